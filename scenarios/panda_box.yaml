name: panda_box
description: A Franka Panda reaches into a smaller box from its left side; a fixed camera above the base sees only the front wall. Needs the example-robot-data wheel (pip install 'blind[panda]').
robot:                   # example-robot-data's Panda, as any URDF/SRDF robot is given (same as `name: panda`)
  name: panda
  urdf: package://example-robot-data/robots/panda_description/urdf/panda_collision.urdf  # capsules: chains of spheres
  srdf: package://example-robot-data/robots/panda_description/srdf/panda.srdf  # disabled collision pairs
  group: arm
  end_effector: panda_hand_tcp
  camera_mount: {name: camera_frame, parent: universe, position: [0.0, 0.0, 1.2], rpy: [0.0, 0.75, 0.0]}  # a fixed camera
  fixed_joints: {panda_finger_joint1: 0.04, panda_finger_joint2: 0.04}
scene:                   # the MotionBenchMaker box scaled to the Panda's reach, on a 0.3 m table
  objects:
    - {name: floor,      type: box, size: [0.46, 0.48, 0.04], pose: {position: [0.65, 0.0, 0.28]},  sensed: false}
    - {name: left_wall,  type: box, size: [0.46, 0.04, 0.40], pose: {position: [0.65, 0.24, 0.50]},  sensed: false}
    - {name: right_wall, type: box, size: [0.46, 0.04, 0.40], pose: {position: [0.65, -0.24, 0.50]}, sensed: false}
    - {name: front_wall, type: box, size: [0.04, 0.48, 0.22], pose: {position: [0.42, 0.0, 0.41]},  sensed: true}
    - {name: back_wall,  type: box, size: [0.04, 0.48, 0.40], pose: {position: [0.88, 0.0, 0.50]},  sensed: false}
    - {name: lid,        type: box, size: [0.46, 0.48, 0.03], pose: {position: [0.74, 0.0, 0.92], rpy: [0.0, 0.7853981634, 0.0]}, sensed: false}
variation:               # half the Fetch box's: the Panda's reach is shorter
  x: [-0.05, 0.05]
  y: [-0.05, 0.05]
  yaw_deg: [-10.0, 10.0]
  pivot: [0.0, 0.0, 0.0]
sensor:
  width: 160
  height: 120
  fov_deg: 60.0
  min_range: 0.25
  max_range: 4.5
  resolution: 0.03
problems:
  start:                 # hand on the left side of the box, outside it, pointing forward
    center: [0.62, 0.42, 0.45]
    tolerance: [0.06, 0.06, 0.06]
    orientation_rpy: [0.0, 1.5707963268, 0.0]
  goal:                  # hand inside the box, pointing down
    center: [0.64, 0.0, 0.46]
    tolerance: [0.05, 0.05, 0.03]
    orientation_rpy: [3.1415926536, 0.0, 0.0]
  ik_attempts: 200
