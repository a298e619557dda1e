<?xml version="1.0" encoding="utf-8"?>
<!--
  Three-finger gripper with a single degree of freedom (the paper's "motor-driven three-finger
  gripper with a single degree of freedom"), written for gmm_grasp.  Mesh-free: boxes and a
  cylinder.  Every length in metres, masses in kg.

  Frames
  * gripper_palm: the mounting frame.  gmm_grasp.sim.world composes this file onto the UR3's
    tool0 (the flange) with a fixed joint, so gripper_palm's z axis is the tool axis, pointing
    away from the flange (down for a top-down grasp).
  * finger_<i>_joint (i = 0, 1, 2): prismatic, at the palm's lower face, rotated 0, 120, 240 deg
    about the tool axis from tool0's x axis.  Joint value s in [0, 0.026] is the inward travel:
    the fingertip pad's inner face sits at radius 0.032 - s from the tool axis.
    Open (s = 0): pad span 2 x 32 = 64 mm.  Closed (s = 0.026): span 2 x 6 = 12 mm.
  * gripper_tcp: the tool centre point, on the tool axis at mid-height of the pads,
    0.173 m from the flange (Layout.tcp_offset; world.py adds a spacer for any difference).

  Single degree of freedom: pybullet has no mimic joints.  world.py drives finger_0_joint with
  one position motor (5 N, 0.1 m/s: the joints' effort and velocity limits below) and couples
  finger_1_joint and finger_2_joint to it with two JOINT_GEAR constraints (ratio: equal travel),
  like the scroll of a self-centring chuck.

  Geometry of each finger (in its joint frame: x radially outward, z along the tool axis)
  * bar: 8 mm (radial) x 14 mm (tangential) x 106 mm, from the palm's face (z = 0.075 from the
    flange) down to the fingertip (z = 0.181);
  * pad: 3 mm x 14 mm x 16 mm, protruding inward from the bar's lower end, centred at the TCP
    height (z = 0.173 from the flange); high-friction rubber: lateral_friction 1.0.
  With the TCP at the block's mid-height (15 mm) the pads cover 7-23 mm of the 30 mm block and the
  fingertips clear the table by 7 mm, so a grasp pose up to ~7 mm too low still ends freely.
  pybullet applies one friction coefficient per link, so the whole finger link carries the pad's
  coefficient; only the pad can touch a block resting on the table (the bar above it is recessed
  by 3 mm).
-->
<robot name="three_finger_gripper">
  <material name="gripper_grey"><color rgba="0.25 0.25 0.28 1"/></material>
  <material name="finger_grey"><color rgba="0.70 0.70 0.72 1"/></material>
  <material name="pad_black"><color rgba="0.05 0.05 0.05 1"/></material>

  <link name="gripper_palm">
    <inertial>
      <origin xyz="0 0 0.0375" rpy="0 0 0"/>
      <mass value="0.5"/>
      <!-- solid cylinder r = 0.045, h = 0.075 -->
      <inertia ixx="4.875e-4" iyy="4.875e-4" izz="5.0625e-4" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0375" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.075"/></geometry>
      <material name="gripper_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0375" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.075"/></geometry>
    </collision>
  </link>

  <link name="gripper_tcp">
    <inertial>
      <mass value="0"/>
      <inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="gripper_tcp_joint" type="fixed">
    <parent link="gripper_palm"/>
    <child link="gripper_tcp"/>
    <origin xyz="0 0 0.173" rpy="0 0 0"/>
  </joint>

  <!-- finger 0: along tool0's x axis -->
  <joint name="finger_0_joint" type="prismatic">
    <parent link="gripper_palm"/>
    <child link="finger_0"/>
    <origin xyz="0 0 0.075" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="0.0" upper="0.026" effort="5.0" velocity="0.1"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="finger_0">
    <contact><lateral_friction value="1.0"/><spinning_friction value="0.002"/></contact>
    <inertial>
      <origin xyz="0.039 0 0.053" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="3.81e-5" iyy="3.77e-5" izz="8.7e-7" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.039 0 0.053" rpy="0 0 0"/>
      <geometry><box size="0.008 0.014 0.106"/></geometry>
      <material name="finger_grey"/>
    </visual>
    <visual>
      <origin xyz="0.0335 0 0.098" rpy="0 0 0"/>
      <geometry><box size="0.003 0.014 0.016"/></geometry>
      <material name="pad_black"/>
    </visual>
    <collision>
      <origin xyz="0.039 0 0.053" rpy="0 0 0"/>
      <geometry><box size="0.008 0.014 0.106"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.0335 0 0.098" rpy="0 0 0"/>
      <geometry><box size="0.003 0.014 0.016"/></geometry>
    </collision>
  </link>

  <!-- finger 1: 120 deg about the tool axis -->
  <joint name="finger_1_joint" type="prismatic">
    <parent link="gripper_palm"/>
    <child link="finger_1"/>
    <origin xyz="0 0 0.075" rpy="0 0 2.0943951023931953"/>
    <axis xyz="-1 0 0"/>
    <limit lower="0.0" upper="0.026" effort="5.0" velocity="0.1"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="finger_1">
    <contact><lateral_friction value="1.0"/><spinning_friction value="0.002"/></contact>
    <inertial>
      <origin xyz="0.039 0 0.053" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="3.81e-5" iyy="3.77e-5" izz="8.7e-7" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.039 0 0.053" rpy="0 0 0"/>
      <geometry><box size="0.008 0.014 0.106"/></geometry>
      <material name="finger_grey"/>
    </visual>
    <visual>
      <origin xyz="0.0335 0 0.098" rpy="0 0 0"/>
      <geometry><box size="0.003 0.014 0.016"/></geometry>
      <material name="pad_black"/>
    </visual>
    <collision>
      <origin xyz="0.039 0 0.053" rpy="0 0 0"/>
      <geometry><box size="0.008 0.014 0.106"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.0335 0 0.098" rpy="0 0 0"/>
      <geometry><box size="0.003 0.014 0.016"/></geometry>
    </collision>
  </link>

  <!-- finger 2: 240 deg about the tool axis -->
  <joint name="finger_2_joint" type="prismatic">
    <parent link="gripper_palm"/>
    <child link="finger_2"/>
    <origin xyz="0 0 0.075" rpy="0 0 4.1887902047863905"/>
    <axis xyz="-1 0 0"/>
    <limit lower="0.0" upper="0.026" effort="5.0" velocity="0.1"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="finger_2">
    <contact><lateral_friction value="1.0"/><spinning_friction value="0.002"/></contact>
    <inertial>
      <origin xyz="0.039 0 0.053" rpy="0 0 0"/>
      <mass value="0.04"/>
      <inertia ixx="3.81e-5" iyy="3.77e-5" izz="8.7e-7" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.039 0 0.053" rpy="0 0 0"/>
      <geometry><box size="0.008 0.014 0.106"/></geometry>
      <material name="finger_grey"/>
    </visual>
    <visual>
      <origin xyz="0.0335 0 0.098" rpy="0 0 0"/>
      <geometry><box size="0.003 0.014 0.016"/></geometry>
      <material name="pad_black"/>
    </visual>
    <collision>
      <origin xyz="0.039 0 0.053" rpy="0 0 0"/>
      <geometry><box size="0.008 0.014 0.106"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.0335 0 0.098" rpy="0 0 0"/>
      <geometry><box size="0.003 0.014 0.016"/></geometry>
    </collision>
  </link>
</robot>
