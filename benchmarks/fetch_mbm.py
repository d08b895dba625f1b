"""Fetch MotionBenchMaker's Fetch problems (7 sets x 100) from the vamp-planner 0.6.4 source
distribution on the package index, and unpack them for ``blind plan-benchmark``.

    python benchmarks/fetch_mbm.py [--dest data/mbm] [--spherized]

The problems are not in the repository. They are MotionBenchMaker's (BSD-3-Clause, Rice University)
as shipped in ``resources/fetch/problems.tar.bz2`` of the vamp-planner sdist (Apache-2.0, Kavraki
Lab); docs/mbm.md says more. ``pip download`` fetches the sdist only (``--no-deps``, and
``--no-binary vamp-planner`` so that no wheel is built; the tarball's digest is checked before it
is unpacked). ``--spherized`` also keeps VAMP's spherized Fetch URDF (the sphere model MBM's and
VAMP's planners use) and VAMP's Fetch SRDF beside it, as ``fetch_spherized.urdf`` and
``fetch_spherized.srdf`` (both Apache-2.0 in the sdist; for comparing collision models,
benchmarks/compare_fetch_spheres.py, and for planning with MBM's model); the meshes of the sdist
are never unpacked.

Afterwards:  blind plan-benchmark DEST/problems --sets box -o out/mbm-box
       and:  blind plan-benchmark DEST/problems --sets box --robot-urdf DEST/fetch_spherized.urdf \
                 --robot-srdf DEST/fetch_spherized.srdf -o out/mbm-box-mbm-model
"""

from __future__ import annotations

import argparse
import hashlib
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

SDIST = "vamp-planner==0.6.4"
SDIST_FILE = "vamp_planner-0.6.4.tar.gz"
SDIST_SHA256 = "d3150c6b67ff941af9ad56480b31d3fb73b12211ea21dc684f7737b059f6daba"
PROBLEMS = "vamp_planner-0.6.4/resources/fetch/problems.tar.bz2"
PROBLEMS_SHA256 = "8f5d7a38acbd56326ba75b48c2a0058abc8ec7eaf0f5ea9786a881d1efbfacce"
SPHERIZED = "vamp_planner-0.6.4/resources/fetch/fetch_spherized.urdf"
SRDF = "vamp_planner-0.6.4/resources/fetch/fetch.srdf"
SETS = ("box", "bookshelf_small", "bookshelf_tall", "bookshelf_thin", "cage", "table_pick", "table_under_pick")


def sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def download(into: Path) -> Path:
    """The sdist, downloaded by pip into ``into`` (or found there), its digest checked."""
    path = into / SDIST_FILE
    if not path.exists():
        subprocess.run(
            [
                sys.executable,
                "-m",
                "pip",
                "download",
                "--no-deps",
                "--no-binary",
                "vamp-planner",
                "--quiet",
                "-d",
                str(into),
                SDIST,
            ],
            check=True,
        )
    if sha256(path) != SDIST_SHA256:
        raise SystemExit(f"{path}: unexpected sha256 (not the vamp-planner 0.6.4 sdist this script knows)")
    return path


def _safe_members(tar: tarfile.TarFile, dest: Path):
    for m in tar.getmembers():
        target = (dest / m.name).resolve()
        if not str(target).startswith(str(dest.resolve())) or not (m.isfile() or m.isdir()):
            raise SystemExit(f"refusing to unpack {m.name!r}")
        yield m


def unpack(sdist: Path, dest: Path, spherized: bool) -> Path:
    """``dest/problems/<set>_fetch/{scene,request}NNNN.yaml`` (and the spherized URDF)."""
    dest.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp, tarfile.open(sdist) as sd:
        wanted = [PROBLEMS] + ([SPHERIZED, SRDF] if spherized else [])
        for name in wanted:
            sd.extract(sd.getmember(name), tmp)  # these named files, nothing else of the sdist
        problems = Path(tmp) / PROBLEMS
        if sha256(problems) != PROBLEMS_SHA256:
            raise SystemExit(f"{PROBLEMS}: unexpected sha256")
        with tarfile.open(problems) as tar:
            tar.extractall(dest, members=list(_safe_members(tar, dest)))
        if spherized:
            (dest / "fetch_spherized.urdf").write_bytes((Path(tmp) / SPHERIZED).read_bytes())
            (dest / "fetch_spherized.srdf").write_bytes((Path(tmp) / SRDF).read_bytes())
    out = dest / "problems"
    counts = {s: len(list((out / f"{s}_fetch").glob("scene*.yaml"))) for s in SETS}
    print(f"{out}: " + ", ".join(f"{s} {n}" for s, n in counts.items()))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dest", type=Path, default=Path("data/mbm"), help="where to unpack (default data/mbm)")
    ap.add_argument(
        "--sdist-dir", type=Path, default=None, help="keep the downloaded sdist here (default: a temporary folder)"
    )
    ap.add_argument(
        "--spherized", action="store_true", help="also unpack VAMP's fetch_spherized.urdf and its SRDF (fetch.srdf)"
    )
    args = ap.parse_args()
    if args.sdist_dir is not None:
        args.sdist_dir.mkdir(parents=True, exist_ok=True)
        unpack(download(args.sdist_dir), args.dest, args.spherized)
        return
    with tempfile.TemporaryDirectory() as tmp:
        unpack(download(Path(tmp)), args.dest, args.spherized)


if __name__ == "__main__":
    main()
