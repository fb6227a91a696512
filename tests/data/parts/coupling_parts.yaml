# A part registered from its CAD file alone: no grasps, no symmetries, no size — the mesh (an STL in mm),
# its mass, nothing else. Symmetries are found from the mesh and grasps generated (part_analysis.hpp).
units: mm
workpieces:
  - id: 1
    name: coupling
    mesh: {file: coupling_mm.stl}
    mass: 0.08
