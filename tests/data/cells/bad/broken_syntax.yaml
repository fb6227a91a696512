# A flow mapping that is never closed.
cell:
  name: broken
  robot: {urdf: robots/ur5e_vacuum.urdf
  bins: []
