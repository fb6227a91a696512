# A box (the default cell's type 1) whose only grasps are on its two end faces (normals ±x): lying flat in a
# bin, every grasp approaches sideways, so the detection finds the boxes and can grasp none of them.
units: mm
workpieces:
  - id: 1
    name: end_grasp_box
    shape: {type: box, size: [60, 40, 25]}
    mass: 0.10
    symmetries:
      discrete: [{axis: [1, 0, 0], order: 2}, {axis: [0, 1, 0], order: 2}, {axis: [0, 0, 1], order: 2}]
    grasps:
      vacuum:
        - {point: [30, 0, 0], normal: [1, 0, 0]}
        - {point: [-30, 0, 0], normal: [-1, 0, 0]}
