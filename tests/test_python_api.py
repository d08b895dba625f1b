"""``import blind``: a problem from a robot + map + start/goal, plans, Algorithm 1 with a Python critic, timing."""

import io
import pickle

import numpy as np
import pytest

import blind
import blind_cli
from blind_cli.errors import BlindError
from blind_cli.world.scene import Obstacle, Scene, pose_matrix


@pytest.fixture(scope="module")
def walled(robot):
    """Fetch, a fully known wall in front of it (from_boxes), the wall also as the true scene."""
    wall = Obstacle("wall", "box", (0.1, 0.8, 0.5), pose_matrix((0.75, 0.0, 0.9)))
    sensed = blind.SensedMap.from_boxes(blind.Boxes.from_obstacles([wall]), 0.04)
    start = np.array([0.2, 1.32, 0.7, -0.2, 1.72, 0.0, 1.66, 0.0])
    goal = np.array([0.2, -0.6, 0.4, 0.0, 1.2, 0.0, 1.0, 0.0])
    return blind.make_problem(robot, sensed, start, goal, scene=Scene((wall,), np.eye(4)))


def test_both_import_names():
    assert blind.Robot is blind_cli.robot.Robot and callable(blind.solve)


def test_make_problem_keeps_the_true_scene_from_the_planner(walled):
    found = []

    class Spy(pickle.Pickler):
        def persistent_id(self, obj):
            if isinstance(obj, (Scene, Obstacle)):
                found.append(obj)

    Spy(io.BytesIO()).dump(walled.planning)
    assert found == []


def test_plan_and_time_a_problem_of_your_own(walled, robot):
    result = blind.plan(walled, "trajopt")
    assert result.waypoints.shape == (21, robot.dof) and np.allclose(result.waypoints[0], walled.start)
    timed = blind.time_trajectory(robot, result.waypoints, acceleration=1.5)
    assert np.allclose(timed.positions[-1], walled.goal) and timed.duration > 0
    assert set(timed.message()) == {"header", "joint_names", "points"}


def test_solve_with_a_python_function_as_the_critic(walled):
    seen = []

    def person(trajectory, problem):
        seen.append(len(trajectory))
        return len(seen) >= 2  # rejects the first proposal outright, accepts the second

    episode = blind.solve(walled, critic=person, max_queries=3)
    assert episode.success and len(episode.queries) == 2 and seen == [21, 21]
    assert not episode.queries[0].critique.segment_labels.any()

    def wrong(trajectory, problem):
        return [True, False]

    with pytest.raises(BlindError, match="expected True/False or 20 segment labels"):
        blind.solve(walled, critic=wrong, max_queries=1)


def test_make_problem_checks_the_configurations(robot):
    sensed = blind.SensedMap.from_boxes(blind.Boxes.empty())
    with pytest.raises(BlindError, match="start: expected 8 finite joint values"):
        blind.make_problem(robot, sensed, np.zeros(7), np.zeros(8))
