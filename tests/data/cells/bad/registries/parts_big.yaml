# A crate-sized part (0.5 x 0.45 x 0.35 m): plausible alone, but no bin of the cell holds it.
units: mm
workpieces:
  - id: 1
    name: crate
    shape: {type: box, size: [500, 450, 350]}
    mass: 2.0
