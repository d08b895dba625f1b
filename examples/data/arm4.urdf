<?xml version="1.0"?>
<!-- A 4-joint arm written for blind's examples (ours, BSD-3-Clause like the project): base yaw,
     shoulder, elbow and wrist pitch; collision geometry as spheres, cylinders and a box. -->
<robot name="arm4">
  <link name="base_link">
    <collision><origin xyz="0 0 0.1"/><geometry><cylinder radius="0.08" length="0.2"/></geometry></collision>
  </link>
  <link name="turret">
    <collision><origin xyz="0 0 0.05"/><geometry><box size="0.12 0.12 0.1"/></geometry></collision>
  </link>
  <link name="upper_arm">
    <collision><origin xyz="0 0 0.2"/><geometry><cylinder radius="0.045" length="0.4"/></geometry></collision>
  </link>
  <link name="forearm">
    <collision><origin xyz="0 0 0.175"/><geometry><cylinder radius="0.04" length="0.35"/></geometry></collision>
  </link>
  <link name="hand">
    <collision><origin xyz="0 0 0.06"/><geometry><sphere radius="0.05"/></geometry></collision>
  </link>
  <link name="tool"/>
  <joint name="base_yaw" type="revolute"><parent link="base_link"/><child link="turret"/><origin xyz="0 0 0.2"/>
    <axis xyz="0 0 1"/><limit lower="-2.8" upper="2.8" velocity="1.2" effort="50"/></joint>
  <joint name="shoulder" type="revolute"><parent link="turret"/><child link="upper_arm"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 1 0"/><limit lower="-1.8" upper="1.8" velocity="1.0" effort="50"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper_arm"/><child link="forearm"/><origin xyz="0 0 0.4"/>
    <axis xyz="0 1 0"/><limit lower="-2.4" upper="2.4" velocity="1.5" effort="30"/></joint>
  <joint name="wrist" type="revolute"><parent link="forearm"/><child link="hand"/><origin xyz="0 0 0.35"/>
    <axis xyz="0 1 0"/><limit lower="-2.0" upper="2.0" velocity="2.0" effort="10"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="hand"/><child link="tool"/><origin xyz="0 0 0.12"/></joint>
</robot>
