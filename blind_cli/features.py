"""Edge features φ(v_a, v_b) of the task model (paper Sec. III-B and Sec. IV).

A feature set is a function ``fn(positions_a (E,3), positions_b (E,3), sensed) -> (E,F)`` of the
end-effector positions at the two ends of every edge and the sensed map; ``sensed`` needs only
a vectorised ``is_known(points (n,3)) -> (n,) bool``. Feature sets are registered in
:data:`FEATURES` by name; ``fn.names`` labels the columns.

"Known region" M (the paper leaves it open): an edge (a, b) lies in M iff every one of
:data:`EDGE_SAMPLES` points spread evenly along the straight segment a → b (endpoints included)
falls in an OctoMap cell that was observed, free or occupied.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from blind_cli.errors import BlindError

EDGE_SAMPLES = 5  # endpoints + 3 interior points per edge for the known-region test


class FeatureFn(Protocol):
    names: tuple[str, ...]  # a label per column

    def __call__(self, positions_a: np.ndarray, positions_b: np.ndarray, sensed, /) -> np.ndarray: ...


FEATURES: dict[str, FeatureFn] = {}


def feature_set(name: str, names: tuple[str, ...]):
    """Register ``fn`` in :data:`FEATURES` under ``name``, with column names ``names``."""

    def register(fn):
        fn.names = names
        FEATURES[name] = fn
        return fn

    return register


def get_feature_set(name: str) -> FeatureFn:
    """The feature set called ``name``; an unknown name lists the available ones."""
    if name not in FEATURES:
        raise BlindError(f"unknown edge feature set {name!r}; available: {', '.join(sorted(FEATURES))}")
    return FEATURES[name]


def known_fraction(positions_a: np.ndarray, positions_b: np.ndarray, sensed, samples: int = EDGE_SAMPLES) -> np.ndarray:
    """(E,) fraction of the points sampled along each edge that lie in the known region M."""
    s = np.linspace(0.0, 1.0, samples)
    a = np.asarray(positions_a, dtype=float)[:, None, :]
    b = np.asarray(positions_b, dtype=float)[:, None, :]
    points = a + s[None, :, None] * (b - a)  # (E, samples, 3)
    known = np.asarray(sensed.is_known(points.reshape(-1, 3)), dtype=bool).reshape(len(a), samples)
    return known.mean(axis=1)


@feature_set("paper", names=("|xa+xb|", "|ya+yb|", "|za+zb|", "in M", "not in M"))
def paper_features(positions_a: np.ndarray, positions_b: np.ndarray, sensed) -> np.ndarray:
    """Sec. IV: φ = [|x_a+x_b|, |y_a+y_b|, |z_a+z_b|, 1[(a,b) ∈ M], 1[(a,b) ∉ M]]."""
    spatial = np.abs(np.asarray(positions_a, dtype=float) + np.asarray(positions_b, dtype=float))
    in_m = (known_fraction(positions_a, positions_b, sensed) == 1.0).astype(float)
    return np.column_stack([spatial, in_m, 1.0 - in_m])


@feature_set("paper+", names=paper_features.names + ("length", "min z", "unknown fraction"))
def paper_plus_features(positions_a: np.ndarray, positions_b: np.ndarray, sensed) -> np.ndarray:
    """The paper's five, plus edge length, the lower endpoint height, and the unknown fraction along the edge.

    The unknown fraction grades what the paper's binary 1[(a,b) ∉ M] only flags, so an edge that
    grazes the unseen region is told from one that runs through it.
    """
    a = np.asarray(positions_a, dtype=float)
    b = np.asarray(positions_b, dtype=float)
    spatial = np.abs(a + b)
    frac = known_fraction(a, b, sensed)
    in_m = (frac == 1.0).astype(float)
    length = np.linalg.norm(b - a, axis=1)
    min_z = np.minimum(a[:, 2], b[:, 2])
    return np.column_stack([spatial, in_m, 1.0 - in_m, length, min_z, 1.0 - frac])


@feature_set("paper-path", names=tuple(f"{n}·len" for n in paper_features.names))
def paper_path_features(positions_a: np.ndarray, positions_b: np.ndarray, sensed) -> np.ndarray:
    """The paper's five, each times the edge's end-effector length: R(e) = w·φ(e)·‖b − a‖ is then
    a line integral along the route, so a route does not earn reward by taking more edges (with
    w·φ > 0 per edge the DAG's best path would otherwise hop as many edges as T allows)."""
    length = np.linalg.norm(np.asarray(positions_b, dtype=float) - np.asarray(positions_a, dtype=float), axis=1)
    return paper_features(positions_a, positions_b, sensed) * length[:, None]


RBF_GRID = (3, 3, 3)  # radial-basis centres per axis over the edges' bounding box


@feature_set("paper+rbf", names=paper_features.names + tuple(f"rbf{i}" for i in range(int(np.prod(RBF_GRID)))))
def paper_rbf_features(positions_a: np.ndarray, positions_b: np.ndarray, sensed) -> np.ndarray:
    """The paper's five, plus Gaussian radial bases of the edge midpoint on a 3×3×3 grid spanning
    the connected roadmap's end effector (σ = the grid spacing): a weight per region, so a
    critique can make the place where a segment collided costly without changing the whole route.
    """
    a = np.asarray(positions_a, dtype=float)
    b = np.asarray(positions_b, dtype=float)
    mid = 0.5 * (a + b)
    lo, hi = np.minimum(a, b).min(axis=0), np.maximum(a, b).max(axis=0)
    axes = [np.linspace(low, high, n) for low, high, n in zip(lo, hi, RBF_GRID)]
    centres = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    sigma = np.maximum((hi - lo) / (np.array(RBF_GRID) - 1), 1e-3)
    rbf = np.exp(-0.5 * ((((mid[:, None, :] - centres[None]) / sigma) ** 2).sum(axis=2)))
    return np.column_stack([paper_features(a, b, sensed), rbf])


def box_frame(points: np.ndarray, sensed) -> np.ndarray:
    """``points`` (n,3) in the frame of the sensed box: origin at the centre of the occupied
    voxels' footprint, x along its principal axis (:func:`blind_cli.registration.footprint_frame`),
    z up; the base frame itself when the map has too few occupied voxels to fix one."""
    from blind_cli.registration import footprint_frame

    frame = footprint_frame(np.asarray(sensed.occupied)) if hasattr(sensed, "occupied") else None
    p = np.asarray(points, dtype=float)
    if frame is None:
        return p
    c, s = np.cos(frame[2]), np.sin(frame[2])
    d = p[:, :2] - frame[:2]
    return np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], p[:, 2]])


@feature_set("paper-box", names=tuple(f"{n} (box)" for n in paper_features.names))
def paper_box_features(positions_a: np.ndarray, positions_b: np.ndarray, sensed) -> np.ndarray:
    """The paper's five with the positions in the frame of the sensed box (:func:`box_frame`)
    instead of the robot base: an edge that the registration moves with the box keeps its
    features from problem to problem, so a reward learned on one box means the same on the next."""
    a, b = box_frame(positions_a, sensed), box_frame(positions_b, sensed)
    spatial = np.abs(a + b)
    in_m = (known_fraction(positions_a, positions_b, sensed) == 1.0).astype(float)
    return np.column_stack([spatial, in_m, 1.0 - in_m])
