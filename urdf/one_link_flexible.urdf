<?xml version="1.0"?>
<!--
  one_link_flexible: link 1 of two_link_flexible.urdf alone on its hub, free tip (no payload),
  for the single-link checks of the S4 study's group "trajectories" (a hub angle prescribed:
  the link is then a clamped-free beam, whose modes and residual vibration have closed forms).
  Data chosen by this project, the same as two_link_flexible's link 1:
    aluminium E = 71 GPa, rho = 2700 kg/m^3, solid rectangle 20 mm (z) x 3 mm (y, bending):
    EI = 3.195 N m^2, rho A = 0.162 kg/m, L = 0.5 m, m = 0.081 kg, izz = m L^2/12.
    hub1 at the joint: 1.0 kg, izz 1.0e-2 kg m^2.
  Kinematics: joint about z, the link along +x, frame "tip" at (L, 0, 0).
-->
<robot name="one_link_flexible">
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
  <joint name="tip_joint" type="fixed">
    <parent link="link1"/>
    <child link="tip"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip"/>
  <flexdyn_beam link="link1" E="71e9" rho="2700" section="rect:0.02x0.003"/>
</robot>
