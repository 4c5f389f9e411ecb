"""ISO 4138 steady-state circular driving: the handling diagram as algebraic steady states of
the nonlinear model, batched over designs.

Each point of the curve is a steady turn of the time-domain model
(:func:`rollmatch.models.nonlinear.steady_turns`: v' = r' = p' = 0 with p = 0 and a_y = u·r,
solved for sideslip, roll and steering-wheel angle by Newton's method), so the curve is the
one a slow ramp in the time domain follows (a test holds them together). The lateral
acceleration is continued from 0.5 m/s² in steps of :data:`MARCH_STEP` until the turn no
longer exists or leaves the branch of small turns (the Jacobian's determinant changes sign:
the fold where an axle saturates), then bisected :data:`BISECTIONS` times: that is the maximum
steady-state lateral acceleration. The curve is then solved at ``points`` lateral
accelerations up to it.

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

from rollmatch.core.errors import InputError, Range, check_settings
from rollmatch.core.registry import MetricSpec, ProcedureSpec, register_metric, register_procedure
from rollmatch.core.results import TestResult
from rollmatch.manoeuvres.inputs import as_batch
from rollmatch.manoeuvres.step_steer import blank
from rollmatch.physics.suspension import GRAVITY

__all__ = ["steady_state_circular", "CIRCULAR_SETTINGS", "MARCH_STEP", "BISECTIONS"]

#: the lateral-acceleration step of the march to the limit [m/s²] and the bisections after it
MARCH_STEP = 1.0
BISECTIONS = 9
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
    lim, top, bad = _limit(solver, n)
    if bad.any() and strict:
        raise InputError("designs", f"design(s) {np.flatnonzero(bad)[:5].tolist()}",
                         f"no steady turn at {MARCH_STEP:g} m/s²: the car cannot corner")
    P = st["points"]
    levels = lim[:, None] * np.linspace(1.0 / P, 1.0, P)[None, :]
    levels[:, -1] = lim  # the last point: the limit's own solution
    curve = [None] * P
    z, z0 = None, None
    for k in range(P - 1):
        start = None if z is None else _extrapolate(z, levels[:, k - 1], z0,
                                                    levels[:, k - 2] if k > 1 else None,
                                                    levels[:, k])
        turn = solver.solve(levels[:, k], start)
        z0, z = z, turn.unknowns
        curve[k] = turn
    curve[-1] = top
    lm = nv.lm
    wb = np.broadcast_to(lm.a + lm.b, (n,))
    i_s = np.broadcast_to(lm.steering_ratio, (n,))
    out = _curve_series(solver, curve, levels, wb, i_s)
    values, notes = _gradients(solver, curve, levels, st["gradient_at_mps2"], lim, wb, i_s)
    values["max_lateral_acceleration_g"] = lim / GRAVITY
    hit_cap = lim >= AY_CAP * (1 - 1e-9)
    if hit_cap.any():
        notes["max_lateral_acceleration_g"] = np.where(
            hit_cap, f"no limit up to {AY_CAP / GRAVITY:g} g (a tyre that never saturates?)", "")
    labels = {"limit_axle": _limit_axle(solver, top)}
    blank(values, notes, bad, f"no steady turn at {MARCH_STEP:g} m/s²: the car cannot corner")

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
    """Steady turns at given lateral accelerations, constant radius or constant speed."""

    def __init__(self, nv, radius, speed_kmh, path):
        from rollmatch.models.nonlinear import steady_turns

        self.nv, self.radius = nv, radius
        self.speed = None if speed_kmh is None else speed_kmh / 3.6
        self._solve = steady_turns
        self.path = path
        self.ref = None
        first = self.solve(np.full(nv.lm.shape, 0.05), None, check=False)
        self.ref = first[1]

    def kinematics(self, ay):
        """Speed [m/s] and yaw rate [rad/s] of the turn at lateral acceleration ``ay``."""
        if self.speed is None:
            u = np.sqrt(ay * self.radius)
            return u, u / self.radius
        return np.full_like(ay, self.speed), ay / self.speed

    def solve(self, ay, start, check=True, active=None):
        from rollmatch.models.nonlinear import with_speed

        u, r = self.kinematics(np.asarray(ay, dtype=float))
        turn, sign = self._solve(with_speed(self.nv, u), r, start,
                                 reference_sign=self.ref if check else None, active=active,
                                 path=self.path)
        return turn if check else (turn, sign)


def _extrapolate(z1, a1, z0, a0, a):
    """The start at lateral acceleration ``a`` on the line through (a0, z0), (a1, z1)."""
    if z0 is None:
        return z1
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(a1 > a0, (a - a1) / (a1 - a0), 0.0)
    return z1 + t * (z1 - z0)


def _limit(solver, n):
    """The maximum steady lateral acceleration [m/s²] per design and the turn there: a march
    in steps of MARCH_STEP from a linear extrapolation of the last two turns, then
    bisection."""
    lo = np.zeros(n)
    hi = np.full(n, np.nan)
    z_lo, z_prev, a_prev = None, None, np.zeros(n)
    best = None
    live = np.ones(n, bool)
    ay = MARCH_STEP
    while live.any() and ay <= AY_CAP + 1e-9:
        start = None if z_lo is None else _extrapolate(z_lo, lo, z_prev, a_prev, ay)
        turn = solver.solve(np.where(live, ay, lo), start, active=live)
        ok = turn.converged & live
        hi[live & ~ok] = ay
        z_new = turn.unknowns
        if z_lo is None:
            z_prev, z_lo = None, z_new
        else:
            z_prev = np.where(ok, z_lo, z_prev if z_prev is not None else z_lo)
            z_lo = np.where(ok, z_new, z_lo)
        a_prev = np.where(ok, lo, a_prev)
        lo = np.where(ok, ay, lo)
        best = turn if best is None else _pick(ok, turn, best)
        live &= ok
        ay += MARCH_STEP
    bad = lo == 0
    lo = np.where(bad, MARCH_STEP, lo)  # (their values are blanked)
    cap = np.isnan(hi) | bad
    hi = np.where(cap, lo, hi)
    for _ in range(BISECTIONS):
        todo = ~cap
        if not todo.any():
            break
        mid = 0.5 * (lo + hi)
        turn = solver.solve(np.where(todo, mid, lo),
                            _extrapolate(z_lo, lo, z_prev, a_prev, mid), active=todo)
        ok = turn.converged & todo
        z_prev = np.where(ok, z_lo, z_prev)
        a_prev = np.where(ok, lo, a_prev)
        lo = np.where(ok, mid, lo)
        hi = np.where(todo & ~ok, mid, hi)
        z_lo = np.where(ok, turn.unknowns, z_lo)
        best = _pick(ok, turn, best)
    return lo, best, bad


def _pick(mask, a, b):
    """The turns of ``a`` where ``mask``, else of ``b``."""
    from rollmatch.models.nonlinear import SteadyTurn

    return SteadyTurn(**{k: np.where(mask, getattr(a, k), getattr(b, k))
                         for k in SteadyTurn.__dataclass_fields__})


def _axle_slips(solver, turn):
    """Mean tyre slip angle of the front and rear wheels [rad], (2, N)."""
    fy, alpha, fz, gam = _wheel_state(solver, turn)
    return np.stack([alpha[:2].mean(axis=0), alpha[2:].mean(axis=0)])


def _wheel_state(solver, turn):
    """Per-wheel forces [N], tyre slips [rad], loads [N] and inclinations [rad] of turns."""
    from rollmatch.models.nonlinear import with_speed

    nv = with_speed(solver.nv, turn.speed)
    n = turn.speed.shape
    x = np.stack([turn.lateral_velocity, turn.yaw_rate, turn.roll, np.zeros(n)])
    fy, td, _, fz, dc, gam = nv.wheel_forces(x, turn.steer_sw, turn.speed * turn.yaw_rate)
    w = nv.wheel
    q = (x[0] + w["x"] * x[1]) / (turn.speed - w["y"] * x[1])
    alpha = np.arctan((td - q) / (1.0 + q * td))
    if dc is not None:
        alpha = alpha + dc
    return fy, alpha, fz, gam


def _curve_series(solver, curve, levels, wb, i_s):
    n, P = levels.shape
    cols = {k: np.empty((n, P)) for k in ("steer_sw_deg", "sideslip_deg", "roll_deg",
                                           "slip_front_deg", "slip_rear_deg", "speed_kmh",
                                           "radius_m", "understeer_deg")}
    for k, turn in enumerate(curve):
        u = turn.speed
        radius = u / turn.yaw_rate
        slips = _axle_slips(solver, turn)
        cols["steer_sw_deg"][:, k] = np.rad2deg(turn.steer_sw)
        cols["sideslip_deg"][:, k] = np.rad2deg(turn.lateral_velocity / u)
        cols["roll_deg"][:, k] = np.rad2deg(turn.roll)
        cols["slip_front_deg"][:, k] = np.rad2deg(slips[0])
        cols["slip_rear_deg"][:, k] = np.rad2deg(slips[1])
        cols["speed_kmh"][:, k] = 3.6 * u
        cols["radius_m"][:, k] = radius
        cols["understeer_deg"][:, k] = np.rad2deg(turn.steer_sw / i_s - wb / radius)
    return cols


def _gradients(solver, curve, levels, at, lim, wb, i_s):
    """Understeer, roll and sideslip gradients at ``at`` m/s² by central differences, and
    the characteristic / critical speeds."""
    n = levels.shape[0]
    h = min(GRADIENT_STEP, 0.5 * at)
    ok = lim >= at + h
    # start from the curve point nearest below ``at``
    idx = np.clip(np.sum(levels < at, axis=1) - 1, 0, levels.shape[1] - 1)
    z = np.stack([c.unknowns for c in curve])[idx, :, np.arange(n)].T
    ends = []
    for ay in (at - h, at + h):
        level = np.where(ok, ay, np.minimum(lim, ay))
        turn = solver.solve(level, z)
        ends.append(turn)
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
    fy, alpha, fz, gam = _wheel_state(solver, turn)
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
    settings={k: v[0] for k, v in CIRCULAR_SETTINGS.items()}, models=("nonlinear",),
    description="steady turns from 0 to the limit (the handling diagram)",
    check=lambda **kw: _settings(**({k: v[0] for k, v in CIRCULAR_SETTINGS.items()} | kw))))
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
