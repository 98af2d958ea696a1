<?xml version="1.0"?>
<!--
  s2_space_arm: the two-link flexible manipulator of S2 (Karray, Modi & Chan, 1995; SEEDS.md S2),
  planar, in the orbit plane. Numbers of the source: each link 7.5 m, 1800 kg, a uniform rod
  (I about its joint = m L^2 / 3 = 33 750 kg m^2), first bending frequency 0.16 Hz.
  Chosen by this project (the source gives none of them):
    hub1, hub2: the joint drives, 100 kg each, izz 5000 kg m^2 (link-side equivalent motor
      inertia N^2 J_m of an elastic joint);
    payload at the tip of link 2: 200 kg, izz 100 kg m^2 about its own centre.
  EI below is a placeholder: the study derives each link's EI from the 0.16 Hz of its
  clamped-mass basis (flexdyn.studies.s2.model.derive_stiffness) and replaces it.
  rho A = 1800 / 7.5 = 240 kg/m.
  Kinematics: joints about z, link i along +x of joint i's frame, joint 2 at (7.5, 0, 0),
  frame "tip" at (7.5, 0, 0) of link 2. Out-of-plane moments: iyy = izz, ixx = izz/100.
-->
<robot name="s2_space_arm">
  <link name="base_link"/>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1e6" velocity="1"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="3.75 0 0" rpy="0 0 0"/>
      <mass value="1800"/>
      <inertia ixx="84.375" ixy="0" ixz="0" iyy="8437.5" iyz="0" izz="8437.5"/>
    </inertial>
  </link>
  <joint name="hub1_joint" type="fixed">
    <parent link="link1"/>
    <child link="hub1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="hub1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="100"/>
      <inertia ixx="50" ixy="0" ixz="0" iyy="5000" iyz="0" izz="5000"/>
    </inertial>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="7.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1e6" velocity="1"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="3.75 0 0" rpy="0 0 0"/>
      <mass value="1800"/>
      <inertia ixx="84.375" ixy="0" ixz="0" iyy="8437.5" iyz="0" izz="8437.5"/>
    </inertial>
  </link>
  <joint name="hub2_joint" type="fixed">
    <parent link="link2"/>
    <child link="hub2"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="hub2">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="100"/>
      <inertia ixx="50" ixy="0" ixz="0" iyy="5000" iyz="0" izz="5000"/>
    </inertial>
  </link>
  <joint name="payload_joint" type="fixed">
    <parent link="link2"/>
    <child link="payload"/>
    <origin xyz="7.5 0 0" rpy="0 0 0"/>
  </joint>
  <link name="payload">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="200"/>
      <inertia ixx="1" ixy="0" ixz="0" iyy="100" iyz="0" izz="100"/>
    </inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="7.5 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip"/>

  <flexdyn_beam link="link1" EI="1e6"/>
  <flexdyn_beam link="link2" EI="1e6"/>
</robot>
