"""The compiled solve of :mod:`rollmatch.physics.kinematics` (numba).

The same linkage as ``kinematics._solve_numpy`` (the reference it is tested against), in the
upright's pose instead of its triangle: the wheel centre o at its height (design + travel) and
the rotation R from the design, equations the five rod lengths |o + R·r_i − h_i|² = l_i² (r_i
the rod's upright point from the design wheel centre); Newton in (δo_x, δo_y, δθ) — five
unknowns — with the rotation updated by Rodrigues' formula, the Jacobian rows
2·(d_i, r_i × d_i), partial-pivoting Gaussian elimination; at the solution the same Jacobian gives the exact
velocity and angular velocity per unit travel. Each geometry is continued along the travel from
the design height outwards (predictor: the previous point moved by its velocity), geometries
in parallel. Returns the triangle and its rates as the reference does."""

from __future__ import annotations

import numba as nb
import numpy as np

__all__ = ["solve_corners"]


@nb.njit(cache=True)
def _gauss(A, b, x, work):
    """x = A⁻¹ b by Gaussian elimination with partial pivoting (A, b copied into work);
    False if singular or not finite."""
    n = b.size
    for i in range(n):
        for j in range(n):
            work[i, j] = A[i, j]
        work[i, n] = b[i]
    for k in range(n):
        piv = k
        big = abs(work[k, k])
        for i in range(k + 1, n):
            if abs(work[i, k]) > big:
                big = abs(work[i, k])
                piv = i
        if not big > 0.0:
            return False
        if piv != k:
            for j in range(k, n + 1):
                t = work[k, j]
                work[k, j] = work[piv, j]
                work[piv, j] = t
        inv = 1.0 / work[k, k]
        for i in range(k + 1, n):
            f = work[i, k] * inv
            if f != 0.0:
                for j in range(k + 1, n + 1):
                    work[i, j] -= f * work[k, j]
    for i in range(n - 1, -1, -1):
        acc = work[i, n]
        for j in range(i + 1, n):
            acc -= work[i, j] * x[j]
        x[i] = acc / work[i, i]
        if not np.isfinite(x[i]):
            return False
    return True



@nb.njit(cache=True)
def _rotate(R, t0, t1, t2, out):
    """out = Rot(θ)·R for the rotation vector θ (Rodrigues)."""
    th2 = t0 * t0 + t1 * t1 + t2 * t2
    if th2 < 1e-16:
        s, c = 1.0 - th2 / 6.0, 0.5 - th2 / 24.0  # sin θ/θ, (1 − cos θ)/θ²
    else:
        th = np.sqrt(th2)
        s, c = np.sin(th) / th, (1.0 - np.cos(th)) / th2
    m00 = 1.0 - c * (t1 * t1 + t2 * t2)
    m11 = 1.0 - c * (t0 * t0 + t2 * t2)
    m22 = 1.0 - c * (t0 * t0 + t1 * t1)
    m01, m10 = c * t0 * t1 - s * t2, c * t0 * t1 + s * t2
    m02, m20 = c * t0 * t2 + s * t1, c * t0 * t2 - s * t1
    m12, m21 = c * t1 * t2 - s * t0, c * t1 * t2 + s * t0
    for j in range(3):
        a, b, d = R[0, j], R[1, j], R[2, j]
        out[0, j] = m00 * a + m01 * b + m02 * d
        out[1, j] = m10 * a + m11 * b + m12 * d
        out[2, j] = m20 * a + m21 * b + m22 * d


@nb.njit(cache=True)
def _res_jac(o, R, r0, H, rod2, res, jac, jz):
    """Rod residuals (5) and their Jacobian in (o_x, o_y, θ) (5 × 5), and in o_z (jz): the
    height equation fixes o_z, so it is not an unknown."""
    for i in range(5):
        r_0 = R[0, 0] * r0[i, 0] + R[0, 1] * r0[i, 1] + R[0, 2] * r0[i, 2]
        r_1 = R[1, 0] * r0[i, 0] + R[1, 1] * r0[i, 1] + R[1, 2] * r0[i, 2]
        r_2 = R[2, 0] * r0[i, 0] + R[2, 1] * r0[i, 1] + R[2, 2] * r0[i, 2]
        d0 = o[0] + r_0 - H[i, 0]
        d1 = o[1] + r_1 - H[i, 1]
        d2 = o[2] + r_2 - H[i, 2]
        res[i] = d0 * d0 + d1 * d1 + d2 * d2 - rod2[i]
        jac[i, 0], jac[i, 1], jz[i] = 2 * d0, 2 * d1, 2 * d2
        jac[i, 2] = 2 * (r_1 * d2 - r_2 * d1)
        jac[i, 3] = 2 * (r_2 * d0 - r_0 * d2)
        jac[i, 4] = 2 * (r_0 * d1 - r_1 * d0)


@nb.njit(cache=True)
def _newton(o, R, r0, H, rod2, zt, vel, res, jac, jz, step, work, rhs, Rn, tol, max_iter):
    """Newton on the pose (o, R) in place at the wheel-centre height zt; the velocity and
    angular velocity per unit travel into vel (v_z = 1). False if it does not converge."""
    o[2] = zt
    last = np.inf
    for _ in range(max_iter):
        _res_jac(o, R, r0, H, rod2, res, jac, jz)
        if last < tol:  # converged at the previous step: this Jacobian gives the rates
            for i in range(5):
                if not abs(res[i]) < 1e-9:
                    return False
                rhs[i] = -jz[i]
            if not _gauss(jac, rhs, step, work):
                return False
            vel[0], vel[1], vel[2] = step[0], step[1], 1.0
            vel[3], vel[4], vel[5] = step[2], step[3], step[4]
            return True
        for i in range(5):
            rhs[i] = -res[i]
        if not _gauss(jac, rhs, step, work):
            return False
        last = 0.0
        for i in range(5):
            last = max(last, abs(step[i]))
        o[0] += step[0]
        o[1] += step[1]
        _rotate(R, step[2], step[3], step[4], Rn)
        R[:, :] = Rn
    return False


@nb.njit(parallel=True, nogil=True, cache=True)
def solve_corners(x0, chassis, abc, rod2, side2, travel, tol=1e-8, max_iter=30):
    """Triangles X (G, T, 3, 3), their travel rates dX (G, T, 3, 3), the angular velocity per
    unit travel W (G, T, 3) and convergence (G, T),
    from the arguments of ``kinematics._System`` (``side2`` is implied by the rigid pose).
    Newton stops after a step below ``tol`` [m, rad]: quadratic convergence leaves an error of
    the order of (tol)²/(link length), below 1e-14 m."""
    G = x0.shape[0]
    T = travel.size
    X = np.full((G, T, 3, 3), np.nan)
    dX = np.full((G, T, 3, 3), np.nan)
    W = np.full((G, T, 3), np.nan)
    ok = np.zeros((G, T), dtype=np.bool_)
    order = np.argsort(travel)
    i0 = 0  # the travel point nearest the design height
    for k in range(T):
        if abs(travel[order[k]]) < abs(travel[order[i0]]):
            i0 = k
    for g in nb.prange(G):
        res = np.empty(5)
        jac = np.empty((5, 5))
        jz = np.empty(5)
        step = np.empty(5)
        work = np.empty((5, 6))
        rhs = np.empty(5)
        vel = np.empty(6)
        o = np.empty(3)
        R = np.empty((3, 3))
        Rn = np.empty((3, 3))
        o_keep = np.empty(3)
        R_keep = np.empty((3, 3))
        v_keep = np.empty(6)
        o_0 = np.empty(3)
        R_0 = np.empty((3, 3))
        v_0 = np.empty(6)
        # the rods' and the triangle's upright points from the design wheel centre
        r0 = np.empty((5, 3))
        tri = np.empty((3, 3))
        for a in range(3):
            for b in range(3):
                tri[a, b] = x0[g, a, b] - x0[g, 0, b]
        u = tri[1]
        v = tri[2]
        w0 = u[1] * v[2] - u[2] * v[1]
        w1 = u[2] * v[0] - u[0] * v[2]
        w2 = u[0] * v[1] - u[1] * v[0]
        for i in range(5):
            a, b, c = abc[g, i, 0], abc[g, i, 1], abc[g, i, 2]
            r0[i, 0] = a * u[0] + b * v[0] + c * w0
            r0[i, 1] = a * u[1] + b * v[1] + c * w1
            r0[i, 2] = a * u[2] + b * v[2] + c * w2
        z0 = x0[g, 0, 2]
        for direction in (1, -1):
            start = i0 if direction == 1 else i0 - 1
            stop = T if direction == 1 else -1
            have = direction == -1 and ok[g, order[i0]]
            s_prev = travel[order[i0]]
            if have:  # downwards: from the point nearest the design
                o_keep[:], R_keep[:, :], v_keep[:] = o_0, R_0, v_0
            for k in range(start, stop, direction):
                j = order[k]
                s = travel[j]
                if have:  # predictor: the last solution moved by its rates
                    ds = s - s_prev
                    for a in range(3):
                        o[a] = o_keep[a] + v_keep[a] * ds
                    _rotate(R_keep, v_keep[3] * ds, v_keep[4] * ds, v_keep[5] * ds, R)
                else:  # the design translated by the travel
                    o[:] = x0[g, 0]
                    o[2] += s
                    R[:, :] = 0.0
                    R[0, 0] = R[1, 1] = R[2, 2] = 1.0
                good = _newton(o, R, r0, chassis[g], rod2[g], z0 + s, vel, res, jac, jz, step,
                               work, rhs, Rn, tol, max_iter)
                if good:
                    ok[g, j] = True
                    for a in range(3):
                        # the triangle o, o + R·(p0 − o0), o + R·(q0 − o0) and its rates
                        for t in range(3):
                            x = o[a]
                            dx = vel[a]
                            if t > 0:
                                x += R[a, 0] * tri[t, 0] + R[a, 1] * tri[t, 1] + R[a, 2] * tri[t, 2]
                            X[g, j, t, a] = x
                            dX[g, j, t, a] = dx
                    W[g, j, 0], W[g, j, 1], W[g, j, 2] = vel[3], vel[4], vel[5]
                    for t in range(1, 3):  # rates of p, q: v + ω × (x − o)
                        e0 = X[g, j, t, 0] - o[0]
                        e1 = X[g, j, t, 1] - o[1]
                        e2 = X[g, j, t, 2] - o[2]
                        dX[g, j, t, 0] += vel[4] * e2 - vel[5] * e1
                        dX[g, j, t, 1] += vel[5] * e0 - vel[3] * e2
                        dX[g, j, t, 2] += vel[3] * e1 - vel[4] * e0
                    o_keep[:], R_keep[:, :], v_keep[:] = o, R, vel
                    s_prev = s
                    have = True
                    if k == i0:  # kept for the downward pass
                        o_0[:], R_0[:, :], v_0[:] = o, R, vel
    return X, dX, W, ok
