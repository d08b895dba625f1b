"""The picture of one plan (``blind plan``): the end-effector path over what was sensed and what is there.

It is the critique picture without labels: sensed voxels (what the planner used), the true scene
as wireframes (drawn for the reader only; the planner never saw it), the end-effector path, and
the guidance poses it was asked to pass through.
"""

from __future__ import annotations

from pathlib import Path

from blind_cli.contracts import Guidance, PlanResult, Problem
from blind_cli.viz.critique import plot_critique


def plan_title(problem: Problem, result: PlanResult, planner: str) -> str:
    valid = "free on the sensed map" if result.valid_on_sensed_map else "NOT free on the sensed map"
    return (
        f"problem {problem.planning.seed}, {planner}: {result.status}, {valid}, "
        f"{result.iterations} iterations, {result.timings.get('total', 0.0):.2f} s"
    )


def plot_plan(
    path, problem: Problem, result: PlanResult, guidance: Guidance | None = None, planner: str = "trajopt"
) -> Path:
    """Write the PNG of one plan to ``path``: EE path, sensed voxels, true-scene wireframe, guidance."""
    return plot_critique(
        Path(path), problem, result.waypoints, guidance, None, title=plan_title(problem, result, planner)
    )
