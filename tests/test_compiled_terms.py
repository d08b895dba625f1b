"""The compiled loops of TrajOpt's swept terms and of the dense path check give what the numpy
expressions they replaced gave (those expressions are written out here as the oracle)."""

from __future__ import annotations

import numpy as np
import pytest

from blind_cli.collision import Boxes, densify, path_clearance, smallest_self_gaps, swept_pairs_sd
from blind_cli.planners.trajopt import Terms, Timer, TrajOpt
from blind_cli.planners.trajopt.terms import (
    Point,
    Rows,
    SweptBoxCollision,
    SweptSelfCollision,
    hinge_rows,
    pairs_near,
    worst_per_group,
)
from test_trajopt import GOAL, START, problem, robot, thin_wall


def trajectories(n: int = 4, T: int = 10) -> list[np.ndarray]:
    """The straight line START → GOAL and perturbed copies (ends fixed)."""
    rng = np.random.default_rng(7)
    out = []
    for k in range(n):
        X = TrajOpt.straight_line(START, GOAL, T + 1) + (k > 0) * rng.normal(0.0, 0.3, (T + 1, len(START)))
        X[[0, T]] = START, GOAL
        out.append(X)
    return out


def walls() -> Boxes:
    """The thin wall across the swing and a second box at the start, so the start is nearer than
    d_s to a box (the clearance asked ramps there: ``end_ramp``)."""
    w = thin_wall()
    c = robot().sphere_centers(START[None])[0]
    lo = c.min(axis=0)
    near_start = Boxes.aabb([[lo[0] - 0.3, lo[1] - 0.3, lo[2] - 0.31]], [[lo[0] + 0.3, lo[1] + 0.3, lo[2] - 0.01]])
    return Boxes(
        np.vstack([w.centers, near_start.centers]),
        np.vstack([w.rotations, near_start.rotations]),
        np.vstack([w.half, near_start.half]),
    )


def term_of(terms: Terms, cls):
    return next(t for t in terms.terms if type(t) is cls)


def numpy_swept_box_rows(term: SweptBoxCollision, point: Point) -> Rows:
    """SweptBoxCollision's rows as numpy expressions (as before :func:`worst_swept_intervals`)."""
    shared, T = term.shared, term.T
    ds, near, radii = shared.safe_distance, shared.near, shared.radii
    chain = point.chain(term.steps)
    C = chain.centers
    sd = shared.signed_distances(point)[0]
    bound = chain.segment_bound(sd, chain.length[..., None])
    t, i, b = np.nonzero(bound < near)
    seg_thr = np.minimum(shared.asked(sd, t, i, b), shared.asked(sd, t + 1, i, b))
    seg_thr = np.where(t == 0, np.minimum(seg_thr, sd[0, i, b]), seg_thr)
    seg_thr = np.where(t == T - 1, np.minimum(seg_thr, sd[T, i, b]), seg_thr)
    keep = bound[t, i, b] - seg_thr < near - ds
    t, i, b, seg_thr = t[keep], i[keep], b[keep], seg_thr[keep]
    r, k = chain.intervals(t)
    a, i_r, b_r = chain.first[k], i[r], b[r]
    sw, sigma, normal = swept_pairs_sd(C[a, i_r], C[a + 1, i_r], radii[i_r], shared.boxes, b_r)
    thr = np.minimum(
        np.minimum(shared.asked(sd, t[r] + chain.s[a], i_r, b_r), shared.asked(sd, t[r] + chain.s[a + 1], i_r, b_r)),
        seg_thr[r],
    )
    worst = worst_per_group(r, sw - thr)
    thr = thr[worst]
    near_enough = sw[worst] - thr < near - ds
    close, thr = worst[near_enough], thr[near_enough]
    k, a, i, sw, sigma, normal = k[close], a[close], i_r[close], sw[close], sigma[close], normal[close]
    na = np.einsum("mk,mkd->md", normal, chain.jacobians(a, i))
    nb = np.einsum("mk,mkd->md", normal, chain.jacobians(a + 1, i))
    return hinge_rows(chain, k, sigma, na, nb, thr - sw)


def numpy_pairs_near(term: SweptSelfCollision, point: Point):
    """SweptSelfCollision's (segment, pair) selection as numpy expressions (as before :func:`pairs_near`)."""
    chain = point.chain(term.steps)
    pi, pj = term.pairs[:, 0], term.pairs[:, 1]
    Cw = point.spheres()[0]
    Ew = Cw[:, pi] - Cw[:, pj]
    gap = np.sqrt(np.einsum("tpk,tpk->tp", Ew, Ew)) - term.radii[pi] - term.radii[pj] - term.threshold
    bound = chain.segment_bound(gap, chain.length[:, pi] + chain.length[:, pj])
    return np.nonzero(bound < term.check_distance)


def assert_same_rows(a: Rows, b: Rows) -> None:
    np.testing.assert_allclose(a.values, b.values, rtol=0, atol=1e-12)
    assert len(a.parts) == len(b.parts)
    for (ta, ga), (tb, gb) in zip(a.parts, b.parts):
        np.testing.assert_array_equal(ta, tb)
        np.testing.assert_allclose(ga, gb, rtol=0, atol=1e-12)
    assert a.violation == pytest.approx(b.violation, abs=1e-12)


@pytest.mark.parametrize("end_ramp", [0.0, 2.0])
def test_the_compiled_swept_terms_give_the_numpy_rows(end_ramp):
    pb = problem(walls(), waypoints=11)
    terms = Terms(pb, None, TrajOpt.Options(end_ramp=end_ramp), Timer())
    box, own = term_of(terms, SweptBoxCollision), term_of(terms, SweptSelfCollision)
    box_rows = self_pairs = 0
    for X in trajectories():
        point = Point(X, pb.robot, Timer())
        expected = numpy_swept_box_rows(box, point)
        assert_same_rows(box.rows(point), expected)
        box_rows += len(expected.values)
        chain = point.chain(own.steps)
        t, p = pairs_near(
            point.spheres()[0],
            chain.length,
            own.pairs[:, 0],
            own.pairs[:, 1],
            own.radii,
            own.threshold,
            own.check_distance,
        )
        t0, p0 = numpy_pairs_near(own, point)
        np.testing.assert_array_equal(t, t0)
        np.testing.assert_array_equal(p, p0)
        self_pairs += len(t)
        # each sphere's polyline over a segment: the sum of its interval chords
        move = np.linalg.norm(chain.centers[chain.first + 1] - chain.centers[chain.first], axis=2)
        np.testing.assert_allclose(chain.length, np.add.reduceat(move, chain.opening, axis=0), rtol=0, atol=1e-12)
    assert box_rows > 0 and self_pairs > 0  # both stages were exercised, not passed over


def test_the_dense_checks_smallest_self_gap_is_the_numpy_one():
    r = robot()
    i, j = r.self_pairs[:, 0], r.self_pairs[:, 1]
    for X in trajectories():
        C = r.sphere_centers(X)
        expected = (np.linalg.norm(C[:, i] - C[:, j], axis=-1) - r.sphere_radii[i] - r.sphere_radii[j]).min(axis=1)
        np.testing.assert_allclose(smallest_self_gaps(C, i, j, r.sphere_radii), expected, rtol=0, atol=1e-12)
    # and the dense check's per-segment self distance is the least over its sub-step transitions
    X = trajectories()[1]
    _, C, seg = densify(r, X, 0.02, 0.01)
    sc = (np.linalg.norm(C[:, i] - C[:, j], axis=-1) - r.sphere_radii[i] - r.sphere_radii[j]).min(axis=1)
    expected = np.full(len(X) - 1, np.inf)
    np.minimum.at(expected, seg, np.minimum(sc[:-1], sc[1:]))
    np.testing.assert_allclose(path_clearance(r, X, Boxes.empty())[1], expected, rtol=0, atol=1e-12)
