"""The box signed distance and its minimum along a segment: the one implementation of both formulas.

In a box's own frame (half extents h) the exact signed distance of a point p is

    sd_box(p) = |max(q, 0)| + min(max_k q_k, 0),    q = |p| − h.

Along a segment p(s) = a + s b, s ∈ [0, 1] (a sphere's chord between two sub-steps: the capsule it
sweeps), the minimum is exact, without a line search: outside the box, g(s) = |max(|a + s b| − h, 0)|²
is a convex piecewise quadratic whose pieces change where |a_k + s b_k| = h_k, so g' is
nondecreasing and linear between those knots and its root lies between the last knot with g' ≤ 0
and the first with g' > 0 (most short segments have their minimum at an end, found from g' at 0
and 1). When the segment reaches the box, sd_box along it is the max of six linear functions
(±(a_k + s b_k) − h_k), smallest at an end or where two of them cross.

The scalar forms are numba-compiled (:mod:`blind_cli.validity` calls them in its loops); the same
source, compiled as numpy ufuncs (:func:`box_sd_values`, :func:`segment_box_sd_values`),
broadcasts over arrays for :mod:`blind_cli.collision` (TrajOpt's terms, the dense path check).
"""

from __future__ import annotations

import math

import numpy as np
from numba import guvectorize, njit, vectorize

_HIT = 1e-12  # a segment this close reaches the box: its minimum is the deepest penetration
_TINY = 1e-12  # the gradient's guard against a zero distance (a point on the surface)


def _box_sd(px, py, pz, hx, hy, hz):
    qx, qy, qz = abs(px) - hx, abs(py) - hy, abs(pz) - hz
    ox, oy, oz = max(qx, 0.0), max(qy, 0.0), max(qz, 0.0)
    return math.sqrt(ox * ox + oy * oy + oz * oz) + min(max(qx, max(qy, qz)), 0.0)


#: sd_box of one point given in the box frame (scalar arguments, compiled).
box_sd = njit(cache=True, inline="always")(_box_sd)


@njit(cache=True, inline="always")
def _half_slope(a, b, h, s):
    """g'(s)/2 for g(s) = |max(|a + s b| − h, 0)|²."""
    out = 0.0
    for k in range(3):
        p = a[k] + s * b[k]
        out += b[k] * (p - min(max(p, -h[k]), h[k]))
    return out


@njit(cache=True, inline="always")
def _at(a, b, h, s):
    return box_sd(a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2], h[0], h[1], h[2])


def _segment_box_sd(a, b, h):
    if _half_slope(a, b, h, 0.0) >= 0.0:
        s = 0.0
    elif _half_slope(a, b, h, 1.0) <= 0.0:
        s = 1.0
    else:  # g'(0) < 0 < g'(1): the root is between the knots that bracket it
        lo, hi = 0.0, 1.0
        for k in range(3):
            for side in (1.0, -1.0):
                knot = (side * h[k] - a[k]) / b[k] if b[k] != 0.0 else 0.0
                knot = min(max(knot, 0.0), 1.0) if math.isfinite(knot) else 0.0
                if _half_slope(a, b, h, knot) <= 0.0:
                    lo = max(lo, knot)
                else:
                    hi = min(hi, knot)
        g_lo, g_hi = _half_slope(a, b, h, lo), _half_slope(a, b, h, hi)
        den = g_hi - g_lo
        root = lo - g_lo * (hi - lo) / den if den != 0.0 else math.nan
        s = min(max(root if math.isfinite(root) else lo, 0.0), 1.0)
    sd = _at(a, b, h, s)
    if sd <= _HIT:  # inside: the ends and the crossings of the six face functions
        alpha = np.empty(6)
        beta = np.empty(6)
        for k in range(3):
            alpha[k], alpha[k + 3] = a[k] - h[k], -a[k] - h[k]
            beta[k], beta[k + 3] = b[k], -b[k]
        best, best_t = _at(a, b, h, 0.0), 0.0
        v = _at(a, b, h, 1.0)
        if v < best:
            best, best_t = v, 1.0
        for i in range(6):
            for j in range(i + 1, 6):
                den = beta[j] - beta[i]
                t = (alpha[i] - alpha[j]) / den if den != 0.0 else 0.0
                t = min(max(t, 0.0), 1.0) if math.isfinite(t) else 0.0
                v = _at(a, b, h, t)
                if v < best:
                    best, best_t = v, t
        if best < sd:
            sd, s = best, best_t
    return sd, s


#: (min over s ∈ [0,1] of sd_box(a + s b), its argmin s) for one segment in the box frame (compiled).
segment_box_sd = njit(cache=True)(_segment_box_sd)


@vectorize(["float64(float64, float64, float64, float64, float64, float64)"], cache=True)
def _box_sd_ufunc(px, py, pz, hx, hy, hz):
    return box_sd(px, py, pz, hx, hy, hz)


@guvectorize(["void(float64[:], float64[:], float64[:], float64[:], float64[:])"], "(k),(k),(k)->(),()", cache=True)
def _segment_gufunc(a, b, h, sd, s):
    sd[0], s[0] = segment_box_sd(a, b, h)


def box_sd_values(p, half) -> np.ndarray:
    """sd_box of points p (..., 3) in the box frame, half extents ``half`` broadcast against them: (...)."""
    p, half = np.broadcast_arrays(np.asarray(p, dtype=float), np.asarray(half, dtype=float))
    return _box_sd_ufunc(p[..., 0], p[..., 1], p[..., 2], half[..., 0], half[..., 1], half[..., 2])


def segment_box_sd_values(a, b, h) -> tuple[np.ndarray, np.ndarray]:
    """min over s ∈ [0,1] of sd_box(a + s b), and its argmin s, for segments (..., 3) in box frames."""
    a, b, h = np.broadcast_arrays(np.asarray(a, dtype=float), np.asarray(b, dtype=float), np.asarray(h, dtype=float))
    return _segment_gufunc(a, b, h)


@njit(cache=True, inline="always")
def _to_local(R, v0, v1, v2, i):
    """Component i of Rᵀ v (a base-frame vector in the frame of the box of rotation R)."""
    return R[0, i] * v0 + R[1, i] * v1 + R[2, i] * v2


@njit(cache=True, inline="always")
def _write_normal(R, px, py, pz, hx, hy, hz, out, row):
    """The box SDF's gradient at the box-frame point p, turned into the base frame (R ∇sd), into
    out[row]: the unit vector from the closest surface point toward p; inside the box the outward
    normal of the nearest face (the first of equals)."""
    qx, qy, qz = abs(px) - hx, abs(py) - hy, abs(pz) - hz
    ox, oy, oz = max(qx, 0.0), max(qy, 0.0), max(qz, 0.0)
    outside = math.sqrt(ox * ox + oy * oy + oz * oz)
    if outside > 0.0:
        guard = max(outside, _TINY)
        gx, gy, gz = ox / guard, oy / guard, oz / guard
    elif qx >= qy and qx >= qz:
        gx, gy, gz = 1.0, 0.0, 0.0
    elif qy >= qz:
        gx, gy, gz = 0.0, 1.0, 0.0
    else:
        gx, gy, gz = 0.0, 0.0, 1.0
    gx = gx if px >= 0.0 else -gx
    gy = gy if py >= 0.0 else -gy
    gz = gz if pz >= 0.0 else -gz
    for i in range(3):
        out[row, i] = R[i, 0] * gx + R[i, 1] * gy + R[i, 2] * gz


@njit(cache=True)
def sphere_box_pairs(centers, radii, box_centers, rotations, half, box_index):
    """sd of sphere p (centre centers[p], radius radii[p]) to box box_index[p], (P,), and d sd /
    d centre, (P,3) unit: pairs of a sphere list and a box list in one pass."""
    n = len(centers)
    sd, normal = np.empty(n), np.empty((n, 3))
    for p in range(n):
        j = box_index[p]
        R, h = rotations[j], half[j]
        v0, v1, v2 = (
            centers[p, 0] - box_centers[j, 0],
            centers[p, 1] - box_centers[j, 1],
            centers[p, 2] - box_centers[j, 2],
        )
        px, py, pz = _to_local(R, v0, v1, v2, 0), _to_local(R, v0, v1, v2, 1), _to_local(R, v0, v1, v2, 2)
        sd[p] = box_sd(px, py, pz, h[0], h[1], h[2]) - radii[p]
        _write_normal(R, px, py, pz, h[0], h[1], h[2], normal, p)
    return sd, normal


@njit(cache=True, inline="always")
def swept_pair_into(c0, c1, center, R, h, a, b, normal, row):
    """sd_box's minimum along the chord c0 → c1 (3,) of a sphere centre from the box (centre, rotation R,
    half extents h): (its value, the closest point's s ∈ [0, 1]); the SDF's unit gradient there
    (base frame) into normal[row]. ``a``, ``b`` (3,): scratch for the chord in the box frame."""
    v0, v1, v2 = c0[0] - center[0], c0[1] - center[1], c0[2] - center[2]
    w0, w1, w2 = c1[0] - c0[0], c1[1] - c0[1], c1[2] - c0[2]
    for i in range(3):
        a[i] = _to_local(R, v0, v1, v2, i)
        b[i] = _to_local(R, w0, w1, w2, i)
    value, s = segment_box_sd(a, b, h)
    _write_normal(R, a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2], h[0], h[1], h[2], normal, row)
    return value, s


@njit(cache=True)
def swept_box_pairs(c0, c1, radii, box_centers, rotations, half, box_index):
    """sd of the capsule swept by sphere p from c0[p] to c1[p] to box box_index[p], (P,), the
    closest point's s ∈ [0, 1] along it, (P,), and the SDF's unit gradient there, (P,3) — by the
    envelope theorem d sd / d c0 = (1 − s) normal, d sd / d c1 = s normal."""
    n = len(c0)
    sd, s_out, normal = np.empty(n), np.empty(n), np.empty((n, 3))
    a, b = np.empty(3), np.empty(3)
    for p in range(n):
        j = box_index[p]
        value, s_out[p] = swept_pair_into(c0[p], c1[p], box_centers[j], rotations[j], half[j], a, b, normal, p)
        sd[p] = value - radii[p]
    return sd, s_out, normal
