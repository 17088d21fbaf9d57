# Rethink Robotics Sawyer (right arm): the kinematic chain softlab's sawyer arm plugin uses (thesis
# ch. 1: the right SoftHand and the RBO Hand 2 on the Sawyer, §1.3).
#
# Source: the body offsets, orientations, joint limits and home of Rethink Robotics' published
# Sawyer URDF (sawyer_description) as given in MuJoCo Menagerie's rethink_robotics_sawyer/sawyer.xml
# (google-deepmind/mujoco_menagerie, Apache-2.0), written down here as numbers (the model file itself
# is not copied). Each joint rotates about the local z axis of its body; a body's pose is given
# relative to its parent (pos in m, quat w x y z, not necessarily normalised). Joint names are the
# Intera SDK's (/robot/joint_states, /robot/limb/right/joint_command).
# devices/arms/sawyer.urdf is generated from this file (`python -m softlab_plugins.arms.chain`).
format: 1
name: sawyer
source: Rethink Robotics Sawyer URDF, as given in mujoco_menagerie rethink_robotics_sawyer/sawyer.xml (Apache-2.0)
base_link: base
joints:
  - {name: right_j0, link: right_l0, pos: [0, 0, 0.08], quat: [1, 0, 0, 0], axis: [0, 0, 1], lower: -3.0503, upper: 3.0503}
  - {name: right_j1, link: right_l1, pos: [0.081, 0.05, 0.237], quat: [1, -1, 1, 1], axis: [0, 0, 1], lower: -3.8095, upper: 2.2736}
  - {name: right_j2, link: right_l2, pos: [0, -0.14, 0.1425], quat: [1, 1, 0, 0], axis: [0, 0, 1], lower: -3.0426, upper: 3.0426}
  - {name: right_j3, link: right_l3, pos: [0, -0.042, 0.26], quat: [1, -1, 0, 0], axis: [0, 0, 1], lower: -3.0439, upper: 3.0439}
  - {name: right_j4, link: right_l4, pos: [0, -0.125, -0.1265], quat: [1, 1, 0, 0], axis: [0, 0, 1], lower: -2.9761, upper: 2.9761}
  - {name: right_j5, link: right_l5, pos: [0, 0.031, 0.275], quat: [1, -1, 0, 0], axis: [0, 0, 1], lower: -2.9761, upper: 2.9761}
  - {name: right_j6, link: right_l6, pos: [0, -0.11, 0.1053], quat: [0.0616248, 0.06163, -0.704416, 0.704416], axis: [0, 0, 1], lower: -4.7124, upper: 4.7124}
flange: {link: right_hand, pos: [0, 0, 0.0245], quat: [1, 0, 0, 0]}
home: [0, -1.18, 0, 2.18, 0, 0.57, 3.3161]
