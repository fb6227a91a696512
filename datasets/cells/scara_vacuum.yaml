# A 4-axis SCARA (0.325 + 0.275 m arms, 200 mm quill; synthetic dynamics) with a vacuum cup, picking top-down:
# raised on a pedestal so that the quill's stroke spans the bin floor to above the bin, a shallow bin and an
# 8-pocket tray inside its 0.17-0.6 m annulus. Every other key as in default.yaml, which documents them
# (hw_sim/include/hcm/hw_sim/cell_config.hpp). Run: hcm demo --cell <this file>.
# Units: m, rad, s, kg. Poses: {position: [x, y, z], rpy: [roll, pitch, yaw]} in the world frame (FrameId 0,
# the work-area origin); rpy may be omitted (no rotation). Paths are relative to datasets/.
# Seeds: the scene uses `seed`, the plant seed+1, the surrounding sensor seed+2, the WS sensor seed+3.
cell:
  name: scara_vacuum
  seed: 42
  noise_profile: N1          # depth camera profile (N0 ideal, N1 industrial, N2 Kinect-like)
  rate_hz: 1000              # world step rate
  robot:
    urdf: robots/scara_vacuum.urdf
    base: {position: [0.0, 0.0, 0.185]}   # on a pedestal: the 200 mm quill stroke spans bin floor to lift
    end_effector: vacuum     # vacuum | parallel_jaw
    initial_q: [-2.0, 1.5, 0.0, 0.0]   # arm swung aside, quill up: clear of the bin camera's view
    plant:                   # the "true" arm, unknown in detail to the controller
      mass_scale: 1.05
      unknown_payload_mass: 0.0
      viscous: 0.05          # N m s/rad, every joint (the tool-yaw joint turns at up to 40 rad/s)
      coulomb: 0.02          # N m, every joint (smoothed; the tool-yaw joint has 5 g m² of inertia)
      encoder_resolution: 1.0e-5
      encoder_noise: 0.0
      velocity_noise: 0.0
      command_delay: false
  table: {pose: {position: [0.3, 0.2, 0.0]}, size: [1.6, 1.4, 0.05]}   # pose: centre of the top face
  bins:                      # pose: centre of the outer bottom face; size: outer
    - {name: bin, pose: {position: [0.4, 0.0, 0.0]}, size: [0.32, 0.26, 0.08], wall: 0.01, floor: 0.01}
  trays:
    - {name: tray, pose: {position: [-0.05, 0.4, 0.0]}, size: [0.44, 0.22, 0.05], wall: 0.005, floor: 0.005,
       pockets: [4, 2], divider: 0.004}   # a kitting tray: 8 pockets of 11 x 10 cm
  obstacles:                 # known: part of the static cell; unknown: seen by the WS/surrounding sensors
    - {name: post, shape: cylinder, pose: {position: [-0.5, 0.6, 0.5]}, radius: 0.05, length: 1.0, known: true}
    - {name: cart, shape: box, pose: {position: [1.3, -1.0, 0.4]}, size: [0.5, 0.4, 0.8], known: false,
       appear: 22.0, vanish: 30.0}
    # Someone puts a box down between the bin and the tray for a while: it stands on a planned path.
    - {name: parcel, shape: box, pose: {position: [0.28, 0.28, 0.07]}, size: [0.14, 0.14, 0.14], known: false,
       appear: 14.0, vanish: 26.0}
  cameras:                   # parsed and stored; the depth cameras use them
    - {name: bin_camera, frame_id: 10, pose: {position: [0.4, 0.0, 1.0], rpy: [3.141592653589793, 0.0, 0.0]},
       width: 640, height: 480, fx: 600.0, fy: 600.0, cx: 319.5, cy: 239.5, rate_hz: 0}
    - {name: tray_camera, frame_id: 11, pose: {position: [-0.05, 0.4, 1.0], rpy: [3.141592653589793, 0.0, 0.0]},
       width: 640, height: 480, fx: 600.0, fy: 600.0, cx: 319.5, cy: 239.5, rate_hz: 0}
  workpieces:
    # drop: flat, non-overlapping drops, as a dozen parts lie in a real bin; physics: Bullet settling, whose
    # leaning piles (earlier parts are kept static) are steeper than that (the dataset generator uses it).
    placement: drop
    # Parts are defined once, in the workpiece registry (mesh, units, mass, symmetries, grasps); the cell
    # names them by id.
    registry: workpieces/parts.yaml
    fill:
      - {container: bin, type: 1, count: 3}
      - {container: bin, type: 2, count: 3}
  people:
    - name: worker
      appear: 2.0
      vanish: 20.0
      waypoints:             # position: torso axis on the floor; heading about +z; reach 0 (arm down) .. 1
        - {t: 2.0, position: [2.5, -1.5], heading: 2.356, reach: 0.0}
        - {t: 8.0, position: [1.3, 0.0], heading: 3.1416, reach: 0.0}
        - {t: 9.0, position: [1.3, 0.0], heading: 3.1416, reach: 1.0}
        - {t: 11.0, position: [1.3, 0.0], heading: 3.1416, reach: 1.0}
        - {t: 12.0, position: [1.3, 0.0], heading: 0.785, reach: 0.0}
        - {t: 18.0, position: [2.5, 1.5], heading: 0.785, reach: 0.0}
  surrounding_sensor:
    rate_hz: 30
    max_areas: 16
    latency: 0.0
    detect_obstacles: true
    areas:                   # set at start; the function replaces them with SetMonitoringAreas
      - {category: caution, start: [-2.0, -2.0, 0.0], end: [2.0, 2.0, 2.2]}
      - {category: warning, start: [-1.5, -1.5, 0.0], end: [1.5, 1.5, 2.2]}
      - {category: danger, start: [-1.0, -1.0, 0.0], end: [1.0, 1.0, 2.2]}
    faults: {dropout_probability: 0.0, stale_probability: 0.0, late_probability: 0.0, late_delay: 0.2,
             dropout_windows: []}
  ws_sensor:
    frame_id: 20
    pose: {position: [0.3, 0.0, 2.5], rpy: [3.141592653589793, 0.0, 0.0]}
    rate_hz: 30
    latency: 0.0
    points_per_capsule: 32
    points_per_obstacle: 300
    point_noise: 0.005
    max_range: 6.0
    presence_areas:
      - {start: [0.24, -0.13, 0.0], end: [0.56, 0.13, 0.4]}   # above the bin
