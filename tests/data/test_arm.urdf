<?xml version="1.0"?>
<!-- Project-written test robot for robots_urdf_test: a base with a fixed sensor, one revolute
     arm hanging off the sensor (so merging must re-attach it), and a massless foot on a fixed
     joint. Numbers are chosen so the merged masses and inertias can be worked out by hand. -->
<robot name="test_arm">
  <material name="grey"><color rgba="0.5 0.5 0.5 1"/></material>
  <joint name="shoulder" type="revolute">
    <parent link="sensor"/>
    <child link="arm"/>
    <origin xyz="0 0.05 0" rpy="0 0 0"/>
    <axis xyz="0 2 0"/>
    <limit lower="-1.0" upper="1.5" effort="12" velocity="7"/>
    <dynamics damping="0.1" friction="0"/>
  </joint>
  <link name="base">
    <visual><geometry><mesh filename="package://nowhere/base.stl"/></geometry></visual>
    <inertial>
      <origin xyz="0.01 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.006"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.2 0.1 0.1"/></geometry>
    </collision>
  </link>
  <joint name="sensor_mount" type="fixed">
    <parent link="base"/>
    <child link="sensor"/>
    <origin xyz="0.1 0 0.05" rpy="0 0 1.5707963267948966"/>
    <axis xyz="0 0 0"/>
  </joint>
  <link name="sensor">
    <inertial>
      <mass value="0.5"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
    <collision><geometry><sphere radius="0.02"/></geometry></collision>
  </link>
  <link name="arm">
    <!-- principal moments 0.01, 0.02, 0.03 about axes rotated 30 degrees about z -->
    <inertial>
      <origin xyz="0 0 -0.1"/>
      <mass value="1.0"/>
      <inertia ixx="0.0125" ixy="-0.004330127018922193" ixz="0" iyy="0.0175" iyz="0" izz="0.03"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.1"/>
      <geometry><cylinder radius="0.03" length="0.2"/></geometry>
    </collision>
  </link>
  <joint name="foot_mount" type="fixed">
    <parent link="arm"/>
    <child link="foot"/>
    <origin xyz="0 0 -0.2"/>
  </joint>
  <link name="foot">
    <collision><geometry><box size="0.05 0.05 0.01"/></geometry></collision>
  </link>
  <transmission name="t1"><type>SimpleTransmission</type></transmission>
</robot>
