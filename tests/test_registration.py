"""Registering demonstrations to a problem's sensed scene (roadmap.register)."""

from __future__ import annotations

import numpy as np
import pytest

from blind_cli.registration import footprint_frame, planar_transform, registered
from blind_cli.roadmap import Roadmap, RoadmapError, connect
from blind_cli.world.scene import variation_transform

PIVOT = (0.8, 0.0, 0.8)


def wall_points(T: np.ndarray, rng, n=600) -> np.ndarray:
    """Points on the front face of fetch_box's front wall (x = 0.43, |y| < 0.35, 0.4 < z < 1.0), moved by T."""
    p = np.column_stack([np.full(n, 0.43), rng.uniform(-0.35, 0.35, n), rng.uniform(0.4, 1.0, n)])
    return p @ T[:3, :3].T + T[:3, 3]


def apply(T, p):
    return np.asarray(p) @ T[:3, :3].T + T[:3, 3]


@pytest.mark.parametrize("dx,dy,yaw_deg", [(0.05, -0.08, 12.0), (-0.1, 0.1, -15.0), (0.0, 0.0, 0.0)])
def test_footprint_frames_recover_the_motion_between_two_scenes(dx, dy, yaw_deg):
    rng = np.random.default_rng(0)
    A = variation_transform(0.03, 0.02, np.deg2rad(-4.0), PIVOT)
    B = variation_transform(dx, dy, np.deg2rad(yaw_deg), PIVOT)
    T = planar_transform(footprint_frame(wall_points(A, rng)), footprint_frame(wall_points(B, rng)))
    truth = B @ np.linalg.inv(A)
    box_corners = apply(A, [[0.45, 0.35, 1.15], [1.15, -0.35, 1.15], [0.8, 0.0, 0.8]])
    assert np.abs(apply(T, box_corners) - apply(truth, box_corners)).max() < 0.01
    assert np.allclose(T[:3, :3], truth[:3, :3], atol=np.deg2rad(0.5))


def test_a_heading_is_a_lines_heading_so_the_sign_of_the_axis_does_not_matter():
    frame = np.array([0.4, 0.0, np.pi - 0.05])  # just below π: the same line as heading −0.05
    T = planar_transform(frame, np.array([0.4, 0.0, 0.05]))
    assert np.isclose(np.arctan2(T[1, 0], T[0, 0]), 0.10)
    assert footprint_frame(np.zeros((2, 3))) is None  # two voxels fix no axis


class Sensed:
    def __init__(self, occupied):
        self.occupied = occupied


def two_demo_roadmap():
    def line(y):
        P = np.tile(np.eye(4), (5, 1, 1))
        P[:, :3, 3] = np.column_stack([np.linspace(0.3, 0.8, 5), np.full(5, y), np.full(5, 1.2)])
        return P

    return Roadmap.from_poses([line(0.2), line(-0.2)], [np.zeros((5, 2)), np.ones((5, 2))], k=2, radius=0.5)


def test_registered_moves_every_demo_by_the_motion_from_its_own_scene():
    rng = np.random.default_rng(1)
    rm = two_demo_roadmap()
    here = wall_points(np.eye(4), rng)
    moved = variation_transform(0.06, -0.04, np.deg2rad(10.0), PIVOT)
    frames = [footprint_frame(here).tolist(), footprint_frame(wall_points(moved, rng)).tolist()]
    out = registered(rm, frames, Sensed(here))
    d0, d1 = rm.demo == 0, rm.demo == 1
    assert np.allclose(out.positions[d0], rm.positions[d0], atol=1e-6)  # its scene is the problem's
    back = np.linalg.inv(moved)  # demo 1's scene is `moved`: its poses come back by the inverse
    assert np.abs(out.positions[d1] - apply(back, rm.positions[d1])).max() < 0.01
    yaw = np.arctan2(back[1, 0], back[0, 0])
    from scipy.spatial.transform import Rotation

    turned = Rotation.from_quat(out.quaternions[d1]).as_euler("xyz")[:, 2]
    assert np.allclose(turned, yaw, atol=np.deg2rad(0.5))
    assert np.array_equal(out.edges, rm.edges) and np.array_equal(out.t, rm.t)
    assert registered(rm, frames, Sensed(np.zeros((0, 3)))) is rm  # nothing seen: nothing moved


def test_register_with_a_roadmap_without_frames_says_to_rebuild(scenario, robot):
    from blind_cli.world.problems import sample_problem

    problem = sample_problem(scenario, robot, 0).planning
    rm = Roadmap.from_demos([np.linspace(problem.start, problem.goal, 10)], robot, scenario.roadmap)
    spec = scenario.roadmap.model_copy(update={"register_demos": True})
    with pytest.raises(RoadmapError, match="rebuild it"):
        connect(rm, problem, spec)


def test_sensed_maps_of_real_problems_give_the_true_relative_motion(scenario, robot):
    """The real sensor on fetch_box: what the head camera saw of two test scenes tells how the
    box moved between them, to a few centimetres at its top edge."""
    from blind_cli.world.problems import sample_problem, test_seeds

    problems = [sample_problem(scenario, robot, s) for s in test_seeds(scenario, 3)]
    first = problems[0]
    for other in problems[1:]:
        T = planar_transform(
            footprint_frame(first.planning.sensed.occupied), footprint_frame(other.planning.sensed.occupied)
        )
        truth = other.scene.transform @ np.linalg.inv(first.scene.transform)
        edge = apply(first.scene.transform, [[0.45, 0.35, 1.15], [0.45, -0.35, 1.15], [1.15, 0.35, 1.15]])
        error = np.abs(apply(T, edge) - apply(truth, edge)).max()
        assert error < 0.08 and error < 0.5 * np.abs(edge - apply(truth, edge)).max()
