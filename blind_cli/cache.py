"""Where blind keeps what it computes once: task-model roadmaps and numba's compiled kernels.

numba's own cache (``cache=True``, files in ``__pycache__`` next to the source) is invalidated by
the source file of the function it compiled and nothing else: a kernel in ``validity.py`` that
calls one from ``box_distance.py`` keeps its compiled copy of the callee after the callee's file
changes (numba's documentation says so under "Cache invalidation"). After an upgrade or a
``git pull`` that changes one kernel file, a caller's stale machine code can compute with the old
layout and crash the process (a segfault was seen exactly so). So the compiled kernels live in a
directory named by a hash of EVERY kernel source file and numba's version: any change to any of
them starts an empty cache, and several checkouts never share one.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

# The modules whose functions numba compiles with cache=True (tests/test_compiled_cache.py checks
# the list against the package's sources).
KERNEL_MODULES = (
    "kinematics.py",
    "ik.py",
    "validity.py",
    "box_distance.py",
    "collision.py",
    "critics/oracle.py",
    "world/sensor.py",
    "planners/trajopt/terms.py",
    "planners/trajopt/initial.py",
)


def cache_dir() -> Path:
    """``$BLIND_CACHE``, else ``$XDG_CACHE_HOME/blind``, else ``~/.cache/blind``."""
    return Path(os.environ.get("BLIND_CACHE", Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "blind"))


def kernel_cache_dir(package: Path | None = None) -> Path:
    """The numba cache directory for this exact set of kernel sources (in ``package``, by default
    this one) and this numba."""
    from importlib.metadata import PackageNotFoundError, version

    package = package or Path(__file__).resolve().parent
    digest = hashlib.sha256()
    try:
        digest.update(version("numba").encode())
    except PackageNotFoundError:  # numba is a dependency; without it nothing is compiled anyway
        pass
    for name in KERNEL_MODULES:
        digest.update(name.encode() + b"\0" + (package / name).read_bytes())
    return cache_dir() / "numba" / digest.hexdigest()[:16]


def configure_kernel_cache() -> None:
    """Point numba's cache at :func:`kernel_cache_dir` unless the user chose one (NUMBA_CACHE_DIR).

    Runs when blind_cli is imported, before any kernel module imports numba; if numba was imported
    earlier its config is set too (its cache locator reads it when a kernel is first compiled)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    directory = str(kernel_cache_dir())
    os.environ["NUMBA_CACHE_DIR"] = directory  # worker processes inherit it
    import sys

    config = sys.modules.get("numba.core.config")
    if config is not None:
        config.CACHE_DIR = directory  # type: ignore[attr-defined]
