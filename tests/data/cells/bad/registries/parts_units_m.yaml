# A registry in metres whose part mesh is in millimetres (no unit_scale).
units: m
workpieces:
  - id: 1
    name: cube
    mesh: {file: ../../../perception/cube_20mm.off}
