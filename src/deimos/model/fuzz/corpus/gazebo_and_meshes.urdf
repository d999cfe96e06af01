<?xml version="1.0"?>
<robot name="g">
  <link name="base"><visual><geometry><mesh filename="package://pkg/meshes/base.STL" scale="0.001 0.001 0.001"/></geometry></visual></link>
  <link name="arm"><collision><geometry><mesh filename="meshes/arm.dae"/></geometry></collision></link>
  <joint name="j" type="planar"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/></joint>
  <gazebo><joint name="screw" type="screw"><parent>base</parent><child>arm</child></joint></gazebo>
  <transmission name="t"><joint name="j"/><actuator name="m"/></transmission>
</robot>
