"""A session's learned cells (``--carry phantom``): cleared by good segments, blamed by bad ones,
laid back into the planner's map in the base frame, never over the start or the goal."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from blind_cli.collision import Boxes, sphere_box_sd
from blind_cli.phantom import PhantomMap, box_frame, with_phantoms
from blind_cli.planners.trajopt import TrajOpt
from test_trajopt import GOAL, START, problem, robot, thin_wall

T = 10


def judged(good: list[bool]) -> list[dict]:
    """One query: the straight line START → GOAL in two segments with the critique ``good``."""
    W = TrajOpt.straight_line(START, GOAL, T + 1)
    return [{"waypoints": W.tolist(), "critique": {"waypoints": [[0, 5], [5, T]], "good": good}}]


def turned(yaw: float, shift) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    M = np.eye(4)
    M[:2, :2] = [[c, -s], [s, c]]
    M[:3, 3] = shift
    return M


def test_good_segments_clear_their_cells_and_a_bad_one_shares_its_blame_among_the_rest():
    m, to_box = PhantomMap(), turned(0.3, [0.1, -0.2, 0.0])
    m.learn(robot(), judged([True, False]), to_box)
    W = np.asarray(judged([True, True])[0]["waypoints"])
    first, second = m.swept_cells(robot(), W, 0, 5, to_box), m.swept_cells(robot(), W, 5, T, to_box)
    assert m.cleared == first  # only the good segment cleared cells
    assert set(m.blame) == second - first and len(m.blame) > 0
    assert sum(m.blame.values()) == pytest.approx(1.0)  # one bad segment, one unit of blame
    again = PhantomMap()
    again.learn(robot(), judged([True, True]), to_box)
    assert not again.blame  # nothing is blamed without a bad segment
    again.learn(robot(), judged([False, False]), to_box)
    assert not again.blame  # what was cleared before is never blamed
    silent = judged([True, True])
    silent[0]["critique"]["labelled"] = [True, False]  # she said nothing of the second segment
    quiet = PhantomMap()
    quiet.learn(robot(), silent, to_box)
    assert quiet.cleared == first  # an unlabelled segment clears nothing


def inside(points: np.ndarray, boxes) -> np.ndarray:
    """(n,) whether each point is inside some box (a cell centre: well inside, never on a face)."""
    local = np.einsum("bji,nbj->nbi", boxes.rotations, points[:, None, :] - boxes.centers[None])
    return (np.abs(local) <= boxes.half[None] + 1e-9).all(axis=2).any(axis=1)


def test_suspected_cells_come_back_in_the_base_frame_as_few_boxes_covering_exactly_them():
    m, to_box = PhantomMap(), turned(0.3, [0.1, -0.2, 0.0])
    m.learn(robot(), judged([True, False]), to_box)
    boxes = m.boxes(0.0, to_box)
    cells = m.suspected(0.0)
    assert 0 < len(boxes.centers) < len(cells)  # merged
    back = np.linalg.inv(to_box)
    centres = (cells + 0.5) * m.cell @ back[:3, :3].T + back[:3, 3]
    assert inside(centres, boxes).all()
    volume = (8 * boxes.half.prod(axis=1)).sum()
    assert volume == pytest.approx(len(cells) * m.cell**3)  # the same cells, no more
    np.testing.assert_allclose(boxes.rotations[0], back[:3, :3], atol=1e-12)
    assert len(m.suspected(1.01)) == 0  # no cell holds more than the one unit of blame


def test_the_planner_map_gains_the_suspected_cells_but_none_at_the_start_or_goal():
    pb = problem(thin_wall())
    # a sensed map with a footprint: a row of occupied voxels along x
    occupied = np.array([[0.7 + 0.04 * k, 0.0, 0.6] for k in range(8)])
    pb = replace(pb, sensed=replace(pb.sensed, occupied=occupied))
    to_box = box_frame(pb.sensed)
    assert to_box is not None
    m = PhantomMap()
    # blame every cell the whole straight line sweeps: the start's and the goal's included
    m.learn(robot(), judged([False, False]), to_box)
    planned, frame = with_phantoms(pb, m, 0.0)
    np.testing.assert_array_equal(frame, to_box)
    before, after = pb.sensed.boxes, planned.sensed.boxes
    n = len(before.centers)
    np.testing.assert_array_equal(after.centers[:n], before.centers)  # what the sensor saw stays
    added = Boxes(after.centers[n:], after.rotations[n:], after.half[n:])
    assert len(added.centers) > 0
    kept = (8 * added.half.prod(axis=1)).sum() / m.cell**3
    assert 0 < kept < len(m.suspected(0.0)) - 0.5  # some cells dropped: those at the start and goal
    for q in (START, GOAL):  # every sphere keeps the safe distance from what was added
        sd, _ = sphere_box_sd(robot().sphere_centers(q[None])[0], robot().sphere_radii, added)
        assert sd.min() >= pb.safe_distance
    assert pb.sensed.boxes is before  # the problem itself is not changed
    # no box frame (too few occupied voxels): the map is what the sensor saw
    bare = problem(thin_wall())
    assert with_phantoms(bare, m, 0.0) == (bare, None)
