name: ur5_box
description: A Universal Robots UR5 (spherized by blind spherize) reaches into a box from above its left wall; a fixed camera above the base sees only the front wall. Its SRDF (disabled collision pairs) comes from the example-robot-data wheel (pip install 'blind[panda]'); the spherized URDF is bundled.
robot:                   # any URDF robot: the UR5 of example-robot-data, its meshes replaced by spheres
  urdf: package://blind_cli/robots/ur5/ur5.urdf   # blind spherize ...ur5_joint_limited_robot.urdf (its header)
  srdf: package://example-robot-data/robots/ur_description/srdf/ur5_joint_limited_robot.srdf  # its disabled collision pairs
  planning_joints: [shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint, wrist_3_joint]
  end_effector: tool0    # the flange: z out of it
  camera_mount: {name: camera_frame, parent: universe, position: [0.0, 0.0, 1.2], rpy: [0.0, 1.0, 0.0]}  # a fixed external camera, x forward
scene:                   # a box sized for the UR5's wrist, on the table the arm stands on (floor top at the base's z = 0)
  objects:
    - {name: floor,      type: box, size: [0.46, 0.60, 0.04], pose: {position: [0.60, 0.0, -0.02]}, sensed: false}
    - {name: left_wall,  type: box, size: [0.46, 0.04, 0.36], pose: {position: [0.60, 0.30, 0.18]},  sensed: false}
    - {name: right_wall, type: box, size: [0.46, 0.04, 0.36], pose: {position: [0.60, -0.30, 0.18]}, sensed: false}
    - {name: front_wall, type: box, size: [0.04, 0.60, 0.22], pose: {position: [0.37, 0.0, 0.11]},  sensed: true}
    - {name: back_wall,  type: box, size: [0.04, 0.60, 0.36], pose: {position: [0.83, 0.0, 0.18]},  sensed: false}
    - {name: lid,        type: box, size: [0.46, 0.60, 0.03], pose: {position: [0.69, 0.0, 0.58], rpy: [0.0, 0.7853981634, 0.0]}, sensed: false}
variation:               # as panda_box's
  x: [-0.05, 0.05]
  y: [-0.05, 0.05]
  yaw_deg: [-10.0, 10.0]
  pivot: [0.6, 0.0, 0.18]   # the box turns about its own centre
sensor:
  width: 160
  height: 120
  fov_deg: 60.0
  min_range: 0.25
  max_range: 4.5
  resolution: 0.03
problems:
  start:                 # flange left of the box, 0.26 m above its side wall, in front of the lid, pointing forward
    center: [0.45, 0.50, 0.62]
    tolerance: [0.05, 0.05, 0.05]
    orientation_rpy: [0.0, 1.5707963268, 0.0]
    ik_seed: [0.7, -0.8, 0.5, -2.9, -2.4, 1.6]    # elbow up (a 6-joint arm has up to 8 IK branches; see README)
  goal:                  # flange inside the box, pointing down
    center: [0.59, 0.0, 0.22]
    tolerance: [0.05, 0.05, 0.03]
    orientation_rpy: [3.1415926536, 0.0, 0.0]
    ik_seed: [-0.1, -1.25, 1.7, -2.0, -1.57, -1.6]  # elbow up, wrist over the flange
  ik_attempts: 200
