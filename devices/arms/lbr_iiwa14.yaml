# KUKA LBR iiwa 14 R820: the kinematic chain softlab's lbr_iiwa arm plugin uses (thesis ch. 1, the
# left SoftHand's arm in the precision experiment, §1.3.4.2).
#
# Source: the body offsets, orientations, joint limits and home of KUKA's published iiwa 14 URDF as
# given in MuJoCo Menagerie's kuka_iiwa_14/iiwa14.xml (google-deepmind/mujoco_menagerie, Apache-2.0),
# written down here as numbers (the model file itself is not copied). Each joint rotates about the
# local z axis of its body; a body's pose is given relative to its parent (pos in m, quat w x y z,
# not necessarily normalised). Cross-checked against the arm's equivalent DH parameters (d1 0.36,
# d3 0.42, d5 0.40, d7 0.126 m, alpha = ±pi/2) in tests/arms/test_chain.py.
# devices/arms/lbr_iiwa14.urdf is generated from this file (`python -m softlab_plugins.arms.chain`).
format: 1
name: lbr_iiwa14
source: KUKA LBR iiwa 14 R820 URDF, as given in mujoco_menagerie kuka_iiwa_14/iiwa14.xml (Apache-2.0)
base_link: iiwa_link_0
joints:
  - {name: iiwa_joint_1, link: iiwa_link_1, pos: [0, 0, 0.1575], quat: [1, 0, 0, 0], axis: [0, 0, 1], lower: -2.96706, upper: 2.96706}
  - {name: iiwa_joint_2, link: iiwa_link_2, pos: [0, 0, 0.2025], quat: [0, 0, 1, 1], axis: [0, 0, 1], lower: -2.0944, upper: 2.0944}
  - {name: iiwa_joint_3, link: iiwa_link_3, pos: [0, 0.2045, 0], quat: [0, 0, 1, 1], axis: [0, 0, 1], lower: -2.96706, upper: 2.96706}
  - {name: iiwa_joint_4, link: iiwa_link_4, pos: [0, 0, 0.2155], quat: [1, 1, 0, 0], axis: [0, 0, 1], lower: -2.0944, upper: 2.0944}
  - {name: iiwa_joint_5, link: iiwa_link_5, pos: [0, 0.1845, 0], quat: [0, 0, 1, 1], axis: [0, 0, 1], lower: -2.96706, upper: 2.96706}
  - {name: iiwa_joint_6, link: iiwa_link_6, pos: [0, 0, 0.2155], quat: [1, 1, 0, 0], axis: [0, 0, 1], lower: -2.0944, upper: 2.0944}
  - {name: iiwa_joint_7, link: iiwa_link_7, pos: [0, 0.081, 0], quat: [0, 0, 1, 1], axis: [0, 0, 1], lower: -3.05433, upper: 3.05433}
flange: {link: iiwa_link_ee, pos: [0, 0, 0.045], quat: [1, 0, 0, 0]}
home: [0, 0.785398, 0, -1.5708, 0, 0, 0]
