<?xml version="1.0"?>
<!-- The KUKA LBR iiwa 14 R820 for throwplan's built-in robot `iiwa14`, written from
     published values (not a copy of any one file):
     * joint placements and axes, link masses, centres of mass and inertias: the iiwa14
       model of Drake (RobotLocomotion/drake, manipulation/models/iiwa_description,
       BSD-3-Clause), whose values come from the iiwa_stack model; its link lengths are
       KUKA's 0.360 / 0.420 / 0.400 / 0.126 m (base-shoulder, shoulder-elbow,
       elbow-wrist, wrist-media flange);
     * position limits +/-170, 120, 170, 120, 170, 120, 175 deg, velocity limits and
       torque limits (efforts): KUKA, "LBR iiwa" brochure, axis data of the LBR iiwa 14
       R820 (85, 85, 100, 75, 130, 135, 135 deg/s; 320, 320, 176, 176, 110, 40, 40 N m);
     * collision cylinders: an assumption of throwplan, each link's housing from its
       joint to the next joint, radii 45-90 mm (the housings are 120-140 mm across).
     tests/robot/test_urdf.py compares the built-in with Pinocchio's model of this file. -->
<robot name="iiwa14">
  <link name="iiwa_link_0">
    <inertial><origin xyz="-0.1 0 0.07" rpy="0 0 0"/><mass value="5.0"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.03"/></inertial>
    <collision><origin xyz="0 0 0.07875" rpy="0 0 0"/><geometry><cylinder radius="0.09" length="0.1575"/></geometry></collision>
  </link>
  <joint name="iiwa_joint_1" type="revolute">
    <parent link="iiwa_link_0"/><child link="iiwa_link_1"/>
    <origin xyz="0 0 0.1575" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" velocity="1.4835298641951802" effort="320"/>
  </joint>
  <link name="iiwa_link_1">
    <inertial><origin xyz="0 -0.03 0.12" rpy="0 0 0"/><mass value="5.76"/>
      <inertia ixx="0.033" ixy="0" ixz="0" iyy="0.0333" iyz="0" izz="0.0123"/></inertial>
    <collision><origin xyz="0 0 0.10125" rpy="0 0 0"/><geometry><cylinder radius="0.07" length="0.2025"/></geometry></collision>
  </link>
  <joint name="iiwa_joint_2" type="revolute">
    <parent link="iiwa_link_1"/><child link="iiwa_link_2"/>
    <origin xyz="0 0 0.2025" rpy="1.5707963267948966 0 3.141592653589793"/><axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" velocity="1.4835298641951802" effort="320"/>
  </joint>
  <link name="iiwa_link_2">
    <inertial><origin xyz="0.0003 0.059 0.042" rpy="0 0 0"/><mass value="6.35"/>
      <inertia ixx="0.0305" ixy="0" ixz="0" iyy="0.0304" iyz="0" izz="0.011"/></inertial>
    <collision><origin xyz="0 0.10225 0" rpy="-1.5707963267948966 0 0"/><geometry><cylinder radius="0.07" length="0.2045"/></geometry></collision>
  </link>
  <joint name="iiwa_joint_3" type="revolute">
    <parent link="iiwa_link_2"/><child link="iiwa_link_3"/>
    <origin xyz="0 0.2045 0" rpy="1.5707963267948966 0 3.141592653589793"/><axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" velocity="1.7453292519943295" effort="176"/>
  </joint>
  <link name="iiwa_link_3">
    <inertial><origin xyz="0 0.03 0.13" rpy="0 0 0"/><mass value="3.5"/>
      <inertia ixx="0.025" ixy="0" ixz="0" iyy="0.0238" iyz="0" izz="0.0076"/></inertial>
    <collision><origin xyz="0 0 0.10775" rpy="0 0 0"/><geometry><cylinder radius="0.065" length="0.2155"/></geometry></collision>
  </link>
  <joint name="iiwa_joint_4" type="revolute">
    <parent link="iiwa_link_3"/><child link="iiwa_link_4"/>
    <origin xyz="0 0 0.2155" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" velocity="1.3089969389957472" effort="176"/>
  </joint>
  <link name="iiwa_link_4">
    <inertial><origin xyz="0 0.067 0.034" rpy="0 0 0"/><mass value="3.5"/>
      <inertia ixx="0.017" ixy="0" ixz="0" iyy="0.0164" iyz="0" izz="0.006"/></inertial>
    <collision><origin xyz="0 0.09225 0" rpy="-1.5707963267948966 0 0"/><geometry><cylinder radius="0.065" length="0.1845"/></geometry></collision>
  </link>
  <joint name="iiwa_joint_5" type="revolute">
    <parent link="iiwa_link_4"/><child link="iiwa_link_5"/>
    <origin xyz="0 0.1845 0" rpy="-1.5707963267948966 3.141592653589793 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" velocity="2.2689280275926285" effort="110"/>
  </joint>
  <link name="iiwa_link_5">
    <inertial><origin xyz="0.0001 0.021 0.076" rpy="0 0 0"/><mass value="3.5"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.0087" iyz="0" izz="0.00449"/></inertial>
    <collision><origin xyz="0 0 0.10775" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.2155"/></geometry></collision>
  </link>
  <joint name="iiwa_joint_6" type="revolute">
    <parent link="iiwa_link_5"/><child link="iiwa_link_6"/>
    <origin xyz="0 0 0.2155" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" velocity="2.356194490192345" effort="40"/>
  </joint>
  <link name="iiwa_link_6">
    <inertial><origin xyz="0 0.0006 0.0004" rpy="0 0 0"/><mass value="1.8"/>
      <inertia ixx="0.0049" ixy="0" ixz="0" iyy="0.0047" iyz="0" izz="0.0036"/></inertial>
    <collision><origin xyz="0 0.0405 0" rpy="-1.5707963267948966 0 0"/><geometry><cylinder radius="0.06" length="0.081"/></geometry></collision>
  </link>
  <joint name="iiwa_joint_7" type="revolute">
    <parent link="iiwa_link_6"/><child link="iiwa_link_7"/>
    <origin xyz="0 0.081 0" rpy="-1.5707963267948966 3.141592653589793 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.0543261909900767" upper="3.0543261909900767" velocity="2.356194490192345" effort="40"/>
  </joint>
  <link name="iiwa_link_7">
    <inertial><origin xyz="0 0 0.02" rpy="0 0 0"/><mass value="1.2"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <collision><origin xyz="0 0 0.0225" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.045"/></geometry></collision>
  </link>
  <!-- The media flange: 45 mm beyond joint 7's frame (0.126 m from the wrist point). -->
  <joint name="iiwa_joint_ee" type="fixed">
    <parent link="iiwa_link_7"/><child link="iiwa_link_ee"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
  </joint>
  <link name="iiwa_link_ee">
    <inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
  </link>
</robot>
