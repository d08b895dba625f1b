"""A user study's numbers from ``blind solve`` runs with a person as the critic (``episode.json`` files).

Every query a person answered carries, in its record, the time to decide (proposal shown →
accept/reject), the time to the complete critique (labels included), every answer, and the
oracle's verdict on the same units (``person`` in :func:`blind_cli.record.query_record`). This
module gathers them from a folder of runs: per participant and method the queries, the median
time per query, and how often the person agreed with the true scene; ``answers.csv`` holds one
row per query for the study's own analysis.
"""

from __future__ import annotations

import csv
import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from blind_cli.errors import BlindError

ANSWER_COLUMNS = [
    "file",
    "participant",
    "interface",
    "scenario",
    "method",
    "seed",
    "query",
    "accepted",
    "decide_s",
    "total_s",
    "answers",
    "bad_segments",
    "truth_bad_segments",
    "agreement",
    "unsafe_accepted",
    "shown_at",
]


def episode_files(path: Path) -> list[Path]:
    """``path`` itself when it is an episode.json, else every episode.json below it (sorted)."""
    path = Path(path)
    if path.is_file():
        return [path]
    return sorted(path.rglob("episode.json"))


def _bad(good: list[bool] | None) -> str:
    from blind_cli.contracts import number_spans

    return "" if good is None else number_spans([k + 1 for k, ok in enumerate(good) if not ok])


def answer_rows(files: list[Path]) -> tuple[list[dict[str, Any]], int]:
    """One row per query a person answered, and the number of episodes read."""
    rows, episodes = [], 0
    for f in files:
        try:
            episode = json.loads(Path(f).read_text())
        except (OSError, ValueError) as exc:
            raise BlindError(f"{f}: not an episode record ({exc})") from None
        episodes += 1
        for q in episode.get("queries", []):
            person = q.get("person")
            if not person:
                continue
            good = q.get("critique", {}).get("good")
            truth = person.get("truth_good")
            agree = (
                None
                if truth is None or good is None or len(truth) != len(good)
                else float(np.mean(np.asarray(truth) == np.asarray(good)))
            )
            rows.append(
                {
                    "file": str(f),
                    "participant": person.get("participant", ""),
                    "interface": person.get("interface", ""),
                    "scenario": episode.get("scenario"),
                    "method": episode.get("method"),
                    "seed": episode.get("seed"),
                    "query": q.get("index"),
                    "accepted": bool(q.get("accepted")),
                    "decide_s": person.get("decide_s"),
                    "total_s": person.get("total_s"),
                    "answers": len(person.get("answers", [])),
                    "bad_segments": _bad(good) if not q.get("accepted") else "",
                    "truth_bad_segments": _bad(truth),
                    "agreement": agree,
                    "unsafe_accepted": bool(q.get("accepted")) and truth is not None and not all(truth),
                    "shown_at": person.get("shown_at", ""),
                }
            )
    return rows, episodes


@dataclass(frozen=True)
class GroupSummary:
    participant: str
    method: str
    episodes: int
    queries: int  # answered by the person
    accepted: int
    decide_median_s: float | None  # proposal shown -> accept/reject
    total_median_s: float | None  # proposal shown -> critique complete: the time to decide a query
    total_sum_s: float
    agreement_mean: float | None  # share of units labelled as the true scene would
    unsafe_accepted: int  # accepted although the true scene has a bad unit


def summarize(rows: list[dict[str, Any]]) -> list[GroupSummary]:
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["participant"], r["method"]), []).append(r)
    out = []
    for (who, method), rs in sorted(groups.items()):
        decide = [r["decide_s"] for r in rs if r["decide_s"] is not None]
        total = [r["total_s"] for r in rs if r["total_s"] is not None]
        agree = [r["agreement"] for r in rs if r["agreement"] is not None]
        out.append(
            GroupSummary(
                who,
                method,
                len({r["file"] for r in rs}),
                len(rs),
                sum(r["accepted"] for r in rs),
                float(np.median(decide)) if decide else None,
                float(np.median(total)) if total else None,
                float(np.sum(total)),
                float(np.mean(agree)) if agree else None,
                sum(r["unsafe_accepted"] for r in rs),
            )
        )
    return out


def table(groups: list[GroupSummary], title: str):
    from rich import box
    from rich.table import Table

    t = Table(
        title=title,
        box=box.SIMPLE_HEAD,
        caption_justify="left",
        collapse_padding=True,
        pad_edge=False,
        caption="s/query: median seconds from a proposal on screen to the complete critique; s/verdict: to "
        "accept/reject; agree: share of segments labelled as the true scene would (the oracle's "
        "verdict, recorded, never shown); unsafe: accepted although a segment collides (or is closer "
        "than the critic's margin) in the true scene",
    )
    for name in ("who", "method", "runs", "queries", "accepted", "s/query", "s/verdict", "agree", "unsafe"):
        t.add_column(
            name, justify="left" if name in ("who", "method") else "right", no_wrap=name not in ("who", "method")
        )
    s = lambda v: "—" if v is None else f"{v:.1f} s"
    for g in groups:
        t.add_row(
            g.participant or "(none)",
            g.method,
            str(g.episodes),
            str(g.queries),
            str(g.accepted),
            s(g.total_median_s),
            s(g.decide_median_s),
            "—" if g.agreement_mean is None else f"{100 * g.agreement_mean:.0f} %",
            f"[red]{g.unsafe_accepted}[/]" if g.unsafe_accepted else "0",
        )
    return t


def write_study_report(path: Path, console=None) -> dict[str, Any]:
    """The study's table on the console; ``study.json`` and ``answers.csv`` next to the records."""
    path = Path(path)
    files = episode_files(path)
    if not files:
        raise BlindError(f"{path}: neither a benchmark results store nor any episode.json of `blind solve`")
    rows, n_episodes = answer_rows(files)
    groups = summarize(rows)
    directory = path if path.is_dir() else path.parent
    total = [r["total_s"] for r in rows if r["total_s"] is not None]
    decide = [r["decide_s"] for r in rows if r["decide_s"] is not None]
    out = {
        "episodes": n_episodes,
        "queries_answered_by_a_person": len(rows),
        "time_per_query_median_s": float(np.median(total)) if total else None,
        "decide_median_s": float(np.median(decide)) if decide else None,
        "groups": [asdict(g) for g in groups],
    }
    (directory / "study.json").write_text(json.dumps(out, indent=2) + "\n")
    with open(directory / "answers.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=ANSWER_COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    if console is not None:
        if rows:
            console.print(table(groups, f"{n_episodes} episode(s) of `blind solve`: the person's answers"))
            console.print(
                f"median decision time: {out['time_per_query_median_s']:.1f} s per query "
                f"(accept/reject {out['decide_median_s']:.1f} s) over {len(rows)} queries a person answered"
            )
        else:
            console.print(
                f"{n_episodes} episode(s), none answered by a person (an automatic critic): no decision times"
            )
        console.print(f"wrote {directory / 'study.json'}, {directory / 'answers.csv'}")
    return out
