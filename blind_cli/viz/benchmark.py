"""Fig. 4 of the paper: box plots of the human queries each method needed, failures at the cap."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from blind_cli.benchmark.statistics import capped_queries


def queries_boxplot(episodes: list[dict[str, Any]], methods: list[str], path: Path, title: str = "") -> Path:
    """One box per method over its finished episodes; every episode also drawn as a jittered dot
    (queries are small integers, so a bare box hides how many problems sit on each value)."""
    rows = [[e for e in episodes if e["method"] == m and e["error"] is None] for m in methods]
    cap = max((e["max_queries"] for r in rows for e in r), default=10)
    solved = [np.array([bool(e["success"]) for e in r], dtype=bool) for r in rows]
    data = [
        capped_queries(ok, np.array([e["queries"] for e in r]), np.array([e["max_queries"] for e in r]))
        for ok, r in zip(solved, rows)
    ]

    pad = max(0.3, 0.1 * cap)  # room above the cap for the failure counts
    fig, ax = plt.subplots(figsize=(max(5.0, 1.6 + 1.5 * len(methods)), 4.6), dpi=150)
    pos = np.arange(1, len(methods) + 1)
    ax.boxplot(
        [d if len(d) else [np.nan] for d in data],
        positions=pos,
        widths=0.55,
        whis=1.5,
        showfliers=False,
        patch_artist=True,
        boxprops={"facecolor": "#cfe0f3", "edgecolor": "#2b5d8a"},
        medianprops={"color": "#c0392b", "linewidth": 2},
        whiskerprops={"color": "#2b5d8a"},
        capprops={"color": "#2b5d8a"},
    )
    means = [d.mean() if len(d) else np.nan for d in data]
    ax.scatter(pos, means, marker="D", s=28, color="black", zorder=5, label="mean (failures at the cap)")
    rng = np.random.default_rng(0)  # fixed jitter: the same store gives the same picture
    for p, d, ok in zip(pos, data, solved):
        x = p + rng.uniform(-0.18, 0.18, len(d))
        y = d + rng.uniform(-0.12, 0.12, len(d))
        ax.scatter(
            x[ok],
            y[ok],
            s=9,
            color="#2b5d8a",
            alpha=0.45,
            linewidths=0,
            zorder=3,
            label="solved problem" if p == 1 else None,
        )
        ax.scatter(
            x[~ok],
            np.full((~ok).sum(), cap),
            s=12,
            marker="x",
            color="#c0392b",
            alpha=0.6,
            zorder=4,
            label=f"failure, drawn at the cap ({cap})" if p == 1 else None,
        )
        if (~ok).any():
            ax.text(
                float(p),
                cap + 0.25 * pad,
                f"{(~ok).sum()} failed",
                color="#c0392b",
                fontsize=7,
                ha="center",
                va="bottom",
            )
    ax.axhline(cap, color="#c0392b", linestyle=":", linewidth=1, zorder=1)
    labels = [
        f"{m}\nsuccess {ok.mean():.2f}\nn={len(ok)}" if len(ok) else f"{m}\nn=0" for m, ok in zip(methods, solved)
    ]
    ax.set_xticks(pos, labels, fontsize=8)
    ax.set_xlim(0.4, len(methods) + 0.6)
    ax.set_ylim(0, cap + pad)
    ax.set_yticks(range(0, cap + 1, 1 if cap <= 12 else max(1, cap // 10)))
    ax.set_ylabel("human queries")
    ax.grid(axis="y", color="0.9")
    ax.set_axisbelow(True)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.22), ncol=3, fontsize=7, frameon=False)
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path
