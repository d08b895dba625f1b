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
    assert {f.name for f in fields(PlanningProblem)} == {
        "robot",
        "start",
        "goal",
        "sensed",
        "waypoints",
        "safe_distance",
        "seed",
    }
    # the Problem does carry it, for the critic
    Spy(io.BytesIO()).dump(problem)
    assert found


def test_edge_is_bad_if_any_of_its_segments_is():
    g = Guidance(
        vertices=np.arange(4),
        edges=np.array([10, 11, 12]),
        timesteps=np.array([0, 2, 5, 6]),
        poses=np.tile(np.eye(4), (4, 1, 1)),
        configurations=np.zeros((4, 2)),
    )
    labels = np.ones(6, dtype=bool)
    labels[3] = False  # segment 3 lies in guidance edge 1 (timesteps 2..5)
    assert edge_labels(g, Critique(False, labels)).tolist() == [True, False, True]


def test_no_learner_can_reach_what_the_critic_measured_or_the_training_truth(scenario, robot):
    """At the learner's seam Algorithm 1 hands over the labels only (no clearance), and a roadmap
    whose metadata says which demos hit their true training scenes arrives without that."""
    from blind_cli.contracts import Labels
    from blind_cli.loop import EpisodeStreams, solve
    from blind_cli.methods import build_critic
    from blind_cli.planners.trajopt import TrajOpt
    from blind_cli.roadmap import Roadmap, base_costs
    from blind_cli.scenario import RoadmapSpec

    problem = sample_problem(scenario, robot, 3)
    demo = np.linspace(problem.start, problem.goal, 12)
    truth = {
        "demo_collides_with_truth": [True, False],
        "demo_truth_clearance": [-0.05, 0.2],
        "demos_colliding_with_truth": 1,
        "demo_seeds": [7, 8],
        "scenario": scenario.name,
    }
    roadmap = Roadmap.from_demos(
        [demo, demo + 0.01], robot, RoadmapSpec(keyposes=5, k=1), metadata={"demo_frames": [None, None], **truth}
    )
    oracle = build_critic(scenario)

    class Rejecting:  # the oracle's critique, always a rejection: the learner is asked every query
        def review(self, problem, trajectory, guidance):
            c = oracle.review(problem, trajectory, guidance)
            assert c.clearance is not None
            return Critique(False, c.segment_labels, c.clearance)

    given = []

    class Spy:  # a learner that keeps whatever it is given
        def reset(self, g, rng):
            given.append(g)
            return base_costs(g)

        def update(self, g, guidance, labels):
            given.extend([g, guidance, labels])
            return base_costs(g)

    episode = solve(
        problem,
        TrajOpt(TrajOpt.Options(restarts=0, max_iterations=5)),
        Rejecting(),
        2,
        EpisodeStreams.of(3, "spy"),
        roadmap=roadmap,
        learner=Spy(),
        roadmap_spec=scenario.roadmap,
    )
    assert len(episode.queries) == 2 and episode.queries[0].critique.clearance is not None
    labels = [x for x in given if isinstance(x, Labels)]
    assert len(labels) == 2 and {f.name for f in fields(Labels)} == {"accepted", "segment_labels", "labelled"}

    found, keys = [], []

    class Spy(pickle.Pickler):
        def persistent_id(self, obj):
            if isinstance(obj, (Scene, Obstacle, Critique)):
                found.append(obj)
            if isinstance(obj, dict):
                keys.extend(obj)
            return None

    Spy(io.BytesIO()).dump(given)
    assert found == [] and keys  # the metadata was walked
    assert not [k for k in keys if k in truth]
    assert roadmap.metadata["demo_truth_clearance"] == [-0.05, 0.2]  # the file keeps its bookkeeping
