"""The head scan (sensor.scan_pan_deg / scan_tilt_deg): several head views fused into one OctoMap."""

from __future__ import annotations

import numpy as np
import pytest

from blind_cli.scenario import load_scenario, resolve_scenario
from blind_cli.world.problems import load_robot, sample_problem, test_seeds
from blind_cli.world.sensor import scan_poses, sense

PAN, TILT = [-30.0, 0.0, 30.0], [0.0, -25.0]


@pytest.fixture(scope="module")
def scenarios():
    single = load_scenario(resolve_scenario("fetch_box"))
    one_view = single.sensor.model_copy(update={"scan_pan_deg": [0.0], "scan_tilt_deg": [0.0]})
    scan = single.sensor.model_copy(update={"scan_pan_deg": PAN, "scan_tilt_deg": TILT})
    return single.model_copy(update={"sensor": one_view}), single.model_copy(update={"sensor": scan})


def test_scan_poses_turn_the_camera_about_the_head_axes(scenarios):
    single, scan = scenarios
    robot = load_robot(single)
    q = sample_problem(single, robot, test_seeds(single, 1)[0]).planning.start
    camera = robot.fk(q, robot.camera_frame)
    np.testing.assert_allclose(scan_poses(robot, q, single.sensor), camera[None])
    poses = scan_poses(robot, q, scan.sensor)
    assert poses.shape == (len(PAN) * len(TILT), 4, 4)
    np.testing.assert_allclose(poses[0], camera, atol=1e-12)  # the head's own view first
    # then (pan, tilt) in order, (0, 0) left out: (-30,0) (-30,-25) (0,-25) (30,0) (30,-25)
    views = [(p, t) for p in PAN for t in TILT if (p, t) != (0.0, 0.0)]
    pan = robot.fk(q, scan.sensor.pan_frame)
    axis, origin = pan[:3, 2], pan[:3, 3]
    untilted = {t: poses[1 + views.index((0.0, t))] if t else camera for t in TILT}
    for pose, (p, t) in zip(poses[1:], views):
        np.testing.assert_allclose(pose[:3, :3].T @ pose[:3, :3], np.eye(3), atol=1e-12)
        # a pan keeps the camera's height along and distance from the pan axis
        rel, rel0 = pose[:3, 3] - origin, untilted[t][:3, 3] - origin
        np.testing.assert_allclose(rel @ axis, rel0 @ axis, atol=1e-12)
        np.testing.assert_allclose(
            np.linalg.norm(np.cross(rel, axis)), np.linalg.norm(np.cross(rel0, axis)), atol=1e-12
        )
        if p:  # and turns the optical axis by the pan angle about it
            flat = lambda v: v - (v @ axis) * axis  # noqa: E731
            a, b = flat(pose[:3, 0]), flat(untilted[t][:3, 0])
            angle = np.degrees(np.arctan2(np.cross(b, a) @ axis, a @ b))
            assert angle == pytest.approx(p, abs=1e-6)
    # looking 25° up (negative tilt) raises the optical axis (camera x) by 25°
    up = untilted[-25.0][:3, 0] @ axis - camera[:3, 0] @ axis
    expected = np.sin(np.arcsin(camera[:3, 0] @ axis) + np.deg2rad(25.0)) - camera[:3, 0] @ axis
    assert up == pytest.approx(expected, abs=1e-9)


def test_a_head_scan_sees_more_of_the_front_wall_and_still_nothing_unsensed(scenarios):
    single, scan = scenarios
    robot = load_robot(single)
    problem = sample_problem(single, robot, test_seeds(single, 1)[0])
    q, scene = problem.planning.start, problem.scene
    one = sense(single, scan_poses(robot, q, single.sensor), scene)
    many = sense(scan, scan_poses(robot, q, scan.sensor), scene)
    assert many.camera_poses.shape[0] == len(PAN) * len(TILT)
    np.testing.assert_allclose(many.camera_pose, many.camera_poses[0])
    front = next(o for o in scene.obstacles if o.name == "front_wall")
    assert front.contains(many.occupied, margin=many.resolution).all()
    assert many.n_occupied > one.n_occupied and many.n_known > one.n_known
    rng = np.random.default_rng(0)
    for name in ("left_wall", "right_wall", "back_wall", "lid"):
        pts = next(o for o in scene.obstacles if o.name == name).surface_points(3000, rng)
        away = ~front.contains(pts, margin=2 * many.resolution)
        assert not many.is_known(pts[away]).any(), name
    # the top edge of the wall, where the arm crosses, is seen
    face = front.surface_points(4000, rng)
    local = (face - front.pose[:3, 3]) @ front.pose[:3, :3]
    top = face[(local[:, 0] < -front.size[0] / 2 + 1e-6) & (local[:, 2] > front.size[2] / 2 - 0.08)]
    assert many.is_occupied(top).mean() > 0.8 and many.is_occupied(top).mean() >= one.is_occupied(top).mean()
