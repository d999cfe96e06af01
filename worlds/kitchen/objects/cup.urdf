<?xml version="1.0"?>
<!-- A cup: 8.8 cm diameter, 10 cm high, 0.25 kg, frame at the centre of its base; the wall stands on the foot. Built from primitives. BSD-3-Clause (the Deimos project). -->
<robot name="cup">
  <material name="cup"><color rgba="0.80 0.25 0.20 1"/></material>
  <link name="cup">
    <inertial><origin xyz="0 0 0.045"/><mass value="0.25"/><inertia ixx="3.300e-04" ixy="0" ixz="0" iyy="3.300e-04" iyz="0" izz="2.400e-04"/></inertial>
    <visual name="cup_base"><origin xyz="0.0000 0.0000 0.0030"/><geometry><cylinder radius="0.0440" length="0.0060"/></geometry><material name="cup"/></visual>
    <!-- The foot collides as two square plates at 45 degrees (MuJoCo gives a cylinder on a box a single contact point, and it rocks). -->
    <collision name="cup_foot0"><origin xyz="0.0000 0.0000 0.0030"/><geometry><box size="0.0620 0.0620 0.0060"/></geometry></collision>
    <collision name="cup_foot1"><origin xyz="0.0000 0.0000 0.0030" rpy="0 0 0.7854"/><geometry><box size="0.0620 0.0620 0.0060"/></geometry></collision>
    <visual name="cup_wall0"><origin xyz="0.0420 0.0000 0.0520" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0040 0.0280 0.0960"/></geometry><material name="cup"/></visual>
    <collision name="cup_wall0"><origin xyz="0.0420 0.0000 0.0520" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0040 0.0280 0.0960"/></geometry></collision>
    <visual name="cup_wall1"><origin xyz="0.0340 0.0247 0.0520" rpy="0.0000 0.0000 0.6283"/><geometry><box size="0.0040 0.0280 0.0960"/></geometry><material name="cup"/></visual>
    <collision name="cup_wall1"><origin xyz="0.0340 0.0247 0.0520" rpy="0.0000 0.0000 0.6283"/><geometry><box size="0.0040 0.0280 0.0960"/></geometry></collision>
    <visual name="cup_wall2"><origin xyz="0.0130 0.0399 0.0520" rpy="0.0000 0.0000 1.2566"/><geometry><box size="0.0040 0.0280 0.0960"/></geometry><material name="cup"/></visual>
    <collision name="cup_wall2"><origin xyz="0.0130 0.0399 0.0520" rpy="0.0000 0.0000 1.2566"/><geometry><box size="0.0040 0.0280 0.0960"/></geometry></collision>
    <visual name="cup_wall3"><origin xyz="-0.0130 0.0399 0.0520" rpy="0.0000 0.0000 1.8850"/><geometry><box size="0.0040 0.0280 0.0960"/></geometry><material name="cup"/></visual>
    <collision name="cup_wall3"><origin xyz="-0.0130 0.0399 0.0520" rpy="0.0000 0.0000 1.8850"/><geometry><box size="0.0040 0.0280 0.0960"/></geometry></collision>
    <visual name="cup_wall4"><origin xyz="-0.0340 0.0247 0.0520" rpy="0.0000 0.0000 2.5133"/><geometry><box size="0.0040 0.0280 0.0960"/></geometry><material name="cup"/></visual>
    <collision name="cup_wall4"><origin xyz="-0.0340 0.0247 0.0520" rpy="0.0000 0.0000 2.5133"/><geometry><box size="0.0040 0.0280 0.0960"/></geometry></collision>
    <visual name="cup_wall5"><origin xyz="-0.0420 0.0000 0.0520" rpy="0.0000 0.0000 3.1416"/><geometry><box size="0.0040 0.0280 0.0960"/></geometry><material name="cup"/></visual>
    <collision name="cup_wall5"><origin xyz="-0.0420 0.0000 0.0520" rpy="0.0000 0.0000 3.1416"/><geometry><box size="0.0040 0.0280 0.0960"/></geometry></collision>
    <visual name="cup_wall6"><origin xyz="-0.0340 -0.0247 0.0520" rpy="0.0000 0.0000 3.7699"/><geometry><box size="0.0040 0.0280 0.0960"/></geometry><material name="cup"/></visual>
    <collision name="cup_wall6"><origin xyz="-0.0340 -0.0247 0.0520" rpy="0.0000 0.0000 3.7699"/><geometry><box size="0.0040 0.0280 0.0960"/></geometry></collision>
    <visual name="cup_wall7"><origin xyz="-0.0130 -0.0399 0.0520" rpy="0.0000 0.0000 4.3982"/><geometry><box size="0.0040 0.0280 0.0960"/></geometry><material name="cup"/></visual>
    <collision name="cup_wall7"><origin xyz="-0.0130 -0.0399 0.0520" rpy="0.0000 0.0000 4.3982"/><geometry><box size="0.0040 0.0280 0.0960"/></geometry></collision>
    <visual name="cup_wall8"><origin xyz="0.0130 -0.0399 0.0520" rpy="0.0000 0.0000 5.0265"/><geometry><box size="0.0040 0.0280 0.0960"/></geometry><material name="cup"/></visual>
    <collision name="cup_wall8"><origin xyz="0.0130 -0.0399 0.0520" rpy="0.0000 0.0000 5.0265"/><geometry><box size="0.0040 0.0280 0.0960"/></geometry></collision>
    <visual name="cup_wall9"><origin xyz="0.0340 -0.0247 0.0520" rpy="0.0000 0.0000 5.6549"/><geometry><box size="0.0040 0.0280 0.0960"/></geometry><material name="cup"/></visual>
    <collision name="cup_wall9"><origin xyz="0.0340 -0.0247 0.0520" rpy="0.0000 0.0000 5.6549"/><geometry><box size="0.0040 0.0280 0.0960"/></geometry></collision>
    <visual name="cup_handle"><origin xyz="0.0580 0.0000 0.0550" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0120 0.0120 0.0600"/></geometry><material name="cup"/></visual>
    <collision name="cup_handle"><origin xyz="0.0580 0.0000 0.0550" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0120 0.0120 0.0600"/></geometry></collision>
  </link>
</robot>
