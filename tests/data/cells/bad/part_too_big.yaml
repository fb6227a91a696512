# A part that does not fit the bin it is filled into (its CAD was exported in the wrong unit, say).
cell:
  name: part_too_big
  robot:
    urdf: robots/ur5e_vacuum.urdf
    initial_q: [0.0, -1.4, 1.6, -1.77, -1.5708, 0.0]
  table: {pose: {position: [0.3, 0.2, 0.0]}, size: [1.6, 1.4, 0.05]}
  bins:
    - {name: bin, pose: {position: [0.5, 0.0, 0.0]}, size: [0.4, 0.3, 0.15]}
  trays:
    - {name: tray, pose: {position: [0.0, 0.5, 0.0]}, size: [0.5, 0.36, 0.05], wall: 0.005, floor: 0.005}
  obstacles:
    - {name: post, shape: cylinder, pose: {position: [-0.5, 0.6, 0.5]}, radius: 0.05, length: 1.0}
  cameras:
    - {name: bin_camera, frame_id: 10, pose: {position: [0.5, 0.0, 1.2], rpy: [3.141592653589793, 0.0, 0.0]}}
    - {name: tray_camera, frame_id: 11, pose: {position: [0.0, 0.5, 1.0], rpy: [3.141592653589793, 0.0, 0.0]}}
  workpieces:
    registry: ../tests/data/cells/bad/registries/parts_big.yaml
    fill:
      - {container: bin, type: 1, count: 4}
