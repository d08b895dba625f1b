"""A person at the terminal as the critic (paper Alg. 1 lines 5 and 8, with a real human).

For each proposed trajectory the critic writes an offline 3-D HTML view and a PNG, prints links
to them (``file://``, clickable in most terminals), a table of the segments with what the robot
knew about each and remarks, then asks ``Accept this trajectory? [y/n]``. On ``n`` it asks about
each segment. With guidance a "segment" is one guidance edge (the trajectory between two
guidance poses, as in the paper's Fig. 3c); its label is given to each trajectory segment it
holds. Segments carry the same number in the table, the prompts, the pictures and the record
(:class:`~blind_cli.contracts.LabelUnits`). A trajectory that passes through the sensed map is
accepted only after a second question.

Answers: ``y``/``yes``/``n``/``no``; while labelling, also ``bad: 3-5`` or ``good: 1-2,6`` to
label several segments at once (later answers overwrite earlier ones); ``?`` explains the table
again. Invalid answers are asked again. Answers are read line by line from standard input (or an
injected stream); without an interactive terminal the critic fails at once with a
:class:`CriticInputError` instead of waiting forever. ``assume_tty`` lets tests drive it with
scripted input. Every answer is recorded with its time (:class:`~blind_cli.contracts.Response`).
"""

from __future__ import annotations

import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TextIO, TypeVar

import numpy as np
from pydantic import Field
from rich import box
from rich.console import Console
from rich.table import Table
from rich.text import Text

from blind_cli.critics import explain
from blind_cli.critics.person import Answer, Clock, PersonCritic, Proposal, UnitFacts
from blind_cli.errors import BlindError

YES, NO = ("y", "yes"), ("n", "no")
_RANGE = re.compile(r"^(good|bad)\s*:\s*(\d+(\s*-\s*\d+)?(\s*,\s*\d+(\s*-\s*\d+)?)*)$")


T = TypeVar("T")


class CriticInputError(BlindError):
    """The person cannot be asked: no interactive terminal, or input ended before an answer."""


def parse_range(spec: str, count: int) -> list[int]:
    """``"1-2,6"`` → [0, 1, 5] (1-based on screen, 0-based out); raises ValueError when out of 1..count."""
    out: list[int] = []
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


def link(path: Path) -> str:
    """Rich markup of a clickable ``file://`` link to ``path`` (OSC 8; the URL is also the text)."""
    uri = Path(path).resolve().as_uri()
    return f"[link={uri}]{uri}[/link]"


class TerminalCritic(PersonCritic):
    """A person judges each proposal by looking at its pictures and answers y/n prompts."""

    interface = "terminal"

    class Options(PersonCritic.Options):
        assume_tty: bool = Field(
            default=False, description="tests only: read answers from stdin even when it is not a terminal"
        )

    options: TerminalCritic.Options  # PersonCritic.__init__ sets it; its own Options

    def __init__(
        self,
        options: TerminalCritic.Options | None = None,
        *,
        stdin: TextIO | None = None,
        console: Console | None = None,
    ):
        super().__init__(options)
        self._stdin = stdin  # None: sys.stdin at the time of asking (so CliRunner's input works)
        self._console = console
        self._clock: Clock | None = None
        self._explained = False
        self._safe_distance = 0.02  # d_s of the last proposal shown (for the ? help)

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

    def ask_line(self, question: str, valid: Callable[[str], T], decision: bool = False) -> T:
        """Ask until ``valid(answer)`` returns a value (it raises ValueError on a bad answer)."""
        console = self.console
        while True:
            console.print(Text(question + " ", style="bold"), end="")
            console.file.flush()
            line = self.stdin.readline()
            if line == "":
                console.print()
                raise CriticInputError(f"input ended before an answer to {question!r}")
            answer = line.strip()
            if answer == "?":
                console.print(self.help_text())
                console.print(Text(explain.COLUMNS.format(d_s=self._safe_distance), style="dim"))
                continue
            try:
                value = valid(answer)
            except ValueError as exc:
                console.print(
                    Text(f"not understood: {answer!r} ({exc}); please answer again, or ? for help", style="yellow")
                )
                continue
            if self._clock is not None:
                self._clock.note(question, answer, decision)
            return value

    # --- the review ------------------------------------------------------------------------
    def review(self, problem, trajectory, guidance=None):
        self._require_terminal()  # before any work: an unattended run fails at once
        return super().review(problem, trajectory, guidance)

    def wrote(self, path: Path) -> None:
        self.console.print(f"wrote {link(path)}", soft_wrap=True)  # never broken: the terminal wraps it

    def tell(self, text: str) -> None:
        self.console.print(Text(text, style="cyan"))

    def ask(self, proposal: Proposal) -> Answer:
        console = self.console
        for written in proposal.pictures:
            self.wrote(written)
        console.print(
            self.table(proposal.facts, proposal.guidance is not None, proposal.problem.planning.safe_distance)
        )
        self._safe_distance = proposal.problem.planning.safe_distance
        if not self._explained:  # the columns in words once; ? repeats it
            console.print(Text(self.columns_text(proposal), style="dim"))
            self._explained = True
        else:
            console.print(
                Text("seen, clearance: what the robot knew (answer ? to have the columns explained)", style="dim")
            )
        for note in proposal.notes:
            console.print(Text("! " + note, style="bold red" if "through what the camera saw" in note else "yellow"))
        self._clock = clock = Clock()

        def yes_no(answer: str) -> bool:
            if answer.lower() in YES + NO:
                return answer.lower() in YES
            raise ValueError("expected y or n")

        count = len(proposal.units)
        accepted = self.ask_line("Accept this trajectory? [y/n]", yes_no, decision=True)
        confirm = explain.confirm_question(proposal)
        if accepted and confirm:
            accepted = self.ask_line(confirm + " [y/n]", yes_no)
        if accepted:
            labels = np.ones(count, dtype=bool)
        else:
            labels = self.ask_labels(count)
            if labels.all():
                console.print(
                    "[yellow]no segment marked bad: the trajectory stays rejected, but there is nothing to avoid[/]"
                )
        self._clock = None
        return Answer(accepted, labels, clock.response(self.interface, self.options.participant, proposal.truth_good))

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
            for u, good in self.ask_line(f"Segment {k + 1} good? [y/n] (or e.g. bad: 3-5)", answer(k)):
                labels[u] = good
        return np.array(labels, dtype=bool)

    @staticmethod
    def columns_text(proposal: Proposal) -> str:
        return explain.COLUMNS.format(d_s=proposal.problem.planning.safe_distance)

    @staticmethod
    def help_text() -> str:
        return (
            "Answer y or n. While labelling segments: y/n for the segment asked, or a range for many at once, "
            "e.g. 'bad: 3-5' or 'good: 1-2,6' (later answers overwrite earlier ones). The numbers are those of "
            "the table and of the pictures (the numbered blocks under the PNG, the slider of the HTML view)."
        )

    # --- what the person is shown -----------------------------------------------------------
    @staticmethod
    def table(rows: list[UnitFacts], guided: bool, safe_distance: float) -> Table:
        title = "segments (one per guidance edge)" if guided else "segments"
        table = Table(
            "#",
            "wp",
            "EE start (m)",
            "EE end (m)",
            "seen",
            "clearance (m)",
            "remarks",
            title=title,
            box=box.SIMPLE_HEAD,
            show_edge=False,
        )
        for column in table.columns[:-1]:
            column.no_wrap = True
        fmt = lambda p: " ".join(f"{v:.2f}" for v in p)
        for k, r in enumerate(rows):
            color = "red" if r.sensed_clearance < 0 else "yellow" if r.sensed_clearance < safe_distance else "green"
            table.add_row(
                str(k + 1),
                f"{r.first}-{r.last + 1}",
                fmt(r.ee_start),
                fmt(r.ee_end),
                f"{100 * r.seen:.0f} %",
                f"[{color}]{r.sensed_clearance:+.3f}[/]",
                "; ".join(r.remarks),
            )
        return table
