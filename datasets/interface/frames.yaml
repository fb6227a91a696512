# FrameId registry of the default cell (see docs/interface.md).
# FrameId 0: the world (work-area origin), metres + quaternion [x, y, z, w] — the default for world data.
# FrameId 1: the same world, in millimetres + Euler ZYX degrees (for line controllers that speak mm/deg).
# FrameId 10: the camera over the bin (work detection sensor); 11: the camera over the tray (discharge).
# FrameId 100: the workpiece frame (grasp poses relative to the detected part).
defaults: {world: 0, sensor: 10, workpiece: 100}
frames:
  - {id: 0, name: world, kind: world, position: cartesian_m, orientation: quaternion_xyzw}
  - {id: 1, name: world_mm_deg, kind: world, parent: 0, position: cartesian_mm, orientation: euler_zyx_deg}
  - id: 10
    name: bin_camera
    kind: sensor
    parent: 0
    pose: {position: [0.5, 0.0, 1.2], orientation: [1, 0, 0, 0]}   # looking straight down
  - id: 11
    name: tray_camera
    kind: sensor
    parent: 0
    pose: {position: [0.0, 0.5, 1.0], orientation: [1, 0, 0, 0]}
  - {id: 100, name: workpiece, kind: workpiece}
