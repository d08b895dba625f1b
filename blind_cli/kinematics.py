"""Compiled forward kinematics of the sphere model: sphere centres from planning configurations.

The robot stays defined by pinocchio (:class:`blind_cli.robot.Robot` loads the URDF and reduces
the model to the planning joints); this module only reads, once, what the reduced model holds
for every joint — its parent, its placement in the parent's frame and its motion axis (pinocchio's
motion subspace S: angular for revolute joints, linear for prismatic ones) — and composes them in
a numba-compiled loop, as pinocchio's forward pass does:

    oMi[j] = oMi[parent(j)] · jointPlacement[j] · M_j(q_j),
    M_j(θ) = (exp([a_j]ₓ θ), 0) revolute,   (I, a_j θ) prismatic,

with the continuous joints (pinocchio's cos/sin pair) taken as their planning angle θ. A sphere
centre is oMi[its joint] applied to its centre in that joint's frame. ``tests/test_validity.py``
checks the result against pinocchio to 1e-9.

Why compiled: one pinocchio pass from Python costs ~20 µs per configuration (the binding's call
and the conversion of the placements), which made FK most of a validity check; this loop costs
well under a microsecond (``benchmarks/bench_validity.py``). ``cache=True`` keeps the machine code
on disk next to the module, so a process loads it instead of compiling it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numba import njit


@dataclass(frozen=True, eq=False)
class Chain:
    """The reduced model's joints (index 0: the universe) and the spheres fixed to them, as arrays."""

    parents: np.ndarray  # (J,) int64, parents[0] = 0
    placement_R: np.ndarray  # (J,3,3) joint placement in the parent frame
    placement_p: np.ndarray  # (J,3)
    axis: np.ndarray  # (J,3) unit motion axis in the joint frame
    prismatic: np.ndarray  # (J,) bool
    q_index: np.ndarray  # (J,) int64: the planning coordinate of each joint (-1: universe)
    sphere_joint: np.ndarray  # (S,) int64
    sphere_local: np.ndarray  # (S,3) centre in its joint's frame

    @classmethod
    def from_model(cls, model: pin.Model, joint_names: list[str], sphere_joint, sphere_local) -> Chain:
        """From a pinocchio model whose joints are exactly the 1-DOF planning joints ``joint_names``."""
        J = model.njoints
        data = model.createData()
        pin.forwardKinematics(model, data, pin.neutral(model))  # fills every joint's motion subspace
        parents = np.array([model.parents[j] for j in range(J)], dtype=np.int64)
        R = np.empty((J, 3, 3))
        p = np.empty((J, 3))
        axis = np.zeros((J, 3))
        prismatic = np.zeros(J, dtype=bool)
        q_index = np.full(J, -1, dtype=np.int64)
        R[0], p[0] = np.eye(3), np.zeros(3)
        for j in range(1, J):
            R[j], p[j] = model.jointPlacements[j].rotation, model.jointPlacements[j].translation
            S = np.asarray(data.joints[j].S, dtype=float).reshape(6, -1)
            if S.shape[1] != 1:
                raise ValueError(f"kinematics: joint {model.names[j]!r} has {S.shape[1]} degrees of freedom, not 1")
            linear, angular = S[:3, 0], S[3:, 0]
            prismatic[j] = np.linalg.norm(angular) < 1e-12
            a = linear if prismatic[j] else angular
            axis[j] = a / np.linalg.norm(a)
            q_index[j] = joint_names.index(model.names[j])
        return cls(
            parents,
            R,
            p,
            axis,
            prismatic,
            q_index,
            np.array(sphere_joint, dtype=np.int64),
            np.array(sphere_local, dtype=float).reshape(-1, 3),
        )

    def args(self) -> tuple:
        """The arrays :func:`sphere_centers_into` takes after ``q``, in order."""
        return (
            self.parents,
            self.placement_R,
            self.placement_p,
            self.axis,
            self.prismatic,
            self.q_index,
            self.sphere_joint,
            self.sphere_local,
        )

    def centers(self, Q) -> np.ndarray:
        """(n, S, 3) sphere centres of configurations Q (n, d)."""
        Q = np.ascontiguousarray(np.atleast_2d(np.asarray(Q, dtype=float)))
        out = np.empty((len(Q), len(self.sphere_joint), 3))
        batch_sphere_centers(Q, *self.args(), out)
        return out

    def frame_poses(self, Q, frame: tuple[int, np.ndarray, np.ndarray]) -> np.ndarray:
        """(n, 4, 4) poses of a frame (its joint, rotation and translation in that joint) at Q (n, d)."""
        Q = np.ascontiguousarray(np.atleast_2d(np.asarray(Q, dtype=float)))
        out = np.empty((len(Q), 4, 4))
        batch_frame_placements(Q, *self.args()[:6], *frame, out)
        return out

    def placements(self, q) -> tuple[np.ndarray, np.ndarray]:
        """Every joint's world rotation (J,3,3) and translation (J,3) at one configuration."""
        oR, op = np.empty_like(self.placement_R), np.empty_like(self.placement_p)
        joint_placements(
            np.asarray(q, dtype=float),
            self.parents,
            self.placement_R,
            self.placement_p,
            self.axis,
            self.prismatic,
            self.q_index,
            oR,
            op,
        )
        return oR, op


@njit(cache=True, fastmath=False)
def joint_placements(q, parents, PR, Pp, axis, prismatic, q_index, oR, op):
    """oMi of every joint into (oR, op): the forward pass of the module docstring."""
    oR[0, :, :] = 0.0
    for k in range(3):
        oR[0, k, k] = 1.0
        op[0, k] = 0.0
    M = np.empty((3, 3))
    for j in range(1, len(parents)):
        t = q[q_index[j]]
        ax, ay, az = axis[j, 0], axis[j, 1], axis[j, 2]
        if prismatic[j]:
            for r in range(3):
                for c in range(3):
                    M[r, c] = PR[j, r, c]
            lx, ly, lz = (
                Pp[j, 0] + t * (PR[j, 0, 0] * ax + PR[j, 0, 1] * ay + PR[j, 0, 2] * az),
                Pp[j, 1] + t * (PR[j, 1, 0] * ax + PR[j, 1, 1] * ay + PR[j, 1, 2] * az),
                Pp[j, 2] + t * (PR[j, 2, 0] * ax + PR[j, 2, 1] * ay + PR[j, 2, 2] * az),
            )
        else:  # Rodrigues: exp([a]x t) = I + sin t [a]x + (1 - cos t) [a]x²
            s, c1 = np.sin(t), 1.0 - np.cos(t)
            E00, E01, E02 = 1.0 - c1 * (ay * ay + az * az), -s * az + c1 * ax * ay, s * ay + c1 * ax * az
            E10, E11, E12 = s * az + c1 * ax * ay, 1.0 - c1 * (ax * ax + az * az), -s * ax + c1 * ay * az
            E20, E21, E22 = -s * ay + c1 * ax * az, s * ax + c1 * ay * az, 1.0 - c1 * (ax * ax + ay * ay)
            for r in range(3):
                a0, a1, a2 = PR[j, r, 0], PR[j, r, 1], PR[j, r, 2]
                M[r, 0] = a0 * E00 + a1 * E10 + a2 * E20
                M[r, 1] = a0 * E01 + a1 * E11 + a2 * E21
                M[r, 2] = a0 * E02 + a1 * E12 + a2 * E22
            lx, ly, lz = Pp[j, 0], Pp[j, 1], Pp[j, 2]
        i = parents[j]
        for r in range(3):
            b0, b1, b2 = oR[i, r, 0], oR[i, r, 1], oR[i, r, 2]
            for c in range(3):
                oR[j, r, c] = b0 * M[0, c] + b1 * M[1, c] + b2 * M[2, c]
            op[j, r] = op[i, r] + b0 * lx + b1 * ly + b2 * lz


@njit(cache=True)
def frame_placement(oR, op, joint, fR, fp, R, p):
    """oMf = oMi[joint] · jMf into (R, p)."""
    for r in range(3):
        for c in range(3):
            R[r, c] = oR[joint, r, 0] * fR[0, c] + oR[joint, r, 1] * fR[1, c] + oR[joint, r, 2] * fR[2, c]
        p[r] = op[joint, r] + oR[joint, r, 0] * fp[0] + oR[joint, r, 1] * fp[1] + oR[joint, r, 2] * fp[2]


@njit(cache=True)
def batch_frame_placements(Q, parents, PR, Pp, axis, prismatic, q_index, joint, fR, fp, out):
    """Homogeneous poses (n, 4, 4) of one frame (fixed to ``joint`` at (fR, fp)) for every row of Q into out."""
    oR = np.empty(PR.shape)
    op = np.empty(Pp.shape)
    R, p = np.empty((3, 3)), np.empty(3)
    for k in range(Q.shape[0]):
        joint_placements(Q[k], parents, PR, Pp, axis, prismatic, q_index, oR, op)
        frame_placement(oR, op, joint, fR, fp, R, p)
        out[k, :3, :3] = R
        out[k, :3, 3] = p
        out[k, 3, :3] = 0.0
        out[k, 3, 3] = 1.0


@njit(cache=True)
def sphere_centers_into(q, parents, PR, Pp, axis, prismatic, q_index, sphere_joint, sphere_local, oR, op, out):
    """Sphere centres (S,3) of one configuration into ``out`` (oR, op: (J,3,3), (J,3) scratch)."""
    joint_placements(q, parents, PR, Pp, axis, prismatic, q_index, oR, op)
    for s in range(len(sphere_joint)):
        j = sphere_joint[s]
        x, y, z = sphere_local[s, 0], sphere_local[s, 1], sphere_local[s, 2]
        for r in range(3):
            out[s, r] = op[j, r] + oR[j, r, 0] * x + oR[j, r, 1] * y + oR[j, r, 2] * z


@njit(cache=True)
def batch_sphere_centers(Q, parents, PR, Pp, axis, prismatic, q_index, sphere_joint, sphere_local, out):
    """:func:`sphere_centers_into` for every row of Q (n, d) into out (n, S, 3)."""
    oR = np.empty(PR.shape)
    op = np.empty(Pp.shape)
    for k in range(Q.shape[0]):
        sphere_centers_into(Q[k], parents, PR, Pp, axis, prismatic, q_index, sphere_joint, sphere_local, oR, op, out[k])
