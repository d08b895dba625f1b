"""The critics: the true-geometry oracle (coal, swept) and a person at the terminal (scripted)."""

import io
import json
import re

import numpy as np
import pytest
import typer
from rich.console import Console
from typer.testing import CliRunner

from blind_cli import registry
from blind_cli.collision import Boxes, path_clearance
from blind_cli.contracts import Guidance, PlanningProblem, Problem
from blind_cli.critics.oracle import Oracle
from blind_cli.critics.terminal import CriticInputError, TerminalCritic, parse_labels
from blind_cli.methods import build_critic
from blind_cli.world.problems import sample_problem
from blind_cli.world.scene import Obstacle, Scene, pose_matrix
from blind_cli.world.sensor import sense


@pytest.fixture(scope="module")
def problem(scenario, robot):
    return sample_problem(scenario, robot, 0)


def arm_out(robot, pan: float) -> np.ndarray:
    """Torso up, arm straight forward, turned by ``pan`` about the shoulder: far from the body."""
    q = np.zeros(robot.dof)
    q[robot.joint_names.index("torso_lift_joint")] = 0.2
    q[robot.joint_names.index("shoulder_pan_joint")] = pan
    return q


def problem_in(scenario, robot, obstacles, Q) -> Problem:
    """A Problem whose TRUE scene is ``obstacles``; the camera senses it from Q[0]."""
    scene = Scene(tuple(obstacles), np.eye(4))
    sensed = sense(scenario, robot.fk(Q[0], robot.camera_frame), scene)
    return Problem(PlanningProblem(robot, Q[0], Q[-1], sensed, len(Q), 0.02, seed=7), scene)


def static_clearance(oracle, problem, q) -> float:
    return float(oracle.clearances(problem, np.stack([q, q])).scene[0])


# --- the oracle -------------------------------------------------------------------------------


def test_oracle_sees_a_thin_wall_between_two_free_waypoints(scenario, robot):
    Q = np.stack([arm_out(robot, -0.35), arm_out(robot, 0.35), arm_out(robot, 0.55)])
    ee = robot.fk_many(Q)[:, :3, 3]
    assert ee[0, 1] < -0.2 and ee[1, 1] > 0.2  # the end effector crosses the plane y = 0 in segment 0
    wall = Obstacle(
        "glass", "box", (0.45, 0.004, 0.25), pose_matrix((ee[:2, 0].mean(), 0.0, ee[:2, 2].mean())), sensed=False
    )
    problem = problem_in(scenario, robot, [wall], Q)
    oracle = Oracle(Oracle.Options())
    assert all(static_clearance(oracle, problem, q) > 0.05 for q in Q)  # every waypoint is free
    critique = oracle.review(problem, Q, None)
    assert not critique.accepted
    assert critique.segment_labels.tolist() == [False, True]
    assert critique.clearance[0] < 0 < critique.clearance[1]


def test_oracle_accepts_a_trajectory_far_from_everything(scenario, robot):
    Q = np.stack([arm_out(robot, a) for a in np.linspace(-0.5, 0.5, 6)])
    far = [
        Obstacle("far_box", "box", (0.3, 0.3, 0.3), pose_matrix((3.0, 3.0, 0.5))),
        Obstacle("far_post", "cylinder", (0.1, 1.0), pose_matrix((-3.0, 0.0, 0.5))),
        Obstacle("far_ball", "sphere", (0.2,), pose_matrix((0.0, -3.0, 1.0))),
    ]
    oracle, problem = Oracle(Oracle.Options()), problem_in(scenario, robot, far, Q)
    critique = oracle.review(problem, Q, None)
    assert critique.accepted and critique.segment_labels.all()
    assert critique.clearance.shape == (5,) and np.all(critique.clearance > 0)
    assert np.all(oracle.clearances(problem, Q).scene > 1.5)


def test_oracle_safety_margin_and_every_primitive_type(scenario, robot):
    """A ball and a post 5 cm from the swept arm: good at margin 0, bad at margin 0.1."""
    Q = np.stack([arm_out(robot, -0.2), arm_out(robot, 0.2)])
    ee = robot.fk_many(Q)[:, :3, 3]
    top = ee[:, 2].max()
    for ob in (
        Obstacle("ball", "sphere", (0.05,), pose_matrix((ee[0, 0], 0.0, top + 0.2))),
        Obstacle("post", "cylinder", (0.05, 0.3), pose_matrix((ee[0, 0], 0.0, top + 0.35))),
    ):
        problem = problem_in(scenario, robot, [ob], Q)
        loose = Oracle(Oracle.Options()).review(problem, Q, None)
        strict = Oracle(Oracle.Options(safety_margin=0.5)).review(problem, Q, None)
        # a scenario's critic.safety_margin is the oracle's option
        from_scenario = build_critic(
            scenario.model_copy(update={"critic": scenario.critic.model_copy(update={"safety_margin": 0.5})})
        ).review(problem, Q, None)
        assert from_scenario.accepted == strict.accepted
        assert loose.accepted and 0 < loose.clearance[0] < 0.5
        assert not strict.accepted and np.allclose(strict.clearance, loose.clearance)


def test_oracle_labels_self_collision_bad(scenario, robot):
    rng = np.random.default_rng(3)
    Q = np.stack([robot.random_configuration(rng) for _ in range(200)])
    q = Q[np.argmin(robot.self_distances(Q).min(axis=1))]
    assert robot.self_distances(q[None]).min() < 0
    far = [Obstacle("far_box", "box", (0.3, 0.3, 0.3), pose_matrix((3.0, 3.0, 0.5)))]
    traj = np.stack([q, q + 0.01])
    problem = problem_in(scenario, robot, far, traj)
    assert not Oracle(Oracle.Options()).review(problem, traj, None).accepted
    off = Oracle(Oracle.Options(self_collision=False)).review(problem, traj, None)
    assert off.accepted


def test_oracle_subdivides_by_joint_and_point_steps(scenario, robot, problem):
    Q = np.stack([arm_out(robot, -0.3), arm_out(robot, 0.3)])
    coarse = Oracle(Oracle.Options(max_joint_step=0.5, max_point_step=1.0)).clearances(problem, Q)
    fine = Oracle(Oracle.Options(max_joint_step=0.05, max_point_step=0.01)).clearances(problem, Q)
    assert coarse.substeps[0] == 2  # 0.6 rad of pan in steps of at most 0.5
    assert fine.substeps[0] >= 0.6 * 1.0 / 0.01  # the hand, ~1 m from the pan axis, moves ~0.6 m


def test_oracle_agrees_with_the_numpy_swept_check_in_fetch_box(scenario, robot):
    oracle = Oracle(Oracle.Options())
    rng = np.random.default_rng(11)
    ours, theirs = [], []
    for seed in (0, 1):
        problem = sample_problem(scenario, robot, seed)
        boxes = Boxes.from_obstacles(problem.scene.obstacles)
        for Q in (
            np.linspace(problem.start, problem.goal, 11),
            np.linspace(problem.start, robot.random_configuration(rng), 9),
            np.linspace(robot.random_configuration(rng), problem.goal, 9),
        ):
            ours.append(oracle.clearances(problem, Q).scene)
            theirs.append(
                path_clearance(robot, Q, boxes, oracle.options.max_joint_step, oracle.options.max_point_step)[0]
            )
    ours, theirs = np.concatenate(ours), np.concatenate(theirs)
    assert np.any(ours < 0) and np.any(ours > 0.02)  # both collisions and free segments were compared
    # free: both are the exact distance of the swept spheres; penetrating: coal's EPA gives the
    # capsule's penetration depth, never shallower than the deepest point's that numpy reports
    free = theirs > 0
    np.testing.assert_allclose(ours[free], theirs[free], atol=1e-3)
    assert np.all(ours[~free] <= theirs[~free] + 1e-3) and np.all(ours[~free] > theirs[~free] - 0.01)
    clear = np.abs(ours) > 2e-3
    assert np.array_equal((ours >= 0)[clear], (theirs >= 0)[clear])


def test_oracle_is_the_registered_critic(scenario):
    assert registry.get("critics", "oracle") is Oracle
    with pytest.raises(Exception, match="max_joint_step"):
        Oracle.Options(max_joint_step=-1)


# --- the person at the terminal --------------------------------------------------------------


def terminal(scenario, answers: str, tmp_path=None, **options) -> TerminalCritic:
    opts = {"html": False, "png": False, "assume_tty": True, "output_dir": str(tmp_path or ".")} | options
    return TerminalCritic(TerminalCritic.Options(**opts), stdin=io.StringIO(answers))


def five_waypoints(problem) -> np.ndarray:
    return np.linspace(problem.start, problem.goal, 5)  # T = 4 segments


def test_terminal_accept(scenario, problem):
    critique = terminal(scenario, "y\n").review(problem, five_waypoints(problem), None)
    assert critique.accepted and critique.segment_labels.tolist() == [True] * 4


def test_terminal_reject_then_one_answer_per_segment(scenario, problem):
    critique = terminal(scenario, "n\ny\nno\nyes\ny\n").review(problem, five_waypoints(problem), None)
    assert not critique.accepted
    assert critique.segment_labels.tolist() == [True, False, True, True]


def test_terminal_range_answers_label_many_segments(scenario, problem):
    critique = terminal(scenario, "n\ngood: 1-2,4\nn\n").review(problem, five_waypoints(problem), None)
    assert critique.segment_labels.tolist() == [True, True, False, True]
    critique = terminal(scenario, "n\nbad: 2-4\ny\n").review(problem, five_waypoints(problem), None)
    assert critique.segment_labels.tolist() == [True, False, False, False]


def test_terminal_asks_per_guidance_edge(scenario, robot, problem):
    Q = np.linspace(problem.start, problem.goal, 7)  # T = 6
    ts = np.array([0, 2, 5, 6])
    guidance = Guidance(np.arange(4), np.arange(3), ts, robot.fk_many(Q[ts]), Q[ts])
    out = io.StringIO()
    critic = TerminalCritic(
        TerminalCritic.Options(html=False, png=False, assume_tty=True),
        stdin=io.StringIO("n\ny\nn\ny\n"),
        console=Console(file=out, width=120),
    )
    critique = critic.review(problem, Q, guidance)
    assert critique.segment_labels.tolist() == [True, True, False, False, False, True]
    text = out.getvalue()
    assert "Segment 3 good?" in text and "Segment 4 good?" not in text  # three guidance edges
    assert "one per guidance edge" in text


def test_terminal_asks_again_after_an_invalid_answer(scenario, problem):
    out = io.StringIO()
    critic = TerminalCritic(
        TerminalCritic.Options(html=False, png=False, assume_tty=True),
        stdin=io.StringIO("maybe\nn\nbad: 9\nbad 2\nn\nbad: 2-3\nn\n"),
        console=Console(file=out, width=120),
    )
    critique = critic.review(problem, five_waypoints(problem), None)
    assert critique.segment_labels.tolist() == [False, False, False, False]
    assert out.getvalue().count("not understood") == 3
    assert out.getvalue().count("Accept this trajectory? [y/n]") == 2


def test_terminal_without_an_interactive_stdin_fails_at_once(scenario, problem):
    critic = TerminalCritic(TerminalCritic.Options(html=False, png=False), stdin=io.StringIO("y\n"))
    with pytest.raises(CriticInputError, match="interactive terminal"):
        critic.review(problem, five_waypoints(problem), None)
    with pytest.raises(CriticInputError, match="input ended"):  # a scripted run that runs out of answers
        terminal(scenario, "n\ny\n").review(problem, five_waypoints(problem), None)


def test_terminal_reads_stdin_under_typer_clirunner(scenario, problem):
    """The way a `blind` command meets it: answers come through CliRunner(input=...)."""
    app = typer.Typer()
    labels = []

    @app.command()
    def review(assume_tty: bool = True):
        critic = TerminalCritic(TerminalCritic.Options(html=False, png=False, assume_tty=assume_tty))
        labels.append(critic.review(problem, five_waypoints(problem), None).segment_labels.tolist())

    result = CliRunner().invoke(app, [], input="n\nbad: 1\ny\ny\ny\n")
    assert result.exit_code == 0, result.output
    assert labels == [[False, True, True, True]]
    assert "Segment 4 good?" in result.output
    result = CliRunner().invoke(app, ["--no-assume-tty"], input="y\n")
    assert isinstance(result.exception, CriticInputError)


def test_parse_labels():
    assert parse_labels("bad: 3-5", 6) == (False, [2, 3, 4])
    assert parse_labels("GOOD:1-2, 6", 6) == (True, [0, 1, 5])
    for wrong in ("bad: 0", "bad: 5-3", "good: 7", "ugly: 1", "bad:", "bad: 1-"):
        with pytest.raises(ValueError):
            parse_labels(wrong, 6)


def test_terminal_writes_an_offline_html_view_and_pngs(scenario, problem, tmp_path):
    critic = terminal(scenario, "n\nbad: 2-3\ny\ny\n", tmp_path, html=True, png=True)
    critic.review(problem, five_waypoints(problem), None)
    html = (tmp_path / "problem0-query1.html").read_text()
    assert not re.search(r"https?://", html)  # nothing is fetched at view time
    assert "<canvas" in html and "<script src" not in html and "<link" not in html
    data = json.loads(re.search(r"window.BLIND_DATA = (.*?); window.BLIND_API", html).group(1))
    assert data["segments"] == 4 and len(data["ee"]) == 4 * data["framesPerSegment"] + 1
    assert np.array(data["spheres"]).shape == (len(data["ee"]), len(problem.robot.sphere_radii), 3)
    assert len(data["voxels"]) == len(problem.planning.sensed.occupied) > 0
    assert len(data["obstacles"]) == len(problem.scene.obstacles)
    for name in ("problem0-query1.png", "problem0-query1-critique.png"):
        png = (tmp_path / name).read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000
