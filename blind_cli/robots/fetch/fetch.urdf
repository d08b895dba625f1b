<?xml version="1.0"?>
<!--
  Fetch, as the planner of `blind` sees it. Authored for this project; not a copy of fetch_ros.

  Kinematics: the joint table of the public fetch_ros URDF (origins, axes, limits; see
  docs/fetch.md), plus the frame `head_camera_depth_frame` (0.045 m to the left of
  head_camera_link; x forward, y left, z up; the depth rays run along its +x).

  Collision: spheres only, several per link, enclosing the real Fetch collision meshes. The
  meshes themselves are CC BY-NC-SA and are not part of this project: the spheres are written
  into this file by `tools/fit_fetch_spheres.py`, which fits them to the meshes of the
  `rtb-data==1.1.0` wheel. Not modelled: wheels, laser and e-stop (inside the base spheres) and
  the bellows under the raised torso. No visuals and no inertias: we need kinematics and
  collision only.
-->
<robot name="fetch">
  <link name="base_link">
    <collision name="base_link_0"><origin xyz="0.1026 0.0875 0.1400"/><geometry><sphere radius="0.2870"/></geometry></collision>
    <collision name="base_link_1"><origin xyz="0.0546 -0.0133 0.1145"/><geometry><sphere radius="0.2588"/></geometry></collision>
    <collision name="base_link_2"><origin xyz="-0.1142 0.0797 0.1594"/><geometry><sphere radius="0.2518"/></geometry></collision>
    <collision name="base_link_3"><origin xyz="0.0830 -0.0624 0.1056"/><geometry><sphere radius="0.3251"/></geometry></collision>
    <collision name="base_link_4"><origin xyz="-0.1216 -0.0635 0.1545"/><geometry><sphere radius="0.2594"/></geometry></collision>
  </link>

  <joint name="torso_fixed_joint" type="fixed">
    <origin xyz="-0.086875 0 0.377425" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="torso_fixed_link"/>
  </joint>
  <link name="torso_fixed_link">
    <collision name="torso_fixed_link_0"><origin xyz="-0.1268 0.0606 0.3087"/><geometry><sphere radius="0.1889"/></geometry></collision>
    <collision name="torso_fixed_link_1"><origin xyz="-0.1335 -0.0539 0.3095"/><geometry><sphere radius="0.1952"/></geometry></collision>
    <collision name="torso_fixed_link_2"><origin xyz="-0.1815 -0.0000 0.0647"/><geometry><sphere radius="0.2303"/></geometry></collision>
  </link>

  <joint name="torso_lift_joint" type="prismatic">
    <origin xyz="-0.086875 0 0.37743" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="torso_lift_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.38615" effort="450.0" velocity="0.1"/>
  </joint>
  <link name="torso_lift_link">
    <collision name="torso_lift_link_0"><origin xyz="-0.0870 -0.0319 0.2295"/><geometry><sphere radius="0.1393"/></geometry></collision>
    <collision name="torso_lift_link_1"><origin xyz="-0.0518 -0.0784 0.2063"/><geometry><sphere radius="0.1246"/></geometry></collision>
    <collision name="torso_lift_link_2"><origin xyz="-0.0516 -0.0514 0.5362"/><geometry><sphere radius="0.1248"/></geometry></collision>
    <collision name="torso_lift_link_3"><origin xyz="-0.1109 -0.0102 0.3251"/><geometry><sphere radius="0.1731"/></geometry></collision>
    <collision name="torso_lift_link_4"><origin xyz="-0.0606 -0.0245 0.0575"/><geometry><sphere radius="0.1323"/></geometry></collision>
    <collision name="torso_lift_link_5"><origin xyz="-0.0973 -0.0531 0.4965"/><geometry><sphere radius="0.1262"/></geometry></collision>
    <collision name="torso_lift_link_6"><origin xyz="-0.0745 0.0492 0.0685"/><geometry><sphere radius="0.1469"/></geometry></collision>
    <collision name="torso_lift_link_7"><origin xyz="-0.0763 -0.0477 0.0698"/><geometry><sphere radius="0.1489"/></geometry></collision>
    <collision name="torso_lift_link_8"><origin xyz="-0.1017 -0.0042 0.1841"/><geometry><sphere radius="0.1608"/></geometry></collision>
    <collision name="torso_lift_link_9"><origin xyz="-0.1092 0.0602 0.5023"/><geometry><sphere radius="0.1168"/></geometry></collision>
    <collision name="torso_lift_link_10"><origin xyz="-0.1268 0.0197 0.1146"/><geometry><sphere radius="0.1417"/></geometry></collision>
    <collision name="torso_lift_link_11"><origin xyz="-0.0874 0.0053 0.4219"/><geometry><sphere radius="0.1403"/></geometry></collision>
    <collision name="torso_lift_link_12"><origin xyz="-0.0625 0.0645 0.3974"/><geometry><sphere radius="0.1378"/></geometry></collision>
    <collision name="torso_lift_link_13"><origin xyz="-0.0685 0.0539 0.5129"/><geometry><sphere radius="0.1371"/></geometry></collision>
    <collision name="torso_lift_link_14"><origin xyz="-0.0604 0.0634 0.2285"/><geometry><sphere radius="0.1404"/></geometry></collision>
    <collision name="torso_lift_link_15"><origin xyz="-0.0877 -0.0357 0.3542"/><geometry><sphere radius="0.1654"/></geometry></collision>
    <collision name="torso_lift_link_16"><origin xyz="-0.1250 0.0000 0.2956"/><geometry><sphere radius="0.1962"/></geometry></collision>
    <collision name="torso_lift_link_17"><origin xyz="-0.0667 -0.0623 0.4559"/><geometry><sphere radius="0.1341"/></geometry></collision>
    <collision name="torso_lift_link_18"><origin xyz="0.0892 0.0117 0.2547"/><geometry><sphere radius="0.0612"/></geometry></collision>
    <collision name="torso_lift_link_19"><origin xyz="0.1124 -0.0013 0.2509"/><geometry><sphere radius="0.0747"/></geometry></collision>
    <collision name="torso_lift_link_20"><origin xyz="0.1257 0.0030 0.2566"/><geometry><sphere radius="0.0650"/></geometry></collision>
    <collision name="torso_lift_link_21"><origin xyz="0.0990 0.0015 0.2321"/><geometry><sphere radius="0.0776"/></geometry></collision>
    <collision name="torso_lift_link_22"><origin xyz="0.1267 0.0038 0.2253"/><geometry><sphere radius="0.0590"/></geometry></collision>
    <collision name="torso_lift_link_23"><origin xyz="0.0752 -0.0318 0.5501"/><geometry><sphere radius="0.0796"/></geometry></collision>
    <collision name="torso_lift_link_24"><origin xyz="0.0763 0.0291 0.5471"/><geometry><sphere radius="0.0782"/></geometry></collision>
  </link>

  <joint name="shoulder_pan_joint" type="revolute">
    <origin xyz="0.119525 0 0.34858" rpy="0 0 0"/>
    <parent link="torso_lift_link"/>
    <child link="shoulder_pan_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.6056" upper="1.6056" effort="33.82" velocity="1.256"/>
  </joint>
  <link name="shoulder_pan_link">
    <collision name="shoulder_pan_link_0"><origin xyz="0.0160 -0.0050 0.0039"/><geometry><sphere radius="0.0862"/></geometry></collision>
    <collision name="shoulder_pan_link_1"><origin xyz="0.1094 -0.0282 0.0492"/><geometry><sphere radius="0.0816"/></geometry></collision>
    <collision name="shoulder_pan_link_2"><origin xyz="0.0488 -0.0216 0.0592"/><geometry><sphere radius="0.0836"/></geometry></collision>
  </link>

  <joint name="shoulder_lift_joint" type="revolute">
    <origin xyz="0.117 0 0.06" rpy="0 0 0"/>
    <parent link="shoulder_pan_link"/>
    <child link="shoulder_lift_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.221" upper="1.518" effort="131.76" velocity="1.454"/>
  </joint>
  <link name="shoulder_lift_link">
    <collision name="shoulder_lift_link_0"><origin xyz="0.0003 0.0270 0.0005"/><geometry><sphere radius="0.0697"/></geometry></collision>
    <collision name="shoulder_lift_link_1"><origin xyz="0.0562 0.0185 -0.0040"/><geometry><sphere radius="0.0774"/></geometry></collision>
    <collision name="shoulder_lift_link_2"><origin xyz="0.1208 -0.0000 0.0000"/><geometry><sphere radius="0.0713"/></geometry></collision>
  </link>

  <joint name="upperarm_roll_joint" type="continuous">
    <origin xyz="0.219 0 0" rpy="0 0 0"/>
    <parent link="shoulder_lift_link"/>
    <child link="upperarm_roll_link"/>
    <axis xyz="1 0 0"/>
    <limit effort="76.94" velocity="1.571"/>
  </joint>
  <link name="upperarm_roll_link">
    <collision name="upperarm_roll_link_0"><origin xyz="0.0695 -0.0177 -0.0011"/><geometry><sphere radius="0.0744"/></geometry></collision>
    <collision name="upperarm_roll_link_1"><origin xyz="0.0024 -0.0000 -0.0000"/><geometry><sphere radius="0.0725"/></geometry></collision>
    <collision name="upperarm_roll_link_2"><origin xyz="0.1312 -0.0275 0.0013"/><geometry><sphere radius="0.0645"/></geometry></collision>
  </link>

  <joint name="elbow_flex_joint" type="revolute">
    <origin xyz="0.133 0 0" rpy="0 0 0"/>
    <parent link="upperarm_roll_link"/>
    <child link="elbow_flex_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.251" upper="2.251" effort="66.18" velocity="1.521"/>
  </joint>
  <link name="elbow_flex_link">
    <collision name="elbow_flex_link_0"><origin xyz="0.0011 0.0284 -0.0001"/><geometry><sphere radius="0.0630"/></geometry></collision>
    <collision name="elbow_flex_link_1"><origin xyz="0.0569 0.0180 0.0002"/><geometry><sphere radius="0.0721"/></geometry></collision>
    <collision name="elbow_flex_link_2"><origin xyz="0.1147 -0.0000 -0.0000"/><geometry><sphere radius="0.0714"/></geometry></collision>
  </link>

  <joint name="forearm_roll_joint" type="continuous">
    <origin xyz="0.197 0 0" rpy="0 0 0"/>
    <parent link="elbow_flex_link"/>
    <child link="forearm_roll_link"/>
    <axis xyz="1 0 0"/>
    <limit effort="29.35" velocity="1.571"/>
  </joint>
  <link name="forearm_roll_link">
    <collision name="forearm_roll_link_0"><origin xyz="0.0101 0.0000 -0.0000"/><geometry><sphere radius="0.0670"/></geometry></collision>
    <collision name="forearm_roll_link_1"><origin xyz="0.1223 -0.0564 -0.0003"/><geometry><sphere radius="0.0572"/></geometry></collision>
    <collision name="forearm_roll_link_2"><origin xyz="0.0608 -0.0351 -0.0018"/><geometry><sphere radius="0.0695"/></geometry></collision>
  </link>

  <joint name="wrist_flex_joint" type="revolute">
    <origin xyz="0.1245 0 0" rpy="0 0 0"/>
    <parent link="forearm_roll_link"/>
    <child link="wrist_flex_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.16" upper="2.16" effort="25.7" velocity="2.268"/>
  </joint>
  <link name="wrist_flex_link">
    <collision name="wrist_flex_link_0"><origin xyz="0.0645 -0.0000 -0.0000"/><geometry><sphere radius="0.0718"/></geometry></collision>
    <collision name="wrist_flex_link_1"><origin xyz="0.0068 -0.0020 0.0000"/><geometry><sphere radius="0.0772"/></geometry></collision>
    <collision name="wrist_flex_link_2"><origin xyz="0.0085 0.0150 0.0000"/><geometry><sphere radius="0.0751"/></geometry></collision>
  </link>

  <joint name="wrist_roll_joint" type="continuous">
    <origin xyz="0.1385 0 0" rpy="0 0 0"/>
    <parent link="wrist_flex_link"/>
    <child link="wrist_roll_link"/>
    <axis xyz="1 0 0"/>
    <limit effort="7.36" velocity="2.268"/>
  </joint>
  <link name="wrist_roll_link">
    <collision name="wrist_roll_link_0"><origin xyz="-0.0017 0.0000 -0.0000"/><geometry><sphere radius="0.0562"/></geometry></collision>
  </link>

  <joint name="gripper_axis" type="fixed">
    <origin xyz="0.16645 0 0" rpy="0 0 0"/>
    <parent link="wrist_roll_link"/>
    <child link="gripper_link"/>
  </joint>
  <link name="gripper_link">
    <collision name="gripper_link_0"><origin xyz="-0.1152 0.0233 0.0009"/><geometry><sphere radius="0.0567"/></geometry></collision>
    <collision name="gripper_link_1"><origin xyz="-0.0678 -0.0273 0.0015"/><geometry><sphere radius="0.0524"/></geometry></collision>
    <collision name="gripper_link_2"><origin xyz="-0.1152 -0.0224 0.0008"/><geometry><sphere radius="0.0572"/></geometry></collision>
    <collision name="gripper_link_3"><origin xyz="-0.0690 0.0261 0.0016"/><geometry><sphere radius="0.0538"/></geometry></collision>
  </link>

  <joint name="r_gripper_finger_joint" type="prismatic">
    <origin xyz="0 0.015425 0" rpy="0 0 0"/>
    <parent link="gripper_link"/>
    <child link="r_gripper_finger_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.05" effort="60" velocity="0.05"/>
  </joint>
  <link name="r_gripper_finger_link">
    <collision name="r_gripper_finger_link_0"><origin xyz="-0.0139 -0.0086 -0.0000"/><geometry><sphere radius="0.0209"/></geometry></collision>
    <collision name="r_gripper_finger_link_1"><origin xyz="0.0161 -0.0086 0.0002"/><geometry><sphere radius="0.0200"/></geometry></collision>
  </link>

  <joint name="l_gripper_finger_joint" type="prismatic">
    <origin xyz="0 -0.015425 0" rpy="0 0 0"/>
    <parent link="gripper_link"/>
    <child link="l_gripper_finger_link"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.05" effort="60" velocity="0.05"/>
  </joint>
  <link name="l_gripper_finger_link">
    <collision name="l_gripper_finger_link_0"><origin xyz="-0.0141 0.0086 -0.0000"/><geometry><sphere radius="0.0207"/></geometry></collision>
    <collision name="l_gripper_finger_link_1"><origin xyz="0.0159 0.0086 -0.0001"/><geometry><sphere radius="0.0201"/></geometry></collision>
  </link>

  <joint name="head_pan_joint" type="revolute">
    <origin xyz="0.053125 0 0.603001" rpy="0 0 0"/>
    <parent link="torso_lift_link"/>
    <child link="head_pan_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.57" upper="1.57" effort="0.32" velocity="1.57"/>
  </joint>
  <link name="head_pan_link">
    <collision name="head_pan_link_0"><origin xyz="0.1214 0.0655 0.0404"/><geometry><sphere radius="0.1064"/></geometry></collision>
    <collision name="head_pan_link_1"><origin xyz="0.0198 -0.0677 0.0312"/><geometry><sphere radius="0.1153"/></geometry></collision>
    <collision name="head_pan_link_2"><origin xyz="0.1216 -0.0705 0.0420"/><geometry><sphere radius="0.1015"/></geometry></collision>
    <collision name="head_pan_link_3"><origin xyz="0.0213 0.0683 0.0324"/><geometry><sphere radius="0.1130"/></geometry></collision>
    <collision name="head_pan_link_4"><origin xyz="-0.0583 0.0030 0.0182"/><geometry><sphere radius="0.0994"/></geometry></collision>
  </link>

  <joint name="head_tilt_joint" type="revolute">
    <origin xyz="0.14253 0 0.057999" rpy="0 0 0"/>
    <parent link="head_pan_link"/>
    <child link="head_tilt_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.76" upper="1.45" effort="0.68" velocity="1.57"/>
  </joint>
  <link name="head_tilt_link">
    <collision name="head_tilt_link_0"><origin xyz="0.0056 0.0546 0.0056"/><geometry><sphere radius="0.0819"/></geometry></collision>
    <collision name="head_tilt_link_1"><origin xyz="0.0052 -0.0540 0.0052"/><geometry><sphere radius="0.0828"/></geometry></collision>
  </link>

  <joint name="head_camera_joint" type="fixed">
    <origin xyz="0.055 0 0.0225" rpy="0 0 0"/>
    <parent link="head_tilt_link"/>
    <child link="head_camera_link"/>
  </joint>
  <link name="head_camera_link"/>

  <joint name="head_camera_depth_joint" type="fixed">
    <origin xyz="0 0.045 0" rpy="0 0 0"/>
    <parent link="head_camera_link"/>
    <child link="head_camera_depth_frame"/>
  </joint>
  <link name="head_camera_depth_frame"/>
</robot>
