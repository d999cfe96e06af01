<robot name="m">
  <material name="blue"><color rgba="0 0 1 1"/></material>
  <link name="a"/><link name="b"/><link name="c"/><link name="d"><visual><geometry><sphere radius="0.1"/></geometry><material name="blue"/></visual></link>
  <joint name="j1" type="prismatic"><parent link="a"/><child link="b"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j2" type="continuous"><parent link="b"/><child link="c"/><mimic joint="j1" multiplier="2" offset="0.5"/></joint>
  <joint name="j3" type="revolute"><parent link="c"/><child link="d"/><limit lower="-1" upper="1" effort="1" velocity="1"/><mimic joint="j2"/></joint>
</robot>
