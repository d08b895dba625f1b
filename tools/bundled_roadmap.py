"""Build the task-model roadmap shipped with blind for a bundled scenario, or check the shipped one.

A first ``blind solve`` of the default scenario loads ``blind_cli/roadmaps/<name>-<key>.roadmap.npz``
instead of planning its demonstrations (:func:`blind_cli.roadmap_cache.cached_roadmap`). The key
hashes the scenario's demonstration settings, but not the code: a change to the robot model, the
demo planner, the validity checks or the roadmap construction changes the roadmap without changing
the key, so rebuild the file after one (and say so in the commit):

    python tools/bundled_roadmap.py              # rebuild (removes the scenario's older files)
    python tools/bundled_roadmap.py --check      # CI: a fresh build equals every shipped file

A build is the same on any machine at any load and for any ``--jobs``, so the check compares the
arrays, joint names and metadata exactly. Exit status of ``--check``: 0 equal, 1 not.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # as the workers run
    os.environ.setdefault(_var, "1")

from blind_cli.roadmap import Roadmap  # noqa: E402
from blind_cli.roadmap.fileformat import ARRAYS  # noqa: E402
from blind_cli.roadmap_cache import BUNDLED, roadmap_file_name  # noqa: E402
from blind_cli.scenario import load_scenario, resolve_scenario  # noqa: E402

SHIPPED = ("fetch_box",)  # the default scenario: what README's first `blind solve` runs


def fresh(name: str, jobs: int) -> tuple[Roadmap, str, float]:
    """A new build of scenario ``name``'s roadmap, its file name and the seconds it took."""
    from blind_cli.demos import build_roadmap
    from blind_cli.world.problems import load_robot

    sc = load_scenario(resolve_scenario(name))
    t0 = time.perf_counter()
    roadmap, _ = build_roadmap(sc, load_robot(sc), sc.roadmap.demos, sc.seeds.train, jobs=jobs, progress=True)
    return roadmap, roadmap_file_name(sc), time.perf_counter() - t0


def differences(a: Roadmap, b: Roadmap) -> list[str]:
    """What differs between two roadmaps (nothing: the same arrays, joint names and metadata)."""
    out = [
        name
        for name in ARRAYS
        if not (getattr(a, name).shape == getattr(b, name).shape and (getattr(a, name) == getattr(b, name)).all())
    ]
    if list(a.joint_names) != list(b.joint_names):
        out.append("joint_names")
    out += [
        f"metadata.{k}" for k in sorted(set(a.metadata) | set(b.metadata)) if a.metadata.get(k) != b.metadata.get(k)
    ]
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="build afresh and compare with the shipped files")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    parser.add_argument("scenarios", nargs="*", default=list(SHIPPED))
    args = parser.parse_args(argv)
    failed = False
    for name in args.scenarios:
        roadmap, file_name, seconds = fresh(name, args.jobs)
        path = BUNDLED / file_name
        older = [p for p in BUNDLED.glob(f"{name}-*.roadmap.npz") if p.name != file_name]
        if args.check:
            if not path.is_file():
                print(
                    f"{name}: no shipped roadmap for the current settings ({file_name}); "
                    f"{'stale: ' + ', '.join(p.name for p in older) + '; ' if older else ''}"
                    f"run python tools/bundled_roadmap.py",
                    file=sys.stderr,
                )
                failed = True
                continue
            diff = differences(Roadmap.load(path), roadmap)
            if diff:
                print(
                    f"{path}: differs from a fresh build in {', '.join(diff)} (robot model, demo planner or "
                    f"roadmap code changed?); run python tools/bundled_roadmap.py",
                    file=sys.stderr,
                )
                failed = True
            else:
                print(f"{path}: equals a fresh build ({seconds:.1f} s, {args.jobs} jobs)")
            continue
        BUNDLED.mkdir(exist_ok=True)
        roadmap.save(path)
        for p in older:
            p.unlink()
        print(
            f"{path}: {roadmap.n_vertices} vertices, {roadmap.n_edges} edges, {path.stat().st_size / 1024:.0f} kB"
            f" ({seconds:.1f} s, {args.jobs} jobs){'; removed ' + ', '.join(p.name for p in older) if older else ''}"
        )
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
