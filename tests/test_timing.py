"""Timed trajectories: within the limits at every sample, on the certified path, free on the true scene."""

import csv
import json
import subprocess
import sys

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from blind_cli.app import app
from blind_cli.critics.oracle import Oracle
from blind_cli.errors import BlindError
from blind_cli.loop import EpisodeStreams, solve
from blind_cli.methods import build_critic, build_method
from blind_cli.scenario import load_scenario, resolve_scenario
from blind_cli.timing import JointLimits, chord_knots, joint_limits, spline_deviation, time_trajectory
from blind_cli.world.problems import sample_problem

TOL = 1e-6


def within_limits(timed, limits: JointLimits) -> bool:
    return bool(
        np.all(np.abs(timed.velocities) <= limits.velocity * (1 + TOL))
        and np.all(np.abs(timed.accelerations) <= limits.acceleration * (1 + TOL))
    )


def on_the_waypoints(timed, Q) -> bool:
    """Every waypoint is a sample, reached at its instant, and the last sample is the goal at rest."""
    idx = np.searchsorted(timed.time, timed.waypoint_times - 1e-9)
    return (
        np.allclose(timed.time[idx], timed.waypoint_times)
        and np.allclose(timed.positions[idx], Q, atol=1e-9)
        and np.allclose(timed.velocities[[0, -1]], 0.0, atol=1e-9)
    )


def random_path(robot, rng, n=8):
    """A wandering joint path inside the limits: sharp corners at every waypoint."""
    mid, half = (robot.lower + robot.upper) / 2, (robot.upper - robot.lower) / 4
    return mid + half * rng.uniform(-1, 1, (n, robot.dof))


@pytest.fixture(scope="module")
def limits(robot):
    return joint_limits(robot, 1.5)


def test_limits_come_from_the_urdf_and_the_scenario(robot):
    lim = joint_limits(robot, dict.fromkeys(robot.joint_names, 2.0), {"torso_lift_joint": 0.05}, 0.5)
    assert lim.velocity[0] == pytest.approx(0.025)  # the override, scaled
    assert lim.velocity[1] == pytest.approx(robot.velocity_limits[1] * 0.5) and robot.velocity_limits[1] > 0
    assert np.all(lim.acceleration == 2.0)
    with pytest.raises(BlindError, match="acceleration_limits"):
        joint_limits(robot, {"torso_lift_joint": 1.0})
    with pytest.raises(BlindError, match="not a planning joint"):
        joint_limits(robot, 1.0, {"head_pan_joint": 1.0})


@pytest.mark.parametrize("path", ["stop", "spline"])
def test_every_sample_within_limits_and_every_waypoint_reached(robot, limits, path):
    rng = np.random.default_rng(4)
    for _ in range(3):
        Q = random_path(robot, rng)
        timed = time_trajectory(robot, Q, limits, path, period=0.02, max_deviation=0.01)
        assert timed.path == path, timed.fallback
        assert within_limits(timed, limits)
        assert on_the_waypoints(timed, Q)
        # velocities are the positions' derivative, accelerations the velocities' (finite differences)
        mid = slice(1, -1)
        dt = np.diff(timed.time)
        assert np.all(dt > 0)
        v_fd = np.diff(timed.positions, axis=0) / dt[:, None]
        v_mid = 0.5 * (timed.velocities[:-1] + timed.velocities[1:])
        assert np.abs(v_fd - v_mid)[mid].max() < 0.05 * limits.velocity.max()


def test_stop_and_go_stays_on_the_straight_segments(robot, limits):
    Q = random_path(robot, np.random.default_rng(5))
    timed = time_trajectory(robot, Q, limits, "stop")
    seg = np.clip(np.searchsorted(timed.waypoint_times, timed.time, side="right") - 1, 0, len(Q) - 2)
    delta = Q[seg + 1] - Q[seg]
    s = np.einsum("nd,nd->n", timed.positions - Q[seg], delta) / np.einsum("nd,nd->n", delta, delta)
    assert np.allclose(timed.positions, Q[seg] + s[:, None] * delta, atol=1e-9)
    assert np.all((s > -1e-9) & (s < 1 + 1e-9))
    # time-optimal for rest to rest: some joint is at its velocity or acceleration limit at every sample
    v, a = np.abs(timed.velocities) / limits.velocity, np.abs(timed.accelerations) / limits.acceleration
    assert np.all(np.maximum(v.max(axis=1), a.max(axis=1)) > 1 - 1e-6)


def smooth_path(robot, n=21):
    """A gently curving path, like a planner's (a sharp corner needs a stop either way)."""
    mid, half = (robot.lower + robot.upper) / 2, (robot.upper - robot.lower) / 4
    u = np.linspace(0, 1, n)[:, None]
    return mid + half * np.sin(np.pi * u * np.linspace(0.5, 1.5, robot.dof))


def test_spline_is_faster_and_keeps_its_deviation_bound(robot, limits):
    Q = smooth_path(robot)
    stop = time_trajectory(robot, Q, limits, "stop")
    spline = time_trajectory(robot, Q, limits, "spline", max_deviation=0.005)
    assert spline.path == "spline" and spline.duration < stop.duration
    assert spline.deviation <= 0.005
    assert spline_deviation(robot, chord_knots(Q, 0.4)) > spline.deviation  # sparser knots: a wider curve
    # a bound no spline can keep falls back to stop-and-go, and says why
    fallback = time_trajectory(robot, Q, limits, "spline", max_deviation=1e-7)
    assert fallback.path == "stop" and "leaves the certified segments" in fallback.fallback


def test_repeated_waypoints_take_no_time(robot, limits):
    Q = random_path(robot, np.random.default_rng(7), 3)
    Q = np.vstack([Q[:1], Q[:1], Q[1:], Q[-1:]])
    for path in ("stop", "spline"):
        timed = time_trajectory(robot, Q, limits, path)
        assert timed.waypoint_times[1] == pytest.approx(0.0) and timed.waypoint_times[-1] == pytest.approx(
            timed.duration
        )
        assert np.all(np.isfinite(timed.positions)) and within_limits(timed, limits)


@pytest.fixture(scope="module")
def accepted(robot, tmp_path_factory):
    """Accepted trajectories of fetch_box's regions with one wall piece (as in test_solve)."""
    data = yaml.safe_load(resolve_scenario("fetch_box").read_text())
    data["scene"]["objects"] = [o for o in data["scene"]["objects"] if o["name"] in ("right_wall", "front_wall")]
    path = tmp_path_factory.mktemp("open") / "open_scene.yaml"
    path.write_text(yaml.safe_dump(data))
    sc = load_scenario(path)
    method, critic = build_method(sc, "p-trajopt"), build_critic(sc, "oracle")
    out = []
    for seed in range(4):
        problem = sample_problem(sc, robot, seed)
        episode = solve(
            problem, method.planner, critic, 3, EpisodeStreams.split(np.random.default_rng(seed)), method="p-trajopt"
        )
        if episode.success:
            out.append((problem, episode.final_trajectory))
    assert out
    return out


@pytest.mark.parametrize("path", ["stop", "spline"])
def test_timed_accepted_trajectory_is_free_on_the_true_scene(robot, limits, accepted, scenario, path):
    """The timed samples, checked swept by the oracle (coal on the true primitives)."""
    oracle = Oracle()
    for problem, Q in accepted[:2]:  # the oracle's coal check of ~1000 samples takes seconds each
        assert oracle.review(problem, Q).accepted
        timed = time_trajectory(robot, Q, limits, path, period=0.02, sensed_boxes=problem.planning.sensed.boxes)
        assert within_limits(timed, limits) and on_the_waypoints(timed, Q)
        critique = oracle.review(problem, timed.positions)
        assert critique.accepted, (timed.path, critique.clearance.min())


def test_plan_writes_the_joint_trajectory_and_exports_csv(tmp_path):
    out, export = tmp_path / "plan", tmp_path / "traj.csv"
    result = CliRunner().invoke(app, ["plan", "fetch_box", "--seed", "1", "-o", str(out), "--export", str(export)])
    assert result.exit_code == 0, result.output
    record = json.loads((out / "plan.json").read_text())
    msg, timing = record["trajectory"], record["timing"]
    assert msg["joint_names"] == record["joint_names"] and timing["path"] == "stop"
    first, last = msg["points"][0], msg["points"][-1]
    assert {"positions", "velocities", "accelerations", "time_from_start"} <= set(first)
    assert first["time_from_start"] == {"sec": 0, "nanosec": 0}
    assert last["time_from_start"]["sec"] + last["time_from_start"]["nanosec"] * 1e-9 == pytest.approx(
        timing["duration"]
    )
    assert np.allclose(last["positions"], record["waypoints"][-1])
    rows = list(csv.reader(export.open()))
    assert rows[0][0] == "time_from_start" and len(rows[0]) == 1 + 3 * len(msg["joint_names"])
    assert len(rows) - 1 == len(msg["points"])


def test_export_name_is_checked_before_planning(tmp_path):
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "blind_cli.cli",
            "plan",
            "fetch_box",
            "-o",
            str(tmp_path),
            "--export",
            str(tmp_path / "x.txt"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2 and proc.stderr.strip().count("\n") == 0 and ".json or .csv" in proc.stderr
