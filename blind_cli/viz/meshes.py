"""The robot's own meshes for the 3-D view, when an installed package has them (never the repository).

The planner and the critics reason about collision spheres; a person recognises a robot by its
shape. When the meshes extra is installed (``pip install 'blind[meshes]'``: the ``rtb-data`` wheel
holds Fetch's meshes, CC BY-NC-SA, so they are read from the wheel at view time and never
committed) or ``example-robot-data`` (Panda), the view draws each link's collision mesh instead of
its spheres, thinned by vertex clustering to a few hundred triangles a link so a canvas can sort
and fill them every frame. Without them :func:`robot_meshes` returns None and the spheres stay.
"""

from __future__ import annotations

import importlib.util
import xml.etree.ElementTree as ET
from functools import lru_cache
from importlib.metadata import PackageNotFoundError, distribution
from pathlib import Path

import numpy as np


def _rpy(r: float, p: float, y: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def collision_meshes(urdf: Path, packages: dict[str, Path]) -> dict[str, tuple[Path, np.ndarray]]:
    """link → (mesh file, its origin in the link frame (4,4)) from a URDF's ``<collision>`` meshes;
    ``packages`` resolves ``package://name/...``."""
    out: dict[str, tuple[Path, np.ndarray]] = {}
    for link in ET.parse(urdf).getroot().iter("link"):
        col = link.find("collision")
        if col is None or (mesh := col.find("geometry/mesh")) is None:
            continue
        name = mesh.get("filename", "")
        if name.startswith("package://"):
            package, _, rest = name[len("package://") :].partition("/")
            if package not in packages:
                continue
            path = packages[package] / rest
        else:
            path = urdf.parent / name
        origin = col.find("origin")
        pose = np.eye(4)
        if origin is not None:
            pose[:3, :3] = _rpy(*(float(v) for v in origin.get("rpy", "0 0 0").split()))
            pose[:3, 3] = [float(v) for v in origin.get("xyz", "0 0 0").split()]
        if path.exists() and (link_name := link.get("name")) is not None:
            out[link_name] = (path, pose)
    return out


def read_stl(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (n,3) and triangles (m,3) of a binary STL, equal vertices merged."""
    data = Path(path).read_bytes()
    count = int(np.frombuffer(data, "<u4", 1, 80)[0])
    if len(data) != 84 + 50 * count:
        raise ValueError(f"{path}: not a binary STL")
    records = np.frombuffer(data, np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]), count, 84)
    corners = records["v"].reshape(-1, 3).astype(float)
    vertices, index = np.unique(np.round(corners, 6), axis=0, return_inverse=True)
    return vertices, index.reshape(-1, 3)


def thin(vertices: np.ndarray, faces: np.ndarray, target: int) -> tuple[np.ndarray, np.ndarray]:
    """Vertex clustering: vertices snapped to a grid, coarser until at most ``target`` triangles
    remain (those whose corners fall in three different cells)."""
    extent = float(np.ptp(vertices, axis=0).max()) or 1.0
    cell = extent / 64
    while True:
        key = np.floor((vertices - vertices.min(axis=0)) / cell).astype(np.int64)
        cells, which = np.unique(key, axis=0, return_inverse=True)
        which = which.reshape(-1)
        tri = which[faces]
        keep = (tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 0] != tri[:, 2])
        tri = np.unique(np.sort(tri[keep], axis=1), axis=0) if keep.any() else tri[:0]
        if len(tri) <= target or cell > extent:
            centres = np.zeros((len(cells), 3))
            np.add.at(centres, which, vertices)
            centres /= np.bincount(which, minlength=len(cells))[:, None]
            used, tri = np.unique(tri, return_inverse=True)
            return centres[used], tri.reshape(-1, 3)
        cell *= 1.25


def _mesh_sources(robot_name: str) -> dict[str, tuple[Path, np.ndarray]]:
    if robot_name == "fetch":
        spec = importlib.util.find_spec("rtbdata")
        if spec is None or not spec.submodule_search_locations:
            return {}
        root = Path(spec.submodule_search_locations[0]) / "xacro" / "fetch_description"
        packages = {"fetch_description": root}
        return {
            **collision_meshes(root / "robots" / "fetch.urdf", packages),
            **collision_meshes(root / "robots" / "fetch_camera.urdf", packages),
        }
    if robot_name == "panda":
        try:
            share = Path(str(distribution("example-robot-data").locate_file("cmeel.prefix/share/example-robot-data")))
        except PackageNotFoundError:
            return {}
        urdf = share / "robots" / "panda_description" / "urdf" / "panda.urdf"
        return collision_meshes(urdf, {"example-robot-data": share}) if urdf.exists() else {}
    return {}


@lru_cache(maxsize=4)
def _meshes(robot_name: str, links: tuple[str, ...], target: int):
    sources = _mesh_sources(robot_name)
    out = []
    for link in links:
        if link not in sources:  # e.g. Panda's fingers (boxes in its URDF): their spheres are drawn
            continue
        path, origin = sources[link]
        try:
            vertices, faces = thin(*read_stl(path), target)
        except (OSError, ValueError):
            continue
        out.append((link, vertices @ origin[:3, :3].T + origin[:3, 3], faces))
    return out or None


def robot_meshes(robot, target: int = 300) -> list[tuple[str, np.ndarray, np.ndarray]] | None:
    """[(link, vertices in the link frame (n,3), triangles (m,3))] for the links that carry collision
    spheres and have a mesh in an installed package (the others keep their spheres), or None."""
    links = tuple(dict.fromkeys(robot.sphere_links))
    return _meshes(robot.name, links, target)
