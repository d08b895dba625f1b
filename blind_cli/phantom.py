"""What a session's critiques say about an obstacle the sensor cannot see, in the frame of the box
it does see (ours, experimental: ``blind benchmark --session --carry phantom=τ``).

Per problem the person judges segments of real motions. A segment she calls good is free on the
true scene, so every cell its arm swept is free; one she calls bad collides somewhere in what it
swept, so the blame falls on the swept cells no good segment ever cleared, shared equally among
them (the cell a collision is in is one of them). Laid in the footprint frame of the sensed box
(:func:`blind_cli.registration.footprint_frame`: the frame demonstrations are registered in), an
unseen part of the task — the box's lid — stays put from problem to problem while the box
moves, so its cells collect blame. On the next problem the cells whose blame reaches ``τ`` and
that nothing cleared enter the planner's map as boxes: the planner avoids what earlier
critiques implied, before the person sees anything. Nothing here reads the true scene.

Limitation: the frame turns by the footprint's heading itself, which lies in [0, π) (an axis has
no sign), so a task whose box wall runs near the robot's x axis (heading near 0 or π) would get
frames half a turn apart on two similar boxes; fetch_box's headings are 76–105°. Registering each
problem against the session's first box (``registration.planar_transform``, differences wrapped
to ±90°) would remove that and has not been measured.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field, replace

import numpy as np

from blind_cli.collision import Boxes
from blind_cli.registration import footprint_frame
from blind_cli.substeps import substeps
from blind_cli.world.sensor import merge_voxels

SUBSTEPS = 8  # joint-linear points per waypoint step at which the arm's spheres are laid into cells
# each sphere is marked by its centre and six points 0.8 r out along the axes (cells of 4 cm, radii 4–7 cm)
_AXES = np.array([[0, 0, 0], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float)


def box_frame(sensed) -> np.ndarray | None:
    """(4,4) from the robot base to the sensed box's footprint frame (origin at its centre, x along
    its principal axis), None when the map has too few occupied voxels to fix one."""
    f = footprint_frame(sensed.occupied)
    if f is None:
        return None
    c, s = np.cos(f[2]), np.sin(f[2])
    T = np.eye(4)
    T[:2, :2] = [[c, s], [-s, c]]  # the rotation by −heading
    T[:2, 3] = -T[:2, :2] @ f[:2]
    return T


@dataclass
class PhantomMap:
    """Cells (``cell`` metres, in the box frame) that good segments cleared and the blame bad ones put."""

    cell: float = 0.04
    cleared: set = field(default_factory=set)
    blame: dict = field(default_factory=lambda: defaultdict(float))

    def swept_cells(self, robot, waypoints: np.ndarray, t0: int, t1: int, to_box: np.ndarray) -> set:
        """The cells the arm's spheres sweep from waypoint t0 to t1 (joint-linear in between)."""
        Q, _, _ = substeps(waypoints[t0 : t1 + 1], np.full(t1 - t0, SUBSTEPS))
        Q = np.vstack([Q, waypoints[t1 : t1 + 1]])
        C = robot.sphere_centers(Q)
        P = (C[:, :, None, :] + 0.8 * robot.sphere_radii[None, :, None, None] * _AXES[None, None]).reshape(-1, 3)
        P = P @ to_box[:3, :3].T + to_box[:3, 3]
        return set(map(tuple, np.floor(P / self.cell).astype(np.int64).tolist()))

    def learn(self, robot, query_rows: list[dict], to_box: np.ndarray | None) -> None:
        """One problem's critiques: the good segments' cells cleared first, then each bad one's
        blame shared among its cells still uncleared."""
        if to_box is None:
            return
        judged = []
        for q in query_rows:
            c, W = q.get("critique"), q.get("waypoints")
            if not c or W is None or not c.get("waypoints"):
                continue
            W = np.asarray(W, dtype=float)
            said = c.get("labelled") or [True] * len(c["good"])  # a unit she said nothing of is no evidence
            for (t0, t1), good, spoke in zip(c["waypoints"], c["good"], said):
                if spoke:
                    judged.append((self.swept_cells(robot, W, int(t0), int(t1), to_box), bool(good)))
        for cells, good in judged:
            if good:
                self.cleared |= cells
        for cells, good in judged:
            if not good:
                suspects = [v for v in cells if v not in self.cleared]
                for v in suspects:
                    self.blame[v] += 1.0 / len(suspects)

    def suspected(self, threshold: float) -> np.ndarray:
        """(n,3) int: the cells with blame ≥ ``threshold`` that no good segment cleared."""
        cells = [v for v, b in self.blame.items() if b >= threshold and v not in self.cleared]
        return np.array(cells, dtype=np.int64).reshape(-1, 3)

    def boxes(self, threshold: float, to_box: np.ndarray, clear=None) -> Boxes:
        """The suspected cells as few boxes in the robot base frame (merged in the box frame,
        :func:`blind_cli.world.sensor.merge_voxels`: the same cells, far fewer boxes for the
        planner). ``clear``: (points (n,3), reach (n,)) in the base frame; a cell whose centre is
        within its reach of a point is left out."""
        cells = self.suspected(threshold)
        back = np.linalg.inv(to_box)
        if clear is not None and len(cells):
            points, reach = clear
            centers = (cells + 0.5) * self.cell @ back[:3, :3].T + back[:3, 3]
            d = np.linalg.norm(centers[:, None, :] - np.asarray(points)[None], axis=2) - np.asarray(reach)[None]
            cells = cells[d.min(axis=1) > 0.0]
        merged = merge_voxels(cells, self.cell)
        return Boxes(
            merged.centers @ back[:3, :3].T + back[:3, 3],
            np.einsum("ij,njk->nik", back[:3, :3], merged.rotations),
            merged.half,
        )


def with_phantoms(planning, phantom: PhantomMap, threshold: float):
    """``planning`` (a PlanningProblem) whose sensed map also holds the suspected cells, except
    those within a cell and the safe distance of the start's or the goal's spheres (they are
    free: the problem says so), and the box frame it used (None: the map fixes none; nothing added)."""
    to_box = box_frame(planning.sensed)
    if to_box is None or not phantom.blame:
        return planning, to_box
    robot = planning.robot
    ends = robot.sphere_centers(np.stack([planning.start, planning.goal])).reshape(-1, 3)
    reach = np.tile(robot.sphere_radii, 2) + planning.safe_distance + phantom.cell
    extra = phantom.boxes(threshold, to_box, clear=(ends, reach))
    if not len(extra.centers):
        return planning, to_box
    sensed = planning.sensed
    boxes = Boxes(
        np.vstack([sensed.boxes.centers, extra.centers]),
        np.vstack([sensed.boxes.rotations, extra.rotations]),
        np.vstack([sensed.boxes.half, extra.half]),
    )
    return replace(planning, sensed=replace(sensed, boxes=boxes)), to_box
