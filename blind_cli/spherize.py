"""Spheres that enclose a robot's collision meshes: what ``blind spherize URDF -o OUT.urdf`` does.

blind's planners model a robot as spheres (robot.py). A URDF whose links carry mesh collision
geometry becomes such a robot here (VAMP and cuRobo model robots with spheres too):

1. every mesh of a link is loaded (trimesh: STL, OBJ, DAE, ... with its ``scale`` and
   ``<origin>``); its vertices plus area-weighted surface samples are the points to hold;
2. candidate centres are points of the mesh's medial axis (shrinking balls) and a grid inside
   it, each with its depth (distance to the surface);
   a sphere of radius depth + τ sticks out of the link by at most τ, convex link or not;
3. a greedy set cover picks the spheres that hold every point (:func:`greedy_cover`), the fewest
   it finds for τ = ``tolerance``; if that is more than ``max_spheres``, τ grows (bisection)
   until it is not;
4. the link's mesh ``<collision>`` elements are replaced by one ``<sphere>`` each.

Every vertex and sample ends up inside a sphere, so the spheres enclose the mesh (up to the
surface between samples). :func:`coverage` measures any sphere model against the real meshes
the same way: the share of mesh vertices enclosed, and how far each sphere reaches out of its
body's meshes.
"""

from __future__ import annotations

import copy
import xml.etree.ElementTree as ET
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from blind_cli.description import parse_xml, resolve_uri
from blind_cli.errors import BlindError


@dataclass(frozen=True)
class Options:
    """How tight and how many: the knobs of ``blind spherize``."""

    max_spheres: int = 16  # per link
    tolerance: float = 0.01  # m: how far a sphere may stick out of its link
    samples: int = 2000  # surface samples per link, besides the mesh vertices
    medial: int = 1500  # candidate centres on the medial axis (shrinking balls from surface samples)
    grid: int = 20  # and a grid inside the link of about this many steps along its longest side
    cover: float = 1.0  # share of the points (vertices and samples) the spheres must hold
    seed: int = 0


@dataclass(frozen=True)
class LinkSpheres:
    """The fitted spheres of one link (link frame) and the tolerance they keep (m)."""

    centers: np.ndarray  # (k, 3)
    radii: np.ndarray  # (k,)
    tolerance: float


# --- meshes ---------------------------------------------------------------------------------------


def _origin(element: ET.Element | None) -> np.ndarray:
    """The 4x4 transform of a URDF ``<origin xyz rpy>`` (R = Rz Ry Rx)."""
    pose = np.eye(4)
    if element is None:
        return pose
    r, p, y = (float(v) for v in element.get("rpy", "0 0 0").split())
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    pose[:3, :3] = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    pose[:3, 3] = [float(v) for v in element.get("xyz", "0 0 0").split()]
    return pose


def load_mesh(path: Path, where: str):
    """One mesh file as a ``trimesh.Trimesh`` (a scene's parts merged), every failure one line."""
    import trimesh

    if not path.is_file():
        raise BlindError(f"{where}: mesh file not found: {path}")
    try:
        mesh = trimesh.load(str(path), force="mesh", process=True)
    except Exception as exc:  # trimesh raises many kinds for a file it cannot read
        raise BlindError(
            f"{where}: cannot read mesh {path}: {str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__}"
        ) from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise BlindError(f"{where}: mesh {path} holds no triangles")
    return mesh


def link_meshes(urdf: Path, package_dirs=()) -> dict[str, list]:
    """link -> its collision meshes (trimesh, in the link frame: scale and ``<origin>`` applied)."""
    root = parse_xml(urdf, "URDF")
    if root.tag != "robot":
        raise BlindError(f"URDF {urdf}: the root element is <{root.tag}>, not <robot>")
    out: dict[str, list] = {}
    for link in root.findall("link"):
        name = link.get("name") or ""
        for i, collision in enumerate(link.findall("collision")):
            mesh = collision.find("geometry/mesh")
            if mesh is None:
                continue
            where = f"URDF {urdf}: link {name!r} collision {i}"
            filename = mesh.get("filename")
            if not filename:
                raise BlindError(f"{where}: <mesh> has no filename")
            m = load_mesh(resolve_uri(filename, urdf.parent, package_dirs), where)
            scale = np.ones(3) * [float(v) for v in mesh.get("scale", "1 1 1").split()]
            m.apply_scale(scale) if np.allclose(scale, scale[0]) else m.apply_transform(np.diag([*scale, 1.0]))
            m.apply_transform(_origin(collision.find("origin")))
            out.setdefault(name, []).append(m)
    return out


def surface_samples(vertices, triangles, n, rng, triangles_too: bool = False):
    """n points uniform on the mesh surface (area-weighted triangle, uniform barycentric);
    with ``triangles_too`` also the triangle of each."""
    a, b, c = (vertices[triangles[:, i]] for i in range(3))
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    t = rng.choice(len(triangles), n, p=area / area.sum())
    u, v = rng.random((2, n))
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    points = a[t] + u[:, None] * (b[t] - a[t]) + v[:, None] * (c[t] - a[t])
    return (points, t) if triangles_too else points


def cover_points(meshes: list, samples: int, rng) -> np.ndarray:
    """The points a link's spheres must hold: every vertex and ``samples`` surface samples."""
    vertices = [np.asarray(m.vertices, dtype=float) for m in meshes]
    faces = [np.asarray(m.faces) + sum(len(v) for v in vertices[:i]) for i, m in enumerate(meshes)]
    V, F = np.vstack(vertices), np.vstack(faces)
    return np.vstack([V, surface_samples(V, F, samples, rng)]) if samples else V


# --- fitting --------------------------------------------------------------------------------------


def solid(mesh):
    """The mesh itself for inside tests, if it is closed up to a few stray edges (the ray test
    then still holds: fetch_ros's torso has 12 open edges of 1,500); else its convex hull."""
    if mesh.is_watertight:
        return mesh
    _, count = np.unique(mesh.edges_sorted, axis=0, return_counts=True)
    return mesh if (count != 2).mean() < 0.01 else mesh.convex_hull


def solid_contains(meshes: list, points: np.ndarray) -> np.ndarray:
    """Which points lie inside one of the meshes (trimesh's ray test on :func:`solid`)."""
    inside = np.zeros(len(points), dtype=bool)
    for m in meshes:
        inside |= solid(m).contains(points)
    return inside


def medial_points(meshes: list, count: int, rng, iterations: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """Candidate centres on the medial axis and their depths: the shrinking-ball algorithm (Ma,
    Bae, Choi, Ko & Kim 2012). At a surface point p with outward normal n the largest ball inside
    the solid touching p has its centre at p − ρn; starting from a large ρ, the surface point q
    nearest to the centre gives the ball through p and q tangent at p,
    ρ ← |p − q|² / (2 (p − q)·n), until q is p itself."""
    import trimesh

    surface: trimesh.Trimesh = trimesh.util.concatenate(meshes)  # type: ignore[assignment]
    V, F = np.asarray(surface.vertices), np.asarray(surface.faces)
    p, tri = surface_samples(V, F, count, rng, triangles_too=True)
    n = np.asarray(surface.face_normals)[tri]
    rho = np.full(len(p), float(np.ptp(V, axis=0).max()))
    active = np.ones(len(p), dtype=bool)
    for _ in range(iterations):
        if not active.any():
            break
        c = p[active] - rho[active, None] * n[active]
        q, d, _ = trimesh.proximity.closest_point(surface, c)
        done = d >= rho[active] * (1 - 1e-3)
        pq = p[active] - q
        along = (pq * n[active]).sum(axis=1)
        new = np.where(along > 1e-9, (pq**2).sum(axis=1) / (2 * np.maximum(along, 1e-9)), 0.0)
        idx = np.flatnonzero(active)
        rho[idx[~done]] = np.minimum(rho[idx[~done]], new[~done])
        active[idx[done]] = False
    keep = rho > 1e-4
    return p[keep] - rho[keep, None] * n[keep], rho[keep]


def interior_points(meshes: list, grid: int) -> np.ndarray:
    """Candidate sphere centres: a grid inside the meshes, fine enough for their thinnest side."""
    lo = np.min([m.bounds[0] for m in meshes], axis=0)
    hi = np.max([m.bounds[1] for m in meshes], axis=0)
    extent = hi - lo
    step = max(float(extent.min()) / 6, float(extent.max()) / grid, 1e-4)
    axes = [np.arange(a + step / 2, b, step) if b - a > step else np.array([(a + b) / 2]) for a, b in zip(lo, hi)]
    points = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return points[solid_contains(meshes, points)]


def greedy_cover(
    distance: np.ndarray, depth: np.ndarray, tolerance: float, cover: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """Spheres centred at candidates c with radius depth(c) + tolerance that hold every point.

    ``distance`` (C, P): candidate to point; ``depth`` (C,): candidate to the mesh surface. A ball
    of radius depth(c) lies inside the solid, so the sphere of radius depth(c) + τ reaches at most
    τ out of it, whatever the shape (convex or not). Greedy set cover: the sphere holding most of
    the points not yet held, until all are (or the share ``cover``: the last points, on sharp
    edges, cost the most spheres); then each held point belongs to the sphere it is deepest
    in, and each sphere shrinks to its farthest point. Returns (candidate index, radius) per sphere.
    """
    holds = distance <= (depth + tolerance)[:, None]
    free = np.ones(distance.shape[1], dtype=bool)
    picked: list[int] = []
    allowed = int(np.floor((1.0 - cover) * len(free)))
    while free.sum() > allowed:
        gain = holds[:, free].sum(axis=1)
        best = int(gain.argmax())
        if gain[best] == 0:
            raise ValueError("a point no candidate holds")
        picked.append(best)
        free &= ~holds[best]
    chosen = np.array(picked)
    slack = distance[chosen] - (depth[chosen] + tolerance)[:, None]  # < 0 inside
    slack[~holds[chosen]] = np.inf
    owner = np.where(np.isfinite(slack).any(axis=0), slack.argmin(axis=0), -1)
    keep = np.unique(owner[owner >= 0])
    radii = np.array([distance[chosen[k], owner == k].max() for k in keep])
    return chosen[keep], radii


def fit_link(name: str, meshes: list, options: Options) -> LinkSpheres:
    """A link's spheres: the fewest :func:`greedy_cover` finds within ``options.tolerance``; if
    that takes more than ``max_spheres``, the smallest tolerance that needs no more (bisection).
    Reproducible per link name. Centres rounded to 0.1 mm, radii grown to still hold every point."""
    import trimesh

    rng = np.random.default_rng([options.seed, zlib.crc32(name.encode())])
    points = cover_points(meshes, options.samples, rng)
    centers, depth = medial_points(meshes, options.medial, rng)
    grid = interior_points(meshes, options.grid)
    if len(grid):
        _, grid_depth, _ = trimesh.proximity.closest_point(trimesh.util.concatenate(meshes), grid)
        centers, depth = np.vstack([centers, grid]), np.concatenate([depth, grid_depth])
    centers = np.vstack([centers, points])  # a surface point holds itself with depth 0: always a cover
    depth = np.concatenate([depth, np.zeros(len(points))])
    distance = np.sqrt(((centers[:, None, :] - points[None, :, :]) ** 2).sum(-1)).astype(np.float32)

    def fit(tolerance):
        return greedy_cover(distance, depth.astype(np.float32), tolerance, options.cover)

    tolerance = options.tolerance
    index, radii = fit(tolerance)
    if len(index) > options.max_spheres:
        lo, hi = tolerance, float(np.ptp(points, axis=0).max())
        for _ in range(30):
            mid = (lo + hi) / 2
            if len(fit(mid)[0]) > options.max_spheres:
                lo = mid
            else:
                hi = mid
            if hi - lo < 1e-4:
                break
        tolerance = hi
        index, radii = fit(tolerance)
    c = np.round(centers[index], 4)
    r = np.sqrt(((points[None] - c[:, None]) ** 2).sum(-1))  # grow to hold every held point after rounding
    owner = np.where((r <= radii[:, None] + 2e-4).any(axis=0), (r - radii[:, None]).argmin(axis=0), -1)
    radii = np.array([max(radii[k], r[k, owner == k].max(initial=0.0)) for k in range(len(c))])
    return LinkSpheres(c, np.ceil(radii * 1e4) / 1e4, tolerance)


def spherize(urdf: Path, options: Options = Options(), package_dirs=(), progress=None) -> dict[str, LinkSpheres]:
    """Spheres for every link of ``urdf`` with mesh collision geometry."""
    out = {}
    for name, meshes in link_meshes(urdf, package_dirs).items():
        out[name] = fit_link(name, meshes, options)
        if progress is not None:
            progress(name, out[name])
    return out


# --- the spherized URDF ---------------------------------------------------------------------------


def sphere_elements(link: str, spheres: LinkSpheres) -> list[ET.Element]:
    out = []
    for i, (c, r) in enumerate(zip(spheres.centers, spheres.radii)):
        col = ET.Element("collision", name=f"{link}_{i}")
        ET.SubElement(col, "origin", xyz=f"{c[0]:.4f} {c[1]:.4f} {c[2]:.4f}")
        ET.SubElement(ET.SubElement(col, "geometry"), "sphere", radius=f"{r:.4f}")
        out.append(col)
    return out


def spherized_urdf(urdf: Path, spheres: dict[str, LinkSpheres], note: str, package_dirs=()) -> str:
    """The URDF text with each fitted link's mesh ``<collision>`` elements replaced by its spheres.

    Everything else is kept; relative mesh paths of visuals become absolute (the output may be
    written elsewhere), ``package://`` ones stay.
    """
    root = copy.deepcopy(parse_xml(urdf, "URDF"))
    for link in root.findall("link"):
        name = link.get("name")
        for visual_mesh in link.findall("visual/geometry/mesh"):
            filename = visual_mesh.get("filename", "")
            if filename and "://" not in filename:
                visual_mesh.set("filename", str(resolve_uri(filename, urdf.parent.resolve(), package_dirs)))
        if name not in spheres:
            continue
        keep = [c for c in link.findall("collision") if c.find("geometry/mesh") is None]
        for c in link.findall("collision"):
            link.remove(c)
        for c in keep + sphere_elements(name, spheres[name]):
            link.append(c)
    root.insert(0, ET.Comment(f" {note} "))
    ET.indent(root, "  ")
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


# --- how well spheres fit -------------------------------------------------------------------------


def fibonacci_sphere(n: int) -> np.ndarray:
    """n nearly uniform unit vectors (a Fibonacci lattice)."""
    i = np.arange(n) + 0.5
    z = 1 - 2 * i / n
    phi = np.pi * (3 - np.sqrt(5)) * i
    rho = np.sqrt(1 - z**2)
    return np.stack([rho * np.cos(phi), rho * np.sin(phi), z], axis=1)


@dataclass(frozen=True)
class Coverage:
    """A sphere model against the meshes it stands for."""

    enclosed: float  # share of mesh vertices inside some sphere
    vertices: int
    protrusion: np.ndarray  # (S,) per sphere: how far its surface reaches out of the meshes (m, ≥ 0)

    def summary(self) -> dict[str, float]:
        p = self.protrusion
        return {
            "enclosed": float(self.enclosed),
            "vertices": int(self.vertices),
            "spheres": int(len(p)),
            "protrusion_median": float(np.median(p)) if len(p) else 0.0,
            "protrusion_p95": float(np.percentile(p, 95)) if len(p) else 0.0,
            "protrusion_max": float(p.max()) if len(p) else 0.0,
        }


def coverage(meshes: list, centers: np.ndarray, radii: np.ndarray, directions: int = 200) -> Coverage:
    """How ``spheres`` (one rigid body's, in its frame) fit ``meshes`` (the same body's, same frame).

    Enclosed: the share of mesh vertices inside at least one sphere. Protrusion of a sphere: the
    largest distance from a point of its surface (``directions`` samples) that lies outside every
    mesh to the nearest mesh surface — how far the sphere model claims space the robot does not
    occupy. Inside/outside by trimesh's ray test (watertight meshes; a mesh that is not is
    tested as :func:`solid` says).
    """
    import trimesh

    centers, radii = np.atleast_2d(centers), np.asarray(radii, dtype=float)
    V = np.vstack([m.vertices for m in meshes])
    inside = np.zeros(len(V), dtype=bool)
    for c, r in zip(centers, radii):
        inside |= np.einsum("ij,ij->i", V - c, V - c) <= (r + 1e-6) ** 2
    solids = [solid(m) for m in meshes]
    union = trimesh.util.concatenate(meshes)
    unit = fibonacci_sphere(directions)
    out = np.zeros(len(radii))
    for s, (c, r) in enumerate(zip(centers, radii)):
        p = c + r * unit
        outside = np.ones(len(p), dtype=bool)
        for m in solids:
            outside &= ~m.contains(p)
        if outside.any():
            _, d, _ = trimesh.proximity.closest_point(union, p[outside])
            out[s] = float(d.max())
    return Coverage(float(inside.mean()), len(V), out)


def link_coverage(meshes: dict[str, list], spheres: dict[str, LinkSpheres]) -> dict[str, Coverage]:
    return {name: coverage(meshes[name], s.centers, s.radii) for name, s in spheres.items()}
