"""Fit the collision spheres of our Fetch URDF to the real Fetch collision meshes (a dev tool).

The Fetch meshes are CC BY-NC-SA, so the project ships none: it ships spheres that enclose them.
This script makes those spheres, reproducibly, from the meshes of the ``rtb-data==1.1.0`` wheel
(``pip install 'blind[meshes]'``), and decides which link pairs the self-collision check skips:

1. ``fit``: per link, ``blind spherize``'s fitter (``blind_cli.spherize.fit_link``: medial-axis
   candidates, greedy cover, every vertex and surface sample inside a sphere) with the link's
   own tolerance and sphere cap (``LINKS``): tight on the arm, which works close to obstacles,
   looser on the base and the head. The spheres replace the link's ``<collision>`` elements in
   ``blind_cli/robots/fetch/fetch.urdf`` (our URDF keeps its own kinematics and comments); the
   script then reports the clearance at the tuck pose.
2. ``pairs``: like MoveIt's setup assistant, random configurations of all joints are checked
   with the real meshes (coal); link pairs that are adjacent, never in collision or always in
   collision are written as ``<disable_collisions>`` into ``fetch.srdf``.

Usage::

    python tools/fit_fetch_spheres.py              # report only
    python tools/fit_fetch_spheres.py --write      # rewrite the URDF spheres and the SRDF
    python benchmarks/compare_fetch_spheres.py     # how the spheres fit, MBM box problems valid
"""

from __future__ import annotations

import argparse
import importlib.util
import re
import shutil
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from blind_cli import spherize

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / "blind_cli" / "robots" / "fetch" / "fetch.urdf"
SRDF = URDF.with_suffix(".srdf")

# link -> (how far its spheres may stick out of the mesh (m), spheres at most): the arm and the
# gripper, which reach into boxes and shelves. The base, torso and head keep the spheres an
# earlier fit gave them (k-means clusters, each sphere sticking out least through the convex hull
# of its part, more through the torso's back: docs/fetch.md): a tight cover of their large flat
# faces and sharp edges takes 30+ spheres a link and they are rarely near what the arm reaches
# around (the torso's old spheres already keep the tuck pose and 98 of MBM's 100 box starts free).
LINKS: dict[str, tuple[float, int]] = {
    "base_link": (0.03, 16),
    "shoulder_pan_link": (0.02, 24),
    "shoulder_lift_link": (0.02, 24),
    "upperarm_roll_link": (0.02, 24),
    "elbow_flex_link": (0.02, 24),
    "forearm_roll_link": (0.02, 24),
    "wrist_flex_link": (0.02, 24),
    "wrist_roll_link": (0.02, 12),
    "gripper_link": (0.02, 16),
    "r_gripper_finger_link": (0.01, 4),
    "l_gripper_finger_link": (0.01, 4),
}
# the pair table (SRDF) is made with every link's real mesh
PAIR_LINKS = ("base_link", "torso_fixed_link", "torso_lift_link", *LINKS, "head_pan_link", "head_tilt_link")
COVER = 1.0  # every vertex and surface sample inside a sphere
SEED = 20240611


def mesh_dir() -> Path:
    spec = importlib.util.find_spec("rtbdata")
    if spec is None or not spec.submodule_search_locations:
        raise SystemExit("the Fetch meshes come from the rtb-data wheel: pip install 'blind[meshes]'")
    return Path(spec.submodule_search_locations[0]) / "xacro" / "fetch_description"


def fetch_meshes(rtb: Path) -> dict[str, list]:
    """link -> its real collision meshes (fetch_ros arm and head URDFs), in the link frame."""
    out = {}
    for urdf in ("fetch.urdf", "fetch_camera.urdf"):
        out.update(spherize.link_meshes(rtb / "robots" / urdf, (str(rtb.parent),)))
    return {link: out[link] for link in PAIR_LINKS}


def fit_all(meshes: dict[str, list], scale: float = 1.0, cover: float = COVER) -> dict[str, spherize.LinkSpheres]:
    out = {}
    for link, (tolerance, cap) in LINKS.items():
        tolerance *= scale
        t0 = time.perf_counter()
        fit = spherize.fit_link(
            link, meshes[link], spherize.Options(max_spheres=cap, tolerance=tolerance, cover=cover, seed=SEED)
        )
        out[link] = fit
        print(
            f"{link:24s} {len(fit.radii):2d} spheres  r {fit.radii.min():.3f}-{fit.radii.max():.3f}  "
            f"sticks out ≤ {100 * fit.tolerance:.1f} cm  {time.perf_counter() - t0:.1f} s",
            flush=True,
        )
    return out


def write_urdf(spheres: dict, path: Path = URDF) -> None:
    """Replace the body of each fitted ``<link>`` by its spheres, one line each."""
    text = path.read_text()
    for link, fit in spheres.items():
        centers, radii = fit.centers, fit.radii
        lines = "".join(
            f'\n    <collision name="{link}_{i}"><origin xyz="{c[0]:.4f} {c[1]:.4f} {c[2]:.4f}"/>'
            f'<geometry><sphere radius="{r:.4f}"/></geometry></collision>'
            for i, (c, r) in enumerate(zip(centers, radii))
        )
        pattern = re.compile(rf'(<link name="{link}">).*?(\n\s*</link>)', re.S)
        text, found = pattern.subn(lambda m, lines=lines: m.group(1) + lines + m.group(2), text)
        if found != 1:
            raise SystemExit(f'{path}: expected one <link name="{link}"> ... </link>')
    path.write_text(text)


def classify_pairs(meshes: dict[str, list], samples: int) -> list[tuple[str, str, str]]:
    """Link pairs to skip, MoveIt style: adjacent, or never / always in collision with the real meshes."""
    import coal
    import pinocchio as pin

    model = pin.buildModelFromUrdf(str(URDF))
    data = model.createData()
    root = ET.parse(URDF).getroot()
    adjacent = {frozenset((j.find("parent").get("link"), j.find("child").get("link"))) for j in root.iter("joint")}
    geom = pin.GeometryModel()
    for link in PAIR_LINKS:
        mesh = meshes[link][0]
        vertices, triangles = np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces)
        bvh = coal.BVHModelOBBRSS()
        bvh.beginModel(len(triangles), len(vertices))
        bvh.addVertices(np.ascontiguousarray(vertices))
        bvh.addTriangles(np.ascontiguousarray(triangles, dtype=np.int64))
        bvh.endModel()
        frame = model.getFrameId(link)
        geom.addGeometryObject(
            pin.GeometryObject(link, model.frames[frame].parentJoint, frame, model.frames[frame].placement, bvh)
        )
    names = list(PAIR_LINKS)
    pairs = [
        (a, b)
        for a in range(len(names))
        for b in range(a + 1, len(names))
        if frozenset((names[a], names[b])) not in adjacent
    ]
    for a, b in pairs:
        geom.addCollisionPair(pin.CollisionPair(a, b))
    gdata = pin.GeometryData(geom)
    hits = np.zeros(len(pairs), dtype=int)
    rng = np.random.default_rng(SEED)
    for _ in range(samples):
        q = _random_q(model, rng)
        pin.computeCollisions(model, data, geom, gdata, q, False)
        hits += [gdata.collisionResults[k].isCollision() for k in range(len(pairs))]
    out = [
        (names[a], names[b], "Adjacent")
        for a in range(len(names))
        for b in range(a + 1, len(names))
        if frozenset((names[a], names[b])) in adjacent
    ]
    for (a, b), h in zip(pairs, hits):
        if h == 0:
            out.append((names[a], names[b], "Never"))
        elif h == samples:
            out.append((names[a], names[b], "Always"))
        else:
            print(f"  checked: {names[a]:22s} {names[b]:22s} in collision in {100 * h / samples:5.2f} %")
    return out


def _random_q(model, rng) -> np.ndarray:
    """Uniform in the joint limits; continuous joints (cos, sin) uniform in angle."""
    import pinocchio as pin

    q = pin.neutral(model)
    for j in model.joints[1:]:
        lo, hi = model.lowerPositionLimit[j.idx_q], model.upperPositionLimit[j.idx_q]
        if j.nq == 2:
            a = rng.uniform(-np.pi, np.pi)
            q[j.idx_q : j.idx_q + 2] = np.cos(a), np.sin(a)
        else:
            q[j.idx_q] = rng.uniform(lo, hi)
    return q


def write_srdf(pairs, samples: int, path: Path = SRDF) -> None:
    lines = [
        '<?xml version="1.0"?>',
        "<!-- Written by tools/fit_fetch_spheres.py: link pairs the self-collision check skips,",
        f"     from {samples} random configurations checked with the real Fetch meshes. -->",
        '<robot name="fetch">',
    ]
    lines += [f'  <disable_collisions link1="{a}" link2="{b}" reason="{why}"/>' for a, b, why in pairs]
    path.write_text("\n".join(lines + ["</robot>", ""]))


def report(urdf: Path) -> None:
    """How the spheres behave as a robot: clearance at the tuck pose, self-collisions at random."""
    from blind_cli.robot import FETCH_TUCK, Robot, fetch_description

    robot = Robot(fetch_description(urdf=urdf))
    d = robot.self_distances(FETCH_TUCK)[0]
    worst = ", ".join(
        f"{robot.sphere_links[robot.self_pairs[k, 0]]}/{robot.sphere_links[robot.self_pairs[k, 1]]} {100 * d[k]:.1f}"
        for k in np.argsort(d)[:3]
    )
    print(f"{len(robot.sphere_radii)} spheres, {len(robot.self_pairs)} self pairs; tuck clearance (cm): {worst}")
    rng = np.random.default_rng(0)
    q = np.array([robot.random_configuration(rng) for _ in range(5000)])
    print(f"random configurations in self-collision: {100 * (robot.self_distances(q).min(axis=1) < 0).mean():.1f} %")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--write", action="store_true", help="rewrite the URDF spheres and the SRDF")
    parser.add_argument("--samples", type=int, default=20_000, help="configurations for the pair table")
    parser.add_argument("--skip-fit", action="store_true", help="keep the spheres, only redo the pair table")
    parser.add_argument("--skip-pairs", action="store_true", help="keep the pair table")
    parser.add_argument("--cover", type=float, default=COVER, help="share of each mesh's points held (experiments)")
    parser.add_argument("--scale", type=float, default=1.0, help="multiply every link's tolerance (experiments)")
    parser.add_argument("--out", type=Path, default=None, help="write the spherized URDF here instead (report only)")
    args = parser.parse_args()
    meshes = fetch_meshes(mesh_dir())
    if not args.skip_pairs:
        pairs = classify_pairs(meshes, args.samples)
        print(f"{len(pairs)} disabled link pairs")
        if args.write:
            write_srdf(pairs, args.samples)
    if not args.skip_fit:
        spheres = fit_all(meshes, args.scale, args.cover)
        target = URDF if args.write else args.out or Path(tempfile.mkdtemp()) / URDF.name
        if target != URDF:
            shutil.copy(URDF, target)
        write_urdf(spheres, target)
        report(target)


if __name__ == "__main__":
    main()
