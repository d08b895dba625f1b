"""The roadmap file (``.npz``, :data:`FORMAT` version :data:`VERSION`): arrays ``positions (V,3)``,
``quaternions (V,4)`` (xyzw), ``t (V,)``, ``demo (V,)``, ``index (V,)``, ``configurations (V,d)``,
``edges (E,2)`` and ``header``: UTF-8 JSON bytes (uint8) holding ``format``, ``version``,
``joint_names``, ``metadata`` (any JSON) and ``arrays`` (name → shape, dtype). No pickles.

The same roadmap is the same bytes: the zip members carry a fixed time stamp (``np.savez`` would
stamp the time of writing), so two builds can be compared file to file.
"""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path

import numpy as np

from blind_cli.errors import RoadmapError

FORMAT = "blind-roadmap"
VERSION = 1
ARRAYS = {  # name -> (dtype kind, number of dimensions)
    "positions": (np.float64, 2),
    "quaternions": (np.float64, 2),
    "t": (np.float64, 1),
    "demo": (np.int64, 1),
    "index": (np.int64, 1),
    "configurations": (np.float64, 2),
    "edges": (np.int64, 2),
}


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}".rstrip(": ")


def write(path: str | Path, arrays: dict[str, np.ndarray], joint_names, metadata: dict) -> Path:
    """Write a roadmap's :data:`ARRAYS`, joint names and metadata to ``path``; atomic replace."""
    path = Path(path)
    header = {
        "format": FORMAT,
        "version": VERSION,
        "joint_names": list(joint_names),
        "metadata": metadata,
        "arrays": {name: {"shape": list(a.shape), "dtype": str(a.dtype)} for name, a in arrays.items()},
    }
    try:
        text = json.dumps(header)
    except (TypeError, ValueError) as exc:
        raise RoadmapError(f"{path}: roadmap metadata is not JSON ({_first_line(exc)})") from None
    tmp = path.with_name(path.name + ".part")
    try:
        members = {"header": np.frombuffer(text.encode("utf-8"), dtype=np.uint8), **arrays}
        with open(tmp, "wb") as f, zipfile.ZipFile(f, "w", zipfile.ZIP_STORED) as z:  # what np.savez writes
            for name, a in members.items():
                with z.open(
                    zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0)), "w", force_zip64=True
                ) as out:
                    np.lib.format.write_array(out, np.asanyarray(a), allow_pickle=False)
        os.replace(tmp, path)
    except OSError as exc:
        raise RoadmapError(f"{path}: cannot write roadmap ({_first_line(exc)})") from None
    return path


def read(path: str | Path) -> tuple[dict[str, np.ndarray], list, dict]:
    """The arrays, joint names and metadata of a file written by :func:`write`; any other file
    raises :class:`RoadmapError` naming it and what is wrong."""
    path = Path(path)
    if not path.is_file():
        raise RoadmapError(
            f"{path}: {'is a directory' if path.is_dir() else 'file not found'}, expected a roadmap .npz"
        )
    try:
        z = np.load(path, allow_pickle=False)
        if not hasattr(z, "files"):
            raise RoadmapError(f"{path}: not a roadmap (a single .npy array, expected a {FORMAT} .npz)")
        with z:
            if "header" not in z.files:
                raise RoadmapError(f"{path}: not a roadmap (no 'header' entry; expected a {FORMAT} .npz)")
            header = json.loads(z["header"].tobytes().decode("utf-8"))
            if not isinstance(header, dict) or header.get("format") != FORMAT:
                got = header.get("format") if isinstance(header, dict) else type(header).__name__
                raise RoadmapError(f"{path}: not a roadmap (format {got!r}, expected {FORMAT!r})")
            if header.get("version") != VERSION:
                raise RoadmapError(
                    f"{path}: roadmap format version {header.get('version')!r}, this blind reads version {VERSION}; rebuild it"
                )
            arrays = {}
            for name, (dtype, ndim) in ARRAYS.items():
                if name not in z.files:
                    raise RoadmapError(f"{path}: roadmap is missing the {name!r} array")
                a = z[name]
                declared = header.get("arrays", {}).get(name, {})
                if a.dtype != dtype or a.ndim != ndim or list(a.shape) != declared.get("shape"):
                    raise RoadmapError(
                        f"{path}: array {name!r} is {a.dtype}{list(a.shape)}, header says "
                        f"{declared.get('dtype')}{declared.get('shape')} (expected {np.dtype(dtype)}, {ndim}-D)"
                    )
                arrays[name] = a
    except RoadmapError:
        raise
    except Exception as exc:  # a truncated or corrupt archive fails in many library-specific ways
        raise RoadmapError(f"{path}: corrupt or truncated roadmap file ({_first_line(exc)})") from None
    joint_names, metadata = header.get("joint_names", []), header.get("metadata", {})
    if not isinstance(joint_names, list) or not isinstance(metadata, dict):
        raise RoadmapError(f"{path}: header joint_names must be a list and metadata a mapping")
    return arrays, joint_names, metadata
