<?xml version="1.0"?>
<!-- Tactile hand of emds_lab: a palm and three fingers (thumb, index, middle) of two
     phalanges each, sized like an Allegro hand (palm 10 x 9 cm, finger bases 10.4 cm apart, fingers 9.4 cm).
     Hand frame = palm link frame: origin on the mounting face (flange), z along the
     approach direction (out of the palm), x from the thumb towards the two fingers.
     Fingers close with positive joint angles. Generated once by a small script;
     edit the numbers here directly. Every phalanx and the palm are tactile links.
     The phalanx inertias include 5e-5 kg m^2 of "armature" (a finger drive's rotor
     inertia): it keeps explicit PD torques stable at dt = 1 ms. The robot is loaded
     with URDF_USE_INERTIA_FROM_FILE so these values are used.
     A distal phalanx is one capsule (radius 9 mm, from its joint to 44 mm): a convex
     primitive, so PyBullet needs no compound of a cylinder and a sphere for it. -->
<robot name="emds_hand">
  <material name="hand_grey"><color rgba="0.3 0.3 0.32 1"/></material>
  <material name="skin"><color rgba="0.95 0.8 0.65 1"/></material>
  <link name="palm">
    <inertial><origin xyz="0 0 0.03"/><mass value="0.4"/><inertia ixx="4.0e-4" ixy="0" ixz="0" iyy="4.2e-4" iyz="0" izz="6.0e-4"/></inertial>
    <visual><origin xyz="0 0 0.01"/><geometry><cylinder radius="0.035" length="0.02"/></geometry><material name="hand_grey"/></visual>
    <visual><origin xyz="0 0 0.035"/><geometry><box size="0.10 0.09 0.03"/></geometry><material name="hand_grey"/></visual>
    <collision><origin xyz="0 0 0.01"/><geometry><cylinder radius="0.035" length="0.02"/></geometry></collision>
    <collision><origin xyz="0 0 0.035"/><geometry><box size="0.10 0.09 0.03"/></geometry></collision>
  </link>
  <joint name="thumb_joint_0" type="revolute">
    <parent link="palm"/><child link="thumb_proximal"/>
    <origin xyz="-0.052 0.0 0.05"/><axis xyz="0 1 0"/>
    <limit lower="-0.4" upper="1.7" effort="2.0" velocity="3.0"/><dynamics damping="0.01"/>
  </joint>
  <link name="thumb_proximal">
    <inertial><origin xyz="0 0 0.025"/><mass value="0.04"/><inertia ixx="5.933e-05" ixy="0" ixz="0" iyy="5.933e-05" iyz="0" izz="5.200e-05"/></inertial>
    <visual><origin xyz="0 0 0.025"/><geometry><cylinder radius="0.01" length="0.05"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0 0 0.025"/><geometry><cylinder radius="0.01" length="0.05"/></geometry></collision>
  </link>
  <joint name="thumb_joint_1" type="revolute">
    <parent link="thumb_proximal"/><child link="thumb_distal"/>
    <origin xyz="0 0 0.05"/><axis xyz="0 1 0"/>
    <limit lower="0.0" upper="1.7" effort="2.0" velocity="3.0"/><dynamics damping="0.01"/>
  </joint>
  <link name="thumb_distal">
    <inertial><origin xyz="0 0 0.0175"/><mass value="0.03"/><inertia ixx="5.545e-05" ixy="0" ixz="0" iyy="5.545e-05" iyz="0" izz="5.122e-05"/></inertial>
    <visual><origin xyz="0 0 0.022"/><geometry><capsule radius="0.009" length="0.026"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0 0 0.022"/><geometry><capsule radius="0.009" length="0.026"/></geometry></collision>
  </link>
  <joint name="index_joint_0" type="revolute">
    <parent link="palm"/><child link="index_proximal"/>
    <origin xyz="0.052 0.028 0.05"/><axis xyz="0 -1 0"/>
    <limit lower="-0.4" upper="1.7" effort="2.0" velocity="3.0"/><dynamics damping="0.01"/>
  </joint>
  <link name="index_proximal">
    <inertial><origin xyz="0 0 0.025"/><mass value="0.04"/><inertia ixx="5.933e-05" ixy="0" ixz="0" iyy="5.933e-05" iyz="0" izz="5.200e-05"/></inertial>
    <visual><origin xyz="0 0 0.025"/><geometry><cylinder radius="0.01" length="0.05"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0 0 0.025"/><geometry><cylinder radius="0.01" length="0.05"/></geometry></collision>
  </link>
  <joint name="index_joint_1" type="revolute">
    <parent link="index_proximal"/><child link="index_distal"/>
    <origin xyz="0 0 0.05"/><axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="1.7" effort="2.0" velocity="3.0"/><dynamics damping="0.01"/>
  </joint>
  <link name="index_distal">
    <inertial><origin xyz="0 0 0.0175"/><mass value="0.03"/><inertia ixx="5.545e-05" ixy="0" ixz="0" iyy="5.545e-05" iyz="0" izz="5.122e-05"/></inertial>
    <visual><origin xyz="0 0 0.022"/><geometry><capsule radius="0.009" length="0.026"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0 0 0.022"/><geometry><capsule radius="0.009" length="0.026"/></geometry></collision>
  </link>
  <joint name="middle_joint_0" type="revolute">
    <parent link="palm"/><child link="middle_proximal"/>
    <origin xyz="0.052 -0.028 0.05"/><axis xyz="0 -1 0"/>
    <limit lower="-0.4" upper="1.7" effort="2.0" velocity="3.0"/><dynamics damping="0.01"/>
  </joint>
  <link name="middle_proximal">
    <inertial><origin xyz="0 0 0.025"/><mass value="0.04"/><inertia ixx="5.933e-05" ixy="0" ixz="0" iyy="5.933e-05" iyz="0" izz="5.200e-05"/></inertial>
    <visual><origin xyz="0 0 0.025"/><geometry><cylinder radius="0.01" length="0.05"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0 0 0.025"/><geometry><cylinder radius="0.01" length="0.05"/></geometry></collision>
  </link>
  <joint name="middle_joint_1" type="revolute">
    <parent link="middle_proximal"/><child link="middle_distal"/>
    <origin xyz="0 0 0.05"/><axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="1.7" effort="2.0" velocity="3.0"/><dynamics damping="0.01"/>
  </joint>
  <link name="middle_distal">
    <inertial><origin xyz="0 0 0.0175"/><mass value="0.03"/><inertia ixx="5.545e-05" ixy="0" ixz="0" iyy="5.545e-05" iyz="0" izz="5.122e-05"/></inertial>
    <visual><origin xyz="0 0 0.022"/><geometry><capsule radius="0.009" length="0.026"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0 0 0.022"/><geometry><capsule radius="0.009" length="0.026"/></geometry></collision>
  </link>
</robot>
