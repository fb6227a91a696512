# A registry whose part mesh is not there.
units: mm
workpieces:
  - id: 1
    name: bracket
    mesh: {file: meshes/bracket.stl}
    mass: 0.05
