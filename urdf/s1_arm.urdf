<?xml version="1.0"?>
<!--
  s1_arm: the two-link laboratory robot of source S1 (SEEDS.md, S1, Table 4), planar, working
  in a HORIZONTAL plane (S1: no gravity; flexdyn.flexarm.FlexArm(..., gravity=None)).

  Table 4 (SI):                     joint/link 1     joint/link 2
    link mass m_i [kg]               0.15268          0.0535
    link length L_i [m]              0.201            0.201
    equivalent inertia Jeq_i         0.17043          0.0064387   [kg m^2]
    arm inertia Jarm_i               0.002035         0.0007204   [kg m^2]
    viscous damping Beq_i            4                1.5         [N m s/rad]
    gear ratio N_i                   100              50
    stiffness Ks_i                   22               2.5         [N m/rad]
    payload (nominal; 0.3 for the robustness case)    0.145 kg at the tip of link 2
  (efficiencies, back-emf and torque constants, resistances: motor electrics, not used by the
  mechanical model; torques are output-shaft torques.)

  Mapping chosen by this project:
    * link i = a uniform slender rod of mass m_i and length L_i: izz = m_i L_i^2 / 12 about its
      centre. Its inertia about the joint is m_i L_i^2 / 3 = 2.0562e-3 and 7.2049e-4 kg m^2,
      i.e. Jarm_i of Table 4 within 1.0 % and 0.01 %: Jarm is read as the link's own inertia
      about its joint and is NOT added again.
    * Jeq_i is the motor + gearbox inertia reflected to the output shaft (the Quanser-style data
      sheet's "equivalent high-gear inertia", already N_i^2 J_motor): it is the izz of a rigid
      HUB at joint i (fixed link hub<i>, at the joint origin), with zero hub mass (Table 4 gives
      no motor masses; hub 2's motor mass riding on link 1's tip is therefore neglected).
      Flexible-LINK reading: as written, the hub rotates with link i's root (rigid joint);
      the s1 study uses FlexArm(hub_rotors="joint"): Jeq_i, a gear-reflected rotor inertia
      N_i^2 J_motor, sits on the joint RATE (kinetic energy Jeq_i thetadot_i^2 / 2, Spong's
      simplification; flexdyn/flexarm/model.py), not on link i's absolute angle.
      Flexible-JOINT reading: FlexibleJoint(stiffness=Ks_i, motor_inertia=None,
      gear_ratio=N_i, motor_damping=Beq_i): the hub's Jeq_i becomes the motor's link-side
      inertia, Ks_i the transmission stiffness, Beq_i the motor-side viscous damping; links rigid.
    * Beq_i: joint viscous damping (S1's Dr) in the flexible-link reading, motor damping in the
      flexible-joint reading.
    * Payload: point mass 0.145 kg (izz 0) at the tip of link 2 (fixed link "payload").
    * Link EI (S1 gives none): EI_1 = 0.6 N m^2 and EI_2 = 0.3 N m^2, i.e. thin spring-steel
      strips (E = 200 GPa) 25 mm wide and 1.13 mm / 0.90 mm thick (EI = E b h^3 / 12); the
      masses stay those of Table 4 (they include clamps and fittings). With the clamped-mass
      assumed modes this gives joints-locked frequencies of a few Hz (flexdyn.flexarm.frequencies:
      1.71, 7.68, 17.9, 72.7 Hz at theta = (0, 0) with the nominal payload and two modes
      per link; flexible-joint reading, motors locked: 2.54 and 17.4 Hz).
    * The s1 study scales this EI by [s1] ei_scale = 5 (EI 3.0 / 1.5 N m^2, strips 1.9 / 1.5 mm
      thick): every elastic frequency x sqrt(5) (locked first mode 26.8 rad/s with the nominal
      payload), eps / 5 = 1.04e-3, a real time-scale separation against the 7-10 1/s slow loop
      (flexdyn/scenario/s1_runner.py docstring, settling study).
    * Kinematics: joints about z, link i along +x of joint i's frame, joint 2 at (0.201, 0, 0),
      frame "tip" at (0.201, 0, 0) of link 2. iyy = izz, ixx = izz / 100 (out-of-plane moments:
      unused by the planar dynamics, physical tensors only). Zero-mass hubs carry a token
      ixx = iyy = izz / 100.
-->
<robot name="s1_arm">
  <link name="base_link"/>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="20"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.1005 0 0" rpy="0 0 0"/>
      <mass value="0.15268"/>
      <inertia ixx="5.14035390e-6" ixy="0" ixz="0" iyy="5.14035390e-4" iyz="0" izz="5.14035390e-4"/>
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
      <mass value="0.0"/>
      <inertia ixx="1.7043e-3" ixy="0" ixz="0" iyy="1.7043e-3" iyz="0" izz="0.17043"/>
    </inertial>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.201 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="20"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.1005 0 0" rpy="0 0 0"/>
      <mass value="0.0535"/>
      <inertia ixx="1.80121125e-6" ixy="0" ixz="0" iyy="1.80121125e-4" iyz="0" izz="1.80121125e-4"/>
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
      <mass value="0.0"/>
      <inertia ixx="6.4387e-5" ixy="0" ixz="0" iyy="6.4387e-5" iyz="0" izz="6.4387e-3"/>
    </inertial>
  </link>
  <joint name="payload_joint" type="fixed">
    <parent link="link2"/>
    <child link="payload"/>
    <origin xyz="0.201 0 0" rpy="0 0 0"/>
  </joint>
  <link name="payload">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.145"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="0.201 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip"/>

  <flexdyn_beam link="link1" EI="0.6"/>
  <flexdyn_beam link="link2" EI="0.3"/>
</robot>
