"""The planner cannot see the true scene: nothing reachable from a PlanningProblem is scene geometry."""

import io
import pickle
from dataclasses import fields

import numpy as np

from blind_cli.contracts import Critique, Guidance, PlanningProblem, edge_labels
from blind_cli.world.problems import sample_problem
from blind_cli.world.scene import Obstacle, Scene


def test_nothing_reachable_from_the_planners_view_is_the_true_scene(scenario, robot):
    problem = sample_problem(scenario, robot, 0)
    found = []

    class Spy(pickle.Pickler):
        def persistent_id(self, obj):  # called for every object the pickle walks through
            if isinstance(obj, (Scene, Obstacle)):
                found.append(obj)
            return None

    Spy(io.BytesIO()).dump(problem.planning)
    assert found == []
    assert {f.name for f in fields(PlanningProblem)} == {"robot", "start", "goal", "sensed", "waypoints",
                                                         "safe_distance", "seed"}
    # the Problem does carry it, for the critic
    Spy(io.BytesIO()).dump(problem)
    assert found


def test_edge_is_bad_if_any_of_its_segments_is():
    g = Guidance(vertices=np.arange(4), edges=np.array([10, 11, 12]), timesteps=np.array([0, 2, 5, 6]),
                 poses=np.tile(np.eye(4), (4, 1, 1)), configurations=np.zeros((4, 2)))
    labels = np.ones(6, dtype=bool)
    labels[3] = False  # segment 3 lies in guidance edge 1 (timesteps 2..5)
    assert edge_labels(g, Critique(False, labels)).tolist() == [True, False, True]
