<?xml version="1.0"?>
<!-- Probe end effector of emds_lab (Experiment 2): a force-torque sensor housing,
     a 12 cm rod and a sphere tip of 1.5 cm radius, all in one rigid link.
     Probe frame = link frame: origin on the mounting face (flange), z along the rod.
     The tip centre is at z = 0.14 + 0.015 = 0.155 m. -->
<robot name="emds_probe">
  <material name="probe_grey"><color rgba="0.35 0.35 0.38 1"/></material>
  <material name="probe_tip"><color rgba="0.9 0.2 0.2 1"/></material>
  <link name="probe">
    <inertial><origin xyz="0 0 0.06"/><mass value="0.25"/><inertia ixx="4.0e-4" ixy="0" ixz="0" iyy="4.0e-4" iyz="0" izz="1.2e-4"/></inertial>
    <visual><origin xyz="0 0 0.01"/><geometry><cylinder radius="0.03" length="0.02"/></geometry><material name="probe_grey"/></visual>
    <visual><origin xyz="0 0 0.08"/><geometry><cylinder radius="0.008" length="0.12"/></geometry><material name="probe_grey"/></visual>
    <visual><origin xyz="0 0 0.155"/><geometry><sphere radius="0.015"/></geometry><material name="probe_tip"/></visual>
    <collision><origin xyz="0 0 0.01"/><geometry><cylinder radius="0.03" length="0.02"/></geometry></collision>
    <collision><origin xyz="0 0 0.08"/><geometry><cylinder radius="0.008" length="0.12"/></geometry></collision>
    <collision><origin xyz="0 0 0.155"/><geometry><sphere radius="0.015"/></geometry></collision>
  </link>
</robot>
