# PROVISIONAL numbers, to be replaced by tools/measure_robot.py output.
name: talos
mass: 93.0
urdf: example-robot-data/robots/talos_data/robots/talos_reduced.urdf
torso_height: 1.0
com_height: 0.87
end_effectors:
  left_foot:  {shape: rectangle, size: [0.22, 0.13], frame: left_sole_link, link_box: [0.22, 0.13, 0.1]}
  right_foot: {shape: rectangle, size: [0.22, 0.13], frame: right_sole_link, link_box: [0.22, 0.13, 0.1]}
  left_hand:  {shape: rectangle, size: [0.10, 0.10], frame: gripper_left_base_link, link_box: [0.1, 0.1, 0.1]}
  right_hand: {shape: rectangle, size: [0.10, 0.10], frame: gripper_right_base_link, link_box: [0.1, 0.1, 0.1]}
shoulders:
  left_hand: [0.0, 0.2, 0.45]
  right_hand: [0.0, -0.2, 0.45]
reach:
  foot_distance_max: 0.5
  foot_distance_min: 0.16
  step_height_max: 0.25
  palm_distance: [0.3, 0.65]
  com_offset_max: 0.25
