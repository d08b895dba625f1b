"""Fit the collision spheres of our Fetch URDF to the real Fetch collision meshes (a dev tool).

The Fetch meshes are CC BY-NC-SA, so the project ships none: it ships spheres that enclose them.
This script makes those spheres, reproducibly, from the meshes of the ``rtb-data==1.1.0`` wheel
(``pip install 'blind[meshes]'``), and decides which link pairs the self-collision check skips:

1. ``fit``: per link (or per convex-ish part of it, see ``PARTS``), the mesh vertices plus
   area-weighted surface samples are split into k clusters (k-means++), and each cluster gets
   the sphere that holds it while sticking out of the part's convex hull as little as possible
   (:func:`deep_sphere`; some faces may be allowed more, e.g. the back of the torso). Of several
   restarts the one with the smallest worst-plus-mean protrusion wins. Every vertex and sample
   ends up inside a sphere. The spheres replace the link's ``<collision>`` elements in
   ``blind_cli/robots/fetch/fetch.urdf``; the script then reports the clearance at the tuck pose.
2. ``pairs``: like MoveIt's setup assistant, random configurations of all joints are checked
   with the real meshes (coal); link pairs that are adjacent, never in collision or always in
   collision are written as ``<disable_collisions>`` into ``fetch.srdf``.

Usage::

    python tools/fit_fetch_spheres.py              # report only (about 30 s)
    python tools/fit_fetch_spheres.py --write      # rewrite the URDF spheres and the SRDF
"""

from __future__ import annotations

import argparse
import importlib.util
import re
import shutil
import tempfile
import time
import xml.etree.ElementTree as ET
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from qpsolvers import solve_qp
from scipy.optimize import minimize
from scipy.spatial import ConvexHull

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / "blind_cli" / "robots" / "fetch" / "fetch.urdf"
SRDF = URDF.with_suffix(".srdf")

# link -> (collision mesh of the fetch_ros URDF, origin of that <collision> element in the link)
MESHES = {
    "base_link": ("base_link_collision.STL", (0.0, 0.0, 0.0)),
    "torso_fixed_link": ("torso_fixed_link.STL", (0.0, 0.0, 0.0)),
    "torso_lift_link": ("torso_lift_link_collision.STL", (0.0, 0.0, 0.0)),
    "shoulder_pan_link": ("shoulder_pan_link_collision.STL", (0.0, 0.0, 0.0)),
    "shoulder_lift_link": ("shoulder_lift_link_collision.STL", (0.0, 0.0, 0.0)),
    "upperarm_roll_link": ("upperarm_roll_link_collision.STL", (0.0, 0.0, 0.0)),
    "elbow_flex_link": ("elbow_flex_link_collision.STL", (0.0, 0.0, 0.0)),
    "forearm_roll_link": ("forearm_roll_link_collision.STL", (0.0, 0.0, 0.0)),
    "wrist_flex_link": ("wrist_flex_link_collision.STL", (0.0, 0.0, 0.0)),
    "wrist_roll_link": ("wrist_roll_link_collision.STL", (0.0, 0.0, 0.0)),
    "gripper_link": ("gripper_link.STL", (0.0, 0.0, 0.0)),
    "r_gripper_finger_link": ("r_gripper_finger_link.STL", (0.0, 0.101425, 0.0)),
    "l_gripper_finger_link": ("l_gripper_finger_link.STL", (0.0, -0.101425, 0.0)),
    "head_pan_link": ("head_pan_link_collision.STL", (0.0, 0.0, 0.0)),
    "head_tilt_link": ("head_tilt_link_collision.STL", (0.0, 0.0, 0.0)),
}



@dataclass(frozen=True)
class Part:
    """A convex-ish piece of a link's mesh (the points inside the box lo..hi), fitted on its own.

    ``slack`` lets spheres stick out further through some faces, as a multiple of the protrusion
    allowed elsewhere: e.g. through the back of the torso, which the torso shell covers and the
    arm cannot reach. Keys are face directions "+x", "-x", ..., "-z" in the link frame.
    """

    spheres: int
    lo: tuple[float, float, float] = (-np.inf, -np.inf, -np.inf)
    hi: tuple[float, float, float] = (np.inf, np.inf, np.inf)
    slack: dict[str, float] = field(default_factory=dict)


# More spheres where the arm works close by (gripper, forearm, torso front), few on the base.
PARTS: dict[str, list[Part]] = {
    "base_link": [Part(5, slack={"-z": 10.0, "+x": 2.0, "-x": 2.0, "+y": 2.0, "-y": 2.0})],
    "torso_fixed_link": [Part(3, slack={"-x": 4.0, "-z": 4.0})],
    "torso_lift_link": [  # the column, the shoulder mount in front of it, the head mount on top
        Part(18, hi=(0.047, np.inf, np.inf), slack={"-x": 6.0, "-z": 4.0, "+z": 2.0}),
        Part(5, lo=(0.047, -np.inf, -np.inf), hi=(np.inf, np.inf, 0.45)),
        Part(2, lo=(0.047, -np.inf, 0.45)),
    ],
    "shoulder_pan_link": [Part(3)],
    "shoulder_lift_link": [Part(3)],
    "upperarm_roll_link": [Part(3)],
    "elbow_flex_link": [Part(3)],
    "forearm_roll_link": [Part(3)],
    "wrist_flex_link": [Part(3)],
    "wrist_roll_link": [Part(1)],
    "gripper_link": [Part(4)],
    "r_gripper_finger_link": [Part(2)],
    "l_gripper_finger_link": [Part(2)],
    "head_pan_link": [Part(5, slack={"-z": 2.0})],
    "head_tilt_link": [Part(2)],
}

SEED = 20240611
SURFACE_SAMPLES = 2000
RESTARTS = 6


def mesh_dir() -> Path:
    spec = importlib.util.find_spec("rtbdata")
    if spec is None or not spec.submodule_search_locations:
        raise SystemExit("the Fetch meshes come from the rtb-data wheel: pip install 'blind[meshes]'")
    return Path(spec.submodule_search_locations[0]) / "xacro" / "fetch_description" / "meshes"


def read_stl(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V,3) and triangles (F,3) of a binary STL file, duplicates merged."""
    raw = path.read_bytes()
    n = int(np.frombuffer(raw, np.uint32, 1, 80)[0])
    if len(raw) != 84 + 50 * n:
        raise ValueError(f"{path}: not a binary STL file")
    record = np.dtype([("normal", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    corners = np.frombuffer(raw, record, n, 84)["v"].reshape(-1, 3).astype(float)
    vertices, index = np.unique(corners, axis=0, return_inverse=True)
    return vertices, index.reshape(-1, 3)


def link_mesh(link: str, meshes: Path | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The link's collision mesh in the link frame."""
    name, origin = MESHES[link]
    vertices, triangles = read_stl((meshes or mesh_dir()) / name)
    return vertices + np.asarray(origin), triangles


def surface_samples(vertices, triangles, n, rng) -> np.ndarray:
    """n points uniform on the mesh surface (area-weighted triangle, uniform barycentric)."""
    a, b, c = (vertices[triangles[:, i]] for i in range(3))
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    t = rng.choice(len(triangles), n, p=area / area.sum())
    u, v = rng.random((2, n))
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    return a[t] + u[:, None] * (b[t] - a[t]) + v[:, None] * (c[t] - a[t])


def min_enclosing_sphere(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Smallest sphere holding all points, as the QP  min |c|² + s  s.t.  2pᵀc + s ≥ |p|².

    (s = r² − |c|²; the constraint is |p − c|² ≤ r².) Only convex-hull vertices can be active.
    """
    origin = points.mean(axis=0)
    x = points - origin
    if len(x) < 2:
        return points[0].copy(), 0.0
    if len(x) > 4:
        try:
            x = x[ConvexHull(x).vertices]
        except Exception:  # flat or degenerate cluster: keep all points
            pass
    sol = solve_qp(
        sp.csc_matrix(np.diag([2.0, 2.0, 2.0, 0.0])), np.array([0.0, 0.0, 0.0, 1.0]),
        sp.csc_matrix(-np.hstack([2 * x, np.ones((len(x), 1))])), -(x**2).sum(axis=1),
        solver="piqp", eps_abs=1e-10, eps_rel=1e-10,
    )
    center = sol[:3] if sol is not None else np.zeros(3)
    return center + origin, float(np.sqrt(((x - center) ** 2).sum(axis=1).max()))


def _kmeans(points, k, rng, iterations=50) -> np.ndarray:
    """Cluster labels 0 .. m-1 (k-means++ seeding, then Lloyd)."""
    centers = [points[rng.integers(len(points))]]
    for _ in range(k - 1):
        d2 = ((points[:, None] - np.array(centers)[None]) ** 2).sum(-1).min(axis=1)
        centers.append(points[rng.choice(len(points), p=d2 / d2.sum())])
    centers = np.array(centers)
    for _ in range(iterations):
        label = ((points[:, None] - centers[None]) ** 2).sum(-1).argmin(axis=1)
        new = np.array([points[label == j].mean(0) if (label == j).any() else centers[j] for j in range(k)])
        if np.allclose(new, centers):
            break
        centers = new
    return np.unique(label, return_inverse=True)[1]


def face_slack(facets: np.ndarray, slack: dict[str, float]) -> np.ndarray:
    """Per hull facet, the protrusion it allows relative to 1: Σᵢ nᵢ² · slack(sign nᵢ, axis i)."""
    out = np.zeros(len(facets))
    for i, axis in enumerate("xyz"):
        n = facets[:, i]
        out += n**2 * np.where(n > 0, slack.get("+" + axis, 1.0), slack.get("-" + axis, 1.0))
    return out


def deep_sphere(points, facets, weight, eps=0.02) -> tuple[np.ndarray, float, float]:
    """The sphere holding ``points`` that sticks out least through the part's hull facets:

        min t + eps·r   s.t.  |p − c| ≤ r  for every point,  (n_f·c + d_f + r) / w_f ≤ t  for every facet

    (a second-order cone program, solved with SLSQP from the minimal enclosing sphere). A large
    sphere whose centre lies deep inside sticks out less than a small one near the surface.
    Returns centre, radius and t, the weighted protrusion.
    """
    c0, r0 = min_enclosing_sphere(points)
    x = points
    if len(x) > 4:
        try:
            x = x[ConvexHull(x).vertices]
        except Exception:  # flat cluster
            pass
    n, d, iw = facets[:, :3] / weight[:, None], facets[:, 3] / weight, 1.0 / weight
    t0 = (n @ c0 + d + r0 * iw).max()

    def constraints(z):
        return np.concatenate([z[3] - np.linalg.norm(x - z[:3], axis=1), z[4] - n @ z[:3] - d - z[3] * iw])

    def jacobian(z):
        diff = x - z[:3]
        unit = diff / (np.linalg.norm(diff, axis=1, keepdims=True) + 1e-12)
        return np.vstack([np.hstack([unit, np.ones((len(x), 1)), np.zeros((len(x), 1))]),
                          np.hstack([-n, -iw[:, None], np.ones((len(n), 1))])])

    res = minimize(lambda z: z[4] + eps * z[3], np.r_[c0, r0, t0], jac=lambda z: np.r_[0.0, 0.0, 0.0, eps, 1.0],
                   constraints=[{"type": "ineq", "fun": constraints, "jac": jacobian}], method="SLSQP",
                   options={"maxiter": 300, "ftol": 1e-9})
    c = res.x[:3]
    r = float(np.linalg.norm(points - c, axis=1).max())  # exact cover whatever the solver left
    return c, r, float((n @ c + d + r * iw).max())


def fit_part(points, part: Part, rng, restarts=RESTARTS) -> tuple[np.ndarray, np.ndarray, float]:
    """``part.spheres`` spheres holding all points, each sticking out as little as it can.

    Points are split by k-means; each cluster gets its :func:`deep_sphere`. Of several restarts
    the one with the smallest worst-plus-mean protrusion wins. Centres are rounded for the URDF
    and each radius grown so its points stay inside.
    """
    facets = ConvexHull(points).equations
    weight = face_slack(facets, part.slack)
    best, best_score = None, np.inf
    for _ in range(restarts):
        label = _kmeans(points, part.spheres, rng)
        fits = [deep_sphere(points[label == j], facets, weight) for j in range(label.max() + 1)]
        t = np.array([f[2] for f in fits])
        if t.max() + t.mean() < best_score:
            best, best_score = (label, np.array([f[0] for f in fits]), t), t.max() + t.mean()
    label, centers, t = best
    centers = np.round(centers, 4)
    radii = np.array([np.linalg.norm(points[label == j] - centers[j], axis=1).max() for j in range(len(centers))])
    return centers, np.ceil(radii * 1e4) / 1e4, float(t.max())


def fit_link(link: str, meshes: Path) -> tuple[np.ndarray, np.ndarray, list[float]]:
    rng = np.random.default_rng([SEED, zlib.crc32(link.encode())])
    vertices, triangles = link_mesh(link, meshes)
    points = np.vstack([vertices, surface_samples(vertices, triangles, SURFACE_SAMPLES, rng)])
    centers, radii, worst = [], [], []
    for part in PARTS[link]:
        inside = ((points >= part.lo) & (points <= part.hi)).all(axis=1)
        c, r, t = fit_part(points[inside], part, rng)
        centers.append(c), radii.append(r), worst.append(t)
    return np.vstack(centers), np.concatenate(radii), worst


def fit_all(meshes: Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    out = {}
    for link in PARTS:
        t0 = time.perf_counter()
        centers, radii, worst = fit_link(link, meshes)
        out[link] = (centers, radii)
        print(f"{link:24s} {len(radii):2d} spheres  r {radii.min():.3f}-{radii.max():.3f}  "
              f"sticks out ≤ {', '.join(f'{100 * t:.1f}' for t in worst)} cm (weighted, per part)  "
              f"{time.perf_counter() - t0:.1f} s")
    return out


def write_urdf(spheres: dict, path: Path = URDF) -> None:
    """Replace the body of each fitted ``<link>`` by its spheres, one line each."""
    text = path.read_text()
    for link, (centers, radii) in spheres.items():
        lines = "".join(
            f'\n    <collision name="{link}_{i}"><origin xyz="{c[0]:.4f} {c[1]:.4f} {c[2]:.4f}"/>'
            f'<geometry><sphere radius="{r:.4f}"/></geometry></collision>'
            for i, (c, r) in enumerate(zip(centers, radii)))
        pattern = re.compile(rf'(<link name="{link}">).*?(\n\s*</link>)', re.S)
        text, found = pattern.subn(lambda m, lines=lines: m.group(1) + lines + m.group(2), text)
        if found != 1:
            raise SystemExit(f"{path}: expected one <link name=\"{link}\"> ... </link>")
    path.write_text(text)


def classify_pairs(meshes: Path, samples: int) -> list[tuple[str, str, str]]:
    """Link pairs to skip, MoveIt style: adjacent, or never / always in collision with the real meshes."""
    import coal
    import pinocchio as pin

    model = pin.buildModelFromUrdf(str(URDF))
    data = model.createData()
    root = ET.parse(URDF).getroot()
    adjacent = {frozenset((j.find("parent").get("link"), j.find("child").get("link"))) for j in root.iter("joint")}
    geom = pin.GeometryModel()
    for link in MESHES:
        vertices, triangles = link_mesh(link, meshes)
        bvh = coal.BVHModelOBBRSS()
        bvh.beginModel(len(triangles), len(vertices))
        bvh.addVertices(np.ascontiguousarray(vertices))
        bvh.addTriangles(np.ascontiguousarray(triangles, dtype=np.int64))
        bvh.endModel()
        frame = model.getFrameId(link)
        geom.addGeometryObject(pin.GeometryObject(link, model.frames[frame].parentJoint, frame,
                                                  model.frames[frame].placement, bvh))
    names = list(MESHES)
    pairs = [(a, b) for a in range(len(names)) for b in range(a + 1, len(names))
             if frozenset((names[a], names[b])) not in adjacent]
    for a, b in pairs:
        geom.addCollisionPair(pin.CollisionPair(a, b))
    gdata = pin.GeometryData(geom)
    hits = np.zeros(len(pairs), dtype=int)
    rng = np.random.default_rng(SEED)
    for _ in range(samples):
        q = _random_q(model, rng)
        pin.computeCollisions(model, data, geom, gdata, q, False)
        hits += [gdata.collisionResults[k].isCollision() for k in range(len(pairs))]
    out = [(names[a], names[b], "Adjacent") for a in range(len(names)) for b in range(a + 1, len(names))
           if frozenset((names[a], names[b])) in adjacent]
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
            q[j.idx_q:j.idx_q + 2] = np.cos(a), np.sin(a)
        else:
            q[j.idx_q] = rng.uniform(lo, hi)
    return q


def write_srdf(pairs, samples: int, path: Path = SRDF) -> None:
    lines = ['<?xml version="1.0"?>',
             "<!-- Written by tools/fit_fetch_spheres.py: link pairs the self-collision check skips,",
             f"     from {samples} random configurations checked with the real Fetch meshes. -->",
             '<robot name="fetch">']
    lines += [f'  <disable_collisions link1="{a}" link2="{b}" reason="{why}"/>' for a, b, why in pairs]
    path.write_text("\n".join(lines + ["</robot>", ""]))


def report(urdf: Path) -> None:
    """How the spheres behave as a robot: clearance at the tuck pose, self-collisions at random."""
    from blind_cli.robot import FETCH_TUCK, Robot, fetch_description

    robot = Robot(fetch_description(urdf=urdf))
    d = robot.self_distances(FETCH_TUCK)[0]
    worst = ", ".join(f"{robot.sphere_links[robot.self_pairs[k, 0]]}/{robot.sphere_links[robot.self_pairs[k, 1]]} "
                      f"{100 * d[k]:.1f}" for k in np.argsort(d)[:3])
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
    args = parser.parse_args()
    meshes = mesh_dir()
    if not args.skip_pairs:
        pairs = classify_pairs(meshes, args.samples)
        print(f"{len(pairs)} disabled link pairs")
        if args.write:
            write_srdf(pairs, args.samples)
    if not args.skip_fit:
        spheres = fit_all(meshes)
        target = URDF if args.write else Path(tempfile.mkdtemp()) / URDF.name
        if not args.write:
            shutil.copy(URDF, target)
        write_urdf(spheres, target)
        report(target)


if __name__ == "__main__":
    main()
