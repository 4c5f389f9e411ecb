"""The compiled time integration of :mod:`rollmatch.models.nonlinear` (numba): the same fixed-step
RK4 with the same per-wheel equations (slip from tan δ and the wheel velocities, loads with
the lagged a_y, the symmetric Magic Formula of :mod:`rollmatch._kernels.tires`, the compliance
steer's two secant-Newton steps or the relaxation states) and the same Hermite dense output,
designs in parallel, no temporaries. :func:`integrate` takes one design and one wheel at a
time (libm's transcendentals); :func:`integrate_lanes` (no relaxation, one tyre variant) takes
:data:`LANES` designs at a time, their 16 wheels in SIMD lanes with :mod:`rollmatch._kernels.vmath`'s
polynomials, its arithmetic with fused multiply-adds (``fastmath={"contract"}``, no
reassociation): the wheel forces are chains of dependent transcendentals, and four designs'
chains side by side keep the vector units busy (``docs/performance.md``). The numpy
path (:func:`rollmatch.models.nonlinear._integrate`) is the reference both are tested against."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .tires import _fy_at, _fy_at_lanes, _load_terms, lane_constants, pack, variant
from .vmath import vatan, vtan

__all__ = ["WHEEL_FIELDS", "BODY_FIELDS", "LANES", "integrate", "integrate_lanes", "pack_inputs",
           "steady_turns", "steady_turns_lanes", "turn_slips", "branch_starts"]

#: per-wheel coefficients, rows of the (N, len, 4) array (fl, fr, rl, rr)
WHEEL_FIELDS = ("x", "y", "roll_steer", "camber", "fz0", "dfz_phi", "dfz_p", "dfz_ay", "sd",
                "st", "den0", "g0", "mg0", "trail")
#: per-design body coefficients, columns of the (N, len) array
BODY_FIELDS = ("steering_ratio", "mass", "sprung_mass", "h_s", "yaw_inertia",
               "roll_yaw_product", "roll_inertia_axis", "roll_stiffness", "roll_damping")

_SMALL = 1e-7  # |slip| below which the secant slope falls back to the linear one



def pack_inputs(nv, tires, eps_k):
    """The kernels' inputs from the numpy path's model ``nv`` (plain Python, beside the kernels
    it feeds): ``W`` (N, WHEEL_FIELDS, 4) per wheel, ``B`` (N, BODY_FIELDS) per design, both
    tyres' coefficients ``P`` (2, ·) with their MF 6.x flags ``v61``, ``PW`` the coefficients
    per wheel column, and each tyre's formula variant (front, rear)."""
    lm, w = nv.lm, nv.wheel
    shape = lm.shape
    n = int(np.prod(shape)) if shape else 1
    one = np.ones(shape)
    trail = np.stack([np.broadcast_to((ax.pneumatic_trail if ax.pneumatic_trail is not None
                                       else 0.0) * one, shape) for ax in (nv.front, nv.rear)])
    cols = dict(w, trail=trail[[0, 0, 1, 1]], roll_steer=w["roll_steer"][[0, 0, 1, 1]])
    W = np.stack([np.broadcast_to(np.asarray(cols[k], dtype=float).reshape((4,) + shape),
                                  (4,) + shape).reshape(4, n) for k in WHEEL_FIELDS])
    W = np.ascontiguousarray(np.moveaxis(W, -1, 0))  # (N, fields, 4)
    B = np.ascontiguousarray(np.stack(
        [np.broadcast_to(np.asarray(getattr(lm, k), dtype=float), shape).reshape(n)
         for k in BODY_FIELDS], axis=-1))
    packed = [pack(tr, eps_k) for tr in tires]
    P = np.stack([pk[0] for pk in packed])
    v61 = np.array([pk[1] for pk in packed], dtype=np.int64)
    var, var_rear = (variant(pk) for pk in packed)  # each tyre's formula variant
    PW = np.ascontiguousarray(P[[0, 0, 1, 1]].T)  # (coefficients, wheels)
    return W, B, P, v61, PW, var, var_rear

@nb.njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _tan_series(ta, de):
    """tan(a + de) for tan a = ta and |de| <= 0.05 [rad] (the next term is below 1e-16 de;
    :func:`_tan_sum` falls back to math.tan beyond, SIMD lanes repeat the stage with vtan)."""
    e2 = de * de
    te = de * (1.0 + e2 * (1.0 / 3.0 + e2 * (2.0 / 15.0 + e2 * (17.0 / 315.0
                                                              + e2 * (62.0 / 2835.0)))))
    return (ta + te) / (1.0 - ta * te)


@nb.njit(cache=True, inline="always")
def _tan_sum(ta, a_k, e):
    """tan(a_k + e) for tan a_k = ta and a small e [rad], without a transcendental where
    |e| <= 0.05 (:func:`_tan_series`; math.tan beyond)."""
    if abs(e) > 0.05:
        return math.tan(a_k + e)
    return _tan_series(ta, e)


@nb.njit(cache=True, inline="always")
def _body(x, dx, fy_tot, yaw, B, u, grav):
    """The lateral, yaw and roll equations with the tyres' total force and yaw moment: dx and
    a_y = v' + u r."""
    return _body_sc(x, dx, fy_tot, yaw, B, u, grav, math.sin(x[2]), math.cos(x[2]))


@nb.njit(cache=True, inline="always")
def _body_sc(x, dx, fy_tot, yaw, B, u, grav, sn, cs):
    """:func:`_body` with sin φ and cos φ given."""
    r, phi, p = x[1], x[2], x[3]
    ms, hs = B[2], B[3]
    c = ms * hs * cs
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


@nb.njit(cache=True, inline="always")
def _wheel_inputs(W, j, v, r, phi, p, ay_prev, td, u):
    """Wheel ``j``'s tan of the kinematic slip (from tan δ ``td`` and the wheel's velocity),
    load (with the lagged a_y) and inclination: one wheel of :func:`_derivatives` or one lane
    of :func:`_lane_forces` (``W`` has the same rows in both)."""
    q = (v + W[0, j] * r) / (u - W[1, j] * r)
    ta = (td - q) / (1.0 + q * td)
    fz = W[4, j] + W[5, j] * phi + W[6, j] * p + W[7, j] * ay_prev
    return ta, fz, W[3, j] * phi


@nb.njit(cache=True, inline="always")
def _secant_update(a0, a_k, f0, sd, st, tr, g0, mg0, gam, den0):
    """The compliance-steered slip after one secant-Newton step from ``a0`` with the force
    ``f0`` there: the slopes of F and M_a from the origin, the linear one ``den0`` near zero
    slip or where the secant turns too flat."""
    ma0 = tr * f0
    dc0 = sd * f0 + st * ma0
    small = abs(a0) < _SMALL
    a0s = 1.0 if small else a0
    den = 1.0 - (sd * (f0 - g0 * gam) + st * (ma0 - mg0 * gam)) / a0s
    den = den0 if small | (den < 0.2) else den
    return a0 - (a0 - a_k - dc0) / den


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
        ta, fz, gam = _wheel_inputs(W, j, v, r, phi, p, ay_prev, td, u)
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
                f0 = _fy_at(_tan_sum(ta, a_k, a1 - a_k), d, c, b, e, shy, svy)
                a1 = _secant_update(a1, a_k, f0, sd, st, tr, g0, mg0, gam, den0)
            fy = _fy_at(_tan_sum(ta, a_k, a1 - a_k), d, c, b, e, shy, svy)
        else:
            fy = _fy_at(ta, d, c, b, e, shy, svy)
        fyx = fy * (1.0 / math.sqrt(1.0 + td * td))
        fy_tot += fyx
        yaw += xw * fyx + yw * fyx * td
    return _body(x, dx, fy_tot, yaw, B, u, grav)


@nb.njit(parallel=True, nogil=True, cache=True)
def integrate(W, B, P, v61, u, grav, comp, relax_rate, ns, h, steer, sample_step, sample_theta,
              out):
    """RK4 of every design (rows of ``W``, ``B``) from rest.

    ``steer`` (1 or N, 2 n_steps + 1) holds the steering-wheel angle at the half steps
    t0 + k h/2 (one row for all designs, or one per design);
    output sample j >= 1 lies in step ``sample_step[j]`` at fraction ``sample_theta[j]``;
    ``out`` (5, N, T) receives v, r, φ, p, a_y."""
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
        ay = _derivatives(x, f0, sw[0], 0.0, Wi, Bi, P, v61, u, grav, comp, relax_rate, ns)
        for q in range(4):
            out[q, i, 0] = 0.0
        out[4, i, 0] = ay
        j = 1
        for k in range(n_steps):
            dm = sw[2 * k + 1]
            d1 = sw[2 * k + 2]
            for s in range(ns):
                xs[s] = x[s] + 0.5 * h * f0[s]
            ay2 = _derivatives(xs, k2, dm, ay, Wi, Bi, P, v61, u, grav, comp, relax_rate, ns)
            for s in range(ns):
                xs[s] = x[s] + 0.5 * h * k2[s]
            ay3 = _derivatives(xs, k3, dm, ay2, Wi, Bi, P, v61, u, grav, comp, relax_rate, ns)
            for s in range(ns):
                xs[s] = x[s] + h * k3[s]
            ay4 = _derivatives(xs, k4, d1, ay3, Wi, Bi, P, v61, u, grav, comp, relax_rate, ns)
            for s in range(ns):
                x1[s] = x[s] + (h / 6.0) * (f0[s] + 2 * k2[s] + 2 * k3[s] + k4[s])
            ay = _derivatives(x1, f1, d1, ay4, Wi, Bi, P, v61, u, grav, comp, relax_rate, ns)
            while j < T and sample_step[j] == k:
                _dense(out, i, j, x, x1, f0, f1, h, sample_theta[j], u)
                j += 1
            for s in range(ns):
                x[s] = x1[s]
                f0[s] = f1[s]
    return out


@nb.njit(cache=True, inline="always")
def _dense(out, i, j, x, x1, f0, f1, h, th, u):
    """Output sample ``j`` of design ``i`` at fraction ``th`` of the step from (x, f0) to
    (x1, f1): cubic Hermite states, a_y = v' + u r from the interpolant's derivative."""
    th2 = th * th
    th3 = th2 * th
    h00 = 2 * th3 - 3 * th2 + 1
    h10 = th3 - 2 * th2 + th
    h01 = -2 * th3 + 3 * th2
    h11 = th3 - th2
    for q in range(4):
        out[q, i, j] = h00 * x[q] + h10 * h * f0[q] + h01 * x1[q] + h11 * h * f1[q]
    dvs = ((6 * th2 - 6 * th) * (x[0] - x1[0]) / h + (3 * th2 - 4 * th + 1) * f0[0]
           + (3 * th2 - 2 * th) * f1[0])
    out[4, i, j] = dvs + u * out[1, i, j]


#: designs per SIMD block of :func:`integrate_lanes` (their 4 wheels each: 16 lanes, four
#: independent chains of dependent polynomials for the core to overlap)
LANES = 4
#: designs per block of the steady-turn solver (its Broyden steps in 4·TURN_LANES lanes)
TURN_LANES = 4
#: the blocks of the steady-turn kernels go in at most this many chunks, each chunk's scratch
#: allocated once (a few per thread)
TURN_CHUNKS = 64


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _secant_lanes(a0, a_k, ta, d, c, b, e, shy, svy, sd, st, tr, g0, mg0, gam, den0, series):
    """One secant-Newton step of the compliance-steered slip (:func:`_derivatives`' step) in
    SIMD lanes, and 1 where ``series`` (a constant) was used out of its range, else 0."""
    de = a0 - a_k
    if series:
        big = 1 if abs(de) > 0.05 else 0
        t0 = _tan_series(ta, de)
    else:
        big = 0
        t0 = vtan(a0)
    f0 = _fy_at_lanes(t0, d, c, b, e, shy, svy)
    return _secant_update(a0, a_k, f0, sd, st, tr, g0, mg0, gam, den0), big


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _lane_forces(L, W8, PW8, v61, pk2, u, comp, nl, series, store):
    """Each lane's wheel force and yaw moment (rows 7, 8 of ``L``) from its inputs (rows 0-6);
    with ``store``, row 8 holds the tangent of the tyre's slip angle (of the compliance-steered
    slip) instead of the yaw moment (a select: a store to a third row, or on a branch, kept
    the loop from vectorising, 2.5× the evaluation's time);
    with ``series`` (a constant) the compliance-steered slips' tangents come from the
    kinematic slip's by :func:`_tan_series`, and the count of lanes whose compliance steer
    exceeds its range (0.05 rad) is returned (the caller then repeats with ``vtan``)."""
    n_big = 0
    for lane in range(nl):  # a runtime count: whole vector iterations, no remainder
        td, gs = L[4, lane], L[5, lane]
        ta, fz, gam = _wheel_inputs(W8, lane, L[0, lane], L[1, lane], L[2, lane], L[3, lane],
                                    L[6, lane], td, u)
        d, c, b, e, shy, svy = _load_terms(lane_constants(PW8, lane), v61, fz, gs, pk2)
        if comp:  # uniform: a select LLVM hoists (unswitches) out of the loop
            sd, st, tr = W8[8, lane], W8[9, lane], W8[13, lane]
            g0, mg0, den0 = W8[11, lane], W8[12, lane], W8[10, lane]
            a_k = vatan(ta)
            a1 = (a_k + (sd * g0 + st * mg0) * gam) / den0
            # the two secant-Newton steps written out (no inner loop in the vector loop)
            a1, big1 = _secant_lanes(a1, a_k, ta, d, c, b, e, shy, svy, sd, st, tr, g0, mg0,
                                     gam, den0, series)
            a1, big2 = _secant_lanes(a1, a_k, ta, d, c, b, e, shy, svy, sd, st, tr, g0, mg0,
                                     gam, den0, series)
            n_big += big1 + big2
            de = a1 - a_k
            if series:
                n_big += 1 if abs(de) > 0.05 else 0
                t1 = _tan_series(ta, de)
            else:
                t1 = vtan(a1)
            fy = _fy_at_lanes(t1, d, c, b, e, shy, svy)
        else:
            t1 = ta
            fy = _fy_at_lanes(ta, d, c, b, e, shy, svy)
        fyx = fy / math.sqrt(1.0 + td * td)
        L[7, lane] = fyx
        L[8, lane] = t1 if store else W8[0, lane] * fyx + W8[1, lane] * fyx * td
    return n_big


@nb.njit(cache=True, error_model="numpy", fastmath={"contract"})
def _derivatives_lanes(x, dx, dsw, ay_prev, W8, B, b0, PW8, var, u, grav, comp, L):
    """:func:`_derivatives` of the designs of a block without relaxation, their wheels in SIMD
    lanes (lane 4 d + j: design d, wheel j, :func:`_lane_forces`): the same equations,
    :mod:`rollmatch._kernels.vmath`'s atan and sin, branch-free selects; both tyres of one formula
    variant ``var`` (a compile-time constant, :func:`rollmatch._kernels.tires.variant` of one
    tyre). ``x``, ``dx`` (D, 4), ``dsw``, ``ay_prev`` (D,), ``B`` the body rows from ``b0``;
    ``L`` (15, 4 D) lane scratch. Fills ``ay_prev`` with the new a_y."""
    nd = x.shape[0]
    for dd in range(nd):  # the designs' steer, inclinations and roll angle (libm, scalar)
        phi = x[dd, 2]
        L[9, dd] = math.tan(dsw[dd] / B[b0 + dd, 0] + W8[2, 4 * dd] * phi)
        L[10, dd] = math.tan(W8[2, 4 * dd + 2] * phi)
        L[11, dd] = math.sin(W8[3, 4 * dd] * phi)  # sin γ, the same for both wheels of an axle
        L[12, dd] = math.sin(W8[3, 4 * dd + 2] * phi)
        L[13, dd] = math.sin(phi)
        L[14, dd] = math.cos(phi)
    for dd in range(nd):
        for j in range(4):
            lane = 4 * dd + j
            L[0, lane] = x[dd, 0]
            L[1, lane] = x[dd, 1]
            L[2, lane] = x[dd, 2]
            L[3, lane] = x[dd, 3]
            L[4, lane] = L[9, dd] if j < 2 else L[10, dd]
            L[5, lane] = L[11, dd] if j < 2 else L[12, dd]
            L[6, lane] = ay_prev[dd]
    bits = (len(var) - 1) & 3
    v61 = bits & 1
    pk2 = (bits >> 1) & 1
    if _lane_forces(L, W8, PW8, v61, pk2, u, comp, 4 * nd, True, False):
        _lane_forces(L, W8, PW8, v61, pk2, u, comp, 4 * nd, False, False)  # a large compliance steer
    for dd in range(nd):
        k = 4 * dd
        fy_tot = ((L[7, k] + L[7, k + 1]) + L[7, k + 2]) + L[7, k + 3]
        yaw = ((L[8, k] + L[8, k + 1]) + L[8, k + 2]) + L[8, k + 3]
        ay_prev[dd] = _body_sc(x[dd], dx[dd], fy_tot, yaw, B[b0 + dd], u, grav, L[13, dd],
                               L[14, dd])


@nb.njit(parallel=True, nogil=True, cache=True, error_model="numpy", fastmath={"contract"})
def integrate_lanes(W, B, PW, var, u, grav, comp, h, steer, sample_step, sample_theta, out):
    """:func:`integrate` without relaxation, :data:`LANES` designs at a time with their wheels
    in SIMD lanes (:func:`_derivatives_lanes`); the last block overlaps the one before it
    where ``N`` is not a multiple (those designs are computed twice, equally: lanes do not
    mix, except that a block repeats a stage with vtan for all its designs where one of them
    leaves the tangent series' range, a change of an ulp or so). ``PW`` (29, 4) holds each wheel's tyre coefficients, ``var`` their formula
    variant (:func:`rollmatch._kernels.tires.variant` of one tyre)."""
    N = W.shape[0]
    T = out.shape[2]
    nf = W.shape[1]
    n_steps = (steer.shape[1] - 1) // 2
    per_design = 1 if steer.shape[0] > 1 else 0
    D = LANES
    n_blocks = (N + D - 1) // D
    PW8 = np.empty((PW.shape[0], 4 * D))
    for dd in range(D):
        PW8[:, 4 * dd:4 * dd + 4] = PW
    for blk in nb.prange(n_blocks):
        b0 = min(blk * D, N - D) if N >= D else 0
        nd = D if N >= D else N
        W8 = np.empty((nf, 4 * nd))
        for dd in range(nd):
            W8[:, 4 * dd:4 * dd + 4] = W[b0 + dd]
        L = np.zeros((15, 4 * nd))
        x = np.zeros((nd, 4))
        x1 = np.zeros((nd, 4))
        xs = np.zeros((nd, 4))
        f0 = np.zeros((nd, 4))
        f1 = np.zeros((nd, 4))
        k2 = np.zeros((nd, 4))
        k3 = np.zeros((nd, 4))
        k4 = np.zeros((nd, 4))
        ay = np.zeros(nd)
        ayp = np.zeros(nd)
        dm = np.empty(nd)
        d1 = np.empty(nd)
        for dd in range(nd):
            dm[dd] = steer[(b0 + dd) * per_design, 0]
        _derivatives_lanes(x, f0, dm, ay, W8, B, b0, PW8, var, u, grav, comp, L)
        for dd in range(nd):
            i = b0 + dd
            for q in range(4):
                out[q, i, 0] = 0.0
            out[4, i, 0] = ay[dd]
        j = 1
        for k in range(n_steps):
            for dd in range(nd):
                sw = steer[(b0 + dd) * per_design]
                dm[dd] = sw[2 * k + 1]
                d1[dd] = sw[2 * k + 2]
            for dd in range(nd):
                for s in range(4):
                    xs[dd, s] = x[dd, s] + 0.5 * h * f0[dd, s]
            ayp[:] = ay
            _derivatives_lanes(xs, k2, dm, ayp, W8, B, b0, PW8, var, u, grav, comp, L)
            for dd in range(nd):
                for s in range(4):
                    xs[dd, s] = x[dd, s] + 0.5 * h * k2[dd, s]
            _derivatives_lanes(xs, k3, dm, ayp, W8, B, b0, PW8, var, u, grav, comp, L)
            for dd in range(nd):
                for s in range(4):
                    xs[dd, s] = x[dd, s] + h * k3[dd, s]
            _derivatives_lanes(xs, k4, d1, ayp, W8, B, b0, PW8, var, u, grav, comp, L)
            for dd in range(nd):
                for s in range(4):
                    x1[dd, s] = x[dd, s] + (h / 6.0) * (f0[dd, s] + 2 * k2[dd, s]
                                                        + 2 * k3[dd, s] + k4[dd, s])
            _derivatives_lanes(x1, f1, d1, ayp, W8, B, b0, PW8, var, u, grav, comp, L)
            ay[:] = ayp
            while j < T and sample_step[j] == k:
                for dd in range(nd):
                    _dense(out, b0 + dd, j, x[dd], x1[dd], f0[dd], f1[dd], h, sample_theta[j], u)
                j += 1
            for dd in range(nd):
                for s in range(4):
                    x[dd, s] = x1[dd, s]
                    f0[dd, s] = f1[dd, s]
    return out


@nb.njit(cache=True, inline="always")
def _turn_residual(z, r, u, W, B, P, v61, grav, comp, x, dx, res):
    """v', r', p' of the steady turn (v, φ, δ_sw) = z at yaw rate r (p = 0, a_y = u r)."""
    x[0] = z[0]
    x[1] = r
    x[2] = z[1]
    x[3] = 0.0
    _derivatives(x, dx, z[2], u * r, W, B, P, v61, u, grav, comp, 0.0, 4)
    res[0] = dx[0]
    res[1] = dx[1]
    res[2] = dx[3]


@nb.njit(cache=True, inline="always")
def _turn_inputs(zk, mode, steer, radius, r, u, zr):
    """The residual's (v, φ, δ_sw) in ``zr`` and its yaw rate and speed, from the unknowns
    ``zk``: mode 0 (v, φ, δ_sw) at yaw rate ``r`` and speed ``u``; mode 1 (v, φ, a_y) at the
    steer ``steer``, on a circle of ``radius`` (u = √(a_y R)) or, with radius 0, at the
    speed ``u``."""
    zr[0] = zk[0]
    zr[1] = zk[1]
    if mode == 0:
        zr[2] = zk[2]
        return r, u
    zr[2] = steer
    if radius > 0.0:
        uu = math.sqrt(max(zk[2], 0.0) * radius)
        return uu / radius, uu
    return zk[2] / u, u


@nb.njit(parallel=True, nogil=True, cache=True)
def steady_turns(W, B, P, v61, grav, comp, u, r, z, active, max_iter, tol, fd, damp, ok, sign,
                 jac, reuse, mode, steer, radius):
    """Newton's method with Broyden's updates on the steady turn of every active design
    (rows of ``W``, ``B``), step for step as :func:`rollmatch.models.nonlinear._newton_turns`:
    ``z`` (N, 3) of (v, φ, δ_sw) is the start and receives the solution, ``ok`` whether the
    step fell below ``tol``, ``sign`` the sign of the Jacobian's determinant, ``jac`` (N, 3, 3)
    the last Jacobian (with ``reuse``, its contents are the start instead of forward
    differences). ``mode`` 1: the unknowns are (v, φ, a_y) at the steer ``steer`` (N,) on a
    circle of ``radius`` (0: at the speed ``u``), :func:`_turn_inputs`."""
    N = W.shape[0]
    for i in nb.prange(N):
        if not active[i]:
            ok[i] = False
            sign[i] = 0.0
            continue
        x = np.zeros(4)
        dx = np.zeros(4)
        f = np.zeros(3)
        fj = np.zeros(3)
        zi = np.zeros(3)
        zj = np.zeros(3)
        zr = np.zeros(3)
        dz = np.zeros(3)
        J = np.zeros((3, 3))
        for k in range(3):
            zi[k] = z[i, k]
        ok[i] = False
        rr, uu = _turn_inputs(zi, mode, steer[i], radius, r[i], u[i], zr)
        _turn_residual(zr, rr, uu, W[i], B[i], P, v61, grav, comp, x, dx, f)
        for j in range(3):
            if reuse:
                for k in range(3):
                    J[k, j] = jac[i, k, j]
                continue
            for k in range(3):
                zj[k] = zi[k]
            zj[j] += fd[j]
            rr, uu = _turn_inputs(zj, mode, steer[i], radius, r[i], u[i], zr)
            _turn_residual(zr, rr, uu, W[i], B[i], P, v61, grav, comp, x, dx, fj)
            for k in range(3):
                J[k, j] = (fj[k] - f[k]) / fd[j]
        det = _det3(J)
        prev = np.inf
        for it in range(max_iter):
            if not (math.isfinite(det) and det != 0.0 and math.isfinite(f[0])
                    and math.isfinite(f[1]) and math.isfinite(f[2])):
                break
            size = _newton_step(J, f, det, damp, zi, dz)
            if size <= tol:
                ok[i] = math.isfinite(zi[0]) and math.isfinite(zi[1]) and math.isfinite(zi[2])
                break
            if not math.isfinite(size) or (mode == 0 and it >= 2 and size > 0.9 * prev):
                break
            prev = size
            rr, uu = _turn_inputs(zi, mode, steer[i], radius, r[i], u[i], zr)
            _turn_residual(zr, rr, uu, W[i], B[i], P, v61, grav, comp, x, dx, fj)
            # Broyden: J += (Δf − J·Δz) Δzᵀ / (Δzᵀ Δz)
            nrm = dz[0] * dz[0] + dz[1] * dz[1] + dz[2] * dz[2]
            if nrm <= 0.0:
                nrm = 1.0
            for k in range(3):
                c = fj[k] - f[k] - (J[k, 0] * dz[0] + J[k, 1] * dz[1] + J[k, 2] * dz[2])
                for j in range(3):
                    J[k, j] += c * dz[j] / nrm
                f[k] = fj[k]
            det = _det3(J)
        sign[i] = 1.0 if det > 0 else (-1.0 if det < 0 else 0.0)
        for k in range(3):
            z[i, k] = zi[k]
            for j in range(3):
                jac[i, k, j] = J[k, j]


@nb.njit(cache=True, inline="always")
def _newton_step(J, f, det, damp, z, dz):
    """One step of the steady-turn Newton: dz = −J⁻¹ f (by the adjugate, ``det`` = det J),
    shortened to ``damp`` in roll and steer, added to ``z``; returns the step's size relative
    to 1 + |z| (the largest of the three)."""
    c00 = J[1, 1] * J[2, 2] - J[1, 2] * J[2, 1]
    c01 = J[1, 2] * J[2, 0] - J[1, 0] * J[2, 2]
    c02 = J[1, 0] * J[2, 1] - J[1, 1] * J[2, 0]
    c10 = J[0, 2] * J[2, 1] - J[0, 1] * J[2, 2]
    c11 = J[0, 0] * J[2, 2] - J[0, 2] * J[2, 0]
    c12 = J[0, 1] * J[2, 0] - J[0, 0] * J[2, 1]
    c20 = J[0, 1] * J[1, 2] - J[0, 2] * J[1, 1]
    c21 = J[0, 2] * J[1, 0] - J[0, 0] * J[1, 2]
    c22 = J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]
    dz[0] = -(c00 * f[0] + c10 * f[1] + c20 * f[2]) / det
    dz[1] = -(c01 * f[0] + c11 * f[1] + c21 * f[2]) / det
    dz[2] = -(c02 * f[0] + c12 * f[1] + c22 * f[2]) / det
    s = 1.0 / max(1.0, max(abs(dz[1]) / damp[0], abs(dz[2]) / damp[1]))
    size = 0.0
    for k in range(3):
        dz[k] *= s
        z[k] += dz[k]
        size = max(size, abs(dz[k]) / (1.0 + abs(z[k])))
    return size


@nb.njit(cache=True, inline="always")
def _det3(J):
    return (J[0, 0] * (J[1, 1] * J[2, 2] - J[1, 2] * J[2, 1])
            + J[0, 1] * (J[1, 2] * J[2, 0] - J[1, 0] * J[2, 2])
            + J[0, 2] * (J[1, 0] * J[2, 1] - J[1, 1] * J[2, 0]))


@nb.njit(cache=True, error_model="numpy", fastmath={"contract"})
def _turn_residual_lanes(Z, R, U, Wl, Bl, PWl, v61, pk2, grav, comp, L, F, store=False,
                         count=-1):
    """:func:`_turn_residual` of ``m`` states (rows of ``Z``, each with its own yaw rate
    ``R`` and speed ``U``), their wheels in SIMD lanes (:func:`_lane_forces`, lane 4 d + j):
    the slips from v/u and r/u (the kinematics depend on them only), the body equations per
    state at its own speed. ``Wl``, ``PWl`` the states' wheel columns, ``Bl`` their body rows,
    ``L`` (15, 4 m) scratch; ``F`` (m, 3) receives v', r', p'. With ``store``, row 8 of ``L``
    receives the tangents of the tyres' slip angles instead and ``F`` is not filled. With
    ``count`` >= 0, the first ``count`` states only."""
    m = Z.shape[0] if count < 0 else count
    for dd in range(m):
        phi = Z[dd, 1]
        L[9, dd] = math.tan(Z[dd, 2] / Bl[dd, 0] + Wl[2, 4 * dd] * phi)
        L[10, dd] = math.tan(Wl[2, 4 * dd + 2] * phi)
        L[11, dd] = math.sin(Wl[3, 4 * dd] * phi)
        L[12, dd] = math.sin(Wl[3, 4 * dd + 2] * phi)
        L[13, dd] = math.sin(phi)
        L[14, dd] = math.cos(phi)
    for dd in range(m):
        for j in range(4):
            lane = 4 * dd + j
            L[0, lane] = Z[dd, 0] / U[dd]
            L[1, lane] = R[dd] / U[dd]
            L[2, lane] = Z[dd, 1]
            L[3, lane] = 0.0
            L[4, lane] = L[9, dd] if j < 2 else L[10, dd]
            L[5, lane] = L[11, dd] if j < 2 else L[12, dd]
            L[6, lane] = U[dd] * R[dd]
    if _lane_forces(L, Wl, PWl, v61, pk2, 1.0, comp, 4 * m, True, store):
        _lane_forces(L, Wl, PWl, v61, pk2, 1.0, comp, 4 * m, False, store)
    if store:
        return
    x = np.zeros(4)
    dx = np.zeros(4)
    for dd in range(m):
        k = 4 * dd
        fy_tot = ((L[7, k] + L[7, k + 1]) + L[7, k + 2]) + L[7, k + 3]
        yaw = ((L[8, k] + L[8, k + 1]) + L[8, k + 2]) + L[8, k + 3]
        x[0] = Z[dd, 0]
        x[1] = R[dd]
        x[2] = Z[dd, 1]
        x[3] = 0.0
        _body_sc(x, dx, fy_tot, yaw, Bl[dd], U[dd], grav, L[13, dd], L[14, dd])
        F[dd, 0] = dx[0]
        F[dd, 1] = dx[1]
        F[dd, 2] = dx[3]


@nb.njit(cache=True, inline="always")
def _map_states(Zs, per, idx, count, mode, steer, radius, u, r, Zr, R, U):
    """:func:`_turn_inputs` of the first ``count`` states (rows) of ``Zs``, of the designs
    ``idx[row // per]``."""
    zk = np.empty(3)
    zr = np.empty(3)
    for q in range(count):
        i = idx[q // per]
        for k in range(3):
            zk[k] = Zs[q, k]
        R[q], U[q] = _turn_inputs(zk, mode, steer[i], radius, r[i], u[i], zr)
        for k in range(3):
            Zr[q, k] = zr[k]


@nb.njit(parallel=True, nogil=True, cache=True, error_model="numpy", fastmath={"contract"})
def steady_turns_lanes(W, B, PW, var, grav, comp, u, r, z, active, max_iter, tol, fd, damp,
                       ok, sign, jac, reuse, mode, steer, radius):
    """:func:`steady_turns` of :data:`TURN_LANES` designs at a time, their wheels in SIMD
    lanes (:func:`_turn_residual_lanes`): the forward-difference Jacobian's four states of
    the designs in one evaluation, each Broyden step's in one of a quarter the lanes. Each
    design follows the scalar kernel's iteration step for step (its own convergence, damping
    and failure); a design that is done leaves the lanes (it swaps places with the last
    one still iterating), so an evaluation costs what the designs still iterating need. The
    last block overlaps the one before where ``N`` is not a multiple of the block. Both tyres
    of one formula variant ``var``. With ``reuse``, the start Jacobians are ``jac``'s;
    ``mode``, ``steer``, ``radius`` as :func:`steady_turns`'."""
    N = W.shape[0]
    nf = W.shape[1]
    nb_ = B.shape[1]
    D = TURN_LANES
    n_blocks = (N + D - 1) // D
    bits = (len(var) - 1) & 3
    v61 = bits & 1
    pk2 = (bits >> 1) & 1
    nd = D if N >= D else N
    # blocks in a few chunks per thread, each chunk's scratch allocated once
    n_chunks = min(n_blocks, TURN_CHUNKS)
    for ch in nb.prange(n_chunks):
        idx = np.empty(nd, np.int64)
        W4 = np.empty((nf, 4 * nd))
        B4 = np.empty((nd, nb_))
        PW4 = np.empty((PW.shape[0], 4 * nd))
        U4 = np.empty(nd)
        R4 = np.empty(nd)
        Z = np.empty((nd, 3))
        Zr = np.empty((nd, 3))  # the residual's (v, φ, δ_sw) of the unknowns (mode)
        F = np.empty((nd, 3))
        Fn = np.empty((nd, 3))
        J = np.zeros((nd, 3, 3))
        det = np.zeros(nd)
        prev = np.full(nd, np.inf)
        okb = np.zeros(nd, np.bool_)
        dz = np.zeros(3)
        DZ = np.zeros((nd, 3))  # each design's last step, for Broyden's update
        L4 = np.zeros((15, 4 * nd))
        W16 = np.empty((nf, 16 * nd))
        B16 = np.empty((4 * nd, nb_))
        PW16 = np.empty((PW.shape[0], 16 * nd))
        U16 = np.empty(4 * nd)
        R16 = np.empty(4 * nd)
        Z16 = np.empty((4 * nd, 3))
        Zr16 = np.empty((4 * nd, 3))
        F16 = np.empty((4 * nd, 3))
        L16 = np.zeros((15, 16 * nd))
        _pack_tyres(PW, PW4)
        _pack_tyres(PW, PW16)
        for blk in range(ch * n_blocks // n_chunks, (ch + 1) * n_blocks // n_chunks):
            b0 = min(blk * D, N - D) if N >= D else 0
            # the block's active designs in places 0..m-1 (idx: their rows)
            m = 0
            for dd in range(nd):
                i = b0 + dd
                if active[i]:
                    idx[m] = i
                    m += 1
                else:
                    ok[i] = False
                    sign[i] = 0.0
            if m == 0:
                continue
            na = m
            J[:] = 0.0
            det[:] = 0.0
            prev[:] = np.inf
            okb[:] = False
            DZ[:] = 0.0
            L4[:] = 0.0
            _pack_block(W, B, idx, m, 1, W4, B4)
            for p in range(m):
                for k in range(3):
                    Z[p, k] = z[idx[p], k]
            if reuse:
                _map_states(Z, 1, idx, m, mode, steer, radius, u, r, Zr, R4, U4)
                _turn_residual_lanes(Zr, R4, U4, W4, B4, PW4, v61, pk2, grav, comp, L4, F, False,
                                     m)
                for p in range(m):
                    for j in range(3):
                        for k in range(3):
                            J[p, k, j] = jac[idx[p], k, j]
                    det[p] = _det3(J[p])
            else:
                # the forward differences' four states of each design
                m16 = 4 * m
                L16[:] = 0.0
                _pack_block(W, B, idx, m, 4, W16, B16)
                for p in range(m):
                    for q in range(4):
                        for k in range(3):
                            Z16[4 * p + q, k] = Z[p, k]
                        if q > 0:
                            Z16[4 * p + q, q - 1] += fd[q - 1]
                _map_states(Z16, 4, idx, m16, mode, steer, radius, u, r, Zr16, R16, U16)
                _turn_residual_lanes(Zr16, R16, U16, W16, B16, PW16, v61, pk2, grav, comp, L16,
                                     F16, False, m16)
                for p in range(m):
                    for k in range(3):
                        F[p, k] = F16[4 * p, k]
                    for j in range(3):
                        for k in range(3):
                            J[p, k, j] = (F16[4 * p + 1 + j, k] - F[p, k]) / fd[j]
                    det[p] = _det3(J[p])
            for it in range(max_iter):
                p = 0
                while p < m:
                    done = False
                    f = F[p]
                    dt = det[p]
                    if not (math.isfinite(dt) and dt != 0.0 and math.isfinite(f[0])
                            and math.isfinite(f[1]) and math.isfinite(f[2])):
                        done = True
                    else:
                        size = _newton_step(J[p], f, dt, damp, Z[p], dz)
                        for k in range(3):
                            DZ[p, k] = dz[k]
                        if size <= tol:
                            okb[p] = (math.isfinite(Z[p, 0]) and math.isfinite(Z[p, 1])
                                      and math.isfinite(Z[p, 2]))
                            done = True
                        elif not math.isfinite(size) or (mode == 0 and it >= 2
                                                         and size > 0.9 * prev[p]):
                            done = True
                        else:
                            prev[p] = size
                    if done:  # out of the lanes: the last one still iterating takes its place
                        m -= 1
                        if p != m:
                            _swap_places(p, m, idx, W4, B4, Z, F, J, det, prev, okb, DZ)
                    else:
                        p += 1
                if m == 0:
                    break
                _map_states(Z, 1, idx, m, mode, steer, radius, u, r, Zr, R4, U4)
                _turn_residual_lanes(Zr, R4, U4, W4, B4, PW4, v61, pk2, grav, comp, L4, Fn, False,
                                     m)
                for p in range(m):
                    d0, d1, d2 = DZ[p, 0], DZ[p, 1], DZ[p, 2]
                    nrm = d0 * d0 + d1 * d1 + d2 * d2
                    if nrm <= 0.0:
                        nrm = 1.0
                    for k in range(3):
                        c = Fn[p, k] - F[p, k] - (J[p, k, 0] * d0 + J[p, k, 1] * d1
                                                  + J[p, k, 2] * d2)
                        J[p, k, 0] += c * d0 / nrm
                        J[p, k, 1] += c * d1 / nrm
                        J[p, k, 2] += c * d2 / nrm
                        F[p, k] = Fn[p, k]
                    det[p] = _det3(J[p])
            for p in range(na):
                i = idx[p]
                ok[i] = okb[p]
                sign[i] = 1.0 if det[p] > 0 else (-1.0 if det[p] < 0 else 0.0)
                for k in range(3):
                    z[i, k] = Z[p, k]
                    for j in range(3):
                        jac[i, k, j] = J[p, k, j]


@nb.njit(cache=True, inline="always")
def _pack_block(W, B, rows, m, reps, Wl, Bl):
    """The lanes of a block: design ``rows[p]`` (p < ``m``) in states reps·p … reps·p +
    reps − 1, its wheels in lanes 4 s … 4 s + 3 of ``Wl`` and its body in row s of ``Bl``
    (the tyres' coefficients, the same for every design: :func:`_pack_tyres`, once)."""
    for p in range(m):
        for q in range(reps):
            s = reps * p + q
            Wl[:, 4 * s:4 * s + 4] = W[rows[p]]
            Bl[s] = B[rows[p]]


@nb.njit(cache=True, inline="always")
def _pack_tyres(PW, PWl):
    """The tyres' coefficients ``PW`` (·, 4) in every state's lanes of ``PWl``."""
    for s in range(PWl.shape[1] // 4):
        PWl[:, 4 * s:4 * s + 4] = PW


@nb.njit(cache=True, inline="always")
def _swap_places(p, q, idx, W4, B4, Z, F, J, det, prev, okb, DZ):
    """Swap the designs in places ``p`` and ``q`` of a block of the lanes kernel."""
    idx[p], idx[q] = idx[q], idx[p]
    for c in range(4):
        for k in range(W4.shape[0]):
            W4[k, 4 * p + c], W4[k, 4 * q + c] = W4[k, 4 * q + c], W4[k, 4 * p + c]
    for k in range(B4.shape[1]):
        B4[p, k], B4[q, k] = B4[q, k], B4[p, k]
    for k in range(3):
        Z[p, k], Z[q, k] = Z[q, k], Z[p, k]
        F[p, k], F[q, k] = F[q, k], F[p, k]
        DZ[p, k], DZ[q, k] = DZ[q, k], DZ[p, k]
        for j in range(3):
            J[p, k, j], J[q, k, j] = J[q, k, j], J[p, k, j]
    det[p], det[q] = det[q], det[p]
    prev[p], prev[q] = prev[q], prev[p]
    okb[p], okb[q] = okb[q], okb[p]


@nb.njit(parallel=True, nogil=True, cache=True, error_model="numpy", fastmath={"contract"})
def turn_slips(W, B, PW, var, grav, comp, u, r, z, out):
    """The tyre slip angles (K, N, 4) [rad] of fl, fr, rl, rr (with their compliance steer)
    of K steady turns of each design, ``z`` (K, N, 3) of (v, φ, δ_sw) at yaw rates ``r`` and
    speeds ``u`` (K, N): per block of :data:`TURN_LANES` designs, one evaluation of
    :func:`_turn_residual_lanes` for each of the K turns."""
    K = z.shape[0]
    N = W.shape[0]
    nf = W.shape[1]
    nb_ = B.shape[1]
    D = TURN_LANES
    n_blocks = (N + D - 1) // D
    bits = (len(var) - 1) & 3
    v61 = bits & 1
    pk2 = (bits >> 1) & 1
    for blk in nb.prange(n_blocks):
        b0 = min(blk * D, N - D) if N >= D else 0
        nd = D if N >= D else N
        W4 = np.empty((nf, 4 * nd))
        B4 = np.empty((nd, nb_))
        PW4 = np.empty((PW.shape[0], 4 * nd))
        Z = np.empty((nd, 3))
        U4 = np.empty(nd)
        R4 = np.empty(nd)
        _pack_block(W, B, np.arange(b0, b0 + nd), nd, 1, W4, B4)
        _pack_tyres(PW, PW4)
        L = np.zeros((15, 4 * nd))
        F = np.empty((nd, 3))
        for q in range(K):
            for dd in range(nd):
                U4[dd] = u[q, b0 + dd]
                R4[dd] = r[q, b0 + dd]
                for k in range(3):
                    Z[dd, k] = z[q, b0 + dd, k]
            _turn_residual_lanes(Z, R4, U4, W4, B4, PW4, v61, pk2, grav, comp, L, F, True)
            for dd in range(nd):
                for j in range(4):
                    out[q, b0 + dd, j] = math.atan(L[8, 4 * dd + j])


@nb.njit(cache=True, error_model="numpy")
def branch_starts(A, Y, count, scale, a, u, A2, Y2, below, out):
    """:meth:`rollmatch.manoeuvres.circular._Branch.predict`, step for step: the starts
    ``out`` (3, N) of (v, φ, δ_sw) at lateral accelerations ``a`` (N,) [m/s²] and speeds ``u``
    (N,) [m/s] from each design's turns on the branch, ``A`` (K, N) sorted (inf beyond
    ``count``), ``Y`` (K, 3, N) of (v/u, φ, δ_sw), ``scale`` (3, N) y's rates: the parabola
    in the scaled arc length through the three turns around ``a`` (two below, one above;
    ahead of the newest, the last three) or, with ``below``, through the two turns ``A2``
    (2, N), ``Y2`` (2, 3, N) and the branch's first above; the line through the first two
    where a design has fewer than three turns; the newest turn where the parabola is not
    finite."""
    K, N = A.shape
    X = np.empty(3)
    P = np.empty((3, 3))
    d = np.empty((2, 3))
    for i in range(N):
        c = count[i]
        # the index of the first turn at or above a (the last where none is)
        up = 0
        for k in range(K):
            if A[k, i] < a[i]:
                up += 1
        up = min(up, c - 1)
        if below:
            rows = (-1, -1, min(max(up, 0), K - 1))
            for q in range(2):
                X[q] = A2[q, i]
                for j in range(3):
                    P[q, j] = Y2[q, j, i]
            few = False
        else:
            i2 = max(up, 2)
            rows = (min(max(i2 - 2, 0), K - 1), min(max(i2 - 1, 0), K - 1),
                    min(max(i2, 0), K - 1))
            few = c < 3
        for q in range(3):
            if rows[q] >= 0:
                X[q] = A[rows[q], i]
                for j in range(3):
                    P[q, j] = Y[rows[q], j, i]
        # the parabola through the three in their scaled arc length (_on_parabola)
        for j in range(3):
            d[0, j] = (P[1, j] - P[0, j]) / scale[j, i]
            d[1, j] = (P[2, j] - P[1, j]) / scale[j, i]
        S1 = math.sqrt((X[1] - X[0]) ** 2 + ((d[0, 0] * d[0, 0] + d[0, 1] * d[0, 1])
                                             + d[0, 2] * d[0, 2]))
        S2 = S1 + math.sqrt((X[2] - X[1]) ** 2 + ((d[1, 0] * d[1, 0] + d[1, 1] * d[1, 1])
                                                  + d[1, 2] * d[1, 2]))
        S0 = 0.0
        f12 = (X[2] - X[1]) / (S2 - S1)
        f01 = (X[1] - X[0]) / (S1 - S0)
        cc = (f12 - f01) / (S2 - S0)
        b = f12 + cc * (S2 - S1)
        dd = a[i] - X[2]
        root = b * b + 4 * cc * dd
        if root >= 0:
            ahead = 2 * dd / (b + math.sqrt(max(root, 0.0)))
        else:
            ahead = -b / (2 * cc)
        if a[i] >= X[1]:
            chord = (a[i] - X[2]) / (X[2] - X[1]) * (S2 - S1)
        else:
            chord = S1 - S2 + (a[i] - X[1]) / (X[1] - X[0]) * (S1 - S0)
        t = chord
        for _ in range(3):
            t = t - (b * t + cc * t * t - dd) / (b + 2 * cc * t)
        if dd > 0:
            t = ahead
        elif not math.isfinite(t):
            t = chord
        s = S2 + t
        w0 = (s - S1) * (s - S2) / ((S0 - S1) * (S0 - S2))
        w1 = (s - S0) * (s - S2) / ((S1 - S0) * (S1 - S2))
        w2 = (s - S0) * (s - S1) / ((S2 - S0) * (S2 - S1))
        last = min(max(c - 1, 0), K - 1)
        a0, a1 = A[0, i], A[min(max(c - 1, 0), 1), i]
        for j in range(3):
            y = (w0 * P[0, j] + w1 * P[1, j]) + w2 * P[2, j]
            if few:  # the line in a_y through the first two, or the one
                y0, y1 = Y[0, j, i], Y[min(max(c - 1, 0), 1), j, i]
                if c >= 2:
                    y = y1 + (a[i] - a1) / (a1 - a0) * (y1 - y0)
                else:
                    y = y0
            if not math.isfinite(y):
                y = Y[last, j, i]
            out[j, i] = y * u[i] if j == 0 else y
