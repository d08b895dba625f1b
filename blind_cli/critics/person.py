"""A person as the critic (paper Alg. 1 lines 5 and 8, with a real human), whatever the interface.

What every person critic shares (the terminal prompt, the browser page): for each proposal the
units the person labels (:class:`~blind_cli.contracts.LabelUnits`: one guidance edge each, as in
the paper's Fig. 3c, numbered the same in every view), what the robot knew about each
(:class:`UnitFacts`), remarks (it passes through what the camera saw; it repeats an edge the
person called bad, and which learned cost kept it), the pictures, and after each critique one
line on what the learner changed (:mod:`blind_cli.critics.explain`). The answer comes back with
a :class:`~blind_cli.contracts.Response`: every answer with its time, and the oracle's verdict on
the same units, so a user study has its data in ``episode.json``.

A subclass shows a :class:`Proposal` and asks (``ask``), and tells the person things (``tell``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import ClassVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from blind_cli.collision import path_clearance
from blind_cli.contracts import Critique, Guidance, LabelUnits, Problem, Response
from blind_cli.critics import explain
from blind_cli.critics.oracle import Oracle, subdivide
from blind_cli.loop import Learned


@dataclass(frozen=True)
class UnitFacts:
    """What the robot knew about one unit (trajectory segments ``first .. last``, 0-based)."""

    first: int
    last: int
    ee_start: np.ndarray  # (3,)
    ee_end: np.ndarray  # (3,)
    seen: float  # share of the robot's motion in the unit through space the camera observed
    sensed_clearance: float  # smallest swept clearance of the robot to the SENSED voxels (m)
    remarks: tuple[str, ...] = ()


@dataclass
class Proposal:
    """One proposal as a person is shown it."""

    problem: Problem
    trajectory: np.ndarray  # (T+1, d)
    guidance: Guidance | None
    units: LabelUnits
    facts: list[UnitFacts]
    query: int  # 1-based, per problem
    stem: Path  # output files: <stem>.html, <stem>.png, <stem>-critique.png
    notes: list[str] = field(default_factory=list)  # remarks on the whole proposal, under the table
    pictures: list[Path] = field(default_factory=list)
    truth_good: np.ndarray | None = None  # (U,) the oracle's verdict, recorded, never shown

    @property
    def penetrating(self) -> list[int]:
        """0-based units that pass through the sensed map: accepting needs a confirmation."""
        return [k for k, f in enumerate(self.facts) if f.sensed_clearance < 0]

    @property
    def title(self) -> str:
        return f"problem {self.problem.planning.seed}, proposal {self.query}"


@dataclass(frozen=True)
class Answer:
    """What an interface brings back: the verdict, a label per unit, and how it was given."""

    accepted: bool
    unit_labels: np.ndarray  # (U,) bool, True = good
    response: Response


def page_extra(proposal: Proposal) -> dict:
    """What the viewer shows of a proposal beside the 3-D view: the table, the remarks, the words."""
    return {
        "facts": [
            {
                "wp": [f.first, f.last + 1],
                "seen": round(f.seen, 4),
                "clearance": round(f.sensed_clearance, 4),
                "remarks": list(f.remarks),
            }
            for f in proposal.facts
        ],
        "notes": list(proposal.notes),
        "columns": explain.COLUMNS.format(d_s=proposal.problem.planning.safe_distance),
        "confirm": explain.confirm_question(proposal),
    }


class Clock:
    """Times of one proposal's answers, from the moment it was shown."""

    def __init__(self):
        self.start = time.monotonic()
        self.shown_at = datetime.now(timezone.utc).isoformat(timespec="milliseconds")
        self.answers: list[tuple[float, str, str]] = []
        self.decided: float | None = None

    def now(self) -> float:
        return round(time.monotonic() - self.start, 3)

    def note(self, asked: str, answer: str, decision: bool = False) -> None:
        t = self.now()
        self.answers.append((t, asked, answer))
        if decision and self.decided is None:
            self.decided = t

    def response(self, interface: str, participant: str, truth_good) -> Response:
        total = self.answers[-1][0] if self.answers else self.now()
        return Response(
            interface,
            self.shown_at,
            self.decided if self.decided is not None else total,
            total,
            tuple(self.answers),
            participant,
            None if truth_good is None else tuple(bool(v) for v in truth_good),
        )


class PersonCritic:
    """The shared part of a person critic; subclasses implement ``ask`` and ``tell``."""

    person: ClassVar[bool] = True  # needs a person: never run unattended (benchmark, vetting demos)
    interface: ClassVar[str] = "person"
    pictures_first: ClassVar[bool] = True  # write the pictures before asking (the person looks at them)

    class Options(BaseModel):
        model_config = ConfigDict(extra="forbid", frozen=True)

        output_dir: str = Field(default="blind-review", description="folder for the pictures of every proposal")
        html: bool = Field(default=True, description="write the offline 3-D HTML view of each proposal")
        png: bool = Field(default=True, description="write a PNG of each proposal (and of its critique)")
        participant: str = Field(default="", description="who answers (a user study's participant id), recorded")
        record_truth: bool = Field(
            default=True, description="record the oracle's verdict on the same units beside the person's (never shown)"
        )
        safety_margin: float = Field(
            default=0.0, ge=0, description="the recorded oracle's margin (a scenario's critic.safety_margin)"
        )
        meshes: bool = Field(
            default=True,
            description="draw the robot's meshes in the 3-D view when an installed "
            "package has them (the meshes extra); its spheres otherwise",
        )
        max_joint_step: float = Field(default=0.02, gt=0, description="joint step of the sensed-clearance check (rad)")
        max_point_step: float = Field(default=0.01, gt=0, description="sphere step of the sensed-clearance check (m)")

    def __init__(self, options=None):
        self.options = options if options is not None else type(self).Options()
        self._history: dict[int, list[tuple[Proposal, Critique]]] = {}  # problem seed -> what was answered
        self._last_learned: dict[int, Learned] = {}  # problem seed -> the learner's last step

    # --- to implement ------------------------------------------------------------------------
    def ask(self, proposal: Proposal) -> Answer:  # pragma: no cover - abstract
        raise NotImplementedError

    def tell(self, text: str) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    # --- Alg. 1 lines 5 and 8 ------------------------------------------------------------------
    def review(self, problem: Problem, trajectory: np.ndarray, guidance: Guidance | None = None) -> Critique:
        """Show the proposal, ask for acceptance and, on rejection, a label per unit."""
        proposal = self.propose(problem, np.asarray(trajectory, dtype=float), guidance)
        if self.pictures_first:
            proposal.pictures = self.pictures(proposal)
        answer = self.ask(proposal)
        if not self.pictures_first:  # the page shows the proposal itself: its files are the record
            proposal.pictures = self.pictures(proposal)
        units = proposal.units
        labels = np.ones(len(units), dtype=bool) if answer.accepted else np.asarray(answer.unit_labels, dtype=bool)
        critique = Critique(
            accepted=bool(answer.accepted), segment_labels=units.segment_labels(labels), response=answer.response
        )
        self._history.setdefault(problem.planning.seed, []).append((proposal, critique))
        if self.options.png and not critique.accepted:
            from blind_cli.viz.critique import plot_critique

            path = plot_critique(
                proposal.stem.with_name(proposal.stem.name + "-critique.png"),
                problem,
                proposal.trajectory,
                guidance,
                critique,
            )
            self.wrote(path)
        return critique

    def learned(self, step: Learned) -> None:
        """After lines 9–10: tell the person, in one line, what their critique changed."""
        seed = next((s for s, h in self._history.items() if h and h[-1][1] is step.query.critique), None)
        if seed is None:
            return
        self._last_learned[seed] = step
        proposal = self._history[seed][-1][0]
        self.tell(explain.what_changed(step, proposal.units, len(proposal.trajectory)))

    def wrote(self, path: Path) -> None:
        """A picture was written (the terminal prints a link to it)."""

    # --- what the person is shown ---------------------------------------------------------------
    def propose(self, problem: Problem, Q: np.ndarray, guidance: Guidance | None) -> Proposal:
        seed = problem.planning.seed
        history = self._history.get(seed, [])
        units = LabelUnits.of(len(Q) - 1, guidance)
        stem = Path(self.options.output_dir) / f"problem{seed}-query{len(history) + 1}"
        facts = self.unit_facts(problem, Q, units)
        repeats = explain.repeated_bad_edges(guidance, units, [(p.guidance, p.units, c) for p, c in history])
        facts = [
            UnitFacts(
                f.first,
                f.last,
                f.ee_start,
                f.ee_end,
                f.seen,
                f.sensed_clearance,
                f.remarks + tuple(f"you called it bad in {where}" for where in repeats.get(k, ())),
            )
            for k, f in enumerate(facts)
        ]
        proposal = Proposal(problem, Q, guidance, units, facts, len(history) + 1, stem)
        proposal.notes = explain.notes(proposal, repeats, self._last_learned.get(seed), problem.planning.safe_distance)
        if self.options.record_truth:
            truth = Oracle(
                Oracle.Options(
                    max_joint_step=self.options.max_joint_step,
                    max_point_step=self.options.max_point_step,
                    safety_margin=self.options.safety_margin,
                )
            ).review(problem, Q)
            proposal.truth_good = units.labels(truth.segment_labels)
        return proposal

    def unit_facts(self, problem: Problem, Q: np.ndarray, units: LabelUnits) -> list[UnitFacts]:
        """Per unit: its end-effector ends, the share of the robot's motion through space the camera
        observed, and its swept clearance to the SENSED voxels (what the robot knew; not the truth)."""
        robot, sensed = problem.robot, problem.planning.sensed
        d_s = problem.planning.safe_distance
        sensed_sd, _ = path_clearance(robot, Q, sensed.boxes, self.options.max_joint_step, self.options.max_point_step)
        sub = subdivide(robot, Q, self.options.max_joint_step, self.options.max_point_step)
        N, S = sub.centers.shape[:2]
        known = np.asarray(sensed.is_known(sub.centers.reshape(-1, 3)), dtype=bool).reshape(N, S)
        ee = robot.fk_many(Q)[:, :3, 3]
        unit_of_sub = units.of_segment[sub.segment]
        out = []
        for k in range(len(units)):  # one row per unit shown: a handful
            first, last = units.segments(k)
            inside = unit_of_sub == k
            c = sub.centers[inside]
            moving = np.linalg.norm(c - c[:1], axis=2).max(axis=0) > 1e-3  # (S,) spheres that move in the unit
            seen = float(known[inside][:, moving].mean()) if moving.any() else float(known[inside].mean())
            clearance = float(sensed_sd[first : last + 1].min())
            out.append(
                UnitFacts(
                    first, last, ee[first], ee[last + 1], seen, clearance, explain.unit_remarks(seen, clearance, d_s)
                )
            )
        return out

    def pictures(self, proposal: Proposal) -> list[Path]:
        written = []
        if self.options.html:
            from blind_cli.viz.html import write_trajectory_html

            written.append(
                write_trajectory_html(
                    proposal.stem.with_suffix(".html"),
                    proposal.problem,
                    proposal.trajectory,
                    proposal.guidance,
                    None,
                    title=proposal.title,
                    extra=page_extra(proposal),
                    meshes=self.options.meshes,
                )
            )
        if self.options.png:
            from blind_cli.viz.critique import plot_critique

            written.append(
                plot_critique(
                    proposal.stem.with_suffix(".png"),
                    proposal.problem,
                    proposal.trajectory,
                    proposal.guidance,
                    None,
                    title=proposal.title,
                )
            )
        return written
