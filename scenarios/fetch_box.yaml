name: fetch_box
description: Fetch reaches into the MotionBenchMaker box from its left side; the camera sees only the front wall (the paper's setting).
robot:
  name: fetch
  fixed_joints:          # not planned: the head looks down at the box, the fingers are open
    head_pan_joint: 0.0
    head_tilt_joint: 0.85  # 49° down: the whole front wall, top edge included, is in view (blind inspect)
    l_gripper_finger_joint: 0.05
    r_gripper_finger_joint: 0.05
scene:                   # MotionBenchMaker "box", robot base frame, metres (docs/fetch.md)
  objects:
    - {name: floor,      type: box, size: [0.7, 0.7, 0.04], pose: {position: [0.8, 0.0, 0.44]},  sensed: false}
    - {name: left_wall,  type: box, size: [0.7, 0.04, 0.7], pose: {position: [0.8, 0.35, 0.8]},  sensed: false}
    - {name: right_wall, type: box, size: [0.7, 0.04, 0.7], pose: {position: [0.8, -0.35, 0.8]}, sensed: false}
    - {name: front_wall, type: box, size: [0.04, 0.7, 0.6], pose: {position: [0.45, 0.0, 0.7]},  sensed: true}
    - {name: back_wall,  type: box, size: [0.04, 0.7, 0.7], pose: {position: [1.15, 0.0, 0.8]},  sensed: false}
    - {name: lid,        type: box, size: [0.7, 0.7, 0.04], pose: {position: [0.9, 0.0, 1.35], rpy: [0.0, 0.7853981634, 0.0]}, sensed: false}
variation:               # paper Sec. IV: ±10 cm in x and y, ±15° in yaw relative to the robot base
  x: [-0.1, 0.1]
  y: [-0.1, 0.1]
  yaw_deg: [-15.0, 15.0]
  pivot: [0.8, 0.0, 0.8]  # the box turns about its own centre ("its angle"); about the robot base it would move up to 0.3 m
sensor:                  # Fetch head camera (docs/fetch.md), rays subsampled from 640x480
  width: 160
  height: 120
  fov_deg: 60.0
  min_range: 0.25         # the real camera says 0.35; 0.35 m hides the front wall's top edge, where the arm crosses, at low torso
  max_range: 4.5
  resolution: 0.04
problems:
  start:                 # end effector on the left side of the box, outside it, above the side wall's
    center: [0.4, 0.55, 1.4]   # top (1.15) and in front of the lid: plain TrajOpt on what it sees then
    tolerance: [0.1, 0.1, 0.1]  # succeeds about as rarely as in the paper (0.13 here, 0.24 there)
    orientation_rpy: [0.0, 0.0, 0.0]
  goal:                  # end effector inside the box, pointing down, in front of the lid's low end
    center: [0.6, -0.1, 1.0]
    tolerance: [0.1, 0.1, 0.05]
    orientation_rpy: [0.0, 1.5707963268, 0.0]
  ik_attempts: 200
# planner, roadmap and learner: the defaults (preset blind, blind_cli/presets.py) - 80 demonstrations vetted by the
# critic and registered to the sensed box, 12 start/goal edges, TrajOpt's IK chain, BIRL bound 0.1 with contradicted
# edges raised - measured best here and kept, untuned, on every variant (README: Results; docs/experiments.md says
# why each). `preset: paper` here (or `blind benchmark --preset paper`) runs the paper's protocol instead.
methods:                 # the paper's four (benchmark --methods all), and ours
  p-trajopt: {planner: trajopt, roadmap: false, learner: null}
  r-blind: {planner: trajopt, roadmap: true, learner: random}
  p-blind: {planner: trajopt, roadmap: true, learner: penalty}
  blind: {planner: trajopt, roadmap: true, learner: birl}
  blind-track:           # experimental: BLIND with TrajOpt's initial trajectory walked along each guidance segment,
    planner: trajopt     # the arm's posture change put on the start edge (init_ik: track; docs/experiments.md)
    planner_options: {init_ik: track}
    roadmap: true
    learner: birl
  p-blind-track:         # P-BLIND with the same initial trajectory
    planner: trajopt
    planner_options: {init_ik: track}
    roadmap: true
    learner: penalty
  blind+:                # BLIND, plus P-BLIND's cost on every edge the person called bad
    planner: trajopt
    roadmap: true
    learner: birl
    learner_options: {bad_edge_cost: 100.0}
  blind-ompl:            # BLIND's learner with OMPL's constrained planners (atlas, RRTConnect): each leg between two
    planner: ompl-constrained  # guidance poses in a tube around their segment (README: blind vs blind-ompl)
    roadmap: true
    learner: birl
