<?xml version="1.0"?>
<!--
  two_link_flexible: a planar two-link arm with two flexible aluminium links, for AMM/FEM
  comparisons and the rigid-limit test (flexdyn.flexarm). Data chosen by this project.

  Beams (Euler-Bernoulli, bending in the x-y plane, the plane of motion), aluminium
  E = 71 GPa, rho = 2700 kg/m^3, solid rectangle 20 mm wide (z) x 3 mm thick (y, the bending
  direction): A = 6e-5 m^2, Iz = 4.5e-11 m^4, EI = 3.195 N m^2, rho A = 0.162 kg/m.
    link 1: L1 = 0.5 m, m1 = rho A L1 = 0.081 kg,  izz = m1 L1^2/12 = 1.6875e-3 kg m^2
    link 2: L2 = 0.4 m, m2 = rho A L2 = 0.0648 kg, izz = m2 L2^2/12 = 8.64e-4 kg m^2
  The same data are given to flexdyn in the <flexdyn_beam> elements below (ignored by URDF
  parsers); flexdyn.flexarm.read_skeleton checks rho A against mass / L.
  Rigid bodies (fixed joints; Pinocchio merges them into the link inertia, keeping each one's
  inertia on its fixed-joint frame):
    hub1    at joint 1 (rotates with link 1): mass 1.0 kg, izz 1.0e-2 kg m^2 (motor 1 + clamp)
    hub2    at joint 2 (rotates with link 2): mass 0.3 kg, izz 5.0e-4 kg m^2 (motor 2 + clamp)
    payload at the tip of link 2: 0.1 kg, izz 2.0e-5 kg m^2 about its own centre (at the tip)
  Kinematics: joints about z, link i along +x of joint i's frame, joint 2 at (L1, 0, 0),
  frame "tip" at (L2, 0, 0) of link 2. Out-of-plane moments: iyy = izz, ixx = izz/100 (never
  used by the planar dynamics, only to keep the tensors physical).
-->
<robot name="two_link_flexible">
  <link name="base_link"/>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="50" velocity="20"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="0.081"/>
      <inertia ixx="1.6875e-5" ixy="0" ixz="0" iyy="1.6875e-3" iyz="0" izz="1.6875e-3"/>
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
      <mass value="1.0"/>
      <inertia ixx="1.0e-4" ixy="0" ixz="0" iyy="1.0e-2" iyz="0" izz="1.0e-2"/>
    </inertial>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="20" velocity="20"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="0.0648"/>
      <inertia ixx="8.64e-6" ixy="0" ixz="0" iyy="8.64e-4" iyz="0" izz="8.64e-4"/>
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
      <mass value="0.3"/>
      <inertia ixx="5.0e-6" ixy="0" ixz="0" iyy="5.0e-4" iyz="0" izz="5.0e-4"/>
    </inertial>
  </link>
  <joint name="payload_joint" type="fixed">
    <parent link="link2"/>
    <child link="payload"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
  </joint>
  <link name="payload">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="2.0e-5" ixy="0" ixz="0" iyy="2.0e-5" iyz="0" izz="2.0e-5"/>
    </inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip"/>

  <flexdyn_beam link="link1" E="71e9" rho="2700" section="rect:0.02x0.003"/>
  <flexdyn_beam link="link2" E="71e9" rho="2700" section="rect:0.02x0.003"/>
</robot>
