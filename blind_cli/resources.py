"""Memory a setting will take, estimated and checked before anything is allocated.

A scenario whose values are within their bounds may still ask for more memory than a machine has
(a 8000 × 8000 depth image against 50 sensed boxes). Each step that allocates in proportion to a
setting has an estimate here, an upper bound measured on the real code (see
``tests/test_bounds.py``), and :func:`check` turns an estimate above the limit into one line
that names the setting, the estimate and the limit — before the allocation, not after the machine
has started to swap.

The limit is per process (each benchmark worker has its own): ``BLIND_MEMORY_LIMIT`` in bytes or
with a unit (``512M``, ``8G``), default 4 GiB.
"""

from __future__ import annotations

import os
import re

from blind_cli.errors import BlindError

ENV = "BLIND_MEMORY_LIMIT"
DEFAULT_LIMIT = 4 * 2**30

# Measured peaks with a margin (tests/test_bounds.py keeps them upper bounds): depth_readings holds,
# per ray, its direction and distance (~55 B) and, per ray and sensed obstacle of one primitive type,
# the slab or quadratic intermediates (~140-160 B); OctoMap holds ~120-220 B per traced cell, its
# extracted centres and their integer indices included.
RAY_BYTES = 100
RAY_OBSTACLE_BYTES = 200
CELL_BYTES = 300


class ResourceError(BlindError):
    """A setting that would need more memory than the limit allows."""


_UNITS = {"": 1, "b": 1, "k": 2**10, "m": 2**20, "g": 2**30, "t": 2**40}


def memory_limit() -> int:
    """The per-process limit in bytes: ``BLIND_MEMORY_LIMIT`` or 4 GiB."""
    text = os.environ.get(ENV, "").strip()
    if not text:
        return DEFAULT_LIMIT
    m = re.fullmatch(r"(\d+(?:\.\d+)?)\s*([kmgt]?)(?:i?b)?", text.lower())
    if m is None:
        raise BlindError(f"{ENV}: expected a size such as 8G, 512M or a number of bytes, got {text!r}")
    return int(float(m.group(1)) * _UNITS[m.group(2)])


def human(nbytes: float) -> str:
    """``93415538688`` -> ``87.0 GiB``."""
    for unit, size in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if nbytes >= size:
            return f"{nbytes / size:.1f} {unit}"
    return f"{int(nbytes)} B"


def check(nbytes: float, what: str) -> None:
    """Raise :class:`ResourceError` if ``nbytes`` is above the limit; ``what`` names the setting."""
    limit = memory_limit()
    if nbytes > limit:
        raise ResourceError(
            f"{what} needs about {human(nbytes)} of memory, above the limit of {human(limit)} "
            f"(set {ENV}, e.g. {ENV}=16G, to allow more)"
        )


def ray_cast_bytes(rays: int, obstacles_of_one_type: int) -> float:
    """Peak of casting ``rays`` rays of one view against the largest group of same-type obstacles."""
    return rays * (RAY_BYTES + RAY_OBSTACLE_BYTES * max(1, obstacles_of_one_type))


def octree_bytes(cells: float) -> float:
    """Peak of inserting readings that trace ``cells`` cells into an OctoMap and extracting them."""
    return cells * CELL_BYTES


def scenario_resource_errors(scenario) -> list[str]:
    """The settings of a validated scenario whose estimate is above the limit, one line each
    (``field: what needs how much``), so that ``blind validate`` reports them before a run."""
    from collections import Counter

    sensor = scenario.sensor
    by_type = Counter(o.type for o in scenario.scene.objects if o.sensed)
    kind, k = max(by_type.items(), key=lambda kv: kv[1], default=("obstacle", 0))
    errors = []
    try:
        check(
            ray_cast_bytes(sensor.width * sensor.height, k),
            f"sensor.width, sensor.height: casting a {sensor.width} × {sensor.height} depth image against "
            f"{k} sensed {kind}{'es' if kind == 'box' and k != 1 else '' if k == 1 else 's'}",
        )
    except ResourceError as exc:
        errors.append(str(exc))
    return errors
