"""ur5_box: a robot the project never had a loader for (example-robot-data's UR5, spherized by
`blind spherize`), from `robot: {urdf, srdf}` alone; its problems are sampled and planned for real."""

from functools import cache

import numpy as np
import pytest
import yaml

from blind_cli.collision import densify, point_signed_distance, robot_clearance, self_clearance
from blind_cli.contracts import PlanResult
from blind_cli.description import resolve_uri
from blind_cli.errors import BlindError
from blind_cli.planners.trajopt import TrajOpt
from blind_cli.scenario import load_scenario, resolve_scenario, scenario_errors
from blind_cli.world import problems
from blind_cli.world.problems import load_robot, sample_problem

UR5_JOINTS = [
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
]


def _have_srdf() -> bool:
    try:
        resolve_uri(load_scenario(resolve_scenario("ur5_box")).robot.srdf, None)
        return True
    except BlindError:
        return False


pytestmark = pytest.mark.skipif(not _have_srdf(), reason="example-robot-data wheel (the UR5's SRDF) not installed")


@cache
def scenario():
    return load_scenario(resolve_scenario("ur5_box"))


@cache
def problem():
    sc = scenario()
    return sample_problem(sc, load_robot(sc), problems.test_seeds(sc, 1)[0])


def test_ur5_box_validates_and_its_robot_is_its_urdf_and_srdf_only():
    assert scenario_errors(resolve_scenario("ur5_box"))[1] == []
    spec = scenario().robot
    assert spec.urdf == "package://blind_cli/robots/ur5/ur5.urdf" and spec.srdf.startswith(
        "package://example-robot-data/"
    )
    robot = load_robot(scenario())
    assert robot.joint_names == UR5_JOINTS and robot.ee_frame == "tool0"
    assert len(robot.sphere_radii) == 78  # the 77 blind spherize fitted (<= 12 a link) + ee_link's 1 cm box
    # the SRDF's <disable_collisions> take out the neighbouring links' overlapping spheres
    pairs = {frozenset((robot.sphere_links[i], robot.sphere_links[j])) for i, j in robot.self_pairs}
    assert frozenset(("upper_arm_link", "forearm_link")) not in pairs
    assert frozenset(("upper_arm_link", "wrist_3_link")) in pairs


def test_ur5_box_problems_start_left_of_the_box_end_inside_it_and_see_only_the_front_wall():
    sc = scenario()
    robot = load_robot(sc)
    pb = problem()
    inverse = np.linalg.inv(pb.scene.transform)  # the regions move with the box (frame: scene)
    for q, region in ((pb.planning.start, sc.problems.start), (pb.planning.goal, sc.problems.goal)):
        p = (inverse @ robot.fk(q))[:3, 3]
        assert np.all(np.abs(p - region.center) <= np.asarray(region.tolerance) + 1e-3), (p, region.center)
        truth = point_signed_distance(robot.sphere_centers(q), pb.scene.obstacles) - robot.sphere_radii[None, :, None]
        assert truth.min() >= sc.planner.safe_distance - 1e-9 and self_clearance(robot, q)[0] >= 0
    # every occupied voxel belongs to the front wall (within a cell): the rest of the box is unseen
    walls = {o.name: o for o in pb.scene.obstacles}
    occupied = pb.planning.sensed.occupied
    assert len(occupied) > 50 and [o.name for o in pb.scene.obstacles if o.sensed] == ["front_wall"]
    near = point_signed_distance(occupied, [walls["front_wall"], walls["back_wall"], walls["lid"]])
    assert np.all(near[:, 0] <= np.sqrt(3) * pb.planning.sensed.resolution) and np.all(near[:, 1:] > 0.2)


def test_ur5_box_trajopt_plans_a_path_that_is_free_on_the_sensed_map():
    pb = problem()
    robot = pb.planning.robot
    result = TrajOpt().plan(pb.planning, None, np.random.default_rng(0))
    assert result.status == PlanResult.CONVERGED and result.valid_on_sensed_map
    path = result.waypoints
    assert np.allclose(path[0], pb.planning.start) and np.allclose(path[-1], pb.planning.goal)
    # an independent dense re-check: no joint more than 0.01 rad, no sphere more than 5 mm a sub-step
    Q, _, _ = densify(robot, path, 0.01, 0.005)
    assert robot_clearance(robot, Q, pb.planning.sensed.boxes).min() >= 0
    assert self_clearance(robot, Q).min() >= 0
    assert np.all(Q >= robot.lower - 1e-9) and np.all(Q <= robot.upper + 1e-9)


def test_ur5_box_ik_seeds_keep_start_and_goal_elbow_up():
    """problems.*.ik_seed (MoveIt's seed state) picks one of the UR5's up to 8 IK branches."""
    pb = problem()
    for q in (pb.planning.start, pb.planning.goal):
        assert q[1] < 0 < q[2]  # shoulder lifted, elbow bent down: elbow up


def test_an_ik_seed_of_the_wrong_length_is_one_line_naming_it(tmp_path):
    data = yaml.safe_load(resolve_scenario("ur5_box").read_text())
    data["problems"]["goal"]["ik_seed"] = [0.0] * 5
    path = tmp_path / "ur5_seed.yaml"
    path.write_text(yaml.safe_dump(data))
    sc = load_scenario(path)
    with pytest.raises(BlindError, match=r"problems\.goal\.ik_seed: 5 values for the 6 planning joints") as err:
        sample_problem(sc, load_robot(sc), 0)
    assert len(str(err.value).splitlines()) == 1
