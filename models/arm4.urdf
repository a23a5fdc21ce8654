<?xml version="1.0"?>
<!--
  arm4: the 4-joint manipulator of Cedro & Janecki, "Determining of Signal Derivatives in
  Identification Problems - FIR Differential Filters" (section "Identification of the Manipulator
  Model"). Rigid, massless links; a point mass m_o at the far end of link o, at distance l_o from its
  joint. theta = [m1, m2, m3, m4, l1, l2, l3, l4] = [50, 25, 15, 5, 0.4, 0.8, 0.6, 0.2] (kg, m).

  The paper's Fig. 3 did not survive, so the geometry is dynid's choice:
  - joint1 turns about the vertical z axis at the base; link1 is horizontal, along its frame's x axis,
    of length l1;
  - joint2, joint3, joint4 have horizontal, parallel axes (y), each at the end of the previous link;
  - links 2-4 lie along their link frame's x axis (all horizontal at q = 0); gravity is -z.
  m1 sits on the axis of joint2, so it appears only through the joint-1 inertia m1*l1^2.
  Point masses: all inertia tags are zero. ABA stays regular because every body carries a mass off
  its joint axis (articulated inertia about joint o is at least m_o*l_o^2 > 0); M(q) is positive
  definite in every pose (tests/test_arm4_model.py: smallest eigenvalue ~0.12 kg*m^2 over 20000
  random poses).
  Limits: positions +-pi (joint1) and +-2.6 rad; velocities 3 rad/s (6 rad/s for the light joint4);
  efforts 1500, 2500, 800, 100 N*m: at least 5x the largest gravity torque of joints 2-4
  (481, 128, 9.8 N*m, arm stretched) with room for the PD transients of the default excitations.
  Visuals: thin cylinders for links, spheres of radius 0.05*(m/5)^(1/3) m for the masses.
-->
<robot name="arm4">
  <material name="link_grey"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="mass_orange"><color rgba="0.95 0.5 0.1 1"/></material>
  <material name="base_dark"><color rgba="0.2 0.2 0.25 1"/></material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.1"/></geometry>
      <material name="base_dark"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" velocity="3.0" effort="1500"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.4 0 0" rpy="0 0 0"/>
      <mass value="50"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.015" length="0.4"/></geometry>
      <material name="link_grey"/>
    </visual>
    <visual>
      <origin xyz="0.4 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.1077"/></geometry>
      <material name="mass_orange"/>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" velocity="3.0" effort="2500"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.8 0 0" rpy="0 0 0"/>
      <mass value="25"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.4 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.015" length="0.8"/></geometry>
      <material name="link_grey"/>
    </visual>
    <visual>
      <origin xyz="0.8 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0855"/></geometry>
      <material name="mass_orange"/>
    </visual>
  </link>

  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.8 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" velocity="3.0" effort="800"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.6 0 0" rpy="0 0 0"/>
      <mass value="15"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.3 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.015" length="0.6"/></geometry>
      <material name="link_grey"/>
    </visual>
    <visual>
      <origin xyz="0.6 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.0721"/></geometry>
      <material name="mass_orange"/>
    </visual>
  </link>

  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.6 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" velocity="6.0" effort="100"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.1 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.015" length="0.2"/></geometry>
      <material name="link_grey"/>
    </visual>
    <visual>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.05"/></geometry>
      <material name="mass_orange"/>
    </visual>
  </link>
</robot>
