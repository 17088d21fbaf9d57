<?xml version="1.0"?>
<!-- generated from devices/arms/lbr_iiwa14.yaml by softlab_plugins.arms.chain; do not edit -->
<robot name="lbr_iiwa14">
  <link name="iiwa_link_0"/>
  <link name="iiwa_link_1"/>
  <joint name="iiwa_joint_1" type="revolute">
    <parent link="iiwa_link_0"/>
    <child link="iiwa_link_1"/>
    <origin xyz="0 0 0.1575" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" effort="0" velocity="0"/>
  </joint>
  <link name="iiwa_link_2"/>
  <joint name="iiwa_joint_2" type="revolute">
    <parent link="iiwa_link_1"/>
    <child link="iiwa_link_2"/>
    <origin xyz="0 0 0.20250000000000001" rpy="1.5707963267948963 0 3.1415926535897931"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0944" upper="2.0944" effort="0" velocity="0"/>
  </joint>
  <link name="iiwa_link_3"/>
  <joint name="iiwa_joint_3" type="revolute">
    <parent link="iiwa_link_2"/>
    <child link="iiwa_link_3"/>
    <origin xyz="0 0.20449999999999999 0" rpy="1.5707963267948963 0 3.1415926535897931"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" effort="0" velocity="0"/>
  </joint>
  <link name="iiwa_link_4"/>
  <joint name="iiwa_joint_4" type="revolute">
    <parent link="iiwa_link_3"/>
    <child link="iiwa_link_4"/>
    <origin xyz="0 0 0.2155" rpy="1.5707963267948963 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0944" upper="2.0944" effort="0" velocity="0"/>
  </joint>
  <link name="iiwa_link_5"/>
  <joint name="iiwa_joint_5" type="revolute">
    <parent link="iiwa_link_4"/>
    <child link="iiwa_link_5"/>
    <origin xyz="0 0.1845 0" rpy="1.5707963267948963 0 3.1415926535897931"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" effort="0" velocity="0"/>
  </joint>
  <link name="iiwa_link_6"/>
  <joint name="iiwa_joint_6" type="revolute">
    <parent link="iiwa_link_5"/>
    <child link="iiwa_link_6"/>
    <origin xyz="0 0 0.2155" rpy="1.5707963267948963 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0944" upper="2.0944" effort="0" velocity="0"/>
  </joint>
  <link name="iiwa_link_7"/>
  <joint name="iiwa_joint_7" type="revolute">
    <parent link="iiwa_link_6"/>
    <child link="iiwa_link_7"/>
    <origin xyz="0 0.081000000000000003 0" rpy="1.5707963267948963 0 3.1415926535897931"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.05433" upper="3.05433" effort="0" velocity="0"/>
  </joint>
  <link name="iiwa_link_ee"/>
  <joint name="iiwa_link_ee_fixed" type="fixed">
    <parent link="iiwa_link_7"/>
    <child link="iiwa_link_ee"/>
    <origin xyz="0 0 0.044999999999999998" rpy="0 0 0"/>
  </joint>
</robot>
