"""Table I under an imperfect person: BLIND and P-BLIND on fetch_box with each person model.

One benchmark directory per model (``OUT/<model>``), every one on the same roadmap (vetted by the
scenario's own oracle) and the same test problems; then one table: per model and method, success
(accepted AND free on the true scene), unsafe accepted (accepted but colliding), mean queries
(a failure at the cap), each ± its standard error, and the paired BLIND − P-BLIND difference in
success with its z and exact McNemar p (:mod:`blind_cli.benchmark.compare`). Nothing is tuned per
model: every method runs the scenario's settings. Resumes like ``blind benchmark``.

    python benchmarks/bench_noisy_person.py [--problems 100] [--jobs 2] [--models oracle,flip-0.1,...] [-o out/noisy]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

from blind_cli.benchmark.compare import compare, pool
from blind_cli.benchmark.runner import plan_benchmark, run_benchmark
from blind_cli.scenario import resolve_scenario

MODELS: dict[str, tuple[str, dict]] = {  # name -> (critic, its options)
    "oracle": ("oracle", {}),
    "flip-0.05": ("noisy-oracle", {"flip_probability": 0.05}),
    "flip-0.1": ("noisy-oracle", {"flip_probability": 0.1}),
    "flip-0.2": ("noisy-oracle", {"flip_probability": 0.2}),
    "psychometric": ("psychometric-oracle", {}),
    "first-bad": ("first-bad-oracle", {}),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="fetch_box")
    ap.add_argument("--methods", default="blind,p-blind")
    ap.add_argument("--models", default=",".join(MODELS))
    ap.add_argument("--problems", type=int, default=100)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("-o", "--output", type=Path, default=Path("out/noisy"))
    args = ap.parse_args()
    console = Console()
    methods = [m.strip() for m in args.methods.split(",")]
    models = [m.strip() for m in args.models.split(",")]
    unknown = [m for m in models if m not in MODELS]
    if unknown:
        raise SystemExit(f"--models: unknown {', '.join(unknown)}; available: {', '.join(MODELS)}")

    out = Table(title=f"{args.scenario}: Table I under an imperfect person ({args.problems} problems)")
    for name in ("person", "method", "n", "success", "unsafe accepted", "queries", "vs " + methods[-1], "wall"):
        out.add_column(name, justify="left" if name in ("person", "method") else "right")
    for model in models:
        critic, options = MODELS[model]
        tic = time.perf_counter()
        run = plan_benchmark(
            resolve_scenario(args.scenario),
            ",".join(methods),
            args.problems,
            0,
            None,
            critic,
            None,
            args.output / model,
            console=console,
            critic_options=options or None,
        )
        run_benchmark(run, jobs=args.jobs, console=console)
        wall = time.perf_counter() - tic
        c = compare(pool([args.output / model]), methods)
        pairs = {p.a: p for p in c.pairs if p.b == methods[-1]}
        for s in c.methods:
            pair = pairs.get(s.method)
            versus = (
                "—"
                if pair is None or not pair.success.diff.se
                else (
                    f"{pair.success.diff.mean:+.3f} ± {pair.success.diff.se:.3f} (z {pair.success.diff.mean / pair.success.diff.se:+.1f}"
                    + (f", p {pair.success.mcnemar_p:.3g})" if pair.success.mcnemar_p is not None else ")")
                )
            )
            out.add_row(
                model,
                s.method,
                str(s.n),
                f"{s.success.mean:.3f} ± {s.success.se:.3f}",
                f"{s.unsafe.mean:.3f} ± {s.unsafe.se:.3f}",
                f"{s.queries.mean:.2f} ± {s.queries.se:.2f}",
                versus,
                f"{wall / 60:.1f} min",
                end_section=s is c.methods[-1],
            )
    console.print(out)


if __name__ == "__main__":
    main()
