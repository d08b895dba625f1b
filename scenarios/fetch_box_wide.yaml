name: fetch_box_wide
description: A variant of fetch_box it was not tuned for (the same settings) - a box 0.1 m deeper and 0.2 m wider, moved ±15 cm and turned ±20° between problems, the start 0.1 m further left.
robot:
  name: fetch
  fixed_joints:          # not planned: the head looks down at the box, the fingers are open
    head_pan_joint: 0.0
    head_tilt_joint: 0.85  # 49° down: the whole front wall, top edge included, is in view (blind inspect)
    l_gripper_finger_joint: 0.05
    r_gripper_finger_joint: 0.05
scene:                   # the MotionBenchMaker box 0.1 m deeper and 0.2 m wider (fetch_box: 0.7 x 0.7)
  objects:
    - {name: floor,      type: box, size: [0.8, 0.9, 0.04], pose: {position: [0.85, 0.0, 0.44]},  sensed: false}
    - {name: left_wall,  type: box, size: [0.8, 0.04, 0.7], pose: {position: [0.85, 0.45, 0.8]},  sensed: false}
    - {name: right_wall, type: box, size: [0.8, 0.04, 0.7], pose: {position: [0.85, -0.45, 0.8]}, sensed: false}
    - {name: front_wall, type: box, size: [0.04, 0.9, 0.6], pose: {position: [0.45, 0.0, 0.7]},  sensed: true}
    - {name: back_wall,  type: box, size: [0.04, 0.9, 0.7], pose: {position: [1.25, 0.0, 0.8]},  sensed: false}
    - {name: lid,        type: box, size: [0.8, 0.9, 0.04], pose: {position: [0.95, 0.0, 1.35], rpy: [0.0, 0.7853981634, 0.0]}, sensed: false}
variation:               # wider than the paper's ±10 cm, ±15°
  x: [-0.15, 0.15]
  y: [-0.15, 0.15]
  yaw_deg: [-20.0, 20.0]
  pivot: [0.85, 0.0, 0.8]
sensor:                  # Fetch head camera (docs/fetch.md), rays subsampled from 640x480
  width: 160
  height: 120
  fov_deg: 60.0
  min_range: 0.25         # the real camera says 0.35; 0.35 m hides the front wall's top edge, where the arm crosses, at low torso
  max_range: 4.5
  resolution: 0.04
problems:
  start:                 # end effector on the left side of the box, outside it, above the side wall's
    center: [0.4, 0.65, 1.4]   # top (1.15) and in front of the lid: plain TrajOpt on what it sees then
    tolerance: [0.1, 0.1, 0.1]  # succeeds about as rarely as in the paper (0.13 here, 0.24 there)
    orientation_rpy: [0.0, 0.0, 0.0]
  goal:                  # end effector inside the box, pointing down, in front of the lid's low end
    center: [0.6, -0.1, 1.0]
    tolerance: [0.1, 0.1, 0.05]
    orientation_rpy: [0.0, 1.5707963268, 0.0]
  ik_attempts: 200
