"""The robot's view of the world: a depth camera integrated into an OctoMap (paper Fig. 1a).

``sense`` ray-casts a pinhole depth camera against the obstacles the camera can detect (the
``sensed`` ones; the others are invisible and do not occlude), inserts the hit points into a
real ``octomap.OcTree`` (which ray-traces the free space between camera and hits) and keeps
only what came out of the tree: occupied and free cells on the OctoMap grid. A ray with no
hit gives no reading, as on a real depth camera. The result, :class:`SensedMap`, holds numpy
arrays only and no reference to the scene it was measured in.

The planner's obstacles are the occupied voxels merged greedily into few axis-aligned boxes.

Head scan. A single view from Fetch's head, about 0.3 m from the box's front wall at low torso,
misses the wall's top edge and its ends. MoveIt users fuse several head poses into one OctoMap;
:func:`scan_poses` turns the sensor's pan/tilt offsets into camera poses (rotations about the
head's pan and tilt axes at the start configuration) and :func:`sense` inserts every view into
the same tree. Objects that are not ``sensed`` stay invisible from every view.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from itertools import permutations
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import octomap
from numba import njit
from scipy.spatial.transform import Rotation

from blind_cli import resources
from blind_cli.collision import Boxes
from blind_cli.errors import BlindError
from blind_cli.world.cloud_files import checked_pose
from blind_cli.world.scene import Obstacle, Scene

if TYPE_CHECKING:  # pragma: no cover - the sections are read by attribute; the schema stays at the edge
    from blind_cli.scenario import Scenario, SensorSpec

UNKNOWN, FREE, OCCUPIED = 0, 1, 2


@dataclass(frozen=True, eq=False)
class SensedMap:
    """Occupied / free / unknown cells of the OctoMap grid, and the planner's obstacle boxes.

    ``grid[i, j, k]`` is the state of the cell with integer index ``grid_origin + (i, j, k)``;
    cell n covers [n·resolution, (n+1)·resolution) along each axis (the OctoMap key grid).
    Points outside the grid are unknown.
    """

    resolution: float
    occupied: np.ndarray  # (N,3) centres of occupied voxels
    boxes: Boxes  # the occupied voxels merged into axis-aligned boxes
    camera_pose: np.ndarray  # (4,4) where the depth camera was
    grid_origin: np.ndarray  # (3,) int: cell index of grid[0, 0, 0]
    grid: np.ndarray  # (nx, ny, nz) uint8: UNKNOWN, FREE or OCCUPIED
    hits: np.ndarray  # (H,3) the depth readings (ray end points) that went into the OctoMap
    camera_poses: np.ndarray | None = None  # (K,4,4) every view of a head scan; camera_pose is the first
    hit_views: np.ndarray | None = None  # (H,) int: which view of camera_poses each reading came from

    def cells(self, points) -> np.ndarray:
        """Integer cell index of points (n,3)."""
        return np.floor(np.asarray(points, dtype=float).reshape(-1, 3) / self.resolution).astype(np.int64)

    def state(self, points) -> np.ndarray:
        """UNKNOWN / FREE / OCCUPIED for each point (n,3): (n,) uint8, one vectorised lookup."""
        idx = self.cells(points) - self.grid_origin
        inside = np.all((idx >= 0) & (idx < self.grid.shape), axis=1)
        out = np.full(len(idx), UNKNOWN, dtype=np.uint8)
        i = idx[inside]
        out[inside] = self.grid[i[:, 0], i[:, 1], i[:, 2]]
        return out

    def is_known(self, points) -> np.ndarray:
        """Observed free or occupied (the paper's known region M)."""
        return self.state(points) != UNKNOWN

    def is_occupied(self, points) -> np.ndarray:
        return self.state(points) == OCCUPIED

    def is_free(self, points) -> np.ndarray:
        return self.state(points) == FREE

    @property
    def n_occupied(self) -> int:
        return int(np.count_nonzero(self.grid == OCCUPIED))

    @property
    def n_free(self) -> int:
        return int(np.count_nonzero(self.grid == FREE))

    @property
    def n_known(self) -> int:
        return int(np.count_nonzero(self.grid))

    def known_centres(self) -> np.ndarray:
        """Centres of all known cells (n,3)."""
        return (np.argwhere(self.grid != UNKNOWN) + self.grid_origin + 0.5) * self.resolution

    # --- building a map: from OctoMap cells, and from a user's own data -------------------------

    @classmethod
    def from_cells(
        cls,
        occupied: np.ndarray,
        free: np.ndarray,
        resolution: float,
        camera_poses=None,
        hits=None,
        hit_views=None,
        boxes: Boxes | None = None,
    ) -> SensedMap:
        """The map of an OctoMap's occupied and free cells (integer indices (n,3)); the planner's
        boxes are the occupied cells merged (``merge_voxels``) unless ``boxes`` are given."""
        occupied = np.asarray(occupied, dtype=np.int64).reshape(-1, 3)
        free = np.asarray(free, dtype=np.int64).reshape(-1, 3)
        known = np.concatenate([occupied, free])
        if len(known):
            lo = known.min(axis=0)
            grid = np.zeros(tuple(known.max(axis=0) - lo + 1), dtype=np.uint8)
            grid[tuple((free - lo).T)] = FREE
            grid[tuple((occupied - lo).T)] = OCCUPIED
        else:
            lo, grid = np.zeros(3, dtype=np.int64), np.zeros((0, 0, 0), dtype=np.uint8)
        poses = np.eye(4)[None] if camera_poses is None else np.asarray(camera_poses, dtype=float).reshape(-1, 4, 4)
        hits = np.zeros((0, 3)) if hits is None else np.asarray(hits, dtype=float).reshape(-1, 3)
        return cls(
            resolution=float(resolution),
            occupied=(occupied + 0.5) * resolution,
            boxes=merge_voxels(occupied, resolution) if boxes is None else boxes,
            camera_pose=poses[0],
            grid_origin=lo,
            grid=grid,
            hits=hits,
            camera_poses=poses,
            hit_views=np.zeros(len(hits), dtype=int) if hit_views is None else np.asarray(hit_views),
        )

    @classmethod
    def from_points(cls, points, origin, resolution: float = 0.04, max_range: float | None = None) -> SensedMap:
        """A point cloud (n,3) in the base frame measured from the sensor at ``origin`` (3,): every
        beam from the origin to a point is ray-traced free, its end cell occupied (OctoMap's
        ``insertPointCloud``). Several clouds: pass lists of clouds and origins. Points farther
        than ``max_range`` from their origin are dropped."""
        clouds = _clouds(points, origin)
        if max_range is not None:
            clouds = [(p[np.linalg.norm(p - o, axis=1) <= max_range], o) for p, o in clouds]
        occ, free = fused_cells(clouds, resolution)
        poses = np.array([_translation(o) for _, o in clouds])
        return cls.from_cells(
            occ,
            free,
            resolution,
            poses,
            np.concatenate([p for p, _ in clouds]),
            np.repeat(np.arange(len(clouds)), [len(p) for p, _ in clouds]),
        )

    @classmethod
    def from_depth(
        cls, depth, intrinsics, camera_pose, resolution: float = 0.04, min_range: float = 0.0, max_range: float = np.inf
    ) -> SensedMap:
        """A depth image (H, W) in metres, pinhole ``intrinsics`` (fx, fy, cx, cy) or a 3×3 K, from
        a camera whose OPTICAL frame (z forward, x right, y down: ROS's ``*_optical_frame``,
        OpenCV's) is at ``camera_pose`` (4,4) in the base frame. Pixels of depth 0, NaN or inf, or
        outside [min_range, max_range], give no reading (as ROS depth images mean them)."""
        pose = checked_pose(camera_pose, "camera_pose")
        points = depth_points(depth, intrinsics, pose, min_range, max_range)
        return cls.from_points(points, pose[:3, 3], resolution)._replace_camera(pose)

    @classmethod
    def from_octree(cls, tree, camera_pose=None) -> SensedMap:
        """An OctoMap: an ``octomap.OcTree`` or a ``.bt`` (binary) / ``.ot`` file; its resolution
        is the tree's, occupied and free leaves as the tree says (unknown: never observed)."""
        if isinstance(tree, (str, Path)):
            tree = read_octree(tree)
        resolution = float(tree.getResolution())
        occ, free = _tree_cells(tree, resolution)
        return cls.from_cells(
            occ, free, resolution, None if camera_pose is None else checked_pose(camera_pose, "camera_pose")[None]
        )

    @classmethod
    def from_boxes(cls, boxes: Boxes, resolution: float = 0.04, bounds=None) -> SensedMap:
        """A fully known map of exact boxes (the planner told the whole scene): the planner's
        boxes are ``boxes`` themselves; the grid over ``bounds`` ((2,3) lo/hi corners; default the
        boxes' extent plus one cell) is occupied in cells whose centre lies in a box, free elsewhere."""
        if bounds is None:
            corners = boxes.corners().reshape(-1, 3) if len(boxes) else np.zeros((1, 3))
            bounds = np.array([corners.min(axis=0) - resolution, corners.max(axis=0) + resolution])
        lo = np.floor(np.asarray(bounds[0], dtype=float) / resolution).astype(np.int64)
        hi = np.ceil(np.asarray(bounds[1], dtype=float) / resolution).astype(np.int64)
        shape = tuple(int(n) for n in np.maximum(hi - lo, 0))
        cells = np.argwhere(np.ones(shape, dtype=bool)) + lo
        inside = np.zeros(len(cells), dtype=bool)
        if len(boxes) and len(cells):
            local = boxes.to_local((cells + 0.5) * resolution)  # (n, B, 3)
            inside = np.all(np.abs(local) <= boxes.half[None], axis=2).any(axis=1)
        grid = np.where(inside, OCCUPIED, FREE).astype(np.uint8).reshape(shape)
        return cls(
            resolution=float(resolution),
            occupied=(cells[inside] + 0.5) * resolution,
            boxes=boxes,
            camera_pose=np.eye(4),
            grid_origin=lo,
            grid=grid,
            hits=np.zeros((0, 3)),
            camera_poses=np.eye(4)[None],
            hit_views=np.zeros(0, dtype=int),
        )

    def _replace_camera(self, pose: np.ndarray) -> SensedMap:
        from dataclasses import replace

        return replace(self, camera_pose=pose, camera_poses=pose[None])


# --- the camera ------------------------------------------------------------------------------


def camera_rays(sensor: SensorSpec) -> np.ndarray:
    """Unit ray directions of a pinhole camera in its frame (x forward, y left, z up): (H·W,3).

    The focal length follows from the horizontal field of view, f = (W/2) / tan(fov/2); rays
    pass through pixel centres, row 0 at the top of the image.
    """
    f = (sensor.width / 2) / np.tan(np.deg2rad(sensor.fov_deg) / 2)
    u = np.arange(sensor.width) + 0.5 - sensor.width / 2
    v = np.arange(sensor.height) + 0.5 - sensor.height / 2
    uu, vv = np.meshgrid(u, v)
    d = np.stack([np.full(uu.size, f), -uu.ravel(), -vv.ravel()], axis=1)
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def _slab(o, d, half):
    """Entry/exit parameters of rays o + t d (box frame) through |x_k| <= half_k: (t_near, t_far)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / np.where(d == 0, 1e-300, d)
    t1 = (-half - o) * inv
    t2 = (half - o) * inv
    return np.minimum(t1, t2).max(axis=-1), np.maximum(t1, t2).min(axis=-1)


def _quadratic_interval(A, B, C):
    """Where A t² + B t + C <= 0 (A > 0): (t0, t1), empty as (inf, -inf)."""
    disc = B * B - 4 * A * C
    ok = (disc >= 0) & (A > 1e-15)
    root = np.sqrt(np.where(ok, disc, 0.0))
    A2 = np.where(ok, 2 * A, 1.0)
    return np.where(ok, (-B - root) / A2, np.inf), np.where(ok, (-B + root) / A2, -np.inf)


def ray_cast(origin, directions, obstacles: Iterable[Obstacle]) -> np.ndarray:
    """Distance along each ray (R,) to the first obstacle it enters (inf: no hit).

    Vectorised over rays × obstacles of one type, each in the obstacle's local frame: boxes by
    the slab method, cylinders as (infinite cylinder ∩ slab), spheres by the quadratic. An
    obstacle containing the camera is not seen (its entry lies behind the camera).
    """
    origin = np.asarray(origin, dtype=float)
    directions = np.asarray(directions, dtype=float).reshape(-1, 3)
    best = np.full(len(directions), np.inf)
    obstacles = list(obstacles)
    for kind in ("box", "cylinder", "sphere"):
        group = [o for o in obstacles if o.type == kind]
        if not group:
            continue
        poses = np.array([o.pose for o in group])  # (K,4,4)
        size = np.array([o.size for o in group])
        R = poses[:, :3, :3]
        o_loc = np.einsum("kji,kj->ki", R, origin - poses[:, :3, 3])  # (K,3)
        d_loc = np.einsum("kji,rj->rki", R, directions)  # (R,K,3)
        if kind == "box":
            t0, t1 = _slab(o_loc, d_loc, size / 2)
        elif kind == "cylinder":
            r, half_len = size[:, 0], size[:, 1] / 2
            A = d_loc[..., 0] ** 2 + d_loc[..., 1] ** 2
            B = 2 * (o_loc[:, 0] * d_loc[..., 0] + o_loc[:, 1] * d_loc[..., 1])
            C = o_loc[:, 0] ** 2 + o_loc[:, 1] ** 2 - r**2
            c0, c1 = _quadratic_interval(A, B, C)
            # a ray parallel to the axis is inside the infinite cylinder iff its origin is
            parallel = A <= 1e-15
            c0 = np.where(parallel, np.where(C <= 0, -np.inf, np.inf), c0)
            c1 = np.where(parallel, np.where(C <= 0, np.inf, -np.inf), c1)
            z0, z1 = _slab(o_loc[:, 2:3], d_loc[..., 2:3], half_len[:, None])
            t0, t1 = np.maximum(c0, z0), np.minimum(c1, z1)
        else:
            oo = np.broadcast_to(o_loc, d_loc.shape)
            t0, t1 = _quadratic_interval(
                np.ones(d_loc.shape[:-1]), 2 * np.sum(oo * d_loc, -1), np.sum(o_loc**2, -1) - size[:, 0] ** 2
            )
        t = np.where((t0 <= t1) & (t0 > 0), t0, np.inf)
        best = np.minimum(best, t.min(axis=1))
    return best


def depth_readings(sensor: SensorSpec, camera_pose: np.ndarray, obstacles: Iterable[Obstacle]) -> np.ndarray:
    """The depth camera's 3-D readings in the base frame (H,3): first hits with depth (distance
    along the optical axis) within [min_range, max_range]; rays with no such hit give nothing."""
    dirs_cam = camera_rays(sensor)
    dirs = dirs_cam @ camera_pose[:3, :3].T
    origin = camera_pose[:3, 3]
    t = ray_cast(origin, dirs, obstacles)
    depth = t * dirs_cam[:, 0]
    keep = np.isfinite(t) & (depth >= sensor.min_range) & (depth <= sensor.max_range)
    return origin + t[keep, None] * dirs[keep]


# --- OctoMap ---------------------------------------------------------------------------------


def octomap_cells(points: np.ndarray, origin: np.ndarray, resolution: float) -> tuple[np.ndarray, np.ndarray]:
    """Insert a point cloud into a fresh OctoMap; integer indices of its occupied and free cells."""
    return fused_cells([(points, origin)], resolution)


def fused_cells(clouds, resolution: float) -> tuple[np.ndarray, np.ndarray]:
    """Insert every (points (n,3), sensor origin (3,)) cloud into one fresh OctoMap; integer
    indices of its occupied and free cells.

    ``insertPointCloud`` ray-traces every beam from the origin: cells on the beam become free,
    the end cell occupied (occupied wins when both happen in one scan). ``extractPointCloud``
    returns the centres of the finest-resolution cells, also inside pruned (merged) leaves.
    """
    tree = octomap.OcTree(resolution)
    for points, origin in clouds:
        if len(points):
            tree.insertPointCloud(
                np.ascontiguousarray(points, dtype=float), np.asarray(origin, dtype=float), maxrange=-1.0
            )  # every reading kept is within range already
    return _tree_cells(tree, resolution)


def _tree_cells(tree, resolution: float) -> tuple[np.ndarray, np.ndarray]:
    """Integer indices of an OctoMap's occupied and free finest-resolution cells.

    The cells ``extractPointCloud`` lists, in its order (leaf by leaf, a pruned leaf's cells in C
    order), without its numpy work per leaf (~20 µs each: most of a problem's sensing time).
    """
    rows = [
        (leaf.getX(), leaf.getY(), leaf.getZ(), leaf.getSize(), tree.isNodeOccupied(leaf))
        for leaf in tree.begin_leafs()
    ]
    if not rows:
        return np.zeros((0, 3), dtype=np.int64), np.zeros((0, 3), dtype=np.int64)
    table = np.array(rows, dtype=float)
    width = np.maximum(1, np.round(table[:, 3] / resolution)).astype(np.int64)  # cells along each side of a leaf
    corner = np.round((table[:, :3] - (width[:, None] / 2 - 0.5) * resolution) / resolution - 0.5).astype(np.int64)
    occupied = table[:, 4].astype(bool)
    return _leaf_cells(corner[occupied], width[occupied]), _leaf_cells(corner[~occupied], width[~occupied])


def _leaf_cells(corner: np.ndarray, width: np.ndarray) -> np.ndarray:
    """The cells of leaves (their lowest cell, cells per side), leaf by leaf, each leaf's in C order."""
    if np.all(width == 1):
        return corner
    offsets = {int(n): np.argwhere(np.ones((n, n, n), dtype=bool)) for n in np.unique(width)}
    return np.repeat(corner, width**3, axis=0) + np.concatenate([offsets[int(n)] for n in width])


def merge_voxels(cells: np.ndarray, resolution: float) -> Boxes:
    """Occupied cells (n,3 ints) merged greedily into few axis-aligned boxes covering exactly them.

    From the first remaining cell, grow a box along one axis while cells are occupied, then
    along the second while whole rows are, then the third while whole slabs are; remove it and
    repeat. All six axis orders are tried and the one giving the fewest boxes kept.
    """
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 3)
    if len(cells) == 0:
        return Boxes.empty()
    lo = cells.min(axis=0)
    occ = np.zeros(tuple(cells.max(axis=0) - lo + 1), dtype=bool)
    occ[tuple((cells - lo).T)] = True
    best = None
    for order in permutations(range(3)):
        found = _greedy_boxes(np.transpose(occ, order).copy(), 1 << 62 if best is None else len(best))
        if best is None or len(found) < len(best):
            best = found[:, :, np.argsort(order)]
    corners = (best + lo) * resolution  # (M,2,3)
    return Boxes.aabb(corners[:, 0], corners[:, 1])


@njit(cache=True)
def _greedy_boxes(grid, limit):
    """merge_voxels' greedy cover of one axis order (compiled): boxes (M, 2, 3) as [lower, upper)
    cell corners, stopped once ``limit`` boxes were found (another order already needs no more)."""
    nx, ny, nz = grid.shape
    out = np.empty((min(limit, nx * ny * nz), 2, 3), dtype=np.int64)
    m = 0
    for i in range(nx):  # the first remaining cell in C order: a cell once cleared stays cleared
        for j in range(ny):
            for k in range(nz):
                if not grid[i, j, k]:
                    continue
                i1 = i
                while i1 < nx and grid[i1, j, k]:
                    i1 += 1
                j1 = j
                while j1 < ny and grid[i:i1, j1, k].all():
                    j1 += 1
                k1 = k
                while k1 < nz and grid[i:i1, j:j1, k1].all():
                    k1 += 1
                grid[i:i1, j:j1, k:k1] = False
                out[m, 0, 0], out[m, 0, 1], out[m, 0, 2] = i, j, k
                out[m, 1, 0], out[m, 1, 1], out[m, 1, 2] = i1, j1, k1
                m += 1
                if m >= limit:
                    return out[:m]
    return out[:m]


def _rotation_about(frame: np.ndarray, axis: int, angle: float) -> np.ndarray:
    """(4,4) rigid motion turning space by ``angle`` about axis ``axis`` of ``frame`` (through its origin)."""
    R = np.eye(4)
    R[:3, :3] = Rotation.from_rotvec(angle * np.eye(3)[axis]).as_matrix()
    return frame @ R @ np.linalg.inv(frame)


def scan_poses(robot, q, sensor: SensorSpec) -> np.ndarray:
    """(K,4,4) camera poses of the head scan at configuration ``q``: the camera's own first, then
    one per other (pan, tilt) offset.

    The tilt turns the camera about the tilt frame's y axis, then the pan turns camera and tilt
    frame together about the pan frame's z axis, as the head's two joints would. Without a scan
    (all offsets zero) this is the camera pose alone and the robot needs no head frames.
    """
    camera = robot.fk(q, robot.camera_frame)
    if not sensor.scanning:
        return camera[None]
    pan_frame, tilt_frame = robot.fk(q, sensor.pan_frame), robot.fk(q, sensor.tilt_frame)
    out = [camera]  # the head's own pose first: SensedMap.camera_pose
    for pan in sensor.scan_pan_deg:
        turn = _rotation_about(pan_frame, 2, np.deg2rad(pan))
        for tilt in sensor.scan_tilt_deg:
            if pan != 0.0 or tilt != 0.0:
                out.append(turn @ _rotation_about(tilt_frame, 1, np.deg2rad(tilt)) @ camera)
    return np.array(out)


def check_mapping(scenario: Scenario, readings: list[np.ndarray], poses: np.ndarray) -> None:
    """Fail with one line, before OctoMap allocates, if the readings would trace more cells than the
    memory limit holds (each reading crosses at most its length / resolution + 1 cells)."""
    assert scenario.sensor.type == "camera", "the simulated camera's readings"
    res = scenario.sensor.resolution
    cells = sum(float(np.sum(np.linalg.norm(r - p[:3, 3], axis=1))) / res + len(r) for r, p in zip(readings, poses))
    resources.check(
        resources.octree_bytes(cells),
        f"{scenario.source or scenario.name}: sensor.resolution: mapping {sum(map(len, readings))} depth "
        f"readings at {res:g} m (up to {cells:.3g} cells)",
    )


def sense(scenario: Scenario, camera_pose: np.ndarray, scene: Scene) -> SensedMap:
    """What the robot's depth camera at ``camera_pose`` (4,4) — or at each of the views (K,4,4) of
    a head scan, fused into one OctoMap — learns about ``scene``: a SensedMap."""
    sensor = scenario.sensor
    assert sensor.type == "camera", "recorded sensor data is read by recorded_map"
    poses = np.array(camera_pose, dtype=float).reshape(-1, 4, 4)
    camera_pose = poses[0]
    readings = [depth_readings(sensor, pose, scene.sensed) for pose in poses]
    check_mapping(scenario, readings, poses)
    occ, free = fused_cells(zip(readings, poses[:, :3, 3]), sensor.resolution)
    hit_views = np.repeat(np.arange(len(poses)), [len(r) for r in readings])
    known = np.concatenate([occ, free])
    if len(known):
        shape = tuple(known.max(axis=0) - known.min(axis=0) + 1)
        resources.check(
            3.0 * np.prod(shape, dtype=float),  # the grid and merge_voxels' two boolean copies
            f"{scenario.source or scenario.name}: sensor.resolution: a {' × '.join(map(str, shape))} known-cell grid",
        )
    return SensedMap.from_cells(occ, free, sensor.resolution, poses, np.concatenate(readings), hit_views)


def problem_map(scenario: Scenario, robot, q, scene: Scene) -> SensedMap:
    """The planner's map for a problem starting at ``q``: the simulated camera's view of ``scene``
    from ``q`` (``sensor.type: camera``), or the recorded sensor data, the same for every problem."""
    if scenario.sensor.type == "camera":
        return sense(scenario, scan_poses(robot, q, scenario.sensor), scene)
    return recorded_map(scenario)


# --- a user's own data -----------------------------------------------------------------------


def _translation(origin) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = origin
    return T


def _clouds(points, origin) -> list[tuple[np.ndarray, np.ndarray]]:
    """(points, origin) pairs: one cloud and one origin, or lists of both."""
    from blind_cli.world.cloud_files import checked_points

    if isinstance(points, (list, tuple)) and len(points) and np.ndim(points[0]) == 2:
        origins = np.asarray(origin, dtype=float).reshape(-1, 3)
        if len(origins) != len(points):
            raise BlindError(f"from_points: {len(points)} clouds but {len(origins)} origins")
        return [
            (checked_points(p, f"points[{i}]"), _checked_origin(o)) for i, (p, o) in enumerate(zip(points, origins))
        ]
    return [(checked_points(points, "points"), _checked_origin(origin))]


def _checked_origin(origin) -> np.ndarray:
    o = np.asarray(origin, dtype=float)
    if o.shape != (3,) or not np.all(np.isfinite(o)):
        raise BlindError(f"origin: expected the sensor position (x, y, z), got {o.tolist()}")
    return o


def intrinsic_matrix(intrinsics) -> np.ndarray:
    """K (3,3) from (fx, fy, cx, cy) or a 3×3 matrix; fx, fy > 0."""
    K = np.asarray(intrinsics, dtype=float)
    if K.shape == (4,):
        K = np.array([[K[0], 0, K[2]], [0, K[1], K[3]], [0, 0, 1]])
    if K.shape != (3, 3) or not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0:
        raise BlindError(
            f"intrinsics: expected fx, fy, cx, cy (fx, fy > 0) or a 3x3 camera matrix, got {np.asarray(intrinsics).tolist()}"
        )
    return K


def depth_points(
    depth, intrinsics, camera_pose: np.ndarray, min_range: float = 0.0, max_range: float = np.inf
) -> np.ndarray:
    """The 3-D points (n,3, base frame) of a depth image: pixel (u, v) at depth z (along the
    optical axis) is z · K⁻¹ (u, v, 1) in the optical frame (pixel centres at integer u, v)."""
    depth = np.asarray(depth, dtype=float)
    if depth.ndim != 2:
        raise BlindError(f"depth: expected an image of shape (H, W), got {depth.shape}")
    K = intrinsic_matrix(intrinsics)
    v, u = np.nonzero(np.isfinite(depth) & (depth > 0) & (depth >= min_range) & (depth <= max_range))
    z = depth[v, u]
    rays = np.linalg.solve(K, np.stack([u, v, np.ones_like(u)]).astype(float))  # (3, n)
    local = (rays * z).T
    return local @ camera_pose[:3, :3].T + camera_pose[:3, 3]


# the optical frame (z forward, x right, y down) in the camera body frame of camera_rays (x forward, y left, z up)
BODY_TO_OPTICAL = np.array([[0.0, 0.0, 1.0, 0.0], [-1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def read_octree(path: str | Path):
    """An ``octomap.OcTree`` from a .bt (binary) or .ot (full) file, its header checked first
    (OctoMap prints its own errors to stderr; ours is one line)."""
    path = Path(path)
    header = {".bt": b"# Octomap OcTree binary file", ".ot": b"# Octomap OcTree file"}.get(path.suffix.lower())
    if header is None:
        raise BlindError(f"{path}: expected an OctoMap file (.bt or .ot)")
    if not path.is_file():
        raise BlindError(f"{path}: OctoMap file not found")
    with path.open("rb") as f:
        first = f.readline()
    if not first.startswith(header):
        raise BlindError(f"{path}: not an OctoMap {path.suffix} file (its first line is not {header.decode()!r})")
    if path.suffix.lower() == ".bt":
        tree = octomap.OcTree(0.1)
        ok = tree.readBinary(str(path).encode())
    else:
        try:
            tree, ok = octomap.OcTree.read(str(path).encode()), True
        except OSError:
            ok = False
    if not ok:
        raise BlindError(f"{path}: OctoMap could not read the tree (truncated or not an OcTree)")
    return tree


# --- the scenario's recorded sensor ------------------------------------------------------------


def recorded_file(scenario: Scenario) -> Path:
    """The data file of a recorded sensor, relative to the scenario file (absolute as given)."""
    assert scenario.sensor.type != "camera", "a recorded sensor"
    path = Path(scenario.sensor.file)
    return path if path.is_absolute() else Path(scenario.source).parent / path


def _matrix(pose) -> np.ndarray:
    from blind_cli.world.scene import pose_matrix

    return np.asarray(pose, dtype=float) if isinstance(pose, list) else pose_matrix(pose.position, pose.rpy)


_RECORDED: dict[tuple, SensedMap] = {}


def recorded_map(scenario: Scenario) -> SensedMap:
    """The map of the scenario's recorded sensor data (``sensor.type`` pointcloud, depth or octomap),
    read once per file version and sensor setting."""
    from blind_cli.world.cloud_files import read_depth, read_points

    spec, path = scenario.sensor, recorded_file(scenario)
    assert spec.type != "camera"  # (recorded_file says so)
    if not path.is_file():
        raise BlindError(f"{scenario.source}: sensor.file: {path} not found")
    key = (str(path.resolve()), path.stat().st_mtime_ns, spec.model_dump_json())
    if key not in _RECORDED:
        if spec.type == "octomap":
            sensed = SensedMap.from_octree(path)
        elif spec.type == "pointcloud":
            frame = _matrix(spec.frame)
            points = read_points(path) @ frame[:3, :3].T + frame[:3, 3]
            origin = frame[:3, :3] @ np.asarray(spec.origin) + frame[:3, 3]
            sensed = SensedMap.from_points(points, origin, spec.resolution, spec.max_range)
        else:
            sensed = SensedMap.from_depth(
                read_depth(path, spec.depth_scale),
                spec.intrinsics,
                _matrix(spec.camera_pose),
                spec.resolution,
                spec.min_range,
                spec.max_range,
            )
        _RECORDED.clear()  # one scenario's data at a time
        _RECORDED[key] = sensed
    return _RECORDED[key]
