<?xml version="1.0"?>
<!-- The Kinova JACO2 7-DOF spherical-wrist arm (j2s7s300), kinematics only, for amend.
     Written for this project from the published joint origins, axes and limits of the arm
     (see docs/ROBOT.md). Each moving link carries one collision capsule of our own: a
     segment from the link's joint to the next joint (the end effector for link 7) with a
     radius that covers the actuator housing. No meshes, no fingers, no inertia. -->
<robot name="jaco2_j2s7s300">
  <link name="root"/>
  <link name="j2s7s300_link_base"/>
  <joint name="j2s7s300_joint_base" type="fixed">
    <parent link="root"/>
    <child link="j2s7s300_link_base"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="j2s7s300_link_1">
    <collision>
      <origin xyz="0 0 -0.059375" rpy="0 0 0"/>
      <geometry><capsule radius="0.055" length="0.11875"/></geometry>
    </collision>
  </link>
  <joint name="j2s7s300_joint_1" type="continuous">
    <parent link="j2s7s300_link_base"/>
    <child link="j2s7s300_link_1"/>
    <axis xyz="0 0 1"/>
    <origin xyz="0 0 0.15675" rpy="0 3.141592653589793 0"/>
    <limit effort="40" velocity="0.6283185307179586"/>
  </joint>
  <link name="j2s7s300_link_2">
    <collision>
      <origin xyz="0 -0.1025 0" rpy="1.5707963267948966 0 0"/>
      <geometry><capsule radius="0.05" length="0.205"/></geometry>
    </collision>
  </link>
  <joint name="j2s7s300_joint_2" type="revolute">
    <parent link="j2s7s300_link_1"/>
    <child link="j2s7s300_link_2"/>
    <axis xyz="0 0 1"/>
    <origin xyz="0 0.0016 -0.11875" rpy="-1.5707963267948966 0 3.141592653589793"/>
    <limit lower="0.8203047484373349" upper="5.462880558742252" effort="80" velocity="0.6283185307179586"/>
  </joint>
  <link name="j2s7s300_link_3">
    <collision>
      <origin xyz="0 0 -0.1025" rpy="0 0 0"/>
      <geometry><capsule radius="0.045" length="0.205"/></geometry>
    </collision>
  </link>
  <joint name="j2s7s300_joint_3" type="continuous">
    <parent link="j2s7s300_link_2"/>
    <child link="j2s7s300_link_3"/>
    <axis xyz="0 0 1"/>
    <origin xyz="0 -0.205 0" rpy="-1.5707963267948966 0 0"/>
    <limit effort="40" velocity="0.6283185307179586"/>
  </joint>
  <link name="j2s7s300_link_4">
    <collision>
      <origin xyz="0 0.10365 -0.0057" rpy="1.5707963267948966 0 0"/>
      <geometry><capsule radius="0.04" length="0.2073"/></geometry>
    </collision>
  </link>
  <joint name="j2s7s300_joint_4" type="revolute">
    <parent link="j2s7s300_link_3"/>
    <child link="j2s7s300_link_4"/>
    <axis xyz="0 0 1"/>
    <origin xyz="0 0 -0.205" rpy="1.5707963267948966 0 3.141592653589793"/>
    <limit lower="0.5235987755982988" upper="5.759586531581287" effort="40" velocity="0.6283185307179586"/>
  </joint>
  <link name="j2s7s300_link_5">
    <collision>
      <origin xyz="0 0 -0.051875" rpy="0 0 0"/>
      <geometry><capsule radius="0.035" length="0.10375"/></geometry>
    </collision>
  </link>
  <joint name="j2s7s300_joint_5" type="continuous">
    <parent link="j2s7s300_link_4"/>
    <child link="j2s7s300_link_5"/>
    <axis xyz="0 0 1"/>
    <origin xyz="0 0.2073 -0.0114" rpy="-1.5707963267948966 0 3.141592653589793"/>
    <limit effort="20" velocity="0.8377580409572781"/>
  </joint>
  <link name="j2s7s300_link_6">
    <collision>
      <origin xyz="0 0.051875 0" rpy="1.5707963267948966 0 0"/>
      <geometry><capsule radius="0.035" length="0.10375"/></geometry>
    </collision>
  </link>
  <joint name="j2s7s300_joint_6" type="revolute">
    <parent link="j2s7s300_link_5"/>
    <child link="j2s7s300_link_6"/>
    <axis xyz="0 0 1"/>
    <origin xyz="0 0 -0.10375" rpy="1.5707963267948966 0 3.141592653589793"/>
    <limit lower="1.1344640137963142" upper="5.148721293383272" effort="20" velocity="0.8377580409572781"/>
  </joint>
  <link name="j2s7s300_link_7">
    <collision>
      <origin xyz="0 0 -0.08" rpy="0 0 0"/>
      <geometry><capsule radius="0.05" length="0.16"/></geometry>
    </collision>
  </link>
  <joint name="j2s7s300_joint_7" type="continuous">
    <parent link="j2s7s300_link_6"/>
    <child link="j2s7s300_link_7"/>
    <axis xyz="0 0 1"/>
    <origin xyz="0 0.10375 0" rpy="-1.5707963267948966 0 3.141592653589793"/>
    <limit effort="20" velocity="0.8377580409572781"/>
  </joint>
  <link name="j2s7s300_end_effector"/>
  <joint name="j2s7s300_joint_end_effector" type="fixed">
    <parent link="j2s7s300_link_7"/>
    <child link="j2s7s300_end_effector"/>
    <origin xyz="0 0 -0.1600" rpy="3.141592653589793 0 1.5707963267948966"/>
  </joint>
</robot>
