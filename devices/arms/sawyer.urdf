<?xml version="1.0"?>
<!-- generated from devices/arms/sawyer.yaml by softlab_plugins.arms.chain; do not edit -->
<robot name="sawyer">
  <link name="base"/>
  <link name="right_l0"/>
  <joint name="right_j0" type="revolute">
    <parent link="base"/>
    <child link="right_l0"/>
    <origin xyz="0 0 0.080000000000000002" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0503" upper="3.0503" effort="0" velocity="0"/>
  </joint>
  <link name="right_l1"/>
  <joint name="right_j1" type="revolute">
    <parent link="right_l0"/>
    <child link="right_l1"/>
    <origin xyz="0.081000000000000003 0.050000000000000003 0.23699999999999999" rpy="0 1.5707963267948966 1.5707963267948966"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.8095" upper="2.2736" effort="0" velocity="0"/>
  </joint>
  <link name="right_l2"/>
  <joint name="right_j2" type="revolute">
    <parent link="right_l1"/>
    <child link="right_l2"/>
    <origin xyz="0 -0.14000000000000001 0.14249999999999999" rpy="1.5707963267948963 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0426" upper="3.0426" effort="0" velocity="0"/>
  </joint>
  <link name="right_l3"/>
  <joint name="right_j3" type="revolute">
    <parent link="right_l2"/>
    <child link="right_l3"/>
    <origin xyz="0 -0.042000000000000003 0.26000000000000001" rpy="-1.5707963267948963 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0439" upper="3.0439" effort="0" velocity="0"/>
  </joint>
  <link name="right_l4"/>
  <joint name="right_j4" type="revolute">
    <parent link="right_l3"/>
    <child link="right_l4"/>
    <origin xyz="0 -0.125 -0.1265" rpy="1.5707963267948963 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9761" upper="2.9761" effort="0" velocity="0"/>
  </joint>
  <link name="right_l5"/>
  <joint name="right_j5" type="revolute">
    <parent link="right_l4"/>
    <child link="right_l5"/>
    <origin xyz="0 0.031 0.27500000000000002" rpy="-1.5707963267948963 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9761" upper="2.9761" effort="0" velocity="0"/>
  </joint>
  <link name="right_l6"/>
  <joint name="right_j6" type="revolute">
    <parent link="right_l5"/>
    <child link="right_l6"/>
    <origin xyz="0 -0.11 0.1053" rpy="-1.5707969776070407 -0.17453006694042852 -3.1415852146505014"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" effort="0" velocity="0"/>
  </joint>
  <link name="right_hand"/>
  <joint name="right_hand_fixed" type="fixed">
    <parent link="right_l6"/>
    <child link="right_hand"/>
    <origin xyz="0 0 0.024500000000000001" rpy="0 0 0"/>
  </joint>
</robot>
