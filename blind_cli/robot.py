"""The robot: planning joints, forward kinematics, Jacobians, IK and a collision model of spheres.

Kinematics come from pinocchio. A robot is loaded from its URDF, then every joint that is not
planned (head, fingers) is locked at the scenario's ``robot.fixed_joints`` value
(``buildReducedModel``), so ``q`` holds the planning joints only, in ``joint_names`` order.
Continuous joints are plain angles in ``q`` (pinocchio stores them as cos/sin) with limits
[-pi, pi].

Collision geometry is spheres fixed to links (VAMP and cuRobo model Fetch the same way): a
sphere is cheap to move and its distance to anything is a point distance minus a radius, so the
optimiser can evaluate all spheres at all waypoints in a few numpy operations. Fetch's spheres
are fitted to the real meshes by ``tools/fit_fetch_spheres.py``; Panda's capsules become chains
of spheres.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, distribution
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from blind_cli.description import CameraMount, RobotDescription, mount_placement, resolve
from blind_cli.errors import BlindError
from blind_cli.ik import dls
from blind_cli.kinematics import Chain

FETCH_DIR = Path(__file__).resolve().parent / "robots" / "fetch"
FETCH_GROUP = [
    "torso_lift_joint",
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "upperarm_roll_joint",
    "elbow_flex_joint",
    "forearm_roll_joint",
    "wrist_flex_joint",
    "wrist_roll_joint",
]
FETCH_FIXED = {
    "head_pan_joint": 0.0,
    "head_tilt_joint": 0.0,
    "l_gripper_finger_joint": 0.05,
    "r_gripper_finger_joint": 0.05,
}
FETCH_TUCK = np.array([0.1, 1.32, 1.4, -0.2, 1.72, 0.0, 1.66, 0.0])  # docs/fetch.md

PANDA_URDF = "cmeel.prefix/share/example-robot-data/robots/panda_description/urdf/panda_collision.urdf"
PANDA_SRDF = "cmeel.prefix/share/example-robot-data/robots/panda_description/srdf/panda.srdf"
PANDA_GROUP = [f"panda_joint{i}" for i in range(1, 8)]
PANDA_FIXED = {"panda_finger_joint1": 0.04, "panda_finger_joint2": 0.04}
# The Panda has no head: a virtual camera 1.2 m above its base, looking forward (+x) and tilted
# 0.75 rad down like Fetch's head in the box scenario.
PANDA_CAMERA = "camera_frame"
PANDA_CAMERA_MOUNT = CameraMount(PANDA_CAMERA, "universe", (0.0, 0.0, 1.2), (0.0, 0.75, 0.0))

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
IK_DAMPING = 1e-4  # λ of the damped least squares
IK_MAX_STEP = 0.5  # rad or m: the largest joint move of one step


class Robot:
    """A robot as the planners see it (docs/internals.md): planning joints, frames, spheres.

    ``model``/``data`` are the reduced pinocchio model (planning joints only); ``geometry`` is a
    pinocchio ``GeometryModel`` holding one ``coal.Sphere`` per sphere, in sphere order.
    """

    def __init__(self, description: RobotDescription):
        """Load the description's URDF, lock every joint that is not planned at its
        ``fixed_joints`` value (else 0), index joints and spheres. A robot pickles as its description."""
        r = resolve(description)
        name, urdf = r.name, Path(description.urdf)
        self.name, self.spec = name, description
        try:
            full = pin.buildModelFromUrdf(str(urdf))
        except (ValueError, RuntimeError) as exc:
            raise BlindError(
                f"robot {name!r}: robot.urdf {urdf}: pinocchio cannot build a model: "
                f"{str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__}"
            ) from None
        mount = description.camera_mount
        if mount is not None:
            if not full.existFrame(mount.parent):
                raise BlindError(
                    f"robot {name!r}: robot.camera_mount.parent: {mount.parent!r} is not a frame of the model"
                )
            parent_id = full.getFrameId(mount.parent)
            full.addFrame(
                pin.Frame(
                    mount.name,
                    full.frames[parent_id].parentJoint,
                    parent_id,
                    full.frames[parent_id].placement * mount_placement(mount),
                    pin.FrameType.OP_FRAME,
                )
            )
        spheres = _sphere_geometry(full, pin.buildGeomFromUrdf(full, str(urdf), pin.COLLISION), name)
        self.joint_names = list(r.joints)
        fixed = description.fixed
        _check_joints(name, full, self.joint_names, fixed)
        q_ref, locked = pin.neutral(full), []
        for jid in range(1, full.njoints):
            if full.names[jid] not in self.joint_names:
                _set_joint(name, full, q_ref, jid, fixed.get(full.names[jid], 0.0))
                locked.append(jid)
        self.model, self.geometry = pin.buildReducedModel(full, spheres, locked, q_ref)
        self.data = self.model.createData()

        self.ee_frame, self.camera_frame = r.end_effector, r.camera or r.end_effector
        self._frames: dict[str, int] = {}
        self._frame_placements: dict[int, tuple[int, np.ndarray, np.ndarray]] = {}
        for setting, frame in (("end_effector_frame", self.ee_frame), ("camera_frame", self.camera_frame)):
            if not self.model.existFrame(frame):
                raise BlindError(f"robot {name!r}: robot.{setting}: {frame!r} is not a frame of the model")
        self._index_joints()
        self._index_spheres(r.disabled)

    def _index_joints(self) -> None:
        """Where each planning joint sits in pinocchio's q and v, and its limits."""
        joints = [self.model.joints[self.model.getJointId(j)] for j in self.joint_names]
        self.dof = len(joints)
        self._v_index = np.array([j.idx_v for j in joints])
        q_index = np.array([j.idx_q for j in joints])
        self._continuous = np.array([j.nq == 2 for j in joints])  # pinocchio stores (cos, sin)
        self._lin_u, self._lin_q = np.flatnonzero(~self._continuous), q_index[~self._continuous]
        self._rot_u, self._rot_q = np.flatnonzero(self._continuous), q_index[self._continuous]
        self.lower = np.where(self._continuous, -np.pi, self.model.lowerPositionLimit[q_index])
        self.upper = np.where(self._continuous, np.pi, self.model.upperPositionLimit[q_index])
        self.velocity_limits = self.model.velocityLimit[self._v_index].copy()  # URDF <limit velocity>; 0 if absent
        self._revolute = np.array([j.shortname().startswith("JointModelR") for j in joints])  # any axis, continuous too
        self.wrist_flips = _roll_flex_roll(self.model, [self.model.getJointId(j) for j in self.joint_names])

    def _index_spheres(self, disabled: set[frozenset[str]]) -> None:
        """Per sphere: radius, link, parent joint of the reduced model, centre in that joint's
        frame, and which planning joints move it; then the self-collision pairs."""
        objects = list(self.geometry.geometryObjects)
        self.sphere_radii = np.array([g.geometry.radius for g in objects])
        self.sphere_links = [self.model.frames[g.parentFrame].name for g in objects]
        joint = np.array([g.parentJoint for g in objects])
        local = np.array([g.placement.translation for g in objects])
        self._sphere_local_h = np.vstack([local.T, np.ones(len(objects))])  # (4, S) homogeneous
        self._sphere_index = np.arange(len(objects))
        self.chain = Chain.from_model(self.model, self.joint_names, joint, local)  # compiled FK of the centres
        self._moving = [int(j) for j in np.unique(joint)]  # joints whose placement the spheres need
        self._slot = np.searchsorted(self._moving, joint)
        support = np.zeros((self.model.njoints, self.model.nv), dtype=bool)
        for jid in range(1, self.model.njoints):
            for a in self.model.supports[jid][1:]:
                support[jid, self.model.joints[a].idx_v] = True
        self._sphere_support = support[joint][:, self._v_index]  # (S, d): does joint k move sphere s?
        self._turning = np.flatnonzero((self._sphere_support & self._revolute).any(axis=1))
        self.self_pairs = _self_pairs(self.sphere_links, joint, disabled)
        self._pair_radii = self.sphere_radii[self.self_pairs].sum(axis=1)

    def __reduce__(self):
        # pinocchio and coal objects do not pickle reliably: a robot travels as its description
        return Robot, (self.spec,)

    def __repr__(self) -> str:
        return (
            f"Robot({self.name!r}, dof={self.dof}, spheres={len(self.sphere_radii)}, self_pairs={len(self.self_pairs)})"
        )

    # ----- configurations ------------------------------------------------------------------------

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(self.lower, self.upper)

    def equivalent_configurations(self, q) -> np.ndarray:
        """(m, d) configurations with the same forward kinematics as ``q`` (``q`` first).

        A roll–flex–roll triple (a, b, c) of consecutive joints with the rolls about one axis and
        the links between them along it satisfies R(a)·R(b)·R(c) = R(a+π)·R(−b)·R(c+π): every
        frame after c is unchanged and the two links between turn by π about their own axis. Fetch
        has two (upper-arm roll / elbow / forearm roll and forearm roll / wrist / wrist roll), so
        a pose has four such twins; IK and demonstrations land on any of them.
        """
        q = np.asarray(q, dtype=float)
        out = [q]
        for a, b, c in self.wrist_flips:
            for x in list(out):
                y = x.copy()
                y[[a, c]] += np.pi
                y[b] = -y[b]
                y[self._continuous] = (y[self._continuous] + np.pi) % (2 * np.pi) - np.pi
                if np.all(y >= self.lower - 1e-9) and np.all(y <= self.upper + 1e-9):
                    out.append(y)
        return np.array(out)

    def _pin_q(self, Q: np.ndarray) -> np.ndarray:
        """Planning configurations (n, d) → pinocchio configurations (n, nq): angles → (cos, sin)."""
        out = np.empty((len(Q), self.model.nq))
        out[:, self._lin_q] = Q[:, self._lin_u]
        out[:, self._rot_q] = np.cos(Q[:, self._rot_u])
        out[:, self._rot_q + 1] = np.sin(Q[:, self._rot_u])
        return out

    def _project(self, q: np.ndarray) -> np.ndarray:
        """Into the limits: continuous joints wrap to [-pi, pi), the others are clipped."""
        q = np.clip(q, self.lower, self.upper)
        q[self._continuous] = (q[self._continuous] + np.pi) % (2 * np.pi) - np.pi
        return q

    def _frame_id(self, frame: str | None) -> int:
        frame = frame or self.ee_frame
        fid = self._frames.get(frame)
        if fid is None:
            if not self.model.existFrame(frame):
                raise BlindError(f"robot {self.name!r}: no frame named {frame!r}")
            fid = self._frames[frame] = self.model.getFrameId(frame)
        return fid

    # ----- kinematics ----------------------------------------------------------------------------

    def frame(self, frame: str | None = None) -> tuple[int, np.ndarray, np.ndarray]:
        """A frame as the compiled kinematics take it: its parent joint in the reduced model and
        its placement there (rotation, translation); frame None = the end effector."""
        fid = self._frame_id(frame)
        placed = self._frame_placements.get(fid)
        if placed is None:
            f = self.model.frames[fid]
            placed = self._frame_placements[fid] = (
                int(f.parentJoint),
                np.ascontiguousarray(f.placement.rotation),
                np.ascontiguousarray(f.placement.translation),
            )
        return placed

    def fk(self, q, frame: str | None = None) -> np.ndarray:
        """Pose (4, 4) of a frame in the base frame; frame None = the end effector."""
        return self.chain.frame_poses(np.atleast_2d(q)[:1], self.frame(frame))[0]

    def fk_many(self, Q, frame: str | None = None) -> np.ndarray:
        """Poses (n, 4, 4) of a frame at configurations Q (n, d), by the compiled forward pass."""
        return self.chain.frame_poses(Q, self.frame(frame))

    def jacobian(self, q, frame: str | None = None) -> np.ndarray:
        """(6, d) frame Jacobian [v; w] in LOCAL_WORLD_ALIGNED (origin of the frame, base axes)."""
        fid = self._frame_id(frame)
        qp = self._pin_q(np.atleast_2d(q))[0]
        return pin.computeFrameJacobian(self.model, self.data, qp, fid, LWA)[:, self._v_index]

    def ik(
        self,
        target,
        rng: np.random.Generator,
        seed_q=None,
        position_only: bool = False,
        attempts: int = 20,
        tol_pos: float = 1e-3,
        tol_rot: float = 1e-2,
        iterations: int = 100,
    ) -> np.ndarray | None:
        """A configuration within the limits whose end effector reaches ``target`` (4, 4), or None.

        Damped least squares from ``seed_q`` (if given), then from random configurations
        (compiled: :func:`blind_cli.ik.dls`, pinocchio's CLIK loop).
        """
        target = np.asarray(target, dtype=float)
        goal_R, goal_p = np.ascontiguousarray(target[:3, :3]), np.ascontiguousarray(target[:3, 3])
        chain, out = self.chain, np.empty(self.dof)
        for attempt in range(attempts):
            start = seed_q if attempt == 0 and seed_q is not None else self.random_configuration(rng)
            if dls(
                np.array(start, dtype=float),
                *chain.args()[:6],
                *self.frame(None),
                goal_R,
                goal_p,
                self.lower,
                self.upper,
                self._continuous,
                position_only,
                tol_pos,
                tol_rot,
                iterations,
                IK_DAMPING,
                IK_MAX_STEP,
                out,
            ):
                return out.copy()
        return None

    # ----- collision spheres ---------------------------------------------------------------------

    def sphere_centers(self, Q) -> np.ndarray:
        """(n, S, 3) sphere centres in the base frame; Q is (n, d) (or (d,) for n = 1).

        By the compiled forward pass over this model's joints (:mod:`blind_cli.kinematics`, equal
        to pinocchio's to 1e-9); the Jacobians below come from pinocchio itself."""
        return self.chain.centers(Q)

    def sphere_centers_and_jacobians(self, Q) -> tuple[np.ndarray, np.ndarray]:
        """Centres (n, S, 3) and their point Jacobians d c / d q (n, S, 3, d).

        With the world-frame joint Jacobian [v₀; ω] (v₀: velocity of the point at the base
        origin) a point c on the link moves with v₀ + ω × c, i.e. J_point = J_lin − [c]ₓ J_ang,
        restricted to the joints that support the sphere's link. Only spheres behind a revolute
        joint need the cross product (the others, on the base or behind the torso lift, do not).
        """
        R, t, J = self._placements(np.atleast_2d(np.asarray(Q, dtype=float)), jacobians=True)
        c = self._centers(R, t)
        jac = np.empty(c.shape + (self.dof,))
        jac[...] = J[:, None, :3]
        rot = self._turning
        w, (cx, cy, cz) = J[:, None, 3:], (c[:, rot, i, None] for i in range(3))  # (n,1,3,d); (n,S',1)
        jac[:, rot, 0] += w[:, :, 1] * cz - w[:, :, 2] * cy
        jac[:, rot, 1] += w[:, :, 2] * cx - w[:, :, 0] * cz
        jac[:, rot, 2] += w[:, :, 0] * cy - w[:, :, 1] * cx
        jac *= self._sphere_support[None, :, None, :]
        return c, jac

    def _centers(self, R: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Centres from joint placements: every joint moves every local centre in one matrix
        product (n, m·3, 4) @ (4, S), then each sphere keeps its own joint's result."""
        n, m = R.shape[:2]
        A = np.concatenate([R, t[..., None]], axis=-1).reshape(n, 3 * m, 4)
        every = (A @ self._sphere_local_h).reshape(n, m, 3, -1)
        return every[:, self._slot, :, self._sphere_index].transpose(1, 0, 2)

    def _placements(self, Q: np.ndarray, jacobians: bool):
        """Per waypoint one pinocchio pass: rotations (n, m, 3, 3) and translations (n, m, 3) of
        the joints that carry spheres, and the world-frame joint Jacobian (n, 6, d) if asked."""
        model, data, moving = self.model, self.data, self._moving
        H = np.empty((len(Q), len(moving), 4, 4))
        J = np.empty((len(Q) if jacobians else 0, 6, model.nv))
        for k, qp in enumerate(self._pin_q(Q)):
            if jacobians:
                pin.computeJointJacobians(model, data, qp)  # also runs forward kinematics
                J[k] = data.J
            else:
                pin.forwardKinematics(model, data, qp)
            placements = data.oMi.tolist()  # one conversion of the vector: much cheaper than indexing
            for m, jid in enumerate(moving):
                H[k, m] = placements[jid].homogeneous
        R, t = H[:, :, :3, :3], H[:, :, :3, 3]
        return (R, t, J[:, :, self._v_index]) if jacobians else (R, t)

    def self_distances(self, Q) -> np.ndarray:
        """(n, P) |c_i − c_j| − r_i − r_j over ``self_pairs`` (negative: the spheres overlap)."""
        c = self.sphere_centers(Q)
        i, j = self.self_pairs[:, 0], self.self_pairs[:, 1]
        diff = c[:, i] - c[:, j]
        return np.sqrt(np.einsum("npk,npk->np", diff, diff)) - self._pair_radii

    def in_self_collision(self, q, margin: float = 0.0) -> bool:
        return bool(len(self.self_pairs)) and bool((self.self_distances(np.atleast_2d(q))[0] < margin).any())


def _roll_flex_roll(model: pin.Model, jids: list[int]) -> list[tuple[int, int, int]]:
    """Indices (a, b, c) into ``jids`` of roll–flex–roll triples (see equivalent_configurations):
    consecutive revolute joints, the rolls about one axis, the flex about a perpendicular one, no
    rotation between them and every offset along the roll axis."""
    axes = {"X": np.eye(3)[0], "Y": np.eye(3)[1], "Z": np.eye(3)[2]}

    def axis(jid):
        name = model.joints[jid].shortname()  # JointModelRX, JointModelRUBX (continuous), ...
        return axes.get(name[-1]) if name.startswith("JointModelR") and name[-1] in axes else None

    out = []
    for i in range(len(jids) - 2):
        a, b, c = jids[i : i + 3]
        ra, rb, rc = axis(a), axis(b), axis(c)
        if ra is None or rb is None or rc is None or model.parents[b] != a or model.parents[c] != b:
            continue
        placements = [model.jointPlacements[b], model.jointPlacements[c]]
        straight = all(
            np.allclose(m.rotation, np.eye(3)) and np.allclose(np.cross(m.translation, ra), 0.0) for m in placements
        )
        if straight and np.allclose(ra, rc) and abs(ra @ rb) < 1e-9:
            out.append((i, i + 1, i + 2))
    return out


def _check_joints(name: str, model: pin.Model, planned: list[str], fixed: dict[str, float]) -> None:
    names = set(model.names[1:])
    for joint in planned:
        if joint not in names:
            raise BlindError(f"robot {name!r}: robot.planning_joints: no joint named {joint!r}")
        if model.joints[model.getJointId(joint)].nv != 1:
            raise BlindError(f"robot {name!r}: robot.planning_joints: {joint!r} is not a 1-DOF joint")
    if len(set(planned)) != len(planned):
        raise BlindError(f"robot {name!r}: robot.planning_joints: a joint is listed twice")
    for joint in fixed:
        if joint not in names:
            raise BlindError(f"robot {name!r}: robot.fixed_joints: no joint named {joint!r}")
        if joint in planned:
            raise BlindError(f"robot {name!r}: robot.fixed_joints: {joint!r} is also a planning joint")


def _set_joint(name: str, model: pin.Model, q: np.ndarray, jid: int, value: float) -> None:
    joint = model.joints[jid]
    i = joint.idx_q
    if joint.nq == 2:  # continuous: any angle
        q[i : i + 2] = np.cos(value), np.sin(value)
        return
    lo, hi = model.lowerPositionLimit[i], model.upperPositionLimit[i]
    if not lo - 1e-9 <= value <= hi + 1e-9:
        raise BlindError(
            f"robot {name!r}: robot.fixed_joints: {model.names[jid]} = {value:g} is outside its limits [{lo:g}, {hi:g}]"
        )
    q[i] = value


def _sphere_geometry(model: pin.Model, geom: pin.GeometryModel, name: str) -> pin.GeometryModel:
    """Spheres only: URDF spheres as they are, cylinders (capsule bodies) as chains of spheres,
    boxes as grids of spheres (``_box_spheres``).

    A cylinder of radius r and length L is cut into n = ⌈L / r⌉ slices; the sphere around each
    slice has radius √(r² + (L / 2n)²), so the chain encloses the cylinder.
    """
    out = pin.GeometryModel()
    count: dict[str, int] = {}
    for g in geom.geometryObjects:
        link = model.frames[g.parentFrame].name
        shape = g.geometry
        if isinstance(shape, coal.Sphere):
            centers, radius = [g.placement.translation], shape.radius
        elif isinstance(shape, coal.Box):
            centers, radius = _box_spheres(g.placement, 2 * np.asarray(shape.halfSide))
        elif isinstance(shape, coal.Cylinder):
            r, length = shape.radius, 2 * shape.halfLength
            n = max(1, int(np.ceil(length / r - 1e-9)))
            offsets = (np.arange(n) + 0.5) / n * length - length / 2
            axis = g.placement.rotation[:, 2]
            centers = [g.placement.translation + s * axis for s in offsets]
            radius = float(np.hypot(r, length / (2 * n)))
        else:
            raise BlindError(
                f"robot {name!r}: link {link!r} has a {type(shape).__name__} collision shape; "
                "only spheres, cylinders and boxes are supported"
            )
        for c in centers:
            i = count[link] = count.get(link, -1) + 1
            out.addGeometryObject(
                pin.GeometryObject(
                    f"{link}_{i}", g.parentJoint, g.parentFrame, pin.SE3(np.eye(3), np.array(c)), coal.Sphere(radius)
                )
            )
    return out


def _box_spheres(placement: pin.SE3, size: np.ndarray) -> tuple[list[np.ndarray], float]:
    """A box (full lengths ``size``) cut into n_x × n_y × n_z cells no longer than its shortest
    side; the sphere around each cell (radius = half its diagonal) — together they enclose the box."""
    n = np.maximum(1, np.ceil(size / size.min() - 1e-9)).astype(int)
    cell = size / n
    grid = np.stack(np.meshgrid(*[(np.arange(k) + 0.5) / k - 0.5 for k in n], indexing="ij"), axis=-1).reshape(-1, 3)
    local = grid * size
    return list(placement.translation + local @ placement.rotation.T), float(np.linalg.norm(cell) / 2)


def _self_pairs(links: list[str], joints: np.ndarray, disabled: set[frozenset[str]]) -> np.ndarray:
    """Sphere pairs that are checked: on different links, whose link pair is not disabled, and on
    different joints of the reduced model (spheres on one rigid body keep their distance)."""
    i, j = np.triu_indices(len(links), k=1)
    keep = [
        a
        for a in range(len(i))
        if joints[i[a]] != joints[j[a]]
        and frozenset((links[i[a]], links[j[a]])) not in disabled
        and links[i[a]] != links[j[a]]
    ]
    return np.stack([i[keep], j[keep]], axis=1) if keep else np.zeros((0, 2), dtype=int)


def _named(
    spec,
    urdf: Path,
    srdf: Path | None,
    group: list[str],
    fixed: dict[str, float],
    ee_frame: str,
    camera_frame: str | None = None,
    camera_mount: CameraMount | None = None,
) -> RobotDescription:
    """A bundled robot's description with a scenario's ``robot`` overrides (planning joints,
    frames, fixed joint values) laid over its defaults."""
    planned = tuple(spec.planning_joints or group) if spec is not None else tuple(group)
    overrides = dict(spec.fixed_joints) if spec is not None else {}
    fixed = {**{j: v for j, v in fixed.items() if j not in planned}, **overrides}
    ee = (spec.end_effector_frame if spec is not None else None) or ee_frame
    camera = (spec.camera_frame if spec is not None else None) or camera_frame
    if camera_mount is not None and camera not in (None, camera_mount.name):
        camera_mount = None  # the scenario names another camera frame
    return RobotDescription(
        urdf=str(urdf),
        name=spec.name if spec is not None and spec.name else "",
        srdf=None if srdf is None else str(srdf),
        planning_joints=planned,
        end_effector=ee,
        camera=camera,
        camera_mount=camera_mount,
        fixed_joints=tuple(sorted(fixed.items())),
    )


def fetch_description(spec=None, urdf: Path = FETCH_DIR / "fetch.urdf") -> RobotDescription:
    """Fetch from our URDF (spheres fitted to the real meshes), planning torso + 7 arm joints."""
    return _named(
        spec, urdf, FETCH_DIR / "fetch.srdf", FETCH_GROUP, FETCH_FIXED, "gripper_link", "head_camera_depth_frame"
    )


def load_fetch(spec=None) -> Robot:
    """The ``fetch`` robot plugin: a :class:`RobotDescription` of our Fetch URDF."""
    return Robot(fetch_description(spec))


def panda_files() -> tuple[Path, Path]:
    """URDF and SRDF of the Panda in the example-robot-data wheel."""
    try:
        dist = distribution("example-robot-data")
    except PackageNotFoundError:
        raise BlindError("robot 'panda' needs the example-robot-data wheel: pip install 'blind[panda]'") from None
    urdf, srdf = Path(str(dist.locate_file(PANDA_URDF))), Path(str(dist.locate_file(PANDA_SRDF)))  # a SimplePath
    if not urdf.exists():
        raise BlindError(f"robot 'panda': {urdf} is missing from the example-robot-data wheel")
    return urdf, srdf


def load_panda(spec=None) -> Robot:
    """The ``panda`` robot plugin: example-robot-data's Panda (capsules → spheres), fingers locked,
    a virtual camera frame."""
    urdf, srdf = panda_files()
    return Robot(_named(spec, urdf, srdf, PANDA_GROUP, PANDA_FIXED, "panda_hand_tcp", PANDA_CAMERA, PANDA_CAMERA_MOUNT))
