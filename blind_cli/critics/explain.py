"""The words a person critic says: what the robot knew, why a proposal repeats what was called
bad, and what a critique changed. Plain functions of the proposal, the history and the learner's
edge costs; every interface (terminal, browser) shows the same sentences.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from blind_cli.contracts import Critique, Guidance, LabelUnits, number_spans

if TYPE_CHECKING:  # pragma: no cover
    from blind_cli.critics.person import Proposal
    from blind_cli.loop import Learned
    from blind_cli.roadmap import ConnectedRoadmap

COLUMNS = (
    "What the robot knew. It plans on the sensed map only: the grey voxels, what its head camera saw "
    "from the start pose. 'seen' is the share of the robot's motion in a segment through space the camera "
    "observed (free or occupied); unseen space the planner took as free, so judge those segments against "
    "the true scene you see. 'clearance' is the smallest distance from the robot's collision model to the "
    "sensed voxels over the segment (not to the true scene): red below 0 (it passes through something "
    "the camera saw), yellow below the planner's safety distance d_s = {d_s:.2f} m, green otherwise. "
    "One segment is the motion between two guidance poses; 'wp' are its waypoints."
)


def unit_remarks(seen: float, clearance: float, safe_distance: float) -> tuple[str, ...]:
    """Short remarks on one unit from what the robot knew (the seen share has its own column)."""
    if clearance < 0:
        return (f"passes {100 * -clearance:.1f} cm into the sensed map",)
    if clearance < safe_distance:
        return (f"{100 * clearance:.1f} cm from the sensed map, under d_s",)
    return ()


def repeated_bad_edges(
    guidance: Guidance | None, units: LabelUnits, history: list[tuple[Guidance | None, LabelUnits, Critique]]
) -> dict[int, list[str]]:
    """Units (0-based) whose guidance edge the person called bad in an earlier proposal → where:
    ``["proposal 1 (segment 4 there)", ...]``."""
    if guidance is None:
        return {}
    out: dict[int, list[str]] = {}
    for k, edge in enumerate(guidance.edges):
        for i, (past, past_units, critique) in enumerate(history, start=1):
            if past is None or critique.accepted:
                continue
            where = np.flatnonzero(past.edges == edge)
            if len(where) and not past_units.labels(critique.segment_labels)[where[0]]:
                out.setdefault(k, []).append(f"proposal {i} (segment {where[0] + 1} there)")
    return out


def why_kept(g: ConnectedRoadmap, costs: np.ndarray, edge: int) -> str:
    """Why the least-cost route still takes ``edge``: its learned cost against the other ways on."""
    from blind_cli.roadmap import base_costs, cost_to_go

    u, v = (int(x) for x in g.edges[edge])
    ctg = cost_to_go(g, costs)
    through = float(costs[edge] + ctg[v])
    text = f"its learned cost is {costs[edge]:.3f} (base {base_costs(g)[edge]:.3f})"
    others = [int(e) for e in g.out_of(u) if int(e) != edge]
    values = [float(costs[e] + ctg[g.edges[e, 1]]) for e in others]
    finite = [x for x in values if np.isfinite(x)]
    if not others:
        return text + ", and it is the only edge out of its start pose: only a route that avoids that pose can avoid it"
    if not finite:
        return text + ", and every other edge out of its start pose leads nowhere near the goal"
    return (
        text + f"; from its start pose to the goal it costs {through:.3f} through this edge and "
        f"{min(finite):.3f} by the best of the {len(others)} other edges, so the search kept it"
    )


def notes(proposal: Proposal, repeats: dict[int, list[str]], last: Learned | None, safe_distance: float) -> list[str]:
    """Remarks on the whole proposal, shown under the table."""
    out = []
    facts = proposal.facts
    deep = proposal.penetrating
    if deep:
        worst = min(facts[k].sensed_clearance for k in deep)
        out.append(
            f"Segment{'s' if len(deep) > 1 else ''} {number_spans([k + 1 for k in deep])} "
            f"pass{'' if len(deep) > 1 else 'es'} through what the camera saw (by up to {100 * -worst:.1f} cm): "
            "the planner could not keep this trajectory clear of the sensed map. "
            "Accepting it asks you to confirm."
        )
    blind = [k for k, f in enumerate(facts) if f.seen < 0.5]  # the seen column's number, said in words
    if blind:
        out.append(
            f"Segment{'s' if len(blind) > 1 else ''} {number_spans([k + 1 for k in blind])} move mostly "
            "through space the camera never saw: the planner took it as free."
        )
    for k, remarks in sorted(repeats.items()):
        line = f"Segment {k + 1} is an edge you called bad in {' and in '.join(remarks)}"
        if last is not None and last.roadmap is not None and last.after is not None and proposal.guidance is not None:
            line += ": " + why_kept(last.roadmap, last.after, int(proposal.guidance.edges[k]))
        out.append(line + ".")
    return out


def confirm_question(proposal: Proposal) -> str | None:
    """What a person must confirm before accepting a trajectory through the sensed map (None: nothing)."""
    deep = proposal.penetrating
    if not deep:
        return None
    worst = min(proposal.facts[k].sensed_clearance for k in deep)
    return (
        f"Segment{'s' if len(deep) > 1 else ''} {number_spans([k + 1 for k in deep])} "
        f"pass{'' if len(deep) > 1 else 'es'} up to {100 * -worst:.1f} cm into what the camera saw. Accept anyway?"
    )


def what_changed(step: Learned, units: LabelUnits, n_waypoints: int) -> str:
    """One line after a critique: which edge costs the learner moved and where the next guidance goes."""
    if step.roadmap is None or step.query.guidance is None:
        return "What changed: nothing is learned without a task model; the next proposal is planned afresh."
    before, after = step.before, step.after
    name = step.learner or "the learner"
    if before is None or after is None or np.allclose(before, after):
        return f"What changed: {name} left every edge cost as it was; the next guidance is the same route."
    from blind_cli.errors import BlindError
    from blind_cli.roadmap import guidance_search

    edges = step.query.guidance.edges
    changed = int(np.count_nonzero(np.abs(after - before) > 1e-12))
    bad = [k + 1 for k in np.flatnonzero(~units.labels(step.query.critique.segment_labels))]
    up = [k + 1 for k, e in enumerate(edges) if after[e] > before[e] + 1e-12]
    down = [k + 1 for k, e in enumerate(edges) if after[e] < before[e] - 1e-12]
    parts = [f"raised segment{'s' if len(up) > 1 else ''} {number_spans(up)}"] if up else []
    parts += [f"lowered {number_spans(down)}"] if down else []
    text = (
        f"What changed: {name} changed {changed} of {len(after)} edge costs; on this proposal it "
        + (", ".join(parts) if parts else "changed none")
        + f" (you called {number_spans(bad)} bad)"
    )
    try:
        nxt = {int(e) for e in guidance_search(step.roadmap, after, n_waypoints).edges}
    except BlindError:
        return text + "; no route is left from the start to the goal."
    left = [k + 1 for k, e in enumerate(edges) if int(e) not in nxt]
    kept = [k + 1 for k, e in enumerate(edges) if int(e) in nxt]
    if not left:
        return text + "; the next guidance is the same route."
    return (
        text
        + f"; the next guidance moves away from segment{'s' if len(left) > 1 else ''} {number_spans(left)}"
        + (f" and keeps {number_spans(kept)}." if kept else " (a new route altogether).")
    )
