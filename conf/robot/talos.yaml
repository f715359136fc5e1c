# Talos, measured by tools/measure_robot.py from example-robot-data's talos_reduced.urdf
# (pinocchio, SRDF half_sitting posture). Regenerate: python tools/measure_robot.py --write conf/robot/talos.yaml
name: talos
mass: 90.3  # pin.computeTotalMass of the URDF (kg)
urdf: example-robot-data/robots/talos_data/robots/talos_reduced.urdf
torso_height: 1.019  # z_offset (Eq. 3.1): base_link height above the sole frames in half-sitting
com_height: 0.877  # CoM height above the soles in half-sitting
end_effectors:
  # feet: size = xy extent of the flat sole face (collision mesh of leg_*_6_link, vertices within 1 mm of its bottom) in the sole frame: 0.195 x 0.117 (centre [-0.005, 0.003]; whole outline with the rounded rim 0.221 x 0.134); link_box = that mesh's bounding box centred on the sole frame
  left_foot: {shape: rectangle, size: [0.2, 0.12], frame: left_sole_link, link_box: [0.24, 0.14, 0.17]}
  right_foot: {shape: rectangle, size: [0.2, 0.12], frame: right_sole_link, link_box: [0.24, 0.14, 0.17]}
  # hands: Talos has a gripper, no flat palm; the palm contact is the end face of its 3 fixed fingers: size = xy extent of the fingertip meshes' flat bottom (1 mm) = 0.095 x 0.100; frame = gripper base (its z points back up the forearm); frame_offset = footprint centre in that frame; link_box = bounding box of the hand's rigid body (arm_*_7_link subtree: wrist, F/T sensor, gripper) centred on the footprint
  left_hand: {shape: rectangle, size: [0.09, 0.1], frame: gripper_left_base_link, frame_offset: [0, 0, -0.152], link_box: [0.12, 0.18, 0.27]}
  right_hand: {shape: rectangle, size: [0.09, 0.1], frame: gripper_right_base_link, frame_offset: [0, 0, -0.152], link_box: [0.12, 0.18, 0.27]}
shoulders:  # shoulder ball centre (arm_*_2/arm_*_3 joint axes intersect) in the Eq. 3.1 torso frame, half-sitting
  left_hand: [-0.019, 0.291, 0.351]
  right_hand: [-0.019, -0.291, 0.351]
reach:
  # legs: hip width w=0.170, hip height z_h=0.748, ankle height z_a=0.107, straight leg L=0.380+0.325=0.705
  foot_distance_max: 0.76  # w + 2*sqrt(L^2-(z_h-z_a)^2) = 0.756: legs straight and splayed sideways, pelvis at half-sitting height (one foot ahead: 0.610); placo IK, pelvis held: 0.98x ok, 1.2x infeasible
  foot_distance_min: 0.15  # sole outline width 0.134 + 0.02 m gap: side by side the soles do not touch
  step_height_max: 0.37  # placo IK bisection: one foot raised (and x ahead), CoM over each foot in turn, joint limits, no new self-collision (x=0: 0.356, x=0.15: 0.369, x=0.3: 0.331)
  palm_distance: [0.40, 0.79]  # shoulder point -> palm face: min = elbow at its -135 deg limit, straight wrist (0.400); max = arm fully stretched (0.781)
  com_offset_max: 0.28  # placo IK bisection: half the widest foot separation at which the CoM can be held above one foot, by direction/foot (sideways/left: 0.204, sideways/right: 0.201, ahead/left: 0.279, ahead/right: 0.279, diagonal/left: 0.222, diagonal/right: 0.219); for information, CoM lean holdable with the feet in half-sitting, by azimuth deg: 0: 0.48, 90: 0.22, 180: 0.51, 270: 0.22
