"""ISO 4138 steady-state circular driving: the handling diagram as algebraic steady states of
the nonlinear model, batched over designs.

Each point of the curve is a steady turn of the time-domain model
(:func:`rollmatch.models.nonlinear.steady_turns`: v' = r' = p' = 0 with p = 0 and a_y = u·r,
solved for sideslip, roll and steering-wheel angle by Newton's method), so the curve is the
one a slow ramp in the time domain follows (a test holds them together).

The maximum steady-state lateral acceleration is a fold of these equations: there two turns
of one a_y merge and the Jacobian in (v, φ, δ_sw) is singular, so a Newton solve at a given
a_y fails near it whether or not a turn exists. It is found by a continuation that changes
its parameter: from 0.05 m/s² in a_y (:data:`FIRST_STEP`, then steps of at most
:data:`MAX_STEP`) until the steer grows :data:`SWITCH` times as fast with a_y as in the
linear range; then in the steer (:func:`rollmatch.models.nonlinear.steady_turns_at_steer`:
the turn at a given δ_sw, solved for (v, φ, a_y), is regular at the fold), where the limit is
the smooth maximum of a_y(δ_sw): steps that grow until a_y falls, then parabolic
interpolation through the best turn and its neighbours, until the parabola promises less
than :data:`LIMIT_TOL`. The curve is then solved at ``points`` lateral accelerations up to
the limit, in order, each from the parabola through the turns around it.

Two methods of ISO 4138: constant radius (the default, ``radius_m``; speed u = √(a_y R)) and
constant speed (``speed_kmh``; radius u²/a_y). The understeer gradient is that of the
road-wheel angle beyond the Ackermann angle l/R,

    K = d(δ_sw/i_s)/da_y − d(l/R)/da_y      [rad/(m/s²)],

by central differences at ``gradient_at_mps2`` (2 m/s², the linear range), as are the roll
and sideslip gradients; the characteristic speed is √(l/K) (K > 0) and the critical speed
√(−l/K) (K < 0). The axle that limits the turn is the one of higher utilisation (Σ|F_y| over
Σ μ(F_z)·F_z of its wheels) at the limit: ``front`` is limit understeer, ``rear`` limit
oversteer.

References
----------
.. [1] ISO 4138:2021, Passenger cars — Steady-state circular driving behaviour — Open-loop
   test methods.
.. [2] Pacejka, H. B., Tire and Vehicle Dynamics, 3rd ed., 2012, §1.3 (the handling diagram).
"""

from __future__ import annotations

import numpy as np

from rollmatch.core.errors import InputError, Range, check_settings, setting_defaults
from rollmatch.core.registry import MetricSpec, ProcedureSpec, register_metric, register_procedure
from rollmatch.core.results import TestResult
from rollmatch.manoeuvres.inputs import as_batch
from rollmatch.manoeuvres.step_steer import blank
from rollmatch.physics.suspension import GRAVITY

__all__ = ["steady_state_circular", "CIRCULAR_SETTINGS", "FIRST_STEP", "MAX_STEP", "SWITCH",
           "LIMIT_TOL"]

#: the continuation in a_y: its first step [m/s²] and its largest [m/s²]
FIRST_STEP = 1.0
MAX_STEP = 3.0
#: the steer's rate dδ_sw/da_y, relative to the linear range's (at least RATE_FLOOR of
#: road-wheel steer), beyond which the continuation goes on in the steer [-]
SWITCH = 1.4
RATE_FLOOR = np.deg2rad(1.0) / GRAVITY  # 1 deg/g [rad/(m/s²)]
#: the continuation in the steer: its first step (of the steer [-]), the growth of its steps
#: while a_y rises [-], the most steps, and the limit's tolerance [m/s²]
STEER_STEP = 0.25
STEER_GROWTH = 1.6
MAX_STEER_STEPS = 16
LIMIT_TOL = 1e-4
#: the bracket of a limit found by bisection in a_y instead [m/s²]
BISECT_TOL = 1e-3
#: the Newton tolerances (relative step) of the turns at a given steer and of the curve's
STEER_TOL = 1e-9
CURVE_TOL = 1e-6
#: the highest lateral acceleration looked at [m/s²] (2 g: beyond any road tyre)
AY_CAP = 2.0 * GRAVITY
#: half-width of the central differences of the gradients [m/s²]
GRADIENT_STEP = 0.1

#: the procedure's settings, their defaults and ranges (file units)
CIRCULAR_SETTINGS = {
    "radius_m": (100.0, Range(5.0, 10000.0, "turn radius [m] (ISO 4138: 100 m preferred)")),
    "speed_kmh": (None, Range(5.0, 400.0, "constant speed [km/h] (then the radius varies)")),
    "points": (20, Range(2, 200, "points of the curve [-]")),
    "gradient_at_mps2": (2.0, Range(0.05, 15.0, "lateral acceleration of the gradients "
                                                "[m/s²]")),
}


def _settings(radius_m, speed_kmh, points, gradient_at_mps2):
    out = check_settings(CIRCULAR_SETTINGS, radius_m=radius_m, speed_kmh=speed_kmh,
                         points=points, gradient_at_mps2=gradient_at_mps2)
    if not float(points).is_integer():
        raise InputError("points", points, "must be an integer")
    out["points"] = int(points)
    return out


def steady_state_circular(
    vehicle,
    designs=None,
    *,
    radius_m=100.0,
    speed_kmh=None,
    points=20,
    gradient_at_mps2=2.0,
    path="auto",
    strict=True,
):
    """ISO 4138 steady-state circular test of the nonlinear model, batched over designs.

    Parameters
    ----------
    vehicle : Vehicle
        From :func:`rollmatch.load_vehicle`.
    designs : array_like, shape (N, 4), optional
        Design rows (front/rear spring [N/mm], front/rear bar [N·m/rad]).
    radius_m : float
        Turn radius of the constant-radius method [m] (ignored with ``speed_kmh``).
    speed_kmh : float, optional
        Forward speed of the constant-speed method [km/h]; default: constant radius.
    points : int
        Points of the curve from 0 to the maximum lateral acceleration [-].
    gradient_at_mps2 : float
        Lateral acceleration at which the gradients are taken [m/s²].
    path : {"auto", "numpy", "numba", "numba-scalar"}
        The compiled Newton solver (four designs in SIMD lanes; ``"numba-scalar"``: one at a
        time) or the numpy one it is tested against.
    strict : bool
        True: a design without a steady turn at the first lateral acceleration (it cannot
        corner) is an error; False: its values are NaN with a note.

    Returns
    -------
    TestResult
        ``values``: ``circular_understeer_gradient_deg_per_g``,
        ``circular_roll_gradient_deg_per_g``, ``circular_sideslip_gradient_deg_per_g``,
        ``characteristic_speed_kmh``, ``critical_speed_kmh``,
        ``max_lateral_acceleration_g``; ``labels``: ``limit_axle`` (``front``/``rear``);
        ``series`` (N, points) against ``axis`` = a_y [g]: ``steer_sw_deg``,
        ``sideslip_deg``, ``roll_deg``, ``slip_front_deg``, ``slip_rear_deg``,
        ``speed_kmh``, ``radius_m``, ``understeer_deg`` (road-wheel steer beyond l/R).
    """
    from rollmatch.models.nonlinear import NonlinearVehicle

    st = _settings(radius_m, speed_kmh, points, gradient_at_mps2)
    if path not in ("auto", "numpy", "numba", "numba-scalar"):
        raise InputError("path", path, "must be 'auto', 'numpy', 'numba' or 'numba-scalar'")
    veh, scalar = as_batch(vehicle, designs)
    nv = NonlinearVehicle.from_vehicle(veh, 20.0)
    n = nv.lm.shape[0]
    solver = _Solver(nv, st["radius_m"], st["speed_kmh"], path)
    lim, top, bad, open_, branch = _limit(solver, n)
    if bad.any() and strict:
        raise InputError("designs", f"design(s) {np.flatnonzero(bad)[:5].tolist()}",
                         f"no steady turn at {FIRST_STEP:g} m/s²: the car cannot corner")
    P = st["points"]
    levels = lim[:, None] * np.linspace(1.0 / P, 1.0, P)[None, :]
    levels[:, -1] = lim  # the last point: the limit's own solution
    curve, jacs = _curve(solver, branch, levels)
    curve.append(top)
    lm = nv.lm
    wb = np.broadcast_to(lm.a + lm.b, (n,))
    i_s = np.broadcast_to(lm.steering_ratio, (n,))
    out = _curve_series(solver, curve, levels, wb, i_s)
    values, notes = _gradients(solver, branch, levels, jacs, st["gradient_at_mps2"], lim, wb,
                               i_s)
    values["max_lateral_acceleration_g"] = lim / GRAVITY
    failed = ~np.stack([c.converged for c in curve[:-1]] + [np.ones(n, bool)], axis=1)
    if failed.any():  # (not seen: the curve's turns lie on the branch below the limit)
        for v in out.values():
            v[failed] = np.nan
        notes["curve"] = np.where(failed.any(axis=1), [f"{k} curve point(s) without a steady "
                                                       "turn (NaN)" for k in failed.sum(1)], "")
    hit_cap = lim >= AY_CAP * (1 - 1e-9)
    if hit_cap.any() or open_.any():
        notes["max_lateral_acceleration_g"] = np.where(
            hit_cap, f"no limit up to {AY_CAP / GRAVITY:g} g (a tyre that never saturates?)",
            np.where(open_, f"maximum not bracketed in {MAX_STEER_STEPS} steps of the steer: "
                            "a lower bound", ""))
    labels = {"limit_axle": _limit_axle(solver, top)}
    blank(values, notes, bad, f"no steady turn at {FIRST_STEP:g} m/s²: the car cannot corner")

    def squeeze(a):
        return a[0] if scalar else a

    return TestResult(
        procedure="circular", model="nonlinear",
        values={k: squeeze(v) for k, v in values.items()},
        labels={k: squeeze(v) for k, v in labels.items()},
        series={k: squeeze(v) for k, v in out.items()},
        axis=squeeze(levels / GRAVITY),
        settings=st,
        notes={k: squeeze(np.asarray(v, dtype=object)) for k, v in notes.items()},
    )


class _Solver:
    """Steady turns at given lateral accelerations (or steers), constant radius or constant
    speed; the turn at 0.05 m/s² and the sign of its Jacobian's determinant (the branch of
    small turns) on construction."""

    def __init__(self, nv, radius, speed_kmh, path):
        self.nv, self.radius = nv, radius
        self.speed = None if speed_kmh is None else speed_kmh / 3.6
        self.path = path
        self.ref = None
        self.jac = np.zeros(nv.lm.shape + (3, 3))
        self.first, self.ref = self.solve(np.full(nv.lm.shape, 0.05), None, check=False,
                                          jacobian=self.jac)

    def predict_kernel(self, n):
        """The compiled :meth:`_Branch.predict` where the steady turns of ``n`` designs run
        compiled too, else None."""
        from rollmatch._kernels.loader import compiled
        from rollmatch._kernels.policy import NUMBA_MIN

        if self.path == "numpy" or (self.path == "auto"
                                    and n < NUMBA_MIN["nonlinear.steady_turns"]):
            return None
        return compiled("nonlinear", "branch_starts")

    def kinematics(self, ay):
        """Speed [m/s] and yaw rate [rad/s] of the turn at lateral acceleration ``ay``."""
        if self.speed is None:
            u = np.sqrt(ay * self.radius)
            return u, u / self.radius
        return np.full_like(ay, self.speed), ay / self.speed

    def solve(self, ay, start, check=True, active=None, jacobian=None, reuse=False, tol=None):
        """Turns at lateral accelerations ``ay`` (N,) from ``start`` (v, φ, δ_sw)."""
        from rollmatch.models.nonlinear import steady_turns, with_speed

        u, r = self.kinematics(np.asarray(ay, dtype=float))
        turn, sign = steady_turns(with_speed(self.nv, u), r, start,
                                  reference_sign=self.ref if check else None, active=active,
                                  path=self.path, jacobian=jacobian, reuse_jacobian=reuse,
                                  tol=tol)
        return turn if check else (turn, sign)

    def solve_steer(self, steer, start, active=None, jacobian=None, tol=None, reuse=False):
        """Turns at steering-wheel angles ``steer`` (N,) from ``start`` (v, φ, a_y)."""
        from rollmatch.models.nonlinear import steady_turns_at_steer, with_speed

        n = steer.shape
        nv = self.nv if self.speed is None else with_speed(self.nv, np.full(n, self.speed))
        return steady_turns_at_steer(nv, steer, start, radius=self.radius if self.speed is None
                                     else None, active=active, path=self.path,
                                     jacobian=jacobian, tol=tol, reuse_jacobian=reuse)


class _Branch:
    """Turns of each design on the branch of small turns, sorted by lateral acceleration
    (K, N), inf where a design has fewer: a_y and y = (v/u, φ, δ_sw) (the sideslip v/u is
    nearly linear in a_y where the speed u = √(a_y R) is not). A start at a given a_y comes
    from the parabola through three neighbouring turns in their scaled arc length s (a_y and
    y, each y divided by its rate in the linear range): s grows like a_y there and like y
    near the fold, where a_y stalls."""

    def __init__(self, a0, z0, speed, kernel=None):
        self.speed = speed
        self.kernel = kernel  # the compiled predict (_kernels/nonlinear.py: branch_starts)
        self.cols = np.arange(a0.shape[0])
        self.A = a0[None].copy()
        self.Y = _y_of(z0, speed(a0))[None]
        self.count = np.ones(a0.shape[0], int)
        self.scale = None

    def append(self, ok, a, z, sort=False):
        """Add the turns ``z`` (v, φ, δ_sw) at ``a`` of the designs ``ok`` (above the others,
        or anywhere with ``sort``)."""
        row = np.where(ok, a, np.inf)
        y = np.where(ok, _y_of(z, self.speed(a)), 0.0)
        k = self.count.copy()
        if np.max(k) >= self.A.shape[0]:
            self.A = np.concatenate([self.A, np.full_like(self.A, np.inf)])
            self.Y = np.concatenate([self.Y, np.zeros_like(self.Y)])
        self.A[k, self.cols] = row
        self.Y[k, :, self.cols] = y.T
        self.count += ok
        if sort:
            order = np.argsort(self.A, axis=0, kind="stable")
            self.A = np.take_along_axis(self.A, order, axis=0)
            self.Y = np.take_along_axis(self.Y, order[:, None, :], axis=0)
        if self.scale is None:  # the linear range's rates, from the first two turns
            self.scale = np.maximum(np.abs(self.Y[1] - self.Y[0]) / np.maximum(
                np.abs(self.A[1] - self.A[0]), 1e-12), 1e-9)

    def points(self, idx):
        """Turns ``idx`` (m, N) of each design: a (m, N) and y (m, 3, N)."""
        idx = np.clip(idx, 0, self.A.shape[0] - 1)
        return self.A[idx, self.cols], self.Y[idx, :, self.cols].transpose(0, 2, 1)

    def above(self, a):
        """Index of each design's first turn at or above ``a`` (its last where none is)."""
        return np.minimum(np.sum(self.A < a[None, :], axis=0), self.count - 1)

    def predict(self, a, below=None):
        """Starts (v, φ, δ_sw) (3, N) at lateral accelerations ``a`` (N,): from the three
        turns around ``a`` (two below, one above; ahead of the newest, the last three), or
        from two turns ``below`` = (a (2, N), y (2, 3, N)) and the branch's first above."""
        if self.kernel is not None:
            out = np.empty((3,) + a.shape)
            scale = np.ones((3,) + a.shape) if self.scale is None else self.scale
            A2, Y2 = (np.zeros((2,) + a.shape), np.zeros((2, 3) + a.shape)) if below is None \
                else below
            self.kernel(self.A, self.Y, self.count, np.ascontiguousarray(scale), a,
                        self.speed(a), np.ascontiguousarray(A2), np.ascontiguousarray(Y2),
                        below is not None, out)
            return out
        if below is None:
            i2 = np.maximum(self.above(a), 2)
            A, Y = self.points(np.stack([i2 - 2, i2 - 1, i2]))
            few = self.count < 3
        else:
            A2, Y2 = self.points(self.above(a)[None])
            A, Y = np.concatenate([below[0], A2]), np.concatenate([below[1], Y2])
            few = np.zeros(a.shape, bool)
        y = _on_parabola(A, Y, 1.0 if self.scale is None else self.scale, a)
        if few.any():  # the line in a_y through the first two, or the one
            A1, Y1 = self.points(np.stack([np.zeros_like(self.count),
                                           np.minimum(self.count - 1, 1)]))
            with np.errstate(invalid="ignore", divide="ignore"):
                line = Y1[1] + (a - A1[1]) / (A1[1] - A1[0]) * (Y1[1] - Y1[0])
            line = np.where(self.count >= 2, line, Y1[0])
            y = np.where(few, line, y)
        last = self.points((self.count - 1)[None])[1][0]
        y = np.where(np.isfinite(y), y, last)
        y[0] = y[0] * self.speed(a)
        return y


def _on_parabola(A, Y, scale, a):
    """y at lateral acceleration ``a`` on the parabolas through three points (a, y) (rows of
    ``A`` (3, N), ``Y`` (3, 3, N)) in their scaled arc length s (``scale`` (3, N) the rates
    of y): s from a(s) (Newton from the chord between points, the ascending root ahead of
    the third), then y(s)."""
    d1 = (Y[1] - Y[0]) / scale
    d2 = (Y[2] - Y[1]) / scale
    S = np.stack([np.zeros_like(a), np.sqrt((A[1] - A[0]) ** 2 + np.sum(d1 * d1, axis=0))])
    S = np.concatenate([S, (S[1] + np.sqrt((A[2] - A[1]) ** 2 + np.sum(d2 * d2, axis=0)))[None]])
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        f12 = (A[2] - A[1]) / (S[2] - S[1])
        f01 = (A[1] - A[0]) / (S[1] - S[0])
        c = (f12 - f01) / (S[2] - S[0])
        b = f12 + c * (S[2] - S[1])  # a(t) = a₂ + b t + c t², t = s − s₂
        d = a - A[2]
        root = b * b + 4 * c * d
        ahead = np.where(root >= 0, 2 * d / (b + np.sqrt(np.maximum(root, 0.0))),
                         -b / (2 * c))
        chord = np.where(a >= A[1], (a - A[2]) / (A[2] - A[1]) * (S[2] - S[1]),
                         S[1] - S[2] + (a - A[1]) / (A[1] - A[0]) * (S[1] - S[0]))
        t = chord
        for _ in range(3):
            t = t - (b * t + c * t * t - d) / (b + 2 * c * t)
        t = np.where(d > 0, ahead, np.where(np.isfinite(t), t, chord))
        s = S[2] + t
        w0 = (s - S[1]) * (s - S[2]) / ((S[0] - S[1]) * (S[0] - S[2]))
        w1 = (s - S[0]) * (s - S[2]) / ((S[1] - S[0]) * (S[1] - S[2]))
        w2 = (s - S[0]) * (s - S[1]) / ((S[2] - S[0]) * (S[2] - S[1]))
        return w0 * Y[0] + w1 * Y[1] + w2 * Y[2]


def _quadratic(x, X, Y):
    """Lagrange's parabola through (X[i], Y[i]) (rows, (3, N) and (3, ..., N)) at x (N,)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        w0 = (x - X[1]) * (x - X[2]) / ((X[0] - X[1]) * (X[0] - X[2]))
        w1 = (x - X[0]) * (x - X[2]) / ((X[1] - X[0]) * (X[1] - X[2]))
        w2 = (x - X[0]) * (x - X[1]) / ((X[2] - X[0]) * (X[2] - X[1]))
    return w0 * Y[0] + w1 * Y[1] + w2 * Y[2]


def _limit(solver, n):
    """The maximum steady lateral acceleration [m/s²] per design, the turn there, the designs
    without a turn at FIRST_STEP and the branch of turns below it.

    A continuation from 0.05 m/s²: first in a_y (a step to FIRST_STEP, then of MAX_STEP, each
    from the parabola's start of :class:`_Branch`; after a failed step, bisection) until the
    steer changes SWITCH times as fast with a_y as in the linear range: near the fold the
    turn at a given a_y is ill-conditioned, the turn at a given steer is not. Then in the
    steer (:meth:`_Solver.solve_steer`, :func:`_steer_maximum`), to the maximum of a_y(δ_sw)
    within LIMIT_TOL. A bisection that closes to BISECT_TOL first (a corner, not a fold) ends
    it there."""
    A0 = solver.first.lateral_acceleration
    branch = _Branch(A0, solver.first.unknowns, lambda ay: solver.kinematics(ay)[0],
                     solver.predict_kernel(n))
    lo = A0.copy()
    best = solver.first
    live = np.ones(n, bool)
    bad = np.zeros(n, bool)
    capped = np.zeros(n, bool)
    steer_mode = np.zeros(n, bool)
    hi = np.full(n, np.inf)  # the first lateral acceleration without a turn
    rate0 = None
    for _ in range(64):
        todo = live & ~steer_mode
        if not todo.any():
            break
        first = branch.count == 1
        # steps of MAX_STEP; once a step failed, bisection (a fold in a_y the steer passes
        # before it: limit oversteer; or a corner: a tyre that saturates abruptly)
        target = np.where(first, FIRST_STEP, np.where(np.isfinite(hi), 0.5 * (lo + hi),
                                                      np.minimum(lo + MAX_STEP, AY_CAP)))
        target = np.where(todo, target, lo)
        turn = solver.solve(target, branch.predict(target), active=todo)
        ok = turn.converged & todo
        bad |= todo & ~ok & first
        hi = np.where(todo & ~ok, target, hi)
        last = branch.count - 1
        prev_a, prev_d = branch.A[last, branch.cols], branch.Y[last, 2, branch.cols]
        branch.append(ok, target, turn.unknowns)
        best = _pick(ok, turn, best)
        with np.errstate(invalid="ignore", divide="ignore"):
            rate = (turn.steer_sw - prev_d) / (target - prev_a)
        if rate0 is None:
            rate0 = np.maximum(np.abs(rate), RATE_FLOOR * np.broadcast_to(
                solver.nv.lm.steering_ratio, (n,)))
        lo = np.where(ok, target, lo)
        capped |= ok & (target >= AY_CAP)
        steer_mode |= ok & ~capped & (np.abs(rate) > SWITCH * rate0)
        live &= ~bad & ~capped & ~(hi - lo <= BISECT_TOL)
    live &= steer_mode
    lim, top, open_ = lo.copy(), best, np.zeros(n, bool)
    if live.any():
        lim, top, open_, extra = _steer_maximum(solver, branch, live, lo, best)
        near_a, near_z, near_ok = extra
        for j, (a_k, z_k, ok_k) in enumerate(zip(near_a, near_z, near_ok, strict=True)):
            branch.append(ok_k & live, a_k, z_k, sort=j == len(near_a) - 1)
        if open_.any():  # a maximum that is a corner (a tyre that saturates abruptly)
            lim, top, open_ = _bisect(solver, branch, open_, lim, np.maximum(hi, lim), top)
    lim = np.where(bad, FIRST_STEP, lim)  # (their values are blanked)
    return lim, top, bad, open_, branch


def _bisect(solver, branch, todo, lo, hi, top):
    """The limit of the designs ``todo`` by bisection in a_y between ``lo`` (a turn) and
    ``hi`` (none; inf: unknown, then steps of MAX_STEP up to one), to BISECT_TOL: where a_y
    has a corner, not a smooth maximum, in the steer. Returns the limit, its turn and the
    designs still not bracketed."""
    lo, hi = lo.copy(), hi.copy()
    for _ in range(64):
        todo &= (hi - lo > BISECT_TOL) & (lo < AY_CAP)
        if not todo.any():
            break
        mid = np.where(np.isfinite(hi), 0.5 * (lo + hi), np.minimum(lo + MAX_STEP, AY_CAP))
        mid = np.where(todo, mid, lo)
        turn = solver.solve(mid, branch.predict(mid), active=todo)
        ok = turn.converged & todo
        branch.append(ok, mid, turn.unknowns, sort=True)
        top = _pick(ok, turn, top)
        lo = np.where(ok, mid, lo)
        hi = np.where(todo & ~ok, mid, hi)
    return lo, top, todo


def _y_of(z, u):
    """(v/u, φ, δ_sw) of the unknowns (v, φ, δ_sw) (3, N) at the speeds u (N,) [m/s]."""
    y = np.array(z, dtype=float, copy=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        y[0] = y[0] / u
    return y


def _steer_maximum(solver, branch, live, lo, best):
    """The maximum of a_y(δ_sw) of the ``live`` designs, from their last two turns on the
    branch: the steer steps on in their direction (STEER_STEP of it, then STEER_GROWTH times
    the step while a_y rises; half the step after a failure) until a_y falls, then parabolic
    interpolation through the best turn and its neighbours on either side (a vertex too near
    the best moved by a twentieth of the bracket), until the parabola promises less than
    LIMIT_TOL over the best. Returns the limit, its turn, the designs whose maximum was not
    bracketed (their limit is a lower bound) and the turns on the near side of it."""
    n = live.shape[0]
    cols = np.arange(n)
    k = branch.count - 1
    # the last two turns: (δ, a, v, φ) each (N,)
    d1, a1 = branch.Y[k, 2, cols], branch.A[k, cols]
    d0, a0 = branch.Y[k - 1, 2, cols], branch.A[k - 1, cols]
    u1, u0 = solver.kinematics(a1)[0], solver.kinematics(np.maximum(a0, 1e-9))[0]
    v1, v0 = branch.Y[k, 0, cols] * u1, branch.Y[k - 1, 0, cols] * u0
    f1, f0 = branch.Y[k, 1, cols], branch.Y[k - 1, 1, cols]
    direction = np.sign(d1 - d0)
    direction = np.where(direction == 0, 1.0, direction)
    step = np.maximum(STEER_STEP * np.abs(d1), 1e-3)
    # points in the steer, oriented t = direction·δ: rows 0..m-1 of (steps + 2, N) arrays
    T, Aa, V, F = (np.empty((MAX_STEER_STEPS + 2, n)) for _ in range(4))
    T[0], T[1] = direction * d0, direction * d1
    Aa[0], Aa[1] = np.where(live, a0, -np.inf), np.where(live, a1, -np.inf)
    V[0], V[1], F[0], F[1] = v0, v1, f0, f1
    m = 2
    top, lim = best, lo.copy()
    jac = np.zeros((n, 3, 3))
    todo = live.copy()
    t_fail = np.full(n, np.nan)
    for _ in range(MAX_STEER_STEPS):
        c = np.flatnonzero(todo)  # the designs still stepping: the bookkeeping is theirs
        if not c.size:
            break
        k = np.arange(c.size)
        Tm, Am = T[:m, c], Aa[:m, c]
        Ym = np.stack([V[:m, c], F[:m, c], Am], axis=1)  # (m, 3, designs)
        ib = np.argmax(Am, axis=0)
        tb, ab = Tm[ib, k], Am[ib, k]
        # a bracket: the nearest turns of lower a_y on either side of the best
        left = np.where(Tm < tb, Tm, -np.inf)
        right = np.where(Tm > tb, Tm, np.inf)
        il, ir = np.argmax(left, axis=0), np.argmin(right, axis=0)
        tl, tr = left[il, k], right[ir, k]
        bracket = np.isfinite(tl) & np.isfinite(tr)
        al, ar = Am[il, k], Am[ir, k]
        # the parabola through the three: its vertex and its gain over the best
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            pp = (tb - tl) ** 2 * (ab - ar) - (tb - tr) ** 2 * (ab - al)
            qq = (tb - tl) * (ab - ar) - (tb - tr) * (ab - al)
            vertex = tb - 0.5 * pp / qq
            gain = _quadratic(vertex, np.stack([tl, tb, tr]), np.stack([al, ab, ar])) - ab
        width = tr - tl
        inside = bracket & np.isfinite(vertex) & (vertex > tl) & (vertex < tr)
        # a vertex too near the best moves by a twentieth of the bracket (the bracket
        # shrinks on both sides); no vertex: the middle of the wider side
        side = np.where(vertex >= tb, 1.0, -1.0)
        nudge = np.where(np.abs(vertex - tb) < 0.05 * width, tb + side * 0.05 * width, vertex)
        t_next = np.where(inside, nudge, np.where(
            tr - tb > tb - tl, 0.5 * (tb + tr), 0.5 * (tl + tb)))
        t_next = np.where(bracket, t_next, tb + step[c])  # no bracket: step on
        retry = t_next == t_fail[c]  # the same steer failed: half way back to the best
        t_next = np.where(retry, tb + 0.5 * (t_fail[c] - tb), t_next)
        done = (inside & (gain <= LIMIT_TOL)) | (ab >= AY_CAP)
        todo[c[done]] = False
        go = ~done
        if not go.any():
            break
        c, Tm, Ym, t_next, retry, ab = c[go], Tm[:, go], Ym[:, :, go], t_next[go], retry[go], ab[go]
        k = np.arange(c.size)
        # start (v, φ, a): between turns on the parabolas through the three nearest (when
        # they give an a_y near theirs), else the nearest turn's
        dist = np.where(np.isfinite(Tm), np.abs(Tm - t_next[None]), np.inf)
        near = np.argsort(dist, axis=0)[:3]
        X, Yn = Tm[near, k], Ym[near, :, k].transpose(0, 2, 1)
        start = Yn[0].copy()
        if near.shape[0] == 3:
            quad = _quadratic(t_next, X, Yn)
            between = (t_next > np.nanmin(X, axis=0)) & (t_next < np.nanmax(X, axis=0))
            sane = (np.abs(quad[2] - Yn[0][2]) < 0.05 * np.abs(Yn[0][2])) & np.all(
                np.isfinite(quad), axis=0)
            start = np.where(between & sane & ~retry, quad, start)
        start_all, steer_all = np.zeros((3, n)), np.zeros(n)
        start_all[:, c], steer_all[c] = start, direction[c] * t_next
        turn = solver.solve_steer(steer_all, start_all, active=todo, jacobian=jac,
                                  tol=STEER_TOL)
        ok = (turn.converged & np.isfinite(turn.lateral_acceleration))[c]
        t_fail[:] = np.nan
        t_fail[c] = np.where(ok, np.nan, t_next)
        a_new = np.where(ok, turn.lateral_acceleration[c], -np.inf)
        T[m], Aa[m], V[m], F[m] = np.nan, -np.inf, 0.0, 0.0
        T[m, c] = np.where(ok, t_next, np.nan)
        Aa[m, c] = a_new
        V[m, c] = np.where(ok, turn.lateral_velocity[c], 0.0)
        F[m, c] = np.where(ok, turn.roll[c], 0.0)
        m += 1
        better = np.zeros(n, bool)
        better[c] = ok & (a_new > ab)
        top = _pick(better, turn, top)
        lim = np.where(better, turn.lateral_acceleration, lim)
        # no bracket yet: grow the step while a_y rises, halve it on a failure
        step[c] = np.where(~ok, 0.5 * step[c], np.where(better[c], STEER_GROWTH * step[c],
                                                          step[c]))
    # the near side: the turns whose steer is below the best's (in the direction)
    Tm, Am = T[:m], Aa[:m]
    ib = np.argmax(Am, axis=0)
    tb = Tm[ib, cols]
    near_a, near_z, near_ok = [], [], []
    for j in range(2, m):
        ok_j = np.isfinite(Aa[j]) & (T[j] < tb)
        near_a.append(np.where(ok_j, Aa[j], 0.0))
        near_z.append(np.stack([V[j], F[j], direction * T[j]]))
        near_ok.append(ok_j)
    return lim, top, todo, (near_a, near_z, near_ok)


def _curve(solver, branch, levels):
    """The turns at ``levels`` (N, P) but the last, in order, each from the parabola through
    the two before and the branch's turn above, and from the Jacobian of the one before: the
    turns and their Jacobians."""
    n, P = levels.shape
    jac = np.zeros((n, 3, 3))
    curve, jacs = [], []
    below = []
    for k in range(P - 1):
        a = levels[:, k]
        if len(below) == 2:
            start = branch.predict(a, (np.stack([b[0] for b in below]),
                                       np.stack([b[1] for b in below])))
        else:
            start = branch.predict(a)
        turn = solver.solve(a, start, jacobian=jac, reuse=k > 0, tol=CURVE_TOL)
        if not turn.converged.all():  # again from forward differences, to the full tolerance
            again = solver.solve(a, start, active=~turn.converged, jacobian=jac)
            turn = _pick(turn.converged, turn, again)
        curve.append(turn)
        jacs.append(jac.copy())
        below = (below + [(a, _y_of(turn.unknowns, turn.speed))])[-2:]
    return curve, jacs


def _pick(mask, a, b):
    """The turns of ``a`` where ``mask``, else of ``b``."""
    from rollmatch.models.nonlinear import SteadyTurn

    return SteadyTurn(**{k: np.where(mask, getattr(a, k), getattr(b, k))
                         for k in SteadyTurn.__dataclass_fields__})


def _curve_series(solver, curve, levels, wb, i_s):
    """The curves (N, P) of the turns ``curve`` (P turns of (N,))."""
    from rollmatch.models.nonlinear import SteadyTurn, turn_slip_angles

    turns = SteadyTurn(**{k: np.stack([getattr(t, k) for t in curve], axis=1)
                          for k in SteadyTurn.__dataclass_fields__})  # (N, P) each
    u = turns.speed
    radius = u / turns.yaw_rate
    alpha = turn_slip_angles(solver.nv, SteadyTurn(**{
        k: getattr(turns, k).T for k in SteadyTurn.__dataclass_fields__}), solver.path)
    return {
        "steer_sw_deg": np.rad2deg(turns.steer_sw),
        "sideslip_deg": np.rad2deg(turns.lateral_velocity / u),
        "roll_deg": np.rad2deg(turns.roll),
        "slip_front_deg": np.rad2deg(alpha[:2].mean(axis=0)).T,
        "slip_rear_deg": np.rad2deg(alpha[2:].mean(axis=0)).T,
        "speed_kmh": 3.6 * u,
        "radius_m": radius,
        "understeer_deg": np.rad2deg(turns.steer_sw / i_s[:, None] - wb[:, None] / radius),
    }


def _gradients(solver, branch, levels, jacs, at, lim, wb, i_s):
    """Understeer, roll and sideslip gradients at ``at`` m/s² by central differences, and
    the characteristic / critical speeds."""
    n = lim.shape[0]
    h = min(GRADIENT_STEP, 0.5 * at)
    ok = lim >= at + h
    # the Jacobian of the curve's turn nearest ``at``
    idx = np.clip(np.argmin(np.abs(levels[:, :-1] - at), axis=1), 0, len(jacs) - 1)
    jac0 = np.stack(jacs)[idx, np.arange(n)] if jacs else np.zeros((n, 3, 3))
    ends = []
    for ay in (at - h, at + h):
        level = np.where(ok, ay, np.minimum(lim, ay))
        ends.append(solver.solve(level, branch.predict(level), jacobian=jac0.copy(),
                                 reuse=bool(jacs)))
    ok &= ends[0].converged & ends[1].converged

    def d(f):
        return (f(ends[1]) - f(ends[0])) / (2 * h)

    k_us = d(lambda t: t.steer_sw / i_s - wb * t.yaw_rate / t.speed)  # rad/(m/s²)
    roll = d(lambda t: t.roll)
    beta = d(lambda t: t.lateral_velocity / t.speed)
    nan = np.full(n, np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        v_char = np.where(k_us > 0, np.sqrt(wb / np.abs(k_us)), np.nan)
        v_crit = np.where(k_us < 0, np.sqrt(wb / np.abs(k_us)), np.nan)
    deg_g = np.rad2deg(1.0) * GRAVITY
    values = {
        "circular_understeer_gradient_deg_per_g": np.where(ok, k_us * deg_g, nan),
        "circular_roll_gradient_deg_per_g": np.where(ok, roll * deg_g, nan),
        "circular_sideslip_gradient_deg_per_g": np.where(ok, beta * deg_g, nan),
        "characteristic_speed_kmh": np.where(ok, 3.6 * v_char, nan),
        "critical_speed_kmh": np.where(ok, 3.6 * v_crit, nan),
    }
    msg = np.where(ok, "", f"limit below {at + h:g} m/s²: no gradient there")
    notes = {k: msg for k in values if k.startswith("circular_")}
    return values, notes


def _limit_axle(solver, turn):
    """``front`` or ``rear``: the axle of higher utilisation Σ|F_y| / Σ μ F_z at the limit."""
    from rollmatch.models.nonlinear import turn_wheels

    fy, alpha, fz, gam = turn_wheels(solver.nv, turn)
    tires = (solver.nv.tire_front, solver.nv.tire_rear)
    use = []
    for rows, tire in ((slice(0, 2), tires[0]), (slice(2, 4), tires[1])):
        mu = tire.friction_coefficient(np.maximum(fz[rows], 1.0), gam[rows])
        use.append(np.abs(fy[rows]).sum(axis=0) / (mu * np.maximum(fz[rows], 1.0)).sum(axis=0))
    return np.where(use[0] >= use[1], "front", "rear")


# -- the procedure and its metrics in the registries -------------------------------------------
def _run(vehicle, designs=None, model="nonlinear", strict=True, **settings):
    if model != "nonlinear":
        raise InputError("model", model, "the steady-state circular test is 'nonlinear' only")
    return steady_state_circular(vehicle, designs, strict=strict, **settings)


register_procedure(ProcedureSpec(
    "circular", "ISO 4138 steady-state circular driving", _run,
    settings=setting_defaults(CIRCULAR_SETTINGS), models=("nonlinear",),
    description="steady turns from 0 to the limit (the handling diagram)",
    check=lambda **kw: _settings(**(setting_defaults(CIRCULAR_SETTINGS) | kw))))
for _key, _unit, _label, _sense, _desc in (
    ("circular_understeer_gradient_deg_per_g", "deg/g", "understeer gradient (ISO 4138) "
     "[deg/g]", 1.0, "d(δ_sw/i_s − l/R)/da_y at the gradient's lateral acceleration"),
    ("circular_roll_gradient_deg_per_g", "deg/g", "roll gradient (ISO 4138) [deg/g]", 1.0,
     "dφ/da_y of the steady turns"),
    ("circular_sideslip_gradient_deg_per_g", "deg/g", "sideslip gradient (ISO 4138) [deg/g]",
     -1.0, "dβ/da_y of the steady turns (β at the CG; negative: nose into the turn)"),
    ("characteristic_speed_kmh", "km/h", "characteristic speed [km/h]", -1.0,
     "√(l/K) of the understeer gradient K (NaN when K <= 0)"),
    ("critical_speed_kmh", "km/h", "critical speed [km/h]", -1.0,
     "√(−l/K) of an oversteering car (NaN when K >= 0)"),
    ("max_lateral_acceleration_g", "g", "max. steady lateral acceleration [g]", -1.0,
     "the highest lateral acceleration of a steady turn (the fold of the handling diagram)"),
):
    register_metric(MetricSpec(_key, _unit, _label, _sense, "circular", None, _desc))
