"""The learning curve of a lifelong session: per block of problems, mean queries and first-query acceptance."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

COLOURS = {"blind": "#c0392b", "p-blind": "#2b5d8a", "r-blind": "#7f8c8d", "p-trajopt": "#8e44ad", "blind+": "#d35400"}


def learning_curve_plot(curve: dict[str, Any], path: Path, title: str = "") -> Path:
    """Two panels over the session: mean queries per block (failures at the cap, ± one standard
    error) and first-query acceptance per block, a line per method."""
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7.5, 6.4), dpi=150, sharex=True)
    for m, v in curve["methods"].items():
        blocks = v["blocks"]
        x = np.array([0.5 * (b["from"] + b["to"]) for b in blocks])
        q = np.array([b["queries_mean"] for b in blocks])
        se = np.array([b["queries_se"] if b["queries_se"] is not None else 0.0 for b in blocks])
        colour = COLOURS.get(m)
        top.errorbar(
            x,
            q,
            yerr=se,
            marker="o",
            ms=4,
            capsize=2,
            lw=1.6,
            color=colour,
            label=f"{m} (all {v['overall']['queries_mean']:.2f})",
        )
        bottom.plot(x, [b["first_query_acceptance"] for b in blocks], marker="o", ms=4, lw=1.6, color=colour, label=m)
    top.set_ylabel(f"mean queries per {curve['block']} problems\n(a failure at the cap)")
    top.set_ylim(bottom=0.8)
    top.grid(alpha=0.3)
    top.legend(fontsize=8, loc="upper right")
    bottom.set_ylabel("first-query acceptance")
    bottom.set_ylim(-0.02, 1.02)
    bottom.set_xlabel("problem of the session")
    bottom.grid(alpha=0.3)
    if title:
        top.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return Path(path)
