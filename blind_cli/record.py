"""Plain-data records of episodes (JSON files, the benchmark's results store)."""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from blind_cli.contracts import Guidance, LabelUnits, Problem
from blind_cli.loop import Episode, Query


def pose_record(pose: np.ndarray) -> dict[str, list[float]]:
    return {"position": pose[:3, 3].tolist(), "orientation": Rotation.from_matrix(pose[:3, :3]).as_quat().tolist()}


def guidance_record(guidance: Guidance | None) -> list[dict[str, Any]] | None:
    if guidance is None:
        return None
    return [{"timestep": int(t), **pose_record(p)} for t, p in zip(guidance.timesteps, guidance.poses)]


def scene_record(problem: Problem) -> list[dict[str, Any]]:
    """The TRUE scene: every obstacle as {type, size, position, quaternion_xyzw}."""
    out = []
    for ob in problem.scene.obstacles:
        out.append(
            {
                "name": ob.name,
                "type": ob.type,
                "size": list(map(float, ob.size)),
                "position": np.asarray(ob.pose)[:3, 3].tolist(),
                "quaternion_xyzw": Rotation.from_matrix(np.asarray(ob.pose)[:3, :3]).as_quat().tolist(),
                "sensed": bool(ob.sensed),
            }
        )
    return out


def critique_record(q: Query) -> dict[str, Any]:
    """The critique in the units the person labelled, numbered as every view showed them
    (:class:`~blind_cli.contracts.LabelUnits`); ``labels`` beside it is per trajectory segment."""
    units = LabelUnits.of(len(q.critique.segment_labels), q.guidance)
    spans = [units.segments(k) for k in range(len(units))]
    return {
        "unit": units.kind,
        "numbers": list(range(1, len(units) + 1)),
        "good": units.labels(q.critique.segment_labels).tolist(),
        **(
            {}
            if q.critique.labelled is None
            else {"labelled": units.labelled(q.critique.segment_labels, q.critique.labelled).tolist()}
        ),
        "waypoints": [[first, last + 1] for first, last in spans],
        "roadmap_edges": None if q.guidance is None else [int(e) for e in q.guidance.edges],
        "roadmap_vertices": None if q.guidance is None else [int(v) for v in q.guidance.vertices],
        "unit_of_segment": (units.of_segment + 1).tolist(),
    }


def response_record(q: Query) -> dict[str, Any] | None:
    """How the person answered (a person critic only): times in seconds from the proposal shown,
    every answer, and the oracle's verdict per unit beside the person's (agreement)."""
    r = q.critique.response
    if r is None:
        return None
    return {
        "interface": r.interface,
        "participant": r.participant,
        "shown_at": r.shown_at,
        "decide_s": float(r.decide_s),
        "total_s": float(r.total_s),
        "answers": [{"t_s": float(t), "asked": asked, "answer": answer} for t, asked, answer in r.answers],
        "truth_good": None if r.truth_good is None else list(r.truth_good),
    }


def segment_label_record(critique) -> list[bool | None]:
    """Per trajectory segment: True good, False bad, None where the person said nothing."""
    labels = np.asarray(critique.segment_labels, dtype=bool).tolist()
    if critique.labelled is None:
        return labels
    return [label if said else None for label, said in zip(labels, np.asarray(critique.labelled, dtype=bool))]


def query_record(q: Query) -> dict[str, Any]:
    return {
        "index": q.index,
        "guidance": guidance_record(q.guidance),
        "waypoints": np.asarray(q.plan.waypoints).tolist(),
        "accepted": bool(q.critique.accepted),
        "reviews": int(q.reviews),
        "critique": critique_record(q),
        "labels": segment_label_record(q.critique),  # per trajectory segment, derived; null: not labelled
        "person": response_record(q),
        "plan_status": q.plan.status,
        "valid_on_sensed_map": bool(q.plan.valid_on_sensed_map),
        "violations": {k: float(v) for k, v in q.plan.violations.items()},
        "iterations": int(q.plan.iterations),
        **({"plan_details": q.plan.details} if q.plan.details else {}),
        "timings": {
            "plan_detail": {k: float(v) for k, v in q.plan.timings.items()},
            **{k: float(v) for k, v in q.timings.items()},
        },
    }


def episode_record(episode: Episode, problem: Problem, scenario_name: str, timed: dict | None = None) -> dict[str, Any]:
    """The ``episode.json`` of ``blind solve``; ``timed``: the record of the accepted trajectory, timed."""
    final = episode.final_trajectory
    return {
        "scenario": scenario_name,
        "method": episode.method,
        "seed": int(episode.seed),
        "success": bool(episode.success),
        "n_queries": len(episode.queries),
        "joint_names": list(problem.robot.joint_names),
        "true_scene": scene_record(problem),
        "start": np.asarray(problem.start).tolist(),
        "goal": np.asarray(problem.goal).tolist(),
        "timings": {k: float(v) for k, v in episode.timings.items()},
        "queries": [query_record(q) for q in episode.queries],
        "final_trajectory": None if final is None else np.asarray(final).tolist(),
        **(timed or {}),
    }
