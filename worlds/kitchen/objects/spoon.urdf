<?xml version="1.0"?>
<!-- A spoon: 16.5 cm long, 40 g, frame at the centre of its underside. Built from primitives. BSD-3-Clause (the Deimos project). -->
<robot name="spoon">
  <material name="metal"><color rgba="0.75 0.75 0.78 1"/></material>
  <link name="spoon">
    <inertial><origin xyz="0 0 0.003"/><mass value="0.04"/><inertia ixx="3.100e-06" ixy="0" ixz="0" iyy="9.100e-05" iyz="0" izz="9.400e-05"/></inertial>
    <visual name="spoon_handle"><origin xyz="-0.0225 0.0000 0.0020" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.1200 0.0120 0.0040"/></geometry><material name="metal"/></visual>
    <collision name="spoon_handle"><origin xyz="-0.0225 0.0000 0.0020" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.1200 0.0120 0.0040"/></geometry></collision>
    <visual name="spoon_head"><origin xyz="0.0600 0.0000 0.0030" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0450 0.0300 0.0060"/></geometry><material name="metal"/></visual>
    <collision name="spoon_head"><origin xyz="0.0600 0.0000 0.0030" rpy="0.0000 0.0000 0.0000"/><geometry><box size="0.0450 0.0300 0.0060"/></geometry></collision>
  </link>
</robot>
