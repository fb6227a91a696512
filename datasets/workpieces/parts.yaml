# hcm workpiece registry: the procedural parts of the simulated cell plus two mechanical meshes from Debian's
# libcgal-demo data (copied here; CC0 per that package's copyright file). See docs/perception.md.
# Lengths in mm (mesh files too, unless an entry gives unit_scale), masses in kg (else density x volume);
# TCP z points into the part (vacuum cup axis / jaw approach). Symmetries and grasps that are not listed are
# found from the mesh (perception/include/hcm/perception/part_analysis.hpp); `symmetries: none` says there
# are none.
units: mm
end_effector: {cup_radius: 8, cup_length: 20, body_radius: 25, body_length: 100,
               finger_width: 8, finger_depth: 12, finger_length: 40}
workpieces:
  - id: 1
    name: box
    shape: {type: box, size: [60, 40, 25]}
    mass: 0.10
    symmetries:
      discrete: [{axis: [1, 0, 0], order: 2}, {axis: [0, 1, 0], order: 2}, {axis: [0, 0, 1], order: 2}]
    grasps:
      vacuum:
        - {point: [0, 0, 12.5], normal: [0, 0, 1]}
        - {point: [0, 0, -12.5], normal: [0, 0, -1]}
        - {point: [30, 0, 0], normal: [1, 0, 0]}
        - {point: [-30, 0, 0], normal: [-1, 0, 0]}
        - {point: [0, 20, 0], normal: [0, 1, 0]}
        - {point: [0, -20, 0], normal: [0, -1, 0]}
  - id: 2
    name: pin
    shape: {type: pin, radius: 8, length: 70, chamfer: 1}
    mass: 0.03
    symmetries:
      discrete: [{axis: [1, 0, 0], order: 2}]
      continuous: [{axis: [0, 0, 1], offset: [0, 0, 0]}]
    grasps:
      vacuum:
        - {point: [8, 0, 0], normal: [1, 0, 0]}
        - {point: [8, 0, 20], normal: [1, 0, 0]}
        - {point: [8, 0, -20], normal: [1, 0, 0]}
      parallel_jaw:
        - {center: [0, 0, 0], closing_axis: [0, 1, 0], approach: [-1, 0, 0], width: 16}
    end_effector: {cup_radius: 4, cup_length: 15, body_radius: 20}
  - id: 3
    name: washer
    shape: {type: washer, outer_radius: 30, inner_radius: 12, thickness: 5}
    symmetries:
      discrete: [{axis: [1, 0, 0], order: 2}]
      continuous: [{axis: [0, 0, 1]}]
    grasps:
      vacuum:
        - {point: [21, 0, 2.5], normal: [0, 0, 1]}
        - {point: [21, 0, -2.5], normal: [0, 0, -1]}
    end_effector: {cup_radius: 6}
  - id: 4
    name: hex_nut
    shape: {type: hex_nut, across_flats: 40, thickness: 18, hole_radius: 10}
    symmetries:
      discrete: [{axis: [0, 0, 1], order: 6}, {axis: [1, 0, 0], order: 2}]  # generators of D6
    grasps:
      vacuum:
        - {point: [0, 15, 9], normal: [0, 0, 1]}
        - {point: [0, -15, 9], normal: [0, 0, 1]}
        - {point: [0, 15, -9], normal: [0, 0, -1]}
        - {point: [0, 20, 0], normal: [0, 1, 0]}
    end_effector: {cup_radius: 4}
  - id: 5
    name: l_bracket
    shape: {type: l_bracket, leg_x: 70, leg_z: 50, width: 40, thickness: 6}
    symmetries: none
    grasps:
      vacuum:
        - {point: [38, 0, 6], normal: [0, 0, 1]}
        - {point: [38, 0, 0], normal: [0, 0, -1]}
        - {point: [6, 0, 40], normal: [1, 0, 0]}    # high enough that the tool body clears the other flange
        - {point: [0, 0, 25], normal: [-1, 0, 0]}
  - id: 6
    name: t_pipe
    shape: {type: t_pipe, outer_radius: 14, inner_radius: 10, run_length: 100, branch_length: 50}
    symmetries:
      discrete: [{axis: [0, 0, 1], order: 2}]
    grasps:
      vacuum:
        - {point: [32, 0, 14], normal: [0, 0, 1]}
        - {point: [-32, 0, 14], normal: [0, 0, 1]}
        - {point: [32, 0, -14], normal: [0, 0, -1]}
      parallel_jaw:
        - {center: [44, 0, 0], closing_axis: [0, 1, 0], approach: [0, 0, -1], width: 28}  # body clears the branch
    # A 40 mm cup: with the standard 20 mm one the tool body (r 25 mm) hits the upright branch (18 mm from
    # the run's grasp points, 36 mm above them).
    end_effector: {cup_radius: 5, cup_length: 40}
  # A mechanical mesh from Debian's libcgal-demo data (data/meshes/joint.off; CC0 1.0 per
  # /usr/share/doc/libcgal-dev/copyright), centred on its bounding box and scaled to a 90 mm diameter
  # (46 x 61 x 58 mm). Grasp points: on its largest flat faces (the nearest surface point to each face's area
  # centroid, from a one-off analysis of the mesh). No symmetry. (Ids 7 and 8 are the dataset config's extra
  # parts, datasets/configs/bin-sim-v1.yaml.)
  - id: 9
    name: joint
    mesh: {file: meshes/joint.off, scale_to_diameter: 90}
    symmetries: none
    grasps:
      vacuum:
        - {point: [-22.9, 0.9, -0.4], normal: [-1, 0, 0]}
        - {point: [-9.5, 0.0, -29.1], normal: [0, 0, -1]}
        - {point: [-6.6, -30.5, 0.0], normal: [0, -1, 0]}
        - {point: [-8.0, 30.5, -3.5], normal: [0, 1, 0]}
        - {point: [-12.9, -5.0, 29.1], normal: [0, 0, 1]}
