"""The compiled time integration of :mod:`rollmatch.nonlinear` (numba): the same fixed-step
RK4 with the same per-wheel equations (slip from tan δ and the wheel velocities, loads with
the lagged a_y, the symmetric Magic Formula of :mod:`rollmatch._tires_numba`, the compliance
steer's two secant-Newton steps or the relaxation states) and the same Hermite dense output,
one design per iteration, designs in parallel, no temporaries. The numpy path
(:func:`rollmatch.nonlinear._integrate`) is the reference it is tested against."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ._tires_numba import _fy_at, _fy_at_lanes, _load_terms
from ._vmath import vatan, vtan

__all__ = ["WHEEL_FIELDS", "BODY_FIELDS", "integrate"]

#: per-wheel coefficients, rows of the (N, len, 4) array (fl, fr, rl, rr)
WHEEL_FIELDS = ("x", "y", "roll_steer", "camber", "fz0", "dfz_phi", "dfz_p", "dfz_ay", "sd",
                "st", "den0", "g0", "mg0", "trail")  # fmt: skip
#: per-design body coefficients, columns of the (N, len) array
BODY_FIELDS = ("steering_ratio", "mass", "sprung_mass", "h_s", "yaw_inertia",
               "roll_yaw_product", "roll_inertia_axis", "roll_stiffness", "roll_damping")  # fmt: skip

_SMALL = 1e-7  # |slip| below which the secant slope falls back to the linear one


@nb.njit(cache=True, inline="always")
def _tan_sum(ta, a_k, e):
    """tan(a_k + e) for tan a_k = ta and a small e [rad], without a transcendental: tan e by
    its series (the next term is below 1e-16 e for |e| <= 0.05; math.tan beyond)."""
    if abs(e) > 0.05:
        return math.tan(a_k + e)
    e2 = e * e
    te = e * (1.0 + e2 * (1.0 / 3.0 + e2 * (2.0 / 15.0 + e2 * (17.0 / 315.0
                                                             + e2 * (62.0 / 2835.0)))))
    return (ta + te) / (1.0 - ta * te)


@nb.njit(cache=True, inline="always")
def _body(x, dx, fy_tot, yaw, B, u, grav):
    """The lateral, yaw and roll equations with the tyres' total force and yaw moment: dx and
    a_y = v' + u r."""
    r, phi, p = x[1], x[2], x[3]
    ms, hs = B[2], B[3]
    c = ms * hs * math.cos(phi)
    sn = math.sin(phi)
    r1 = fy_tot - B[1] * u * r - ms * hs * p * p * sn
    r2 = yaw
    r3 = c * u * r + ms * grav * hs * sn - B[7] * phi - B[8] * p
    m11, m13 = B[1], -c
    m22, m23 = B[4], -B[5]
    m33 = B[6]
    det = m11 * (m22 * m33 - m23 * m23) - m13 * m13 * m22
    vd = ((m22 * m33 - m23 * m23) * r1 + m13 * m23 * r2 - m13 * m22 * r3) / det
    rd = (m13 * m23 * r1 + (m11 * m33 - m13 * m13) * r2 - m11 * m23 * r3) / det
    pd = (-m13 * m22 * r1 - m11 * m23 * r2 + m11 * m22 * r3) / det
    dx[0] = vd
    dx[1] = rd
    dx[2] = p
    dx[3] = pd
    return vd + u * r


@nb.njit(cache=True)
def _derivatives(x, dx, dsw, ay_prev, W, B, P, v61, u, grav, comp, relax_rate, ns):
    """dx = f(x) for one design; returns a_y = v' + u r."""
    v, r, phi, p = x[0], x[1], x[2], x[3]
    steer_f = dsw / B[0] + W[2, 0] * phi
    steer_r = W[2, 2] * phi
    t_f = math.tan(steer_f)
    t_r = math.tan(steer_r)
    fy_tot = 0.0
    yaw = 0.0
    sg_f = math.sin(W[3, 0] * phi)  # sin γ, the same for both wheels of an axle
    sg_r = math.sin(W[3, 2] * phi)
    for j in range(4):
        axle = 0 if j < 2 else 1
        td = t_f if j < 2 else t_r
        xw, yw = W[0, j], W[1, j]
        q = (v + xw * r) / (u - yw * r)
        ta = (td - q) / (1.0 + q * td)
        fz = W[4, j] + W[5, j] * phi + W[6, j] * p + W[7, j] * ay_prev
        gam = W[3, j] * phi
        sd, st, tr = W[8, j], W[9, j], W[13, j]
        # the tyre's load terms once per wheel and stage, then the force at each slip
        d, c, b, e, shy, svy = _load_terms(P[axle], v61[axle], fz, sg_f if j < 2 else sg_r,
                                           P[axle, 13] == 2.0)
        if ns == 8:
            a_t = x[4 + j]
            fy = _fy_at(math.tan(a_t), d, c, b, e, shy, svy)
            target = math.atan(ta)
            if comp:
                target += sd * fy + st * (tr * fy)
            dx[4 + j] = (target - a_t) * relax_rate
        elif comp:
            a_k = math.atan(ta)
            g0, mg0, den0 = W[11, j], W[12, j], W[10, j]
            a1 = (a_k + (sd * g0 + st * mg0) * gam) / den0
            for _ in range(2):
                a0 = a1
                f0 = _fy_at(_tan_sum(ta, a_k, a0 - a_k), d, c, b, e, shy, svy)
                ma0 = tr * f0
                dc0 = sd * f0 + st * ma0
                small = abs(a0) < _SMALL
                a0s = 1.0 if small else a0
                den = 1.0 - (sd * (f0 - g0 * gam) + st * (ma0 - mg0 * gam)) / a0s
                if small or den < 0.2:
                    den = den0
                a1 = a0 - (a0 - a_k - dc0) / den
            fy = _fy_at(_tan_sum(ta, a_k, a1 - a_k), d, c, b, e, shy, svy)
        else:
            fy = _fy_at(ta, d, c, b, e, shy, svy)
        fyx = fy * (1.0 / math.sqrt(1.0 + td * td))
        fy_tot += fyx
        yaw += xw * fyx + yw * fyx * td
    return _body(x, dx, fy_tot, yaw, B, u, grav)


@nb.njit(cache=True, inline="always")
def _lane_constants(PW, j):
    """The tyre coefficients of wheel ``j`` (column of ``PW``, all of :data:`rollmatch.
    _tires_numba.PARAMS`, tested) as a tuple: one vector load each in the wheels' lanes."""
    return (PW[0, j], PW[1, j], PW[2, j], PW[3, j], PW[4, j], PW[5, j], PW[6, j], PW[7, j],
            PW[8, j], PW[9, j], PW[10, j], PW[11, j], PW[12, j], PW[13, j], PW[14, j],
            PW[15, j], PW[16, j], PW[17, j], PW[18, j], PW[19, j], PW[20, j], PW[21, j],
            PW[22, j], PW[23, j], PW[24, j], PW[25, j], PW[26, j], PW[27, j],
            PW[28, j])  # fmt: skip


@nb.njit(cache=True, inline="always", error_model="numpy")
def _lane_wheel(x, j, ay_prev, W, PW, v61, pk2, u, t_f, t_r, sg_f, sg_r):
    """Wheel ``j``'s tan δ, tan of the kinematic slip, inclination and load terms (the same
    equations as :func:`_derivatives`'), branch-free."""
    v, r, phi, p = x[0], x[1], x[2], x[3]
    front = j < 2
    td = t_f if front else t_r
    gs = sg_f if front else sg_r
    q = (v + W[0, j] * r) / (u - W[1, j] * r)
    ta = (td - q) / (1.0 + q * td)
    fz = W[4, j] + W[5, j] * phi + W[6, j] * p + W[7, j] * ay_prev
    return td, ta, W[3, j] * phi, _load_terms(_lane_constants(PW, j), v61, fz, gs, pk2)


@nb.njit(cache=True, error_model="numpy")
def _derivatives_lanes(x, dx, dsw, ay_prev, W, B, PW, var, u, grav, comp, fy4, yaw4):
    """:func:`_derivatives` without relaxation, the four wheels in SIMD lanes: the same
    equations, :mod:`rollmatch._vmath`'s atan and tan (with compliance steer: tan α from the
    slip itself, not from the kinematic one's tangent), branch-free selects; both tyres of
    one formula variant ``var`` (a compile-time constant, :func:`rollmatch._tires_numba.
    variant` of one tyre)."""
    phi = x[2]
    t_f = math.tan(dsw / B[0] + W[2, 0] * phi)
    t_r = math.tan(W[2, 2] * phi)
    sg_f = math.sin(W[3, 0] * phi)  # sin γ, the same for both wheels of an axle
    sg_r = math.sin(W[3, 2] * phi)
    bits = (len(var) - 1) & 3
    v61 = bits & 1
    pk2 = (bits >> 1) & 1
    nw = W.shape[1]  # the wheels (4; a runtime count: one vector iteration)
    if comp:
        for j in range(nw):
            td, ta, gam, (d, c, b, e, shy, svy) = _lane_wheel(x, j, ay_prev, W, PW, v61, pk2,
                                                              u, t_f, t_r, sg_f, sg_r)  # fmt: skip
            sd, st, tr = W[8, j], W[9, j], W[13, j]
            g0, mg0, den0 = W[11, j], W[12, j], W[10, j]
            a_k = vatan(ta)
            a1 = (a_k + (sd * g0 + st * mg0) * gam) / den0
            for _ in range(2):
                a0 = a1
                f0 = _fy_at_lanes(vtan(a0), d, c, b, e, shy, svy)
                ma0 = tr * f0
                dc0 = sd * f0 + st * ma0
                small = abs(a0) < _SMALL
                a0s = 1.0 if small else a0
                den = 1.0 - (sd * (f0 - g0 * gam) + st * (ma0 - mg0 * gam)) / a0s
                den = den0 if small | (den < 0.2) else den
                a1 = a0 - (a0 - a_k - dc0) / den
            fyx = _fy_at_lanes(vtan(a1), d, c, b, e, shy, svy) / math.sqrt(1.0 + td * td)
            fy4[j] = fyx
            yaw4[j] = W[0, j] * fyx + W[1, j] * fyx * td
    else:
        for j in range(nw):
            td, ta, gam, (d, c, b, e, shy, svy) = _lane_wheel(x, j, ay_prev, W, PW, v61, pk2,
                                                              u, t_f, t_r, sg_f, sg_r)  # fmt: skip
            fyx = _fy_at_lanes(ta, d, c, b, e, shy, svy) / math.sqrt(1.0 + td * td)
            fy4[j] = fyx
            yaw4[j] = W[0, j] * fyx + W[1, j] * fyx * td
    fy_tot = ((fy4[0] + fy4[1]) + fy4[2]) + fy4[3]
    yaw = ((yaw4[0] + yaw4[1]) + yaw4[2]) + yaw4[3]
    return _body(x, dx, fy_tot, yaw, B, u, grav)



@nb.njit(cache=True, inline="always")
def _rhs(x, dx, dsw, ay_prev, W, B, P, v61, u, grav, comp, relax_rate, ns, PW, var, lanes, fy4,
         yaw4):  # fmt: skip
    """The wheels in lanes where ``lanes`` (no relaxation, one tyre variant), else one at a
    time."""
    if lanes:
        return _derivatives_lanes(x, dx, dsw, ay_prev, W, B, PW, var, u, grav, comp, fy4, yaw4)
    return _derivatives(x, dx, dsw, ay_prev, W, B, P, v61, u, grav, comp, relax_rate, ns)


@nb.njit(parallel=True, cache=True)
def integrate(W, B, P, v61, u, grav, comp, relax_rate, ns, h, steer, sample_step, sample_theta,
              out, PW, var, lanes):  # fmt: skip
    """RK4 of every design (rows of ``W``, ``B``) from rest.

    ``steer`` (1 or N, 2 n_steps + 1) holds the steering-wheel angle at the half steps
    t0 + k h/2 (one row for all designs, or one per design);
    output sample j >= 1 lies in step ``sample_step[j]`` at fraction ``sample_theta[j]``;
    ``out`` (5, N, T) receives v, r, φ, p, a_y; ``PW`` (29, 4) holds each wheel's tyre
    coefficients, ``var`` their formula variant (:func:`rollmatch._tires_numba.variant` of
    one tyre) and ``lanes`` whether :func:`_derivatives_lanes` applies."""
    N = W.shape[0]
    T = out.shape[2]
    n_steps = (steer.shape[1] - 1) // 2
    per_design = 1 if steer.shape[0] > 1 else 0
    for i in nb.prange(N):
        Wi = W[i]
        Bi = B[i]
        sw = steer[i * per_design]
        x = np.zeros(ns)
        x1 = np.zeros(ns)
        xs = np.zeros(ns)
        f0 = np.zeros(ns)
        f1 = np.zeros(ns)
        k2 = np.zeros(ns)
        k3 = np.zeros(ns)
        k4 = np.zeros(ns)
        fy4 = np.zeros(4)
        yaw4 = np.zeros(4)
        ay = _rhs(x, f0, sw[0], 0.0, Wi, Bi, P, v61, u, grav, comp, relax_rate, ns,
                       PW, var, lanes, fy4, yaw4)
        for q in range(4):
            out[q, i, 0] = 0.0
        out[4, i, 0] = ay
        j = 1
        for k in range(n_steps):
            dm = sw[2 * k + 1]
            d1 = sw[2 * k + 2]
            for s in range(ns):
                xs[s] = x[s] + 0.5 * h * f0[s]
            ay2 = _rhs(xs, k2, dm, ay, Wi, Bi, P, v61, u, grav, comp, relax_rate, ns,
                       PW, var, lanes, fy4, yaw4)
            for s in range(ns):
                xs[s] = x[s] + 0.5 * h * k2[s]
            ay3 = _rhs(xs, k3, dm, ay2, Wi, Bi, P, v61, u, grav, comp, relax_rate, ns,
                       PW, var, lanes, fy4, yaw4)
            for s in range(ns):
                xs[s] = x[s] + h * k3[s]
            ay4 = _rhs(xs, k4, d1, ay3, Wi, Bi, P, v61, u, grav, comp, relax_rate, ns,
                       PW, var, lanes, fy4, yaw4)
            for s in range(ns):
                x1[s] = x[s] + (h / 6.0) * (f0[s] + 2 * k2[s] + 2 * k3[s] + k4[s])
            ay = _rhs(x1, f1, d1, ay4, Wi, Bi, P, v61, u, grav, comp, relax_rate, ns,
                       PW, var, lanes, fy4, yaw4)
            while j < T and sample_step[j] == k:
                th = sample_theta[j]
                th2 = th * th
                th3 = th2 * th
                h00 = 2 * th3 - 3 * th2 + 1
                h10 = th3 - 2 * th2 + th
                h01 = -2 * th3 + 3 * th2
                h11 = th3 - th2
                for q in range(4):
                    out[q, i, j] = h00 * x[q] + h10 * h * f0[q] + h01 * x1[q] + h11 * h * f1[q]
                dvs = ((6 * th2 - 6 * th) * (x[0] - x1[0]) / h + (3 * th2 - 4 * th + 1) * f0[0]
                       + (3 * th2 - 2 * th) * f1[0])  # fmt: skip
                out[4, i, j] = dvs + u * out[1, i, j]
                j += 1
            for s in range(ns):
                x[s] = x1[s]
                f0[s] = f1[s]
    return out
