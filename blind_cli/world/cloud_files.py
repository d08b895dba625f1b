"""Reading recorded sensor data: point clouds (.ply, .pcd, .npy), depth images (.npy, 16-bit .png), poses.

Small numpy readers of the formats' geometry only (x, y, z of each point), so no 3-D library
is needed for them: PLY (ascii, binary little/big endian; the ``vertex`` element's x, y, z
properties), PCD (ascii and binary; PCL's ``binary_compressed`` is refused with a hint), and
``.npy`` arrays of shape (N, 3) or more columns. Every way a file can be unusable — missing,
truncated, NaN or infinite points, the wrong shape — is one :class:`BlindError` line naming
the file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from blind_cli.errors import BlindError

POINT_SUFFIXES = (".ply", ".pcd", ".npy")
DEPTH_SUFFIXES = (".npy", ".png")

_PLY_TYPES = {
    "char": "i1",
    "int8": "i1",
    "uchar": "u1",
    "uint8": "u1",
    "short": "i2",
    "int16": "i2",
    "ushort": "u2",
    "uint16": "u2",
    "int": "i4",
    "int32": "i4",
    "uint": "u4",
    "uint32": "u4",
    "float": "f4",
    "float32": "f4",
    "double": "f8",
    "float64": "f8",
}


def read_points(path: str | Path) -> np.ndarray:
    """The (N, 3) float points of a .ply, .pcd or .npy file; NaN or infinite points are an error."""
    path = _data_file(path, POINT_SUFFIXES, "point cloud")
    try:
        reader = {".ply": _read_ply, ".pcd": _read_pcd, ".npy": _read_npy_points}[path.suffix.lower()]
        points = reader(path)
    except BlindError:
        raise
    except (OSError, ValueError, KeyError, IndexError, UnicodeDecodeError) as exc:
        raise BlindError(f"{path}: cannot read the point cloud: {exc}") from None
    return checked_points(points, str(path))


def _data_file(path, suffixes: tuple[str, ...], what: str) -> Path:
    path = Path(path)
    if path.suffix.lower() not in suffixes:
        raise BlindError(f"{path}: expected a {what} file ({', '.join(suffixes)})")
    if not path.is_file():
        raise BlindError(f"{path}: {what} file not found")
    return path


def checked_points(points, where: str) -> np.ndarray:
    """Points as (N, 3) floats, refusing NaN, infinite values and other shapes (one line)."""
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3:
        raise BlindError(f"{where}: expected points of shape (N, 3), got {points.shape}")
    bad = ~np.all(np.isfinite(points), axis=1)
    if bad.any():
        raise BlindError(
            f"{where}: {int(bad.sum())} of {len(points)} points are NaN or infinite "
            f"(the first at row {int(np.argmax(bad))}); remove invalid readings before loading"
        )
    return points


def checked_pose(pose, where: str) -> np.ndarray:
    """A (4,4) rigid transform: finite, last row (0, 0, 0, 1), a rotation (orthonormal, det +1)."""
    T = np.asarray(pose, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise BlindError(f"{where}: expected a finite 4x4 homogeneous transform, got shape {T.shape}")
    if not np.allclose(T[3], [0, 0, 0, 1]):
        raise BlindError(f"{where}: the last row of a homogeneous transform must be [0, 0, 0, 1], got {T[3].tolist()}")
    R = T[:3, :3]
    err = np.abs(R.T @ R - np.eye(3)).max()
    if err > 1e-6 or np.linalg.det(R) < 0:
        raise BlindError(
            f"{where}: the upper-left 3x3 block is not a rotation (|RᵀR − I| = {err:.3g}, det = {np.linalg.det(R):.3g})"
        )
    return T


def _read_npy_points(path: Path) -> np.ndarray:
    data = np.load(path, allow_pickle=False)
    if data.dtype.names:  # a structured array with x, y, z fields
        return np.stack([data[k] for k in ("x", "y", "z")], axis=-1).reshape(-1, 3)
    if data.ndim != 2 or data.shape[1] < 3:
        raise BlindError(f"{path}: expected an array of shape (N, 3) (x, y, z per row), got {data.shape}")
    return data[:, :3]


def _header_lines(f, end: bytes, limit: int = 200) -> list[str]:
    lines = []
    for _ in range(limit):
        line = f.readline()
        if not line:
            raise BlindError(f"{f.name}: the header ends before {end.decode()!r}")
        lines.append(line.decode("ascii", errors="replace").strip())
        if line.strip().upper().startswith(end):
            return lines
    raise BlindError(f"{f.name}: no {end.decode()!r} line in the first {limit} header lines")


def _read_ply(path: Path) -> np.ndarray:
    with path.open("rb") as f:
        if f.readline().strip() != b"ply":
            raise BlindError(f"{path}: not a PLY file (the first line is not 'ply')")
        header = _header_lines(f, b"END_HEADER")
        fmt = None
        elements: list[
            tuple[str, int, list[tuple[str, str | None]]]
        ] = []  # (name, count, [(prop, dtype or None: a list)])
        for line in header:
            words = line.split()
            if not words:
                continue
            if words[0] == "format":
                fmt = words[1]
            elif words[0] == "element":
                elements.append((words[1], int(words[2]), []))
            elif words[0] == "property" and elements:
                if words[1] == "list":
                    elements[-1][2].append((words[-1], None))
                elif words[1] not in _PLY_TYPES:
                    raise BlindError(
                        f"{path}: PLY property {words[-1]!r} has type {words[1]!r}; expected one of "
                        f"{', '.join(_PLY_TYPES)}"
                    )
                else:
                    elements[-1][2].append((words[2], _PLY_TYPES[words[1]]))
        if not elements or elements[0][0] != "vertex":
            raise BlindError(f"{path}: expected the 'vertex' element first in the PLY header")
        name, count, props = elements[0]
        names = [p for p, _ in props]
        if not {"x", "y", "z"} <= set(names) or any(t is None for _, t in props):
            raise BlindError(f"{path}: the PLY vertices need x, y, z properties (and no list properties)")
        if fmt == "ascii":
            data = np.loadtxt(f, max_rows=count, ndmin=2)
            if data.shape != (count, len(props)):
                raise BlindError(f"{path}: expected {count} vertices of {len(props)} values, read {data.shape}")
            return data[:, [names.index(k) for k in "xyz"]]
        order = {"binary_little_endian": "<", "binary_big_endian": ">"}.get(fmt or "")
        if order is None:
            raise BlindError(f"{path}: unknown PLY format {fmt!r}")
        dtype = np.dtype([(p, order + t) for p, t in props if t is not None])  # (none is: checked above)
        raw = f.read(dtype.itemsize * count)
        if len(raw) < dtype.itemsize * count:
            raise BlindError(f"{path}: truncated: {count} vertices announced, {len(raw) // dtype.itemsize} present")
        records = np.frombuffer(raw, dtype=dtype, count=count)  # structured: a field per property
        return np.stack([records[k].astype(float) for k in "xyz"], axis=1)


def _read_pcd(path: Path) -> np.ndarray:
    with path.open("rb") as f:
        header = _header_lines(f, b"DATA")
        fields: dict[str, list[str]] = {}
        for line in header:
            if line and not line.startswith("#"):
                key, *values = line.split()
                fields[key.upper()] = values
        names = fields.get("FIELDS", [])
        if not {"x", "y", "z"} <= set(names):
            raise BlindError(f"{path}: the PCD FIELDS need x, y and z, got {names}")
        missing = [key for key in ("SIZE", "TYPE", "POINTS", "DATA") if not fields.get(key)]
        if missing:
            raise BlindError(f"{path}: the PCD header has no {', '.join(missing)} line")
        if unknown := sorted(set(fields["TYPE"]) - set("FIU")):
            raise BlindError(f"{path}: PCD TYPE {', '.join(unknown)}; expected F, I or U")
        sizes = [int(s) for s in fields["SIZE"]]
        types = fields["TYPE"]
        counts = [int(c) for c in fields.get("COUNT", ["1"] * len(names))]
        n = int(fields["POINTS"][0])
        mode = fields["DATA"][0].lower()
        columns = [
            (name, {"F": "f", "I": "i", "U": "u"}[t] + str(s), c) for name, s, t, c in zip(names, sizes, types, counts)
        ]
        if mode == "ascii":
            data = np.loadtxt(f, max_rows=n, ndmin=2)
            offsets = np.cumsum([0] + counts)
            return data[:, [offsets[names.index(k)] for k in "xyz"]]
        if mode != "binary":
            raise BlindError(
                f"{path}: PCD DATA {mode} is not supported; save it as ascii or binary "
                "(pcl_convert_pcd_ascii_binary IN OUT 1)"
            )
        dtype = np.dtype([(name, "<" + t, (c,)) if c > 1 else (name, "<" + t) for name, t, c in columns])
        raw = f.read(dtype.itemsize * n)
        if len(raw) < dtype.itemsize * n:
            raise BlindError(f"{path}: truncated: {n} points announced, {len(raw) // dtype.itemsize} present")
        records = np.frombuffer(raw, dtype=dtype, count=n)  # structured: a field per column
        return np.stack([records[k].astype(float) for k in "xyz"], axis=1)


def read_depth(path: str | Path, scale: float) -> np.ndarray:
    """A depth image (H, W) in metres: a .npy array times ``scale``, or a 16-bit .png of
    ``scale``-metre units (0.001: millimetres, as ROS's 16UC1 images). 0, NaN and inf mean no reading."""
    path = _data_file(path, DEPTH_SUFFIXES, "depth image")
    try:
        if path.suffix.lower() == ".npy":
            depth = np.load(path, allow_pickle=False)
        else:
            from PIL import Image

            with Image.open(path) as image:
                depth = np.array(image)
    except (OSError, ValueError) as exc:
        raise BlindError(f"{path}: cannot read the depth image: {exc}") from None
    if depth.ndim != 2 or depth.dtype.kind not in "fiu":
        raise BlindError(f"{path}: expected a single-channel depth image (H, W), got shape {depth.shape} {depth.dtype}")
    return depth.astype(float) * scale
