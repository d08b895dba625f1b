"""A person at the terminal as the critic (paper Alg. 1 lines 5 and 8, with a real human).

For each proposed trajectory the critic writes an offline 3-D HTML view and a PNG, prints where
they are and a table of the segments, then asks ``Accept this trajectory? [y/n]``. On ``n`` it
asks about each segment. With guidance, a "segment" shown to the person is one guidance edge
(the trajectory segments between two guidance poses, as in the paper's Fig. 3c); its label is
given to each trajectory segment it holds. Segments are numbered from 1 on screen and in the
pictures.

Answers: ``y``/``yes``/``n``/``no``; while labelling, also ``bad: 3-5`` or ``good: 1-2,6`` to
label several segments at once (later answers overwrite earlier ones). Invalid answers are asked
again. Answers are read line by line from standard input (or an injected stream); without an
interactive terminal the critic fails at once with a :class:`CriticInputError` instead of
waiting forever. ``assume_tty`` lets tests drive it with scripted input.
"""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from rich import box
from rich.console import Console
from rich.table import Table
from rich.text import Text

from blind_cli.collision import path_clearance
from blind_cli.contracts import Critique, Guidance, LabelUnits, Problem
from blind_cli.critics.oracle import subdivide
from blind_cli.errors import BlindError

YES, NO = ("y", "yes"), ("n", "no")
_RANGE = re.compile(r"^(good|bad)\s*:\s*(\d+(\s*-\s*\d+)?(\s*,\s*\d+(\s*-\s*\d+)?)*)$")


class CriticInputError(BlindError):
    """The person cannot be asked: no interactive terminal, or input ended before an answer."""


@dataclass(frozen=True)
class SegmentRow:
    """One unit the person labels: trajectory segments ``first .. last`` (inclusive, 0-based)."""

    first: int
    last: int
    ee_start: np.ndarray  # (3,)
    ee_end: np.ndarray  # (3,)
    known: float  # fraction of the end-effector sweep inside the sensed (known) region
    sensed_clearance: float  # smallest swept clearance to the SENSED obstacles (m)


def parse_range(spec: str, count: int) -> list[int]:
    """``"1-2,6"`` → [0, 1, 5] (1-based on screen, 0-based out); raises ValueError when out of 1..count."""
    out = []
    for part in spec.split(","):
        lo, _, hi = part.strip().partition("-")
        a, b = int(lo), int(hi or lo)
        if not 1 <= a <= b <= count:
            raise ValueError(f"{part.strip()!r} is not a range within 1-{count}")
        out.extend(range(a - 1, b))
    return out


def parse_labels(answer: str, count: int) -> tuple[bool, list[int]]:
    """A range answer ``bad: 3-5`` / ``good: 1-2,6`` → (label, 0-based units); ValueError if invalid."""
    m = _RANGE.match(answer.strip().lower())
    if not m:
        raise ValueError("expected y, n, 'bad: 3-5' or 'good: 1-2,6'")
    return m.group(1) == "good", parse_range(m.group(2), count)


class TerminalCritic:
    """A person judges each proposal by looking at its pictures and answers y/n prompts."""

    class Options(BaseModel):
        model_config = ConfigDict(extra="forbid", frozen=True)

        output_dir: str = Field(default="blind-review", description="folder for the HTML view and PNG of every proposal")
        html: bool = Field(default=True, description="write the offline 3-D HTML view of each proposal")
        png: bool = Field(default=True, description="write a PNG of each proposal (and of its critique)")
        assume_tty: bool = Field(
            default=False, description="tests only: read answers from stdin even when it is not a terminal"
        )
        max_joint_step: float = Field(default=0.02, gt=0, description="joint step of the sensed-clearance check (rad)")
        max_point_step: float = Field(default=0.01, gt=0, description="sphere step of the sensed-clearance check (m)")

    def __init__(self, options: "TerminalCritic.Options | None" = None, *,
                 stdin: TextIO | None = None, console: Console | None = None):
        self.options = options if options is not None else TerminalCritic.Options()
        self._stdin = stdin  # None: sys.stdin at the time of asking (so CliRunner's input works)
        self._console = console
        self._queries: dict[int, int] = {}  # problem seed -> proposals shown

    # --- input -----------------------------------------------------------------------------
    @property
    def stdin(self) -> TextIO:
        return self._stdin if self._stdin is not None else sys.stdin

    @property
    def console(self) -> Console:
        return self._console if self._console is not None else Console(highlight=False)

    def _require_terminal(self) -> None:
        stream = self.stdin
        interactive = False
        try:
            interactive = stream is not None and not stream.closed and stream.isatty()
        except (AttributeError, ValueError):
            pass
        if not (interactive or self.options.assume_tty):
            raise CriticInputError(
                "critic 'terminal' needs a person at an interactive terminal, but stdin is not a TTY; "
                "run it in a terminal, or use --critic oracle for unattended runs"
            )

    def ask(self, question: str, valid) -> object:
        """Ask until ``valid(answer)`` returns a value (it raises ValueError on a bad answer)."""
        console = self.console
        while True:
            console.print(Text(question + " ", style="bold"), end="")
            console.file.flush()
            line = self.stdin.readline()
            if line == "":
                console.print()
                raise CriticInputError(f"input ended before an answer to {question!r}")
            try:
                return valid(line.strip())
            except ValueError as exc:
                console.print(Text(f"not understood: {line.strip()!r} ({exc}); please answer again", style="yellow"))

    # --- the review ------------------------------------------------------------------------
    def review(self, problem: Problem, trajectory: np.ndarray, guidance: Guidance | None = None) -> Critique:
        """Show the proposal, ask for acceptance and, on rejection, a label per segment."""
        self._require_terminal()
        Q = np.asarray(trajectory, dtype=float)
        T = len(Q) - 1
        units = LabelUnits.of(T, guidance)
        rows = self.segment_rows(problem, Q, units)
        n = self._queries[problem.planning.seed] = self._queries.get(problem.planning.seed, 0) + 1
        stem = Path(self.options.output_dir) / f"problem{problem.planning.seed}-query{n}"
        console = self.console
        for written in self._pictures(stem, problem, Q, guidance, None):
            console.print(f"wrote [cyan]{written}[/]")
        console.print(self.table(rows, T, guidance is not None))

        def yes_no(answer: str) -> bool:
            if answer.lower() in YES + NO:
                return answer.lower() in YES
            raise ValueError("expected y or n")

        if self.ask("Accept this trajectory? [y/n]", yes_no):
            return Critique(accepted=True, segment_labels=np.ones(T, dtype=bool))
        labels = self.ask_labels(len(rows))
        if labels.all():
            console.print("[yellow]no segment marked bad: the trajectory stays rejected, but there is nothing to avoid[/]")
        critique = Critique(accepted=False, segment_labels=units.segment_labels(labels))
        if self.options.png:
            from blind_cli.viz.critique import plot_critique

            console.print(f"wrote [cyan]{plot_critique(stem.with_name(stem.name + '-critique.png'), problem, Q, guidance, critique)}[/]")
        return critique

    def ask_labels(self, count: int) -> np.ndarray:
        """Per unit ``Segment k good? [y/n]``; a range answer labels many at once. (count,) bool."""
        labels: list[bool | None] = [None] * count

        def answer(k: int):
            def valid(text: str):
                low = text.lower()
                if low in YES + NO:
                    return [(k, low in YES)]
                good, units = parse_labels(text, count)
                return [(u, good) for u in units]
            return valid

        while None in labels:
            k = labels.index(None)
            for u, good in self.ask(f"Segment {k + 1} good? [y/n] (or e.g. bad: 3-5)", answer(k)):
                labels[u] = good
        return np.array(labels, dtype=bool)

    # --- what the person is shown -----------------------------------------------------------
    def segment_rows(self, problem: Problem, Q: np.ndarray, units: LabelUnits) -> list[SegmentRow]:
        """Per unit: its waypoints, end-effector ends, how much of it is in the known region, and
        its clearance to the SENSED obstacles (what the robot knows; not the true scene)."""
        robot, sensed = problem.robot, problem.planning.sensed
        sensed_sd, _ = path_clearance(robot, Q, sensed.boxes, self.options.max_joint_step, self.options.max_point_step)
        sub = subdivide(robot, Q, self.options.max_joint_step, self.options.max_point_step)
        ee_sub = robot.fk_many(sub.configurations)[:, :3, 3]
        known = np.asarray(sensed.is_known(ee_sub), dtype=float)
        ee = robot.fk_many(Q)[:, :3, 3]
        rows = []
        for k in range(len(units)):  # one row per unit shown: a handful
            first, last = units.segments(k)
            inside = (sub.segment >= first) & (sub.segment <= last)
            rows.append(SegmentRow(first, last, ee[first], ee[last + 1],
                                   float(known[inside].mean()), float(sensed_sd[first:last + 1].min())))
        return rows

    @staticmethod
    def table(rows: list[SegmentRow], T: int, guided: bool) -> Table:
        title = "segments (one per guidance edge)" if guided else "segments"
        table = Table("#", "wp", "t", "EE start (m)", "EE end (m)", "known", "sensed sd", title=title,
                      box=box.SIMPLE_HEAD, show_edge=False, caption="known: share of the EE sweep in the sensed region; "
                      "wp: waypoints; sensed sd: swept clearance to what the camera saw (m)")
        for column in table.columns:
            column.no_wrap = True
        fmt = lambda p: " ".join(f"{v:.2f}" for v in p)
        for k, r in enumerate(rows):
            known = "yes" if r.known >= 1 else "no" if r.known <= 0 else f"{100 * r.known:.0f}%"
            color = "red" if r.sensed_clearance < 0 else "yellow" if r.sensed_clearance < 0.02 else "green"
            table.add_row(str(k + 1), f"{r.first}-{r.last + 1}", f"{r.first / T:.2f}-{(r.last + 1) / T:.2f}",
                          fmt(r.ee_start), fmt(r.ee_end), known, f"[{color}]{r.sensed_clearance:+.3f}[/]")
        return table

    def _pictures(self, stem: Path, problem, Q, guidance, critique) -> list[Path]:
        written = []
        if self.options.html:
            from blind_cli.viz.html import write_trajectory_html

            written.append(write_trajectory_html(stem.with_suffix(".html"), problem, Q, guidance, critique,
                                                 title=f"{stem.name}: proposal"))
        if self.options.png:
            from blind_cli.viz.critique import plot_critique

            written.append(plot_critique(stem.with_suffix(".png"), problem, Q, guidance, critique))
        return written
