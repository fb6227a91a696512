# Several problems at once: every one is listed.
cell:
  name: several
  robot: {urdf: robots/ur5e_vacuum.urdf}
  bins:
    - {name: bin, pose: {position: [0.5, 0.0, 0.0]}, size: [0.4, -0.3, 0.15]}
    - {name: bin2, pose: {position: [0.5, 0.0, 0.0]}, sise: [0.4, 0.3, 0.15]}
  cameras:
    - {name: bin_camera, frame_id: 10, pose: {position: [0.5, 0.0, 1.2]}, width: 0}
  workpieces:
    types:
      - {id: 1, name: box, shape: box, dimensions: [0.06, 0.04, 0.025]}
