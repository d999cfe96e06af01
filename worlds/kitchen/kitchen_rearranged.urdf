<?xml version="1.0"?>
<!-- The Deimos kitchen, rearranged (the island moved towards the -y wall and turned 90 degrees; see kitchen_rearranged.json): room, sink area (counter with a sink basin and a drawer), kitchen island, dining table.
     Built from primitives (edit this file directly), textured by scripts/make-textures; SI units, x towards the sink area, z up. BSD-3-Clause (the Deimos project). -->
<robot name="deimos_kitchen">
  <material name="wood"><color rgba="0.66 0.48 0.32 1"/><texture filename="textures/wood.png"/></material>
  <material name="counter"><color rgba="0.52 0.52 0.54 1"/><texture filename="textures/stone.png"/></material>
  <material name="steel"><color rgba="0.72 0.74 0.77 1"/><texture filename="textures/brushed.png"/></material>
  <material name="floor"><color rgba="0.64 0.61 0.56 1"/><texture filename="textures/tiles.png"/></material>
  <material name="wall"><color rgba="0.90 0.89 0.85 1"/><texture filename="textures/plaster.png"/></material>
  <material name="island"><color rgba="0.32 0.38 0.48 1"/><texture filename="textures/wood.png"/></material>
  <material name="handle"><color rgba="0.2 0.2 0.2 1"/></material>
  <link name="room">
    <visual name="floor"><origin xyz="0.0000 0.0000 -0.0500" rpy="0.0000 0.0000 0.0000"/><geometry><box size="8.0000 8.0000 0.1000"/></geometry><material name="floor"/></visual>
    <collision name="floor"><origin xyz="0.0000 0.0000 -0.0500" rpy="0.0000 0.0000 0.0000"/><geometry><box size="8.0000 8.0000 0.1000"/></geometry></collision>
    <visual name="wall0"><origin xyz="4.0500 0.0000 1.3000" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.1000 8.0000 2.6000"/></geometry><material name="wall"/></visual>
    <collision name="wall0"><origin xyz="4.0500 0.0000 1.3000" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.1000 8.0000 2.6000"/></geometry></collision>
    <visual name="wall1"><origin xyz="-4.0500 0.0000 1.3000" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.1000 8.0000 2.6000"/></geometry><material name="wall"/></visual>
    <collision name="wall1"><origin xyz="-4.0500 0.0000 1.3000" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.1000 8.0000 2.6000"/></geometry></collision>
    <visual name="wall2"><origin xyz="0.0000 4.0500 1.3000" rpy="0.0000 0.0000 0.0000"/><geometry><box size="8.0000 0.1000 2.6000"/></geometry><material name="wall"/></visual>
    <collision name="wall2"><origin xyz="0.0000 4.0500 1.3000" rpy="0.0000 0.0000 0.0000"/><geometry><box size="8.0000 0.1000 2.6000"/></geometry></collision>
    <visual name="wall3"><origin xyz="0.0000 -4.0500 1.3000" rpy="0.0000 0.0000 0.0000"/><geometry><box size="8.0000 0.1000 2.6000"/></geometry><material name="wall"/></visual>
    <collision name="wall3"><origin xyz="0.0000 -4.0500 1.3000" rpy="0.0000 0.0000 0.0000"/><geometry><box size="8.0000 0.1000 2.6000"/></geometry></collision>
  </link>
  <link name="sink_area">
    <visual name="carcass_left"><origin xyz="1.5000 -0.6000 0.4300" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.6000 0.8000 0.8600"/></geometry><material name="wood"/></visual>
    <collision name="carcass_left"><origin xyz="1.5000 -0.6000 0.4300" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.6000 0.8000 0.8600"/></geometry></collision>
    <visual name="carcass_right"><origin xyz="1.5000 0.5500 0.4300" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.6000 0.9000 0.8600"/></geometry><material name="wood"/></visual>
    <collision name="carcass_right"><origin xyz="1.5000 0.5500 0.4300" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.6000 0.9000 0.8600"/></geometry></collision>
    <visual name="carcass_back"><origin xyz="1.7500 -0.0500 0.4300" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.1000 0.3000 0.8600"/></geometry><material name="wood"/></visual>
    <collision name="carcass_back"><origin xyz="1.7500 -0.0500 0.4300" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.1000 0.3000 0.8600"/></geometry></collision>
    <visual name="drawer_floor"><origin xyz="1.4500 -0.0500 0.5300" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.5000 0.3000 0.0200"/></geometry><material name="wood"/></visual>
    <collision name="drawer_floor"><origin xyz="1.4500 -0.0500 0.5300" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.5000 0.3000 0.0200"/></geometry></collision>
    <visual name="top_left"><origin xyz="1.4900 -0.3250 0.8800" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.6200 1.3500 0.0400"/></geometry><material name="counter"/></visual>
    <collision name="top_left"><origin xyz="1.4900 -0.3250 0.8800" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.6200 1.3500 0.0400"/></geometry></collision>
    <visual name="top_right"><origin xyz="1.4900 0.9250 0.8800" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.6200 0.1500 0.0400"/></geometry><material name="counter"/></visual>
    <collision name="top_right"><origin xyz="1.4900 0.9250 0.8800" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.6200 0.1500 0.0400"/></geometry></collision>
    <visual name="top_front"><origin xyz="1.2400 0.6000 0.8800" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.1200 0.5000 0.0400"/></geometry><material name="counter"/></visual>
    <collision name="top_front"><origin xyz="1.2400 0.6000 0.8800" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.1200 0.5000 0.0400"/></geometry></collision>
    <visual name="top_back"><origin xyz="1.7400 0.6000 0.8800" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.1200 0.5000 0.0400"/></geometry><material name="counter"/></visual>
    <collision name="top_back"><origin xyz="1.7400 0.6000 0.8800" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.1200 0.5000 0.0400"/></geometry></collision>
    <visual name="basin_bottom"><origin xyz="1.4900 0.6000 0.7000" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.3800 0.5000 0.0100"/></geometry><material name="steel"/></visual>
    <collision name="basin_bottom"><origin xyz="1.4900 0.6000 0.7000" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.3800 0.5000 0.0100"/></geometry></collision>
    <visual name="basin_wall0"><origin xyz="1.3050 0.6000 0.8000" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0100 0.5000 0.2000"/></geometry><material name="steel"/></visual>
    <collision name="basin_wall0"><origin xyz="1.3050 0.6000 0.8000" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0100 0.5000 0.2000"/></geometry></collision>
    <visual name="basin_wall1"><origin xyz="1.6750 0.6000 0.8000" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0100 0.5000 0.2000"/></geometry><material name="steel"/></visual>
    <collision name="basin_wall1"><origin xyz="1.6750 0.6000 0.8000" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0100 0.5000 0.2000"/></geometry></collision>
    <visual name="basin_wall2"><origin xyz="1.4900 0.3550 0.8000" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.3800 0.0100 0.2000"/></geometry><material name="steel"/></visual>
    <collision name="basin_wall2"><origin xyz="1.4900 0.3550 0.8000" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.3800 0.0100 0.2000"/></geometry></collision>
    <visual name="basin_wall3"><origin xyz="1.4900 0.8450 0.8000" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.3800 0.0100 0.2000"/></geometry><material name="steel"/></visual>
    <collision name="basin_wall3"><origin xyz="1.4900 0.8450 0.8000" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.3800 0.0100 0.2000"/></geometry></collision>
  </link>
  <joint name="sink_area_joint" type="fixed"><parent link="room"/><child link="sink_area"/></joint>
  <link name="drawer">
    <inertial><origin xyz="0 0 0"/><mass value="2.0"/><inertia ixx="5.000e-02" ixy="0" ixz="0" iyy="5.000e-02" iyz="0" izz="8.000e-02"/></inertial>
    <visual name="drawer_bottom"><origin xyz="0.0000 0.0000 -0.0600" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.4800 0.2800 0.0100"/></geometry><material name="wood"/></visual>
    <collision name="drawer_bottom"><origin xyz="0.0000 0.0000 -0.0600" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.4800 0.2800 0.0100"/></geometry></collision>
    <visual name="drawer_front"><origin xyz="-0.2500 0.0000 0.0000" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0200 0.2800 0.1600"/></geometry><material name="wood"/></visual>
    <collision name="drawer_front"><origin xyz="-0.2500 0.0000 0.0000" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0200 0.2800 0.1600"/></geometry></collision>
    <visual name="drawer_back"><origin xyz="0.2300 0.0000 -0.0200" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0200 0.2800 0.1200"/></geometry><material name="wood"/></visual>
    <collision name="drawer_back"><origin xyz="0.2300 0.0000 -0.0200" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0200 0.2800 0.1200"/></geometry></collision>
    <visual name="drawer_left"><origin xyz="0.0000 -0.1350 -0.0200" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.4600 0.0100 0.1200"/></geometry><material name="wood"/></visual>
    <collision name="drawer_left"><origin xyz="0.0000 -0.1350 -0.0200" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.4600 0.0100 0.1200"/></geometry></collision>
    <visual name="drawer_right"><origin xyz="0.0000 0.1350 -0.0200" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.4600 0.0100 0.1200"/></geometry><material name="wood"/></visual>
    <collision name="drawer_right"><origin xyz="0.0000 0.1350 -0.0200" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.4600 0.0100 0.1200"/></geometry></collision>
  </link>
  <joint name="drawer_joint" type="prismatic"><parent link="sink_area"/><child link="drawer"/><origin xyz="1.45 -0.05 0.63"/><axis xyz="-1 0 0"/><limit lower="0" upper="0.4" effort="50" velocity="0.5"/><dynamics damping="5" friction="0.5"/></joint>
  <link name="drawer_handle">
    <inertial><origin xyz="0 0 0"/><mass value="0.1"/><inertia ixx="1.000e-04" ixy="0" ixz="0" iyy="1.000e-04" iyz="0" izz="1.000e-04"/></inertial>
    <visual name="handle_bar"><origin xyz="-0.0300 0.0000 0.0000" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0200 0.1600 0.0200"/></geometry><material name="handle"/></visual>
    <collision name="handle_bar"><origin xyz="-0.0300 0.0000 0.0000" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0200 0.1600 0.0200"/></geometry></collision>
    <visual name="handle_post_left"><origin xyz="-0.0150 -0.0700 0.0000" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0300 0.0100 0.0100"/></geometry><material name="handle"/></visual>
    <collision name="handle_post_left"><origin xyz="-0.0150 -0.0700 0.0000" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0300 0.0100 0.0100"/></geometry></collision>
    <visual name="handle_post_right"><origin xyz="-0.0150 0.0700 0.0000" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0300 0.0100 0.0100"/></geometry><material name="handle"/></visual>
    <collision name="handle_post_right"><origin xyz="-0.0150 0.0700 0.0000" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0300 0.0100 0.0100"/></geometry></collision>
  </link>
  <joint name="drawer_handle_joint" type="fixed"><parent link="drawer"/><child link="drawer_handle"/><origin xyz="-0.26 0 0.02"/></joint>
  <link name="island">
    <visual name="island_body"><origin xyz="-1.5000 0.0000 0.4400" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.9000 1.6000 0.8800"/></geometry><material name="island"/></visual>
    <collision name="island_body"><origin xyz="-1.5000 0.0000 0.4400" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.9000 1.6000 0.8800"/></geometry></collision>
    <visual name="island_top"><origin xyz="-1.5000 0.0000 0.9000" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.9600 1.6600 0.0400"/></geometry><material name="counter"/></visual>
    <collision name="island_top"><origin xyz="-1.5000 0.0000 0.9000" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.9600 1.6600 0.0400"/></geometry></collision>
  </link>
  <joint name="island_joint" type="fixed"><parent link="room"/><child link="island"/><origin xyz="-1.3 -0.5 0" rpy="0 0 1.5707963"/></joint>
  <link name="dining_table">
    <visual name="table_top"><origin xyz="0.0000 2.2000 0.7400" rpy="0.0000 0.0000 0.0000"/><geometry><box size="1.2000 0.8000 0.0400"/></geometry><material name="wood"/></visual>
    <collision name="table_top"><origin xyz="0.0000 2.2000 0.7400" rpy="0.0000 0.0000 0.0000"/><geometry><box size="1.2000 0.8000 0.0400"/></geometry></collision>
    <visual name="table_leg0"><origin xyz="0.5500 1.8500 0.3600" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0500 0.0500 0.7200"/></geometry><material name="wood"/></visual>
    <collision name="table_leg0"><origin xyz="0.5500 1.8500 0.3600" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0500 0.0500 0.7200"/></geometry></collision>
    <visual name="table_leg1"><origin xyz="-0.5500 1.8500 0.3600" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0500 0.0500 0.7200"/></geometry><material name="wood"/></visual>
    <collision name="table_leg1"><origin xyz="-0.5500 1.8500 0.3600" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0500 0.0500 0.7200"/></geometry></collision>
    <visual name="table_leg2"><origin xyz="0.5500 2.5500 0.3600" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0500 0.0500 0.7200"/></geometry><material name="wood"/></visual>
    <collision name="table_leg2"><origin xyz="0.5500 2.5500 0.3600" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0500 0.0500 0.7200"/></geometry></collision>
    <visual name="table_leg3"><origin xyz="-0.5500 2.5500 0.3600" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0500 0.0500 0.7200"/></geometry><material name="wood"/></visual>
    <collision name="table_leg3"><origin xyz="-0.5500 2.5500 0.3600" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0500 0.0500 0.7200"/></geometry></collision>
  </link>
  <joint name="dining_table_joint" type="fixed"><parent link="room"/><child link="dining_table"/></joint>
</robot>
