<?xml version="1.0"?>
<!-- A bowl: 16 cm diameter, 6 cm high, 0.3 kg, frame at the centre of its base. Built from primitives. BSD-3-Clause (the Deimos project). -->
<robot name="bowl">
  <material name="ceramic"><color rgba="0.95 0.95 0.93 1"/></material>
  <link name="bowl">
    <inertial><origin xyz="0 0 0.02"/><mass value="0.3"/><inertia ixx="5.400e-04" ixy="0" ixz="0" iyy="5.400e-04" iyz="0" izz="9.600e-04"/></inertial>
    <visual name="bowl_base"><origin xyz="0.0000 0.0000 0.0040"/><geometry><box size="0.0900 0.0900 0.0080"/></geometry><material name="ceramic"/></visual>
    <collision name="bowl_base"><origin xyz="0.0000 0.0000 0.0040"/><geometry><box size="0.0900 0.0900 0.0080"/></geometry></collision>
    <visual name="bowl_wall0"><origin xyz="0.0750 0.0000 0.0325" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0060 0.0420 0.0550"/></geometry><material name="ceramic"/></visual>
    <collision name="bowl_wall0"><origin xyz="0.0750 0.0000 0.0325" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0060 0.0420 0.0550"/></geometry></collision>
    <visual name="bowl_wall1"><origin xyz="0.0650 0.0375 0.0325" rpy="0.0000 0.0000 0.5236"/><geometry><box size="0.0060 0.0420 0.0550"/></geometry><material name="ceramic"/></visual>
    <collision name="bowl_wall1"><origin xyz="0.0650 0.0375 0.0325" rpy="0.0000 0.0000 0.5236"/><geometry><box size="0.0060 0.0420 0.0550"/></geometry></collision>
    <visual name="bowl_wall2"><origin xyz="0.0375 0.0650 0.0325" rpy="0.0000 0.0000 1.0472"/><geometry><box size="0.0060 0.0420 0.0550"/></geometry><material name="ceramic"/></visual>
    <collision name="bowl_wall2"><origin xyz="0.0375 0.0650 0.0325" rpy="0.0000 0.0000 1.0472"/><geometry><box size="0.0060 0.0420 0.0550"/></geometry></collision>
    <visual name="bowl_wall3"><origin xyz="0.0000 0.0750 0.0325" rpy="0.0000 0.0000 1.5708"/><geometry><box size="0.0060 0.0420 0.0550"/></geometry><material name="ceramic"/></visual>
    <collision name="bowl_wall3"><origin xyz="0.0000 0.0750 0.0325" rpy="0.0000 0.0000 1.5708"/><geometry><box size="0.0060 0.0420 0.0550"/></geometry></collision>
    <visual name="bowl_wall4"><origin xyz="-0.0375 0.0650 0.0325" rpy="0.0000 0.0000 2.0944"/><geometry><box size="0.0060 0.0420 0.0550"/></geometry><material name="ceramic"/></visual>
    <collision name="bowl_wall4"><origin xyz="-0.0375 0.0650 0.0325" rpy="0.0000 0.0000 2.0944"/><geometry><box size="0.0060 0.0420 0.0550"/></geometry></collision>
    <visual name="bowl_wall5"><origin xyz="-0.0650 0.0375 0.0325" rpy="0.0000 0.0000 2.6180"/><geometry><box size="0.0060 0.0420 0.0550"/></geometry><material name="ceramic"/></visual>
    <collision name="bowl_wall5"><origin xyz="-0.0650 0.0375 0.0325" rpy="0.0000 0.0000 2.6180"/><geometry><box size="0.0060 0.0420 0.0550"/></geometry></collision>
    <visual name="bowl_wall6"><origin xyz="-0.0750 0.0000 0.0325" rpy="0.0000 0.0000 3.1416"/><geometry><box size="0.0060 0.0420 0.0550"/></geometry><material name="ceramic"/></visual>
    <collision name="bowl_wall6"><origin xyz="-0.0750 0.0000 0.0325" rpy="0.0000 0.0000 3.1416"/><geometry><box size="0.0060 0.0420 0.0550"/></geometry></collision>
    <visual name="bowl_wall7"><origin xyz="-0.0650 -0.0375 0.0325" rpy="0.0000 0.0000 3.6652"/><geometry><box size="0.0060 0.0420 0.0550"/></geometry><material name="ceramic"/></visual>
    <collision name="bowl_wall7"><origin xyz="-0.0650 -0.0375 0.0325" rpy="0.0000 0.0000 3.6652"/><geometry><box size="0.0060 0.0420 0.0550"/></geometry></collision>
    <visual name="bowl_wall8"><origin xyz="-0.0375 -0.0650 0.0325" rpy="0.0000 0.0000 4.1888"/><geometry><box size="0.0060 0.0420 0.0550"/></geometry><material name="ceramic"/></visual>
    <collision name="bowl_wall8"><origin xyz="-0.0375 -0.0650 0.0325" rpy="0.0000 0.0000 4.1888"/><geometry><box size="0.0060 0.0420 0.0550"/></geometry></collision>
    <visual name="bowl_wall9"><origin xyz="-0.0000 -0.0750 0.0325" rpy="0.0000 0.0000 4.7124"/><geometry><box size="0.0060 0.0420 0.0550"/></geometry><material name="ceramic"/></visual>
    <collision name="bowl_wall9"><origin xyz="-0.0000 -0.0750 0.0325" rpy="0.0000 0.0000 4.7124"/><geometry><box size="0.0060 0.0420 0.0550"/></geometry></collision>
    <visual name="bowl_wall10"><origin xyz="0.0375 -0.0650 0.0325" rpy="0.0000 0.0000 5.2360"/><geometry><box size="0.0060 0.0420 0.0550"/></geometry><material name="ceramic"/></visual>
    <collision name="bowl_wall10"><origin xyz="0.0375 -0.0650 0.0325" rpy="0.0000 0.0000 5.2360"/><geometry><box size="0.0060 0.0420 0.0550"/></geometry></collision>
    <visual name="bowl_wall11"><origin xyz="0.0650 -0.0375 0.0325" rpy="0.0000 0.0000 5.7596"/><geometry><box size="0.0060 0.0420 0.0550"/></geometry><material name="ceramic"/></visual>
    <collision name="bowl_wall11"><origin xyz="0.0650 -0.0375 0.0325" rpy="0.0000 0.0000 5.7596"/><geometry><box size="0.0060 0.0420 0.0550"/></geometry></collision>
  </link>
</robot>
