# A part registered from its CAD file alone: the mesh (an STL in mm) and nothing else. Its mass comes from
# the default density (2700 kg/m^3) times the mesh's volume, its symmetries are found from the mesh and its
# grasps generated (perception/include/hcm/perception/part_analysis.hpp).
units: mm
workpieces:
  - id: 1
    name: cross
    mesh: {file: cross_mm.stl}
