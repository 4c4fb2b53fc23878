<?xml version="1.0"?>
<!-- A 3-link arm for the tests: three revolute joints about y in the vertical plane, a
     prismatic finger (locked by default), a box visual, a mesh that does not exist (drawn
     as a capsule) and a mesh that resolves through package:// (tests/data is the package). -->
<robot name="three_link">
  <material name="blue"><color rgba="0.2 0.3 0.8 1"/></material>
  <link name="base">
    <inertial><origin xyz="0 0 0.05"/><mass value="2.0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><box size="0.1 0.1 0.1"/></geometry><material name="blue"/></visual>
  </link>
  <joint name="mount" type="fixed"><parent link="base"/><child link="shoulder"/><origin xyz="0 0 0.1"/></joint>
  <link name="shoulder">
    <inertial><mass value="0.2"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="j1" type="revolute"><parent link="shoulder"/><child link="link1"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="60" velocity="5"/><dynamics damping="0.05" friction="0.05"/></joint>
  <link name="link1">
    <inertial><origin xyz="0 0 0.2"/><mass value="2.0"/><inertia ixx="0.03" iyy="0.03" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><mesh filename="package://data/meshes/missing_link1.stl"/></geometry></visual>
  </link>
  <joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/><origin xyz="0 0 0.4"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="40" velocity="5"/><dynamics damping="0.05" friction="0.05"/></joint>
  <link name="link2">
    <inertial><origin xyz="0 0 0.15"/><mass value="1.5"/><inertia ixx="0.015" iyy="0.015" izz="0.001" ixy="0" ixz="0.001" iyz="0"/></inertial>
    <visual><geometry><mesh filename="package://data/meshes/tetra.stl"/></geometry></visual>
  </link>
  <joint name="j3" type="revolute"><parent link="link2"/><child link="link3"/><origin xyz="0 0 0.3" rpy="0.1 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="20" velocity="5"/><dynamics damping="0.05" friction="0.05"/></joint>
  <link name="link3">
    <inertial><origin xyz="0.01 0 0.1"/><mass value="1.0"/><inertia ixx="0.006" iyy="0.006" izz="0.0005" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="tool_joint" type="fixed"><parent link="link3"/><child link="tool"/><origin xyz="0 0 0.2"/></joint>
  <link name="tool"/>
  <joint name="finger" type="prismatic"><parent link="link3"/><child link="finger_link"/><origin xyz="0 0 0.2"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.04" effort="10" velocity="1"/></joint>
  <link name="finger_link">
    <inertial><mass value="0.1"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
</robot>
