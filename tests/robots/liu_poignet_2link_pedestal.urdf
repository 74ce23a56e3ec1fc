<?xml version="1.0"?>
<!--
  The robot of robots/urdf/liu_poignet_2link.urdf (the same joints, masses and inertias; see
  that file for their sources) with collision geometry, for the contact tests of the MuJoCo
  engine (tests/test_mujoco_contacts.py): a box along each link and the object, and a
  pedestal on the base, a 0.6 m column below the shoulder in the arm's plane (x in
  [-0.04, 0.04], y in [-0.65, -0.05], z in [-0.03, 0.03]). Link 1 touches the pedestal at the
  shoulder by construction (adjacent bodies, never checked); link 2 and the object are two
  joints from the base, so a motion that swings them across the column is a self-collision.
-->
<robot name="liu_poignet_2link_pedestal">

  <material name="base_grey">
    <color rgba="0.35 0.35 0.38 1.0"/>
  </material>
  <material name="joint_black">
    <color rgba="0.1 0.1 0.1 1.0"/>
  </material>
  <material name="link1_blue">
    <color rgba="0.20 0.40 0.80 1.0"/>
  </material>
  <material name="link2_orange">
    <color rgba="0.90 0.55 0.15 1.0"/>
  </material>
  <material name="object_green">
    <color rgba="0.20 0.70 0.30 1.0"/>
  </material>
  <material name="tip_red">
    <color rgba="0.90 0.10 0.10 1.0"/>
  </material>

  <!-- Base (world-fixed root link). No inertia: it does not move. -->
  <link name="base_link">
    <visual>
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <geometry>
        <box size="0.12 0.12 0.02"/>
      </geometry>
      <material name="base_grey"/>
    </visual>
    <visual>
      <origin xyz="0 -0.35 0" rpy="0 0 0"/>
      <geometry>
        <box size="0.08 0.6 0.06"/>
      </geometry>
      <material name="base_grey"/>
    </visual>
    <collision>
      <!-- the pedestal: a column below the shoulder, in the arm's plane -->
      <origin xyz="0 -0.35 0" rpy="0 0 0"/>
      <geometry>
        <box size="0.08 0.6 0.06"/>
      </geometry>
    </collision>
  </link>

  <!-- Joint 1 [A1]: revolute about the base z axis, at the base origin. -->
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- limits: placeholders, not from the paper -->
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="300" velocity="10"/>
  </joint>

  <link name="link1">
    <!-- [paper] m1 = 17.4 kg, CoM l_c1 = 0.068 m along the link (x);
         [A2] izz = iyy = m1 l1^2 / 12 = 17.4 * 0.4318^2 / 12, ixx = 1e-6 (rod axis) -->
    <inertial>
      <origin xyz="0.068 0 0" rpy="0 0 0"/>
      <mass value="17.4"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="0.270354298" iyz="0" izz="0.270354298"/>
    </inertial>
    <visual>
      <!-- joint-1 housing -->
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.035" length="0.06"/>
      </geometry>
      <material name="joint_black"/>
    </visual>
    <visual>
      <!-- rod of length l1 = 0.4318 m [paper] along x -->
      <origin xyz="0.2159 0 0" rpy="0 0 0"/>
      <geometry>
        <box size="0.4318 0.04 0.03"/>
      </geometry>
      <material name="link1_blue"/>
    </visual>
    <collision>
      <origin xyz="0.2159 0 0" rpy="0 0 0"/>
      <geometry>
        <box size="0.4318 0.04 0.03"/>
      </geometry>
    </collision>
  </link>

  <!-- Joint 2 [A1]: revolute about z, at the end of link 1: origin x = l1 = 0.4318 m [paper]. -->
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.4318 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- limits: placeholders, not from the paper -->
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="300" velocity="10"/>
  </joint>

  <link name="link2">
    <!-- [paper] m2 = 4.8 kg, CoM l_c2 = 0.07 m along the link (x);
         [A2] izz = iyy = m2 l2^2 / 12 = 4.8 * 0.4318^2 / 12, ixx = 1e-6 (rod axis) -->
    <inertial>
      <origin xyz="0.07 0 0" rpy="0 0 0"/>
      <mass value="4.8"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="0.074580496" iyz="0" izz="0.074580496"/>
    </inertial>
    <visual>
      <!-- joint-2 housing -->
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.03" length="0.05"/>
      </geometry>
      <material name="joint_black"/>
    </visual>
    <visual>
      <!-- rod of length l2 = 0.4318 m [paper] along x -->
      <origin xyz="0.2159 0 0" rpy="0 0 0"/>
      <geometry>
        <box size="0.4318 0.03 0.025"/>
      </geometry>
      <material name="link2_orange"/>
    </visual>
    <collision>
      <origin xyz="0.2159 0 0" rpy="0 0 0"/>
      <geometry>
        <box size="0.4318 0.03 0.025"/>
      </geometry>
    </collision>
  </link>

  <!-- [A3] The grasped object: rigid on link 2's tip (x = l2 = 0.4318 m [paper]), at the grasp
       angle q0 = 30 deg = 0.5235987755982988 rad [paper] about z. -->
  <joint name="object_joint" type="fixed">
    <parent link="link2"/>
    <child link="object"/>
    <origin xyz="0.4318 0 0" rpy="0 0 0.5235987755982988"/>
  </joint>

  <link name="object">
    <!-- [paper] m_o = 2 kg, CoM l_co = 0.1 m along the object (x);
         [A2] izz = iyy = m_o l_o^2 / 12 = 2 * 0.2^2 / 12, ixx = 1e-6 (rod axis) -->
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="0.006666666666666667" iyz="0"
               izz="0.006666666666666667"/>
    </inertial>
    <visual>
      <!-- object of length l_o = 0.2 m [paper] along its own x -->
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <geometry>
        <box size="0.2 0.05 0.05"/>
      </geometry>
      <material name="object_green"/>
    </visual>
    <collision>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <geometry>
        <box size="0.2 0.05 0.05"/>
      </geometry>
    </collision>
  </link>

  <!-- [A4] Task point: the object's far end, defined directly on link 2 at
       (l2 + l_o cos q0, l_o sin q0, 0) = (0.4318 + 0.2 cos 30deg, 0.2 sin 30deg, 0). -->
  <joint name="tip_joint" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="0.6050050807568877 0.1 0" rpy="0 0 0"/>
  </joint>

  <link name="tip">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.015"/>
      </geometry>
      <material name="tip_red"/>
    </visual>
  </link>

</robot>
