<?xml version="1.0"?>
<!--
  Universal Robots UR5, as the planner of `blind` sees it: the joints, links and limits of
  `ur5_joint_limited_robot.urdf` from the example-robot-data 6.0.0 wheel (robots/ur_description,
  from ros-industrial/universal_robot; BSD licence, notice below), with its collision meshes
  replaced by spheres by `blind spherize` (README, "Your own robot": the command, with at most
  12 spheres a link and a tolerance of 0.015 m)

  No mesh is part of this file; the visuals name the wheel's. blind_cli/robots/ur5/README.md
  has the licence text.
-->
<robot name="ur5">
  <!-- Spherized by `blind spherize` from ur5_joint_limited_robot.urdf (max_spheres 12, tolerance 0.015 m, samples 2000, seed 0): mesh collision geometry replaced by spheres that hold every vertex. -->
  <gazebo>
    <plugin filename="libgazebo_ros_control.so" name="ros_control">
      
      
    </plugin>
  </gazebo>
  <link name="base_link">
    <visual>
      <geometry>
        <mesh filename="package://example-robot-data/robots/ur_description/meshes/ur5/visual/base.dae" />
      </geometry>
    </visual>
    <inertial>
      <mass value="4.0" />
      <origin rpy="0 0 0" xyz="0.0 0.0 0.0" />
      <inertia ixx="0.00443333156" ixy="0.0" ixz="0.0" iyy="0.00443333156" iyz="0.0" izz="0.0072" />
    </inertial>
    <collision name="base_link_0">
      <origin xyz="-0.0390 -0.0008 0.0090" />
      <geometry>
        <sphere radius="0.0396" />
      </geometry>
    </collision>
    <collision name="base_link_1">
      <origin xyz="0.0351 -0.0202 0.0090" />
      <geometry>
        <sphere radius="0.0388" />
      </geometry>
    </collision>
    <collision name="base_link_2">
      <origin xyz="0.0132 0.0436 0.0090" />
      <geometry>
        <sphere radius="0.0360" />
      </geometry>
    </collision>
    <collision name="base_link_3">
      <origin xyz="-0.0155 -0.0432 0.0090" />
      <geometry>
        <sphere radius="0.0349" />
      </geometry>
    </collision>
    <collision name="base_link_4">
      <origin xyz="-0.0288 0.0343 0.0090" />
      <geometry>
        <sphere radius="0.0360" />
      </geometry>
    </collision>
    <collision name="base_link_5">
      <origin xyz="0.0610 0.0198 0.0055" />
      <geometry>
        <sphere radius="0.0334" />
      </geometry>
    </collision>
    <collision name="base_link_6">
      <origin xyz="-0.0014 -0.0813 0.0065" />
      <geometry>
        <sphere radius="0.0296" />
      </geometry>
    </collision>
    <collision name="base_link_7">
      <origin xyz="0.0215 -0.0310 0.0090" />
      <geometry>
        <sphere radius="0.0396" />
      </geometry>
    </collision>
    <collision name="base_link_8">
      <origin xyz="-0.0404 -0.0331 0.0153" />
      <geometry>
        <sphere radius="0.0305" />
      </geometry>
    </collision>
    <collision name="base_link_9">
      <origin xyz="-0.0500 0.0176 0.0061" />
      <geometry>
        <sphere radius="0.0334" />
      </geometry>
    </collision>
    <collision name="base_link_10">
      <origin xyz="-0.0045 0.0404 0.0090" />
      <geometry>
        <sphere radius="0.0384" />
      </geometry>
    </collision>
    <collision name="base_link_11">
      <origin xyz="0.0502 0.0408 -0.0005" />
      <geometry>
        <sphere radius="0.0238" />
      </geometry>
    </collision>
  </link>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link" />
    <child link="shoulder_link" />
    <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.089159" />
    <axis xyz="0 0 1" />
    <limit effort="150.0" lower="-3.14159265359" upper="3.14159265359" velocity="3.15" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  <link name="shoulder_link">
    <visual>
      <geometry>
        <mesh filename="package://example-robot-data/robots/ur_description/meshes/ur5/visual/shoulder.dae" />
      </geometry>
    </visual>
    <inertial>
      <mass value="3.7" />
      <origin rpy="0 0 0" xyz="0.0 0.0 0.0" />
      <inertia ixx="0.010267495893" ixy="0.0" ixz="0.0" iyy="0.010267495893" iyz="0.0" izz="0.00666" />
    </inertial>
    <collision name="shoulder_link_0">
      <origin xyz="0.0053 0.0159 -0.0147" />
      <geometry>
        <sphere radius="0.0740" />
      </geometry>
    </collision>
    <collision name="shoulder_link_1">
      <origin xyz="-0.0198 0.0394 0.0176" />
      <geometry>
        <sphere radius="0.0550" />
      </geometry>
    </collision>
    <collision name="shoulder_link_2">
      <origin xyz="-0.0086 -0.0057 -0.0194" />
      <geometry>
        <sphere radius="0.0693" />
      </geometry>
    </collision>
    <collision name="shoulder_link_3">
      <origin xyz="0.0183 -0.0319 0.0389" />
      <geometry>
        <sphere radius="0.0412" />
      </geometry>
    </collision>
    <collision name="shoulder_link_4">
      <origin xyz="0.0199 0.0384 0.0160" />
      <geometry>
        <sphere radius="0.0565" />
      </geometry>
    </collision>
    <collision name="shoulder_link_5">
      <origin xyz="-0.0275 -0.0140 0.0441" />
      <geometry>
        <sphere radius="0.0401" />
      </geometry>
    </collision>
    <collision name="shoulder_link_6">
      <origin xyz="0.0470 0.0082 0.0541" />
      <geometry>
        <sphere radius="0.0317" />
      </geometry>
    </collision>
    <collision name="shoulder_link_7">
      <origin xyz="0.0165 -0.0302 -0.0420" />
      <geometry>
        <sphere radius="0.0477" />
      </geometry>
    </collision>
    <collision name="shoulder_link_8">
      <origin xyz="-0.0272 0.0504 -0.0263" />
      <geometry>
        <sphere radius="0.0428" />
      </geometry>
    </collision>
    <collision name="shoulder_link_9">
      <origin xyz="-0.0338 0.0322 0.0329" />
      <geometry>
        <sphere radius="0.0361" />
      </geometry>
    </collision>
    <collision name="shoulder_link_10">
      <origin xyz="-0.0339 -0.0287 0.0351" />
      <geometry>
        <sphere radius="0.0342" />
      </geometry>
    </collision>
  </link>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link" />
    <child link="upper_arm_link" />
    <origin rpy="0.0 1.57079632679 0.0" xyz="0.0 0.13585 0.0" />
    <axis xyz="0 1 0" />
    <limit effort="150.0" lower="-3.14159265359" upper="3.14159265359" velocity="3.15" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  <link name="upper_arm_link">
    <visual>
      <geometry>
        <mesh filename="package://example-robot-data/robots/ur_description/meshes/ur5/visual/upperarm.dae" />
      </geometry>
    </visual>
    <inertial>
      <mass value="8.393" />
      <origin rpy="0 0 0" xyz="0.0 0.0 0.28" />
      <inertia ixx="0.22689067591" ixy="0.0" ixz="0.0" iyy="0.22689067591" iyz="0.0" izz="0.0151074" />
    </inertial>
    <collision name="upper_arm_link_0">
      <origin xyz="0.0036 -0.0141 0.4063" />
      <geometry>
        <sphere radius="0.0901" />
      </geometry>
    </collision>
    <collision name="upper_arm_link_1">
      <origin xyz="-0.0003 -0.0140 0.0191" />
      <geometry>
        <sphere radius="0.0902" />
      </geometry>
    </collision>
    <collision name="upper_arm_link_2">
      <origin xyz="-0.0001 -0.0000 0.2420" />
      <geometry>
        <sphere radius="0.0865" />
      </geometry>
    </collision>
    <collision name="upper_arm_link_3">
      <origin xyz="0.0056 0.0124 0.1283" />
      <geometry>
        <sphere radius="0.0743" />
      </geometry>
    </collision>
    <collision name="upper_arm_link_4">
      <origin xyz="-0.0045 0.0412 -0.0241" />
      <geometry>
        <sphere radius="0.0524" />
      </geometry>
    </collision>
    <collision name="upper_arm_link_5">
      <origin xyz="-0.0128 0.0416 0.4478" />
      <geometry>
        <sphere radius="0.0534" />
      </geometry>
    </collision>
    <collision name="upper_arm_link_6">
      <origin xyz="-0.0048 0.0186 0.3236" />
      <geometry>
        <sphere radius="0.0692" />
      </geometry>
    </collision>
    <collision name="upper_arm_link_7">
      <origin xyz="0.0485 0.0574 0.0108" />
      <geometry>
        <sphere radius="0.0398" />
      </geometry>
    </collision>
    <collision name="upper_arm_link_8">
      <origin xyz="-0.0058 -0.0130 0.4068" />
      <geometry>
        <sphere radius="0.0886" />
      </geometry>
    </collision>
    <collision name="upper_arm_link_9">
      <origin xyz="0.0139 -0.0145 0.4244" />
      <geometry>
        <sphere radius="0.0833" />
      </geometry>
    </collision>
    <collision name="upper_arm_link_10">
      <origin xyz="-0.0011 -0.0225 -0.0142" />
      <geometry>
        <sphere radius="0.0715" />
      </geometry>
    </collision>
    <collision name="upper_arm_link_11">
      <origin xyz="-0.0398 0.0585 0.0329" />
      <geometry>
        <sphere radius="0.0432" />
      </geometry>
    </collision>
  </link>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link" />
    <child link="forearm_link" />
    <origin rpy="0.0 0.0 0.0" xyz="0.0 -0.1197 0.425" />
    <axis xyz="0 1 0" />
    <limit effort="150.0" lower="-3.14159265359" upper="3.14159265359" velocity="3.15" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  <link name="forearm_link">
    <visual>
      <geometry>
        <mesh filename="package://example-robot-data/robots/ur_description/meshes/ur5/visual/forearm.dae" />
      </geometry>
    </visual>
    <inertial>
      <mass value="2.275" />
      <origin rpy="0 0 0" xyz="0.0 0.0 0.25" />
      <inertia ixx="0.049443313556" ixy="0.0" ixz="0.0" iyy="0.049443313556" iyz="0.0" izz="0.004095" />
    </inertial>
    <collision name="forearm_link_0">
      <origin xyz="0.0027 0.0083 0.3807" />
      <geometry>
        <sphere radius="0.0559" />
      </geometry>
    </collision>
    <collision name="forearm_link_1">
      <origin xyz="-0.0001 0.0098 0.0208" />
      <geometry>
        <sphere radius="0.0645" />
      </geometry>
    </collision>
    <collision name="forearm_link_2">
      <origin xyz="-0.0003 -0.0004 0.2153" />
      <geometry>
        <sphere radius="0.0580" />
      </geometry>
    </collision>
    <collision name="forearm_link_3">
      <origin xyz="-0.0011 -0.0018 0.1110" />
      <geometry>
        <sphere radius="0.0567" />
      </geometry>
    </collision>
    <collision name="forearm_link_4">
      <origin xyz="0.0006 -0.0002 0.3030" />
      <geometry>
        <sphere radius="0.0588" />
      </geometry>
    </collision>
    <collision name="forearm_link_5">
      <origin xyz="-0.0044 -0.0405 0.3938" />
      <geometry>
        <sphere radius="0.0401" />
      </geometry>
    </collision>
    <collision name="forearm_link_6">
      <origin xyz="-0.0055 0.0241 -0.0216" />
      <geometry>
        <sphere radius="0.0538" />
      </geometry>
    </collision>
    <collision name="forearm_link_7">
      <origin xyz="0.0113 -0.0414 0.3897" />
      <geometry>
        <sphere radius="0.0382" />
      </geometry>
    </collision>
    <collision name="forearm_link_8">
      <origin xyz="-0.0005 -0.0019 0.1337" />
      <geometry>
        <sphere radius="0.0544" />
      </geometry>
    </collision>
    <collision name="forearm_link_9">
      <origin xyz="0.0215 0.0235 -0.0027" />
      <geometry>
        <sphere radius="0.0528" />
      </geometry>
    </collision>
    <collision name="forearm_link_10">
      <origin xyz="0.0014 0.0130 0.3886" />
      <geometry>
        <sphere radius="0.0551" />
      </geometry>
    </collision>
    <collision name="forearm_link_11">
      <origin xyz="-0.0391 0.0363 -0.0048" />
      <geometry>
        <sphere radius="0.0380" />
      </geometry>
    </collision>
  </link>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link" />
    <child link="wrist_1_link" />
    <origin rpy="0.0 1.57079632679 0.0" xyz="0.0 0.0 0.39225" />
    <axis xyz="0 1 0" />
    <limit effort="28.0" lower="-3.14159265359" upper="3.14159265359" velocity="3.2" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  <link name="wrist_1_link">
    <visual>
      <geometry>
        <mesh filename="package://example-robot-data/robots/ur_description/meshes/ur5/visual/wrist1.dae" />
      </geometry>
    </visual>
    <inertial>
      <mass value="1.219" />
      <origin rpy="0 0 0" xyz="0.0 0.0 0.0" />
      <inertia ixx="0.111172755531" ixy="0.0" ixz="0.0" iyy="0.111172755531" iyz="0.0" izz="0.21942" />
    </inertial>
    <collision name="wrist_1_link_0">
      <origin xyz="-0.0017 0.0857 0.0115" />
      <geometry>
        <sphere radius="0.0496" />
      </geometry>
    </collision>
    <collision name="wrist_1_link_1">
      <origin xyz="0.0047 0.1105 -0.0372" />
      <geometry>
        <sphere radius="0.0338" />
      </geometry>
    </collision>
    <collision name="wrist_1_link_2">
      <origin xyz="0.0099 0.0755 -0.0446" />
      <geometry>
        <sphere radius="0.0252" />
      </geometry>
    </collision>
    <collision name="wrist_1_link_3">
      <origin xyz="-0.0186 0.0889 -0.0418" />
      <geometry>
        <sphere radius="0.0316" />
      </geometry>
    </collision>
    <collision name="wrist_1_link_4">
      <origin xyz="0.0018 0.0972 0.0147" />
      <geometry>
        <sphere radius="0.0490" />
      </geometry>
    </collision>
    <collision name="wrist_1_link_5">
      <origin xyz="0.0081 0.0726 -0.0045" />
      <geometry>
        <sphere radius="0.0412" />
      </geometry>
    </collision>
    <collision name="wrist_1_link_6">
      <origin xyz="-0.0117 0.0715 -0.0062" />
      <geometry>
        <sphere radius="0.0382" />
      </geometry>
    </collision>
    <collision name="wrist_1_link_7">
      <origin xyz="0.0226 0.0944 -0.0388" />
      <geometry>
        <sphere radius="0.0278" />
      </geometry>
    </collision>
    <collision name="wrist_1_link_8">
      <origin xyz="-0.0055 0.0940 0.0122" />
      <geometry>
        <sphere radius="0.0478" />
      </geometry>
    </collision>
    <collision name="wrist_1_link_9">
      <origin xyz="0.0016 0.0870 0.0130" />
      <geometry>
        <sphere radius="0.0499" />
      </geometry>
    </collision>
    <collision name="wrist_1_link_10">
      <origin xyz="-0.0035 0.0600 -0.0424" />
      <geometry>
        <sphere radius="0.0176" />
      </geometry>
    </collision>
    <collision name="wrist_1_link_11">
      <origin xyz="-0.0203 0.1188 -0.0425" />
      <geometry>
        <sphere radius="0.0211" />
      </geometry>
    </collision>
  </link>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link" />
    <child link="wrist_2_link" />
    <origin rpy="0.0 0.0 0.0" xyz="0.0 0.093 0.0" />
    <axis xyz="0 0 1" />
    <limit effort="28.0" lower="-3.14159265359" upper="3.14159265359" velocity="3.2" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  <link name="wrist_2_link">
    <visual>
      <geometry>
        <mesh filename="package://example-robot-data/robots/ur_description/meshes/ur5/visual/wrist2.dae" />
      </geometry>
    </visual>
    <inertial>
      <mass value="1.219" />
      <origin rpy="0 0 0" xyz="0.0 0.0 0.0" />
      <inertia ixx="0.111172755531" ixy="0.0" ixz="0.0" iyy="0.111172755531" iyz="0.0" izz="0.21942" />
    </inertial>
    <collision name="wrist_2_link_0">
      <origin xyz="0.0011 0.0135 0.0933" />
      <geometry>
        <sphere radius="0.0503" />
      </geometry>
    </collision>
    <collision name="wrist_2_link_1">
      <origin xyz="-0.0180 -0.0402 0.0977" />
      <geometry>
        <sphere radius="0.0330" />
      </geometry>
    </collision>
    <collision name="wrist_2_link_2">
      <origin xyz="0.0211 -0.0412 0.0928" />
      <geometry>
        <sphere radius="0.0315" />
      </geometry>
    </collision>
    <collision name="wrist_2_link_3">
      <origin xyz="-0.0001 -0.0136 0.0683" />
      <geometry>
        <sphere radius="0.0351" />
      </geometry>
    </collision>
    <collision name="wrist_2_link_4">
      <origin xyz="-0.0014 -0.0373 0.1121" />
      <geometry>
        <sphere radius="0.0357" />
      </geometry>
    </collision>
    <collision name="wrist_2_link_5">
      <origin xyz="-0.0023 0.0085 0.0828" />
      <geometry>
        <sphere radius="0.0494" />
      </geometry>
    </collision>
    <collision name="wrist_2_link_6">
      <origin xyz="0.0033 -0.0449 0.0754" />
      <geometry>
        <sphere radius="0.0287" />
      </geometry>
    </collision>
    <collision name="wrist_2_link_7">
      <origin xyz="0.0313 -0.0067 0.0606" />
      <geometry>
        <sphere radius="0.0217" />
      </geometry>
    </collision>
    <collision name="wrist_2_link_8">
      <origin xyz="-0.0009 0.0147 0.0989" />
      <geometry>
        <sphere radius="0.0488" />
      </geometry>
    </collision>
    <collision name="wrist_2_link_9">
      <origin xyz="-0.0187 -0.0162 0.0640" />
      <geometry>
        <sphere radius="0.0278" />
      </geometry>
    </collision>
    <collision name="wrist_2_link_10">
      <origin xyz="-0.0111 0.0190 0.0933" />
      <geometry>
        <sphere radius="0.0400" />
      </geometry>
    </collision>
  </link>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link" />
    <child link="wrist_3_link" />
    <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.09465" />
    <axis xyz="0 1 0" />
    <limit effort="28.0" lower="-3.14159265359" upper="3.14159265359" velocity="3.2" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  <link name="wrist_3_link">
    <visual>
      <geometry>
        <mesh filename="package://example-robot-data/robots/ur_description/meshes/ur5/visual/wrist3.dae" />
      </geometry>
    </visual>
    <inertial>
      <mass value="0.1879" />
      <origin rpy="0 0 0" xyz="0.0 0.0 0.0" />
      <inertia ixx="0.0171364731454" ixy="0.0" ixz="0.0" iyy="0.0171364731454" iyz="0.0" izz="0.033822" />
    </inertial>
    <collision name="wrist_3_link_0">
      <origin xyz="0.0171 0.0617 -0.0059" />
      <geometry>
        <sphere radius="0.0294" />
      </geometry>
    </collision>
    <collision name="wrist_3_link_1">
      <origin xyz="-0.0190 0.0619 -0.0059" />
      <geometry>
        <sphere radius="0.0287" />
      </geometry>
    </collision>
    <collision name="wrist_3_link_2">
      <origin xyz="0.0140 0.0615 0.0230" />
      <geometry>
        <sphere radius="0.0253" />
      </geometry>
    </collision>
    <collision name="wrist_3_link_3">
      <origin xyz="-0.0150 0.0592 0.0204" />
      <geometry>
        <sphere radius="0.0264" />
      </geometry>
    </collision>
    <collision name="wrist_3_link_4">
      <origin xyz="-0.0008 0.0621 -0.0268" />
      <geometry>
        <sphere radius="0.0250" />
      </geometry>
    </collision>
    <collision name="wrist_3_link_5">
      <origin xyz="-0.0032 0.0757 0.0250" />
      <geometry>
        <sphere radius="0.0208" />
      </geometry>
    </collision>
    <collision name="wrist_3_link_6">
      <origin xyz="0.0345 0.0719 0.0006" />
      <geometry>
        <sphere radius="0.0168" />
      </geometry>
    </collision>
  </link>
  <joint name="ee_fixed_joint" type="fixed">
    <parent link="wrist_3_link" />
    <child link="ee_link" />
    <origin rpy="0.0 0.0 1.57079632679" xyz="0.0 0.0823 0.0" />
  </joint>
  <link name="ee_link">
    <collision>
      <geometry>
        <box size="0.01 0.01 0.01" />
      </geometry>
      <origin rpy="0 0 0" xyz="-0.01 0 0" />
    </collision>
    <inertial>
      <mass value="0.0" />
      <origin rpy="0 0 0" xyz="0 0 0" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0" />
    </inertial>
  </link>
  <transmission name="shoulder_pan_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="shoulder_pan_joint">
      <hardwareInterface>hardware_interface/PositionJointInterface</hardwareInterface>
    </joint>
    <actuator name="shoulder_pan_motor">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <transmission name="shoulder_lift_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="shoulder_lift_joint">
      <hardwareInterface>hardware_interface/PositionJointInterface</hardwareInterface>
    </joint>
    <actuator name="shoulder_lift_motor">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <transmission name="elbow_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="elbow_joint">
      <hardwareInterface>hardware_interface/PositionJointInterface</hardwareInterface>
    </joint>
    <actuator name="elbow_motor">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <transmission name="wrist_1_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wrist_1_joint">
      <hardwareInterface>hardware_interface/PositionJointInterface</hardwareInterface>
    </joint>
    <actuator name="wrist_1_motor">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <transmission name="wrist_2_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wrist_2_joint">
      <hardwareInterface>hardware_interface/PositionJointInterface</hardwareInterface>
    </joint>
    <actuator name="wrist_2_motor">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <transmission name="wrist_3_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wrist_3_joint">
      <hardwareInterface>hardware_interface/PositionJointInterface</hardwareInterface>
    </joint>
    <actuator name="wrist_3_motor">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <gazebo reference="shoulder_link">
    <selfCollide>true</selfCollide>
  </gazebo>
  <gazebo reference="upper_arm_link">
    <selfCollide>true</selfCollide>
  </gazebo>
  <gazebo reference="forearm_link">
    <selfCollide>true</selfCollide>
  </gazebo>
  <gazebo reference="wrist_1_link">
    <selfCollide>true</selfCollide>
  </gazebo>
  <gazebo reference="wrist_3_link">
    <selfCollide>true</selfCollide>
  </gazebo>
  <gazebo reference="wrist_2_link">
    <selfCollide>true</selfCollide>
  </gazebo>
  <gazebo reference="ee_link">
    <selfCollide>true</selfCollide>
  </gazebo>
  <link name="base">
    <inertial>
      <mass value="0.0" />
      <origin rpy="0 0 0" xyz="0 0 0" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0" />
    </inertial>
  </link>
  <joint name="base_link-base_fixed_joint" type="fixed">
    <origin rpy="0 0 -3.14159265359" xyz="0 0 0" />
    <parent link="base_link" />
    <child link="base" />
  </joint>
  <link name="tool0">
    <inertial>
      <mass value="0.0" />
      <origin rpy="0 0 0" xyz="0 0 0" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0" />
    </inertial>
  </link>
  <joint name="wrist_3_link-tool0_fixed_joint" type="fixed">
    <origin rpy="-1.57079632679 0 0" xyz="0 0.0823 0" />
    <parent link="wrist_3_link" />
    <child link="tool0" />
  </joint>
  <link name="world" />
  <joint name="world_joint" type="fixed">
    <parent link="world" />
    <child link="base_link" />
    <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.0" />
  </joint>
</robot>
