"""Compiled inverse kinematics: damped least squares over :mod:`blind_cli.kinematics`' forward pass.

The algorithm is pinocchio's CLIK example (what :meth:`blind_cli.robot.Robot.ik` ran through
pinocchio's bindings before), step by step:

    e  = log6(oMf⁻¹ · goal)                     pose error in the frame (position only: goal − p),
    J  = Jlog6((oMf⁻¹ · goal)⁻¹) · J_local      d e / d q = −J,
    dq = Jᵀ (J Jᵀ + λ I)⁻¹ e,   scaled so |dq|∞ ≤ max_step,   q ← project(q + dq),

stopping when |goal − p| ≤ tol_pos (and |e_ω| ≤ tol_rot). log3, log6 and Jlog6 are pinocchio's
closed forms (``spatial/log.hxx``: the Rodrigues inverse, its Taylor branches near 0 and the
diagonal branch near π); the frame Jacobian is the usual geometric one, a revolute joint j
contributing [ω_j × (p − o_j); ω_j] and a prismatic one [a_j; 0] in the world, rotated into the
frame. ``tests/test_ik.py`` checks log6, Jlog6 and the Jacobian against pinocchio to 1e-9 and the
solutions against the pinocchio loop.

Why compiled: through the bindings one iteration cost ~40 µs of CPU (six calls and their
conversions), and IK was 45 % of a roadmap demonstration's CPU (sampling the start and goal of each
problem); here a whole run of up to 100 iterations costs ~60 µs (``benchmarks/bench_ik.py``: 66×).
The 6×6 solve is a Cholesky factorisation in plain loops (J Jᵀ + λ I is symmetric positive
definite), the products too: no BLAS or LAPACK call, which also keeps numba's one-time compile short.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from blind_cli.kinematics import frame_placement, joint_placements

_EPS = np.finfo(float).eps
_PREC2 = _EPS ** (1.0 / 3.0)  # pinocchio's TaylorSeriesExpansion precision<2>
_PREC3 = _EPS ** (1.0 / 4.0)  # precision<3>


@njit(cache=True)
def frame_jacobian(oR, op, parents, axis, prismatic, q_index, joint, R, p, local, J):
    """The frame's Jacobian (6, d) [v; ω] into J: ``local`` True in the frame's own axes (pinocchio's
    LOCAL), else in the base axes at the frame's origin (LOCAL_WORLD_ALIGNED)."""
    J[:, :] = 0.0
    j = joint
    while j > 0:
        col = q_index[j]
        wx = oR[j, 0, 0] * axis[j, 0] + oR[j, 0, 1] * axis[j, 1] + oR[j, 0, 2] * axis[j, 2]
        wy = oR[j, 1, 0] * axis[j, 0] + oR[j, 1, 1] * axis[j, 1] + oR[j, 1, 2] * axis[j, 2]
        wz = oR[j, 2, 0] * axis[j, 0] + oR[j, 2, 1] * axis[j, 1] + oR[j, 2, 2] * axis[j, 2]
        if prismatic[j]:
            v0, v1, v2, w0, w1, w2 = wx, wy, wz, 0.0, 0.0, 0.0
        else:
            dx, dy, dz = p[0] - op[j, 0], p[1] - op[j, 1], p[2] - op[j, 2]
            v0, v1, v2 = wy * dz - wz * dy, wz * dx - wx * dz, wx * dy - wy * dx
            w0, w1, w2 = wx, wy, wz
        if local:
            for r in range(3):
                J[r, col] = R[0, r] * v0 + R[1, r] * v1 + R[2, r] * v2
                J[r + 3, col] = R[0, r] * w0 + R[1, r] * w1 + R[2, r] * w2
        else:
            J[0, col], J[1, col], J[2, col], J[3, col], J[4, col], J[5, col] = v0, v1, v2, w0, w1, w2
        j = parents[j]


@njit(cache=True)
def _axis_at(i0, val, R, axis):
    """pinocchio's compute_theta_axis<i0> (the θ ≈ π branch of log3): angle, axis into ``axis``."""
    i1, i2 = (i0 + 1) % 3, (i0 + 2) % 3
    s = math.sqrt(val + _EPS + _EPS * _EPS) * (1.0 if R[i2, i1] >= R[i1, i2] else -1.0)
    axis[i0] = s / 2.0
    axis[i1] = 1.0 / (2.0 * s) * (R[i1, i0] + R[i0, i1])
    axis[i2] = 1.0 / (2.0 * s) * (R[i2, i0] + R[i0, i2])
    w = 1.0 / (2.0 * s) * (R[i2, i1] - R[i1, i2])
    n = math.sqrt(axis[0] ** 2 + axis[1] ** 2 + axis[2] ** 2)
    for k in range(3):
        axis[k] /= n
    return 2.0 * math.atan2(n, w)


@njit(cache=True)
def log3(R, w):
    """The rotation vector of R into w (‖w‖ = θ ∈ [0, π]); returns θ. pinocchio's log3."""
    Rn = np.empty((3, 3))  # renormalised: columns 0, 1 unit, then 2 = 0 × 1, 0 = 1 × 2
    n0 = math.sqrt(R[0, 0] ** 2 + R[1, 0] ** 2 + R[2, 0] ** 2)
    n1 = math.sqrt(R[0, 1] ** 2 + R[1, 1] ** 2 + R[2, 1] ** 2)
    for r in range(3):
        Rn[r, 0], Rn[r, 1] = R[r, 0] / n0, R[r, 1] / n1
    Rn[0, 2] = Rn[1, 0] * Rn[2, 1] - Rn[2, 0] * Rn[1, 1]
    Rn[1, 2] = Rn[2, 0] * Rn[0, 1] - Rn[0, 0] * Rn[2, 1]
    Rn[2, 2] = Rn[0, 0] * Rn[1, 1] - Rn[1, 0] * Rn[0, 1]
    Rn[0, 0] = Rn[1, 1] * Rn[2, 2] - Rn[2, 1] * Rn[1, 2]
    Rn[1, 0] = Rn[2, 1] * Rn[0, 2] - Rn[0, 1] * Rn[2, 2]
    Rn[2, 0] = Rn[0, 1] * Rn[1, 2] - Rn[1, 1] * Rn[0, 2]
    tr = Rn[0, 0] + Rn[1, 1] + Rn[2, 2]
    cos_value = (tr - 1.0) / 2.0
    if cos_value < -1.0 + _PREC2:  # θ ≈ π: from the largest diagonal entry
        v0, v1, v2 = 2 * Rn[0, 0] - tr + 1.0, 2 * Rn[1, 1] - tr + 1.0, 2 * Rn[2, 2] - tr + 1.0
        i0 = (0 if v0 >= v2 else 2) if v0 >= v1 else (1 if v1 >= v2 else 2)
        theta = _axis_at(i0, (v0, v1, v2)[i0], Rn, w)
        for k in range(3):
            w[k] *= theta
        return theta
    acos_expansion = math.sqrt(2 * (1 - cos_value) + _EPS * _EPS)
    if tr > 3.0 - _PREC2:
        theta = acos_expansion
    elif tr < -1.0 + _PREC2:
        theta = math.pi - acos_expansion
    else:
        theta = math.acos(cos_value)
    a0, a1, a2 = (Rn[2, 1] - Rn[1, 2]) / 2, (Rn[0, 2] - Rn[2, 0]) / 2, (Rn[1, 0] - Rn[0, 1]) / 2  # unSkew
    n2 = a0 * a0 + a1 * a1 + a2 * a2
    t = theta / math.sin(theta) if theta >= _PREC2 else 1.0 + n2 / 6.0 + n2 * n2 * 3.0 / 40.0
    w[0], w[1], w[2] = t * a0, t * a1, t * a2
    return theta


@njit(cache=True)
def log6(R, p, out):
    """pinocchio's log6 of (R, p) into out = [v; ω]."""
    w = np.empty(3)
    theta = log3(R, w)
    a0, a1, a2 = (R[2, 1] - R[1, 2]) / 2, (R[0, 2] - R[2, 0]) / 2, (R[1, 0] - R[0, 1]) / 2
    t2 = a0 * a0 + a1 * a1 + a2 * a2
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr >= 3.0 - _PREC2:
        alpha, beta = 1.0 - t2 / 12.0 - t2 * t2 / 720.0, 1.0 / 12.0 + t2 / 720.0
    else:
        st, ct = math.sin(theta), math.cos(theta)
        alpha = theta * st / (2.0 * (1.0 - ct))
        beta = 1.0 / (theta * theta) - st / (2.0 * theta * (1.0 - ct))
    wp = beta * (w[0] * p[0] + w[1] * p[1] + w[2] * p[2])
    out[0] = alpha * p[0] - 0.5 * (w[1] * p[2] - w[2] * p[1]) + wp * w[0]
    out[1] = alpha * p[1] - 0.5 * (w[2] * p[0] - w[0] * p[2]) + wp * w[1]
    out[2] = alpha * p[2] - 0.5 * (w[0] * p[1] - w[1] * p[0]) + wp * w[2]
    out[3], out[4], out[5] = w[0], w[1], w[2]


@njit(cache=True)
def _add_skew(v, M, r0, c0):
    """M[r0:r0+3, c0:c0+3] += [v]ₓ."""
    M[r0 + 0, c0 + 1] -= v[2]
    M[r0 + 0, c0 + 2] += v[1]
    M[r0 + 1, c0 + 0] += v[2]
    M[r0 + 1, c0 + 2] -= v[0]
    M[r0 + 2, c0 + 0] -= v[1]
    M[r0 + 2, c0 + 1] += v[0]


@njit(cache=True)
def jlog6(R, p, out):
    """pinocchio's Jlog6 of (R, p) into out (6, 6): [[A, B], [0, A]], A = Jlog3."""
    w = np.empty(3)
    t = log3(R, w)
    st, ct = math.sin(t), math.cos(t)
    out[:, :] = 0.0
    if t < _PREC3:  # Jlog3
        alpha, diag = 1.0 / 12.0 + t * t / 720.0, 0.5 * (2 - t * t / 6.0)
    else:
        st_1mct = st / (1.0 - ct)
        alpha, diag = 1.0 / (t * t) - st_1mct / (2.0 * t), 0.5 * (t * st_1mct)
    for r in range(3):
        for c in range(3):
            out[r, c] = alpha * w[r] * w[c]
        out[r, r] += diag
    half = np.empty(3)
    for k in range(3):
        half[k] = 0.5 * w[k]
    _add_skew(half, out, 0, 0)
    for r in range(3):
        for c in range(3):
            out[r + 3, c + 3] = out[r, c]
    t2 = t * t
    if t < _PREC3:
        beta, beta_dot_over_theta = 1.0 / 12.0 + t2 / 720.0, 1.0 / 360.0
    else:
        tinv = 1.0 / t
        t2inv = tinv * tinv
        inv_2_2ct = 1.0 / (2.0 * (1.0 - ct))
        beta = t2inv - st * tinv * inv_2_2ct
        beta_dot_over_theta = -2.0 * t2inv * t2inv + (1.0 + st * tinv) * t2inv * inv_2_2ct
    wTp = w[0] * p[0] + w[1] * p[1] + w[2] * p[2]
    C = np.empty((3, 3))
    for r in range(3):
        v3 = beta_dot_over_theta * wTp * w[r] - (t2 * beta_dot_over_theta + 2.0 * beta) * p[r]
        for c in range(3):
            C[r, c] = v3 * w[c] + beta * w[r] * p[c]
        C[r, r] += wTp * beta
    for k in range(3):
        half[k] = 0.5 * p[k]
    _add_skew(half, C, 0, 0)
    for r in range(3):
        for c in range(3):
            out[r, c + 3] = C[r, 0] * out[0, c] + C[r, 1] * out[1, c] + C[r, 2] * out[2, c]


@njit(cache=True)
def _cholesky_solve(A, b, x):
    """x = A⁻¹ b for a symmetric positive definite A (m ≤ 6 here: J Jᵀ + λ I), by Cholesky in
    place of A's lower triangle; plain loops, no LAPACK call to compile."""
    m = len(b)
    for j in range(m):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        A[j, j] = math.sqrt(s)
        for i in range(j + 1, m):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / A[j, j]
    for i in range(m):  # L y = b
        s = b[i]
        for k in range(i):
            s -= A[i, k] * x[k]
        x[i] = s / A[i, i]
    for i in range(m - 1, -1, -1):  # Lᵀ x = y
        s = x[i]
        for k in range(i + 1, m):
            s -= A[k, i] * x[k]
        x[i] = s / A[i, i]


@njit(cache=True)
def project(q, lower, upper, continuous):
    """Into the limits in place: continuous joints wrap to [-π, π), the others are clipped."""
    for k in range(len(q)):
        q[k] = min(max(q[k], lower[k]), upper[k])
        if continuous[k]:
            q[k] = (q[k] + math.pi) % (2 * math.pi) - math.pi


@njit(cache=True)
def dls(
    q0,
    parents,
    PR,
    Pp,
    axis,
    prismatic,
    q_index,
    joint,
    fR,
    fp,
    gR,
    gp,
    lower,
    upper,
    continuous,
    position_only,
    tol_pos,
    tol_rot,
    iterations,
    damping,
    max_step,
    out,
):
    """Damped least squares from q0 (projected) toward the frame pose (gR, gp); the solution into
    ``out`` and True, or False after ``iterations`` steps (the module docstring's loop)."""
    d = len(q0)
    q = q0.copy()
    project(q, lower, upper, continuous)
    oR, op = np.empty(PR.shape), np.empty(Pp.shape)
    R, p = np.empty((3, 3)), np.empty(3)
    Jf = np.empty((6, d))
    m = 3 if position_only else 6
    J = np.empty((m, d))
    err = np.empty(m)
    iR, ip, mR, mp = np.empty((3, 3)), np.empty(3), np.empty((3, 3)), np.empty(3)
    L, e6 = np.empty((6, 6)), np.empty(6)
    A = np.empty((m, m))
    y, dq = np.empty(m), np.empty(d)
    for _ in range(iterations):
        joint_placements(q, parents, PR, Pp, axis, prismatic, q_index, oR, op)
        frame_placement(oR, op, joint, fR, fp, R, p)
        dp0, dp1, dp2 = gp[0] - p[0], gp[1] - p[1], gp[2] - p[2]
        dist = math.sqrt(dp0 * dp0 + dp1 * dp1 + dp2 * dp2)
        if position_only:
            if dist <= tol_pos:
                out[:] = q
                return True
            err[0], err[1], err[2] = dp0, dp1, dp2
            frame_jacobian(oR, op, parents, axis, prismatic, q_index, joint, R, p, False, Jf)
            J[:, :] = Jf[:3, :]
        else:
            for r in range(3):  # iMd = oMf⁻¹ · goal = (Rᵀ gR, Rᵀ (gp − p))
                for c in range(3):
                    iR[r, c] = R[0, r] * gR[0, c] + R[1, r] * gR[1, c] + R[2, r] * gR[2, c]
                ip[r] = R[0, r] * dp0 + R[1, r] * dp1 + R[2, r] * dp2
            log6(iR, ip, e6)
            if dist <= tol_pos and math.sqrt(e6[3] ** 2 + e6[4] ** 2 + e6[5] ** 2) <= tol_rot:
                out[:] = q
                return True
            err[:] = e6
            for r in range(3):  # iMd⁻¹ = (iRᵀ, −iRᵀ ip)
                for c in range(3):
                    mR[r, c] = iR[c, r]
                mp[r] = -(iR[0, r] * ip[0] + iR[1, r] * ip[1] + iR[2, r] * ip[2])
            jlog6(mR, mp, L)
            frame_jacobian(oR, op, parents, axis, prismatic, q_index, joint, R, p, True, Jf)
            for r in range(6):
                for c in range(d):
                    acc = 0.0
                    for k in range(6):
                        acc += L[r, k] * Jf[k, c]
                    J[r, c] = acc
        for r in range(m):  # A = J Jᵀ + λ I
            for c in range(r + 1):
                acc = 0.0
                for k in range(d):
                    acc += J[r, k] * J[c, k]
                A[r, c] = A[c, r] = acc
            A[r, r] += damping
        _cholesky_solve(A, err, y)
        for k in range(d):
            acc = 0.0
            for r in range(m):
                acc += J[r, k] * y[r]
            dq[k] = acc
        big = 0.0
        for k in range(d):
            big = max(big, abs(dq[k]))
        scale = min(1.0, max_step / (big + 1e-12))
        for k in range(d):
            q[k] += dq[k] * scale
        project(q, lower, upper, continuous)
    return False
