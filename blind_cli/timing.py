"""Timed trajectories: a plan's T+1 joint waypoints as positions, velocities and accelerations over time.

A planner returns waypoints; a controller needs times. Two ways to time them, under the URDF's
joint velocity limits and the scenario's acceleration limits (``timing`` in the scenario):

``stop`` (default) — stop-and-go: every straight joint segment t → t+1 is run on its own, from
rest to rest, with the time-optimal trapezoidal profile of the path parameter (accelerate at
the largest rate every joint allows, cruise at the largest speed, brake). The robot moves
exactly along the straight segments the critic certified, so the timed path is as safe as
the accepted one, by construction.

``spline`` — TOPP-RA (toppra) along a cubic spline through the waypoints: faster (no stop at
each waypoint), but the spline leaves the straight segments between waypoints and may cut a
corner into something the critic never saw. It is used only if no robot sphere moves more than
``max_deviation`` from where the straight segments put it and the timed samples are free on the
sensed map; otherwise the trajectory falls back to ``stop``. Measured on fetch_box's accepted
trajectories (``benchmarks/bench_timing.py``, 19 of 20 problems): the spline takes 0.62 of
stop-and-go's time (median), leaves the segments by at most 1.9 mm, and all 19 stay free on the
true scene; stop-and-go is the default because it needs no such measurement to be safe.

Every sample is within the limits: toppra's profile is checked on the samples and, where its
piecewise approximation overshoots, the time axis is stretched uniformly (v / r, a / r²) until
it is not. The samples include every waypoint's instant, so a controller interpolating between
samples (quintic from positions, velocities and accelerations) stays on the segment between them.

The record is shaped like ROS's ``trajectory_msgs/JointTrajectory`` (``joint_names``; ``points``
with ``positions``, ``velocities``, ``accelerations``, ``time_from_start`` as ``{sec, nanosec}``).
"""

from __future__ import annotations

import csv
import json
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from blind_cli.errors import BlindError

PATHS = ("stop", "spline")


@dataclass(frozen=True)
class JointLimits:
    """Per planning joint: largest |velocity| and |acceleration| (rad/s, rad/s²; m/s, m/s² for prismatic)."""

    velocity: np.ndarray  # (d,)
    acceleration: np.ndarray  # (d,)

    def __post_init__(self):
        for name in ("velocity", "acceleration"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.ndim != 1 or not np.all(np.isfinite(value)) or np.any(value <= 0):
                raise BlindError(f"timing: {name} limits must be positive and finite, got {value.tolist()}")
            object.__setattr__(self, name, value)


@dataclass(frozen=True)
class TimedTrajectory:
    """Samples of a timed trajectory; ``waypoint_times[t]`` is when the plan's waypoint t is reached."""

    joint_names: tuple[str, ...]
    time: np.ndarray  # (N,) seconds from the start
    positions: np.ndarray  # (N, d)
    velocities: np.ndarray  # (N, d)
    accelerations: np.ndarray  # (N, d)
    waypoint_times: np.ndarray  # (T+1,)
    path: str  # "stop" or "spline": how the samples were made
    deviation: float = 0.0  # largest sphere-centre distance from the straight segments (m); 0 for stop
    fallback: str = ""  # why a requested spline was not used

    @property
    def duration(self) -> float:
        return float(self.time[-1])

    def message(self) -> dict:
        """The ``trajectory_msgs/JointTrajectory`` fields, as JSON-ready data."""
        ns = np.round(self.time * 1e9).astype(np.int64)
        points = [
            {
                "positions": p.tolist(),
                "velocities": v.tolist(),
                "accelerations": a.tolist(),
                "effort": [],
                "time_from_start": {"sec": int(n // 10**9), "nanosec": int(n % 10**9)},
            }
            for p, v, a, n in zip(self.positions, self.velocities, self.accelerations, ns)
        ]
        return {
            "header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
            "joint_names": list(self.joint_names),
            "points": points,
        }

    def record(self, limits: JointLimits | None = None) -> dict:
        """``trajectory`` (the message) and ``timing`` (how it was made) for plan.json / episode.json."""
        timing = {
            "path": self.path,
            "duration": self.duration,
            "samples": len(self.time),
            "waypoint_times": self.waypoint_times.tolist(),
            "deviation": float(self.deviation),
        }
        if self.fallback:
            timing["fallback"] = self.fallback
        if limits is not None:
            timing["velocity_limits"] = limits.velocity.tolist()
            timing["acceleration_limits"] = limits.acceleration.tolist()
        return {"trajectory": self.message(), "timing": timing}

    def write(self, path: Path) -> None:
        """``.json``: the JointTrajectory message; ``.csv``: one row per sample (time, then
        position, velocity and acceleration of every joint)."""
        path = Path(path)
        if path.suffix == ".json":
            path.write_text(json.dumps(self.message(), indent=1))
        elif path.suffix == ".csv":
            with path.open("w", newline="") as f:
                w = csv.writer(f)
                w.writerow(
                    ["time_from_start"]
                    + [f"{kind}.{j}" for kind in ("position", "velocity", "acceleration") for j in self.joint_names]
                )
                for row in np.column_stack([self.time, self.positions, self.velocities, self.accelerations]):
                    w.writerow([f"{x:.9g}" for x in row])
        else:
            raise BlindError(f"--export {path}: expected a .json or .csv file name")


# --- stop-and-go: the time-optimal rest-to-rest profile of each straight segment -----------------


def _segment_profiles(Q: np.ndarray, limits: JointLimits) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per segment q(s) = q_t + s (q_{t+1} − q_t), s ∈ [0, 1]: the path speed and acceleration
    every joint allows (ṡ ≤ min_j v_j / |Δ_j|, s̈ ≤ min_j a_j / |Δ_j|) and the segment's duration.

    Rest to rest, the fastest profile is a trapezoid (accelerate, cruise, brake), or a triangle
    when the segment is too short to reach the cruise speed (ṡ² / s̈ > 1).
    """
    delta = np.abs(np.diff(Q, axis=0))  # (T, d)
    with np.errstate(divide="ignore"):
        sd = np.min(np.where(delta > 0, limits.velocity / delta, np.inf), axis=1)
        sdd = np.min(np.where(delta > 0, limits.acceleration / delta, np.inf), axis=1)
    still = ~np.isfinite(sd)  # a repeated waypoint takes no time
    sd, sdd = np.where(still, 1.0, sd), np.where(still, 1.0, sdd)
    triangle = sd * sd / sdd >= 1.0
    sd = np.where(triangle, np.sqrt(sdd), sd)  # the peak speed of a triangle
    duration = np.where(still, 0.0, np.where(triangle, 2.0 / sd, 1.0 / sd + sd / sdd))
    return sd, sdd, duration


def _path_parameter(t: np.ndarray, sd: np.ndarray, sdd: np.ndarray, duration: np.ndarray):
    """s, ṡ, s̈ of the trapezoid at times t ∈ [0, duration] (arrays of one shape)."""
    ta = sd / sdd  # time to reach the cruise speed
    tb = duration - ta  # time to start braking
    acc, cruise = t < ta, t <= tb
    s = np.where(
        acc,
        0.5 * sdd * t**2,
        np.where(cruise, 0.5 * sdd * ta**2 + sd * (t - ta), 1.0 - 0.5 * sdd * (duration - t) ** 2),
    )
    v = np.where(acc, sdd * t, np.where(cruise, sd, sdd * (duration - t)))
    a = np.where(acc, sdd, np.where(cruise, 0.0, -sdd))
    return np.clip(s, 0.0, 1.0), np.maximum(v, 0.0), a


def stop_and_go(Q, limits: JointLimits, period: float, joint_names=()) -> TimedTrajectory:
    """Rest to rest along every straight segment: exactly the certified path."""
    Q = np.asarray(Q, dtype=float)
    sd, sdd, duration = _segment_profiles(Q, limits)
    waypoint_times = np.concatenate([[0.0], np.cumsum(duration)])
    t = _sample_times(waypoint_times, period)
    seg = np.clip(np.searchsorted(waypoint_times, t, side="right") - 1, 0, len(duration) - 1)
    local = np.minimum(t - waypoint_times[seg], duration[seg])
    s, v, a = _path_parameter(local, sd[seg], sdd[seg], duration[seg])
    still = duration[seg] == 0
    s, v, a = np.where(still, 1.0, s), np.where(still, 0.0, v), np.where(still, 0.0, a)
    delta = Q[seg + 1] - Q[seg]
    return TimedTrajectory(
        tuple(joint_names),
        t,
        Q[seg] + s[:, None] * delta,
        v[:, None] * delta,
        a[:, None] * delta,
        waypoint_times,
        "stop",
    )


def _sample_times(waypoint_times: np.ndarray, period: float) -> np.ndarray:
    """A uniform grid at ``period`` plus every waypoint's instant (a segment's ends are samples)."""
    grid = np.arange(0.0, waypoint_times[-1], period)
    t = np.union1d(grid, waypoint_times)
    return t[np.concatenate([[True], np.diff(t) > 1e-9])]


# --- spline: TOPP-RA along a cubic spline through the waypoints ----------------------------------


def chord_knots(Q: np.ndarray, spacing: float) -> np.ndarray:
    """The waypoints with points added along every straight segment, at most ``spacing`` apart
    (joint-space distance), repeated waypoints dropped. A cubic spline through them hugs the
    segments and bends only near the waypoints, the tighter the closer the knots."""
    Q = np.asarray(Q, dtype=float)
    out = [Q[:1]]
    for a, b in zip(Q[:-1], Q[1:]):
        length = np.linalg.norm(b - a)
        if length > 1e-9:
            n = max(1, int(np.ceil(length / spacing)))
            out.append(a + (b - a) * (np.arange(1, n + 1) / n)[:, None])
    return np.concatenate(out)


def spline_path(knots: np.ndarray):
    """The natural cubic spline through ``knots`` (toppra's ``SplineInterpolator``), parameterised
    by cumulative joint-space distance, and that parameter at the knots."""
    import toppra

    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(knots, axis=0), axis=1))])
    return toppra.SplineInterpolator(s, knots, bc_type="natural"), s


def spline_toppra(knots, limits: JointLimits, period: float, waypoints, joint_names=()) -> TimedTrajectory | None:
    """TOPP-RA's time-optimal parameterisation of the spline through ``knots``, rest to rest (None
    if it finds none); ``waypoints`` (among the knots) get their instants in ``waypoint_times``."""
    import toppra.algorithm as algo
    import toppra.constraint as constraint
    from toppra.parametrizer import ParametrizeConstAccel

    logging.getLogger("toppra").setLevel(logging.ERROR)  # it logs every solve at INFO/WARNING
    path, s = spline_path(knots)
    # every knot is a grid point, so the instant each waypoint is passed is a grid point's
    # 8 per knot: between grid points the profile's path acceleration is constant and overshoots the
    # joint limits by ~20 % at 2 per knot, <1 % at 8 (then stretched away, below)
    gridpoints = np.union1d(np.linspace(0.0, s[-1], 8 * len(s) + 1), s)
    instance = algo.TOPPRA(
        [
            constraint.JointVelocityConstraint(limits.velocity),
            constraint.JointAccelerationConstraint(limits.acceleration),
        ],
        path,
        gridpoints=gridpoints,
    )
    _, sd, _ = instance.compute_parameterization(0.0, 0.0)
    if sd is None or not np.all(np.isfinite(sd)):
        return None
    sd = np.maximum(sd, 0.0)
    traj = ParametrizeConstAccel(path, gridpoints, sd)
    # constant path acceleration between grid points: dt = 2 ds / (sd_i + sd_{i+1})
    grid_times = np.concatenate([[0.0], np.cumsum(2 * np.diff(gridpoints) / np.maximum(sd[:-1] + sd[1:], 1e-12))])
    steps = np.linalg.norm(np.diff(np.asarray(waypoints, dtype=float), axis=0), axis=1)
    waypoint_times = np.interp(np.concatenate([[0.0], np.cumsum(steps)]), gridpoints, grid_times)
    scale, over = 1.0, np.inf
    while over > 1.0:  # stretched, the samples fall elsewhere on the profile: check them again
        scale *= 1.0 if over == np.inf else over
        t = _sample_times(waypoint_times * scale, period)
        u = np.minimum(t / scale, traj.duration)
        over = _overshoot(traj, u, limits, scale)
    return TimedTrajectory(
        tuple(joint_names), t, traj(u), traj(u, 1) / scale, traj(u, 2) / scale**2, waypoint_times * scale, "spline"
    )


def _overshoot(traj, u: np.ndarray, limits: JointLimits, scale: float) -> float:
    """The further uniform time stretch r that brings the samples at profile times ``u`` of the
    profile stretched by ``scale`` within the limits (v / r, a / r²); 1 if they are."""
    v = np.abs(traj(u, 1)).max(axis=0) / scale / limits.velocity
    a = np.abs(traj(u, 2)).max(axis=0) / scale**2 / limits.acceleration
    worst = max(v.max(), np.sqrt(a.max()))
    return 1.0 if worst <= 1.0 else float(worst * (1 + 1e-6))


def spline_deviation(robot, knots: np.ndarray, samples_per_knot: int = 8) -> float:
    """Largest distance (m) of a robot sphere centre on the spline from where the straight
    segments put it at the same path parameter: how far the spline leaves the certified sweep
    (the knots lie on the segments, so the chords between knots are the segments)."""
    path, s = spline_path(knots)
    u = np.linspace(0.0, s[-1], samples_per_knot * (len(s) - 1) + 1)
    straight = np.stack([np.interp(u, s, knots[:, j]) for j in range(knots.shape[1])], axis=1)
    return float(np.linalg.norm(robot.sphere_centers(path(u)) - robot.sphere_centers(straight), axis=2).max())


# --- what the commands call ---------------------------------------------------------------------


def time_trajectory(
    robot,
    Q,
    limits: JointLimits,
    path: str = "stop",
    period: float = 0.05,
    max_deviation: float = 0.002,
    knot_spacing: float = 0.05,
    sensed_boxes=None,
    margin: float = 0.0,
) -> TimedTrajectory:
    """Time the waypoints ``Q`` (T+1, d).

    ``path="spline"``: knots every ``knot_spacing`` along the segments (halved up to three times
    until no sphere leaves the segments by more than ``max_deviation``), TOPP-RA, and the timed
    samples checked swept against ``sensed_boxes`` (``collision.path_is_free``); if any of that
    fails, stop-and-go, with the reason in ``fallback``.
    """
    from blind_cli.collision import path_is_free

    if path not in PATHS:
        raise BlindError(f"timing.path: expected one of {', '.join(PATHS)}, got {path!r}")
    Q = np.asarray(Q, dtype=float)
    if Q.ndim != 2 or Q.shape[1] != len(limits.velocity) or len(Q) < 2 or not np.all(np.isfinite(Q)):
        raise BlindError(f"trajectory: expected finite waypoints of shape (T+1, {len(limits.velocity)}), got {Q.shape}")
    names = tuple(robot.joint_names)
    stop = stop_and_go(Q, limits, period, names)
    if path == "stop":
        return stop
    knots = chord_knots(Q, knot_spacing)
    if len(knots) < 2:
        return _fallback(stop, 0.0, "the waypoints do not move")
    for _ in range(4):
        deviation = spline_deviation(robot, knots)
        if deviation <= max_deviation:
            break
        knot_spacing /= 2
        knots = chord_knots(Q, knot_spacing)
    else:
        return _fallback(
            stop, deviation, f"the spline leaves the certified segments by {deviation:.4f} m > {max_deviation} m"
        )
    timed = spline_toppra(knots, limits, period, Q, names)
    if timed is None:
        return _fallback(stop, deviation, "toppra found no parameterisation")
    if sensed_boxes is not None and not path_is_free(robot, timed.positions, sensed_boxes, margin)[0]:
        return _fallback(stop, deviation, "the spline's samples collide with the sensed map")
    return TimedTrajectory(
        timed.joint_names,
        timed.time,
        timed.positions,
        timed.velocities,
        timed.accelerations,
        timed.waypoint_times,
        "spline",
        deviation,
    )


def _fallback(stop: TimedTrajectory, deviation: float, why: str) -> TimedTrajectory:
    return TimedTrajectory(
        stop.joint_names,
        stop.time,
        stop.positions,
        stop.velocities,
        stop.accelerations,
        stop.waypoint_times,
        "stop",
        deviation,
        why,
    )


def joint_limits(robot, acceleration, velocity: dict | None = None, velocity_scale: float = 1.0) -> JointLimits:
    """The robot's limits for timing: the URDF's velocity limits (``robot.velocity_limits``),
    overridden per joint by ``velocity``, times ``velocity_scale``; ``acceleration`` is one number
    for every joint or a value per joint name (URDF has no acceleration limits; MoveIt keeps them
    in joint_limits.yaml, we in the scenario's ``timing``)."""
    names = list(robot.joint_names)
    v = np.array(robot.velocity_limits, dtype=float)
    for joint, value in (velocity or {}).items():
        if joint not in names:
            raise BlindError(f"timing.velocity_limits: {joint!r} is not a planning joint (they are {', '.join(names)})")
        v[names.index(joint)] = value
    missing = [j for j, x in zip(names, v) if not x > 0]
    if missing:
        raise BlindError(f"timing.velocity_limits: the URDF gives no velocity limit for {', '.join(missing)}; set one")
    if isinstance(acceleration, dict):
        unknown = [j for j in acceleration if j not in names]
        if unknown or len(acceleration) != len(names):
            raise BlindError(
                f"timing.acceleration_limits: expected one value for each of {', '.join(names)}"
                + (f"; not planning joints: {', '.join(unknown)}" if unknown else "")
            )
        a = np.array([acceleration[j] for j in names], dtype=float)
    else:
        a = np.full(len(names), float(acceleration))
    return JointLimits(v * velocity_scale, a)


def time_plan(spec, robot, Q, sensed=None, margin: float = 0.0) -> tuple[TimedTrajectory, JointLimits]:
    """Time a plan as a scenario's ``timing`` section ``spec`` says (see ``TimingSpec``), checking a
    spline against the sensed map ``sensed`` (the planner's view; the true scene is never used here)."""
    limits = joint_limits(robot, spec.acceleration_limits, spec.velocity_limits, spec.velocity_scale)
    timed = time_trajectory(
        robot,
        Q,
        limits,
        spec.path,
        spec.period,
        spec.max_deviation,
        spec.knot_spacing,
        None if sensed is None else sensed.boxes,
        margin,
    )
    return timed, limits


def check_export(path: Path | None) -> None:
    """Refuse an ``--export`` name we cannot write before any work is done."""
    if path is not None and Path(path).suffix not in (".json", ".csv"):
        raise BlindError(f"--export {path}: expected a .json or .csv file name")
    if path is not None and not Path(path).resolve().parent.is_dir():
        raise BlindError(f"--export {path}: directory {Path(path).parent} does not exist")
