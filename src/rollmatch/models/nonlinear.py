"""Nonlinear time-domain vehicle: lateral, yaw and roll with per-wheel Magic Formula forces
(paper §8.2–9, eq. 50–58 at constant speed), integrated with a fixed-step RK4 vectorised over a
leading batch axis of designs (one Python loop over time steps, none over designs).

Model (ISO axes, φ > 0 out of the turn), states (v, r, φ, p) per design::

    m (v' + u r) − m_s h_s (p' cos φ − p² sin φ)        = Σ F_y,ij cos δ_ij
    I_z r' − I_xz p'                               = Σ (x_ij cos δ_ij + y_ij sin δ_ij) F_y,ij
    I_xo p' − I_xz r' − m_s h_s cos φ (v' + u r)         = m_s g h_s sin φ − K_φ φ − C_φ p

Per wheel ij (front/rear, left/right at x = a or −b, y = ±t/2):

* steer δ_ij = δ_sw/i_s (front) plus roll steer (−ε_f φ front, +ε_r φ rear),
  :func:`rollmatch.physics.suspension.roll_steer_angles`;
* slip angle α_ij = δ_ij − atan2(v + x_ij r, u − y_ij r) (eq. 51, large angles);
* inclination γ_ij = −κ φ, :func:`rollmatch.physics.suspension.roll_camber_angles`;
* load F_z = static ± ΔF_z (outer wheel +), ΔF_z from
  :func:`rollmatch.physics.suspension.axle_load_transfer` with the elastic part K_axle·φ + C_axle·p and
  the geometric/unsprung parts at the lateral acceleration a_y of the previous RK stage (the
  only algebraic loop of the model, broken by a one-stage lag: a first-order error O(Δt) in
  the time series, 8e-4 of the peak at the default step, and ≤ 0.011 % in the metrics,
  docs/nonlinear.md);
* lateral force from the *same* tyre object as the linear models (Magic Formula, symmetric
  part: ``offsets=False``; or the linear tyre), with an optional first-order relaxation
  length σ: (σ/u)·α̇_eff + α_eff = α;
* compliance steer (paper §6.2) δ_c = σ(D·F_y + T·M_a) per wheel,
  :func:`rollmatch.physics.suspension.compliance_steer`, with the aligning torque of the tyre file's
  Mz or t·F_y. Without relaxation the tyre slip α = α_k + δ_c(F(α)) is solved by two
  secant-Newton steps from the linear-range solution (exact for a linear tyre; 1e-5 of the
  steady yaw rate at 20° steer, against 3.5e-4 after one step); with relaxation the lag state
  is the tyre slip and its target the kinematic slip plus δ_c of the current force. The
  compliance steer's small turn of the force direction is neglected.

The lumped masses, inertias, roll stiffness and damping come from
:func:`rollmatch.models.linear.linear_model` and the suspension module: no physics is written twice.
At small steering amplitude the model linearises to :mod:`rollmatch.models.linear`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from rollmatch._kernels.loader import compiled
from rollmatch.core.errors import InputError
from rollmatch.core.results import SimulationResult
from rollmatch.models.linear import linear_model
from rollmatch.physics.suspension import (
    GRAVITY,
    axle_parameters,
    compliance_steer,
    roll_camber_angles,
    roll_steer_angles,
)

__all__ = ["NonlinearVehicle", "time_response", "steady_state", "steady_turns",
           "steady_turns_at_steer", "turn_slip_angles", "turn_wheels", "SteadyTurn",
           "with_speed", "wheel_slip_angles", "time_outside_slip_range"]


@dataclass(frozen=True)
class NonlinearVehicle:
    """Everything the time-domain model needs, as arrays over the design batch (SI units)."""

    lm: object  # LinearModel: masses, inertias, K_φ, C_φ, geometry, roll steer/camber
    front: object  # AxleParameters (suspension.axle_parameters)
    rear: object
    relaxation_length: float

    @classmethod
    def from_vehicle(cls, vehicle, speed, relaxation_length=0.0):
        """Collect the parameters of ``vehicle`` (arrays over designs allowed) at ``speed`` [m/s].

        Parameters
        ----------
        vehicle : Vehicle
            The vehicle.
        speed : float
            Forward speed u [m/s].
        relaxation_length : float
            Tyre relaxation length σ [m] (0: none).
        """
        axles = axle_parameters(vehicle)
        return cls(lm=linear_model(vehicle, speed, axles=axles), front=axles[0], rear=axles[1],
                   relaxation_length=float(relaxation_length))

    @property
    def tire_front(self):
        """Tyre of the front wheels."""
        return self.front.tire

    @property
    def tire_rear(self):
        """Tyre of the rear wheels."""
        return self.rear.tire

    @cached_property
    def wheel(self):
        """Per-wheel coefficients (4, N) in the order fl, fr, rl, rr, from the suspension
        functions (all linear in roll angle, roll rate and a_y: evaluated at unit inputs)."""
        lm = self.lm
        one = np.ones(lm.shape)
        side = np.array([-1.0, 1.0, -1.0, 1.0])[:, None] if lm.shape else np.array([-1.0, 1, -1, 1])

        def per_axle(front, rear):
            f, r = np.broadcast_arrays(front * one, rear * one)
            return np.stack([f, f, r, r])

        def transfer(**unit):
            return side * per_axle(self.front.load_transfer(**unit),
                                   self.rear.load_transfer(**unit))

        sf, sr = roll_steer_angles(1.0, lm.roll_steer_f, lm.roll_steer_r)
        return {
            "x": per_axle(lm.a, -lm.b),
            "y": -side * per_axle(0.5 * self.front.track, 0.5 * self.rear.track),
            "steer_rows": np.array([0, 0, 1, 1]),
            "roll_steer": np.stack(np.broadcast_arrays(sf * one, sr * one)),
            "camber": per_axle(
                roll_camber_angles(1.0, lm.roll_camber_f), roll_camber_angles(1.0, lm.roll_camber_r)
            ),
            "fz0": per_axle(self.front.static_load, self.rear.static_load),
            "dfz_phi": transfer(roll_angle=1.0),
            "dfz_p": transfer(roll_rate=1.0),
            "dfz_ay": transfer(lateral_acceleration=1.0),
            # compliance steer (paper §6.2): sigma*D, sigma*T per wheel, and the static-load
            # factor 1 - sigma(D C + T C_M) of the first guess
            "sd": per_axle(self.front.steer_sign * self.front.lateral_force_steer,
                           self.rear.steer_sign * self.rear.lateral_force_steer),
            "st": per_axle(self.front.steer_sign * self.front.aligning_torque_steer,
                           self.rear.steer_sign * self.rear.aligning_torque_steer),
            "den0": per_axle(self.front.compliance_factor, self.rear.compliance_factor),
            "g0": per_axle(self.front.camber_stiffness, self.rear.camber_stiffness),
            "mg0": per_axle(self.front.aligning_camber_stiffness,
                            self.rear.aligning_camber_stiffness),
        }

    #: secant-Newton steps of the compliance-steer slip (tyre evaluations per force: steps + 1)
    COMPLIANCE_STEPS = 2


    @cached_property
    def compliance(self) -> bool:
        """Whether any wheel has compliance steer."""
        return self.front.has_compliance or self.rear.has_compliance

    def _tire_forces(self, fz, tan_alpha, gam):
        """Lateral force of the four wheels [N] from the tangent of their slip angles."""
        if self.tire_front is self.tire_rear:  # one call for the four wheels
            return self.tire_front.lateral_force_from_tangent(fz, tan_alpha, gam, offsets=False)
        return np.concatenate([
            self.tire_front.lateral_force_from_tangent(fz[:2], tan_alpha[:2], gam[:2], False),
            self.tire_rear.lateral_force_from_tangent(fz[2:], tan_alpha[2:], gam[2:], False),
        ])

    def _compliance_slip(self, fz, a_k, a1, gam, steps):
        """Tyre slip a = a_k + dc(F(a)) by ``steps`` secant-Newton steps from ``a1`` [rad]."""
        w = self.wheel
        for _ in range(steps):
            a0 = a1
            f0 = self._tire_forces(fz, np.tan(a0), gam)
            dc0, ma0 = self._steer_of_compliance(fz, a0, gam, f0)
            small = np.abs(a0) < 1e-7
            a0s = np.where(small, 1.0, a0)
            den = 1.0 - (w["sd"] * (f0 - w["g0"] * gam)
                         + w["st"] * (ma0 - w["mg0"] * gam)) / a0s
            den = np.where(small | (den < 0.2), w["den0"], den)
            a1 = a0 - (a0 - a_k - dc0) / den
        return a1

    def _steer_of_compliance(self, fz, alpha, gam, fy):
        """Compliance steer of the four wheels [rad] at their forces (suspension module), and
        their aligning torques [N·m]."""
        w = self.wheel
        if np.any(w["st"] != 0):
            ma = np.concatenate([self.front.aligning_torque(fz[:2], alpha[:2], gam[:2], fy[:2]),
                                 self.rear.aligning_torque(fz[2:], alpha[2:], gam[2:], fy[2:])])
        else:
            ma = 0.0 * fy
        # compliance_steer with the sign folded into sd, st (one multiply per wheel)
        return compliance_steer(fy, ma, w["sd"], w["st"], 1.0), ma

    def forces(self, x, delta_sw, ay_prev):
        """Wheel forces and their resultants at state ``x`` (n_states, N).

        Returns
        -------
        fy_total, yaw_moment : ndarray (N,)
            Σ lateral force [N] and yaw moment [N·m] on the vehicle.
        alpha : ndarray (4, N) or None
            Kinematic slip angles of fl, fr, rl, rr [rad] (computed only with relaxation).
        fz : ndarray (4, N)
            Wheel loads [N].
        dc : ndarray (4, N) or None
            Compliance steer of the wheels [rad] (None without compliance, or with relaxation).
        """
        w = self.wheel
        fy, td, alpha, fz, dc, _ = self.wheel_forces(x, delta_sw, ay_prev)
        cos_d = 1.0 / np.sqrt(1.0 + td * td)  # cos δ, sin δ from tan δ (|δ| < π/2)
        fy_x = fy * cos_d
        fy_total = fy_x.sum(axis=0)
        yaw = (w["x"] * fy_x + w["y"] * fy_x * td).sum(axis=0)  # x·F cos δ − y·(−F sin δ)
        return fy_total, yaw, alpha, fz, dc

    def wheel_forces(self, x, delta_sw, ay_prev):
        """Per-wheel lateral forces at state ``x`` (n_states, N).

        Returns
        -------
        fy : ndarray (4, N)
            Lateral force of fl, fr, rl, rr in the wheel's axes [N].
        tan_steer : ndarray (4, N)
            Tangent of each wheel's steer angle (input and roll steer) [-].
        alpha : ndarray (4, N) or None
            Kinematic slip angles [rad] (computed only with relaxation).
        fz : ndarray (4, N)
            Wheel loads [N].
        dc : ndarray (4, N) or None
            Compliance steer [rad] (None without compliance, or with relaxation).
        gamma : ndarray (4, N)
            Inclination angles [rad].
        """
        w = self.wheel
        lm = self.lm
        u = lm.speed
        v, r, phi, p = x[0], x[1], x[2], x[3]
        # axle steer: the steering-wheel input on the front axle plus roll steer (eq. 26–29)
        steer = (
            np.stack([delta_sw / lm.steering_ratio + 0.0 * phi, 0.0 * phi]) + w["roll_steer"] * phi
        )
        t_ax = np.tan(steer)
        td = t_ax[w["steer_rows"]]
        # slip angles (eq. 51), α = δ − atan2(v_y, v_x) per wheel: the tyre takes
        # tan α = (tan δ − q)/(1 + q·tan δ), q = v_y/v_x, in closed form
        q = (v + w["x"] * r) / (u - w["y"] * r)
        tan_alpha = (td - q) / (1.0 + q * td)
        alpha = None
        dc = None  # the compliance steer this evaluation found (for the next RK stage)
        # loads: static ± transfer (elastic, damping, geometric + unsprung at the lagged a_y)
        fz = w["fz0"] + w["dfz_phi"] * phi + w["dfz_p"] * p + w["dfz_ay"] * ay_prev
        gam = w["camber"] * phi
        if self.relaxation_length > 0:
            # the lag state is the tyre's slip; its target is the kinematic slip plus the
            # compliance steer of the force it makes now (no algebraic loop)
            alpha = np.arctan(tan_alpha)
            fy = self._tire_forces(fz, np.tan(x[4:8]), gam)
            if self.compliance:
                alpha = alpha + self._steer_of_compliance(fz, x[4:8], gam, fy)[0]
        elif self.compliance:
            # tyre slip a = a_k + dc(F(a)): from the linear-range solution
            # a0 = (a_k + (sD G + sT M_g) gamma)/den0, secant-Newton steps (the slopes of F
            # and M_a from the origin), then the force at the result
            a_k = np.arctan(tan_alpha)
            a0 = (a_k + (w["sd"] * w["g0"] + w["st"] * w["mg0"]) * gam) / w["den0"]
            a1 = self._compliance_slip(fz, a_k, a0, gam, self.COMPLIANCE_STEPS)
            fy = self._tire_forces(fz, np.tan(a1), gam)
            dc = a1 - a_k
        else:
            fy = self._tire_forces(fz, tan_alpha, gam)
        return fy, td, alpha, fz, dc, gam

    def derivatives(self, x, delta_sw, ay_prev):
        """State derivative and lateral acceleration a_y = v' + u·r (the next RK stage's
        lagged a_y)."""
        lm = self.lm
        u = lm.speed
        r, phi, p = x[1], x[2], x[3]
        fy, yaw, alpha, _, _ = self.forces(x, delta_sw, ay_prev)
        ms, hs = lm.sprung_mass, lm.h_s
        c = ms * hs * np.cos(phi)
        sn = np.sin(phi)
        # M·[v', r', p'] = rhs
        r1 = fy - lm.mass * u * r - ms * hs * p * p * sn
        r2 = yaw
        r3 = c * u * r + ms * GRAVITY * hs * sn - lm.roll_stiffness * phi - lm.roll_damping * p
        m11, m13 = lm.mass, -c
        m22, m23 = lm.yaw_inertia, -lm.roll_yaw_product
        m33 = lm.roll_inertia_axis
        # symmetric 3x3 [[m11,0,m13],[0,m22,m23],[m13,m23,m33]] solved in closed form
        det = m11 * (m22 * m33 - m23 * m23) - m13 * m13 * m22
        vd = ((m22 * m33 - m23 * m23) * r1 + m13 * m23 * r2 - m13 * m22 * r3) / det
        rd = (m13 * m23 * r1 + (m11 * m33 - m13 * m13) * r2 - m11 * m23 * r3) / det
        pd = (-m13 * m22 * r1 - m11 * m23 * r2 + m11 * m22 * r3) / det
        out = [vd, rd, p, pd]
        if self.relaxation_length > 0:
            out.append((alpha - x[4:8]) * (np.abs(u) / self.relaxation_length))
            return np.concatenate([np.stack(out[:4]), out[4]]), vd + u * r
        return np.stack(out), vd + u * r


def time_response(vehicle, steer, speed, step_s=0.025, relaxation_length=0.0, workers=None,
                  progress=None, path="auto"):
    """Integrate the nonlinear model for a steering input, batched over designs.

    Fixed-step classical RK4 with internal step ``step_s``, independent of the output samples:
    states at the output times come from cubic Hermite interpolation between steps (with the
    state derivatives at both ends), a_y = v' + u·r from the derivative of that interpolant.
    The a_y used by the geometric load transfer is the one of the previous RK stage.

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle (parameters may be arrays over N designs).
    steer : maneuver
        Object with ``time()`` (output times [s], uniform) and ``__call__(t)`` (steering-wheel
        angle [rad]), e.g. :class:`rollmatch.manoeuvres.inputs.SineSweep`.
    speed : float
        Forward speed u [m/s].
    step_s : float
        Internal RK4 step [s]; 0.025 s from the convergence study in ``docs/nonlinear.md``.
    relaxation_length : float
        Tyre relaxation length [m] (0: none).
    workers : int, optional
        Threads over chunks of designs; default 1 (measured: numpy's per-call overhead holds
        the GIL, two threads on two cores ran slower than one). Scale out with Dask instead.
    progress : callable, optional
        Called with the fraction done (0–1) now and then.
    path : {"auto", "numpy", "numba", "numba-wheels"}, optional
        The compiled integration (:mod:`rollmatch._kernels.nonlinear`: the same equations and
        steps, designs in parallel on all cores) or the numpy reference it is tested against.
        "auto" (default) takes the compiled one when numba is installed and the model is one
        it covers (scalar Magic Formula tyres; aligning-torque steer only through a pneumatic
        trail), else numpy. The compiled one takes four designs' wheels in SIMD lanes where it
        can (no relaxation, both tyres of one formula variant); "numba-wheels": one wheel at a
        time (the benchmarks compare the two).

    Returns
    -------
    SimulationResult
    """
    if path not in ("auto", "numpy", "numba", "numba-wheels"):
        raise InputError("path", path, "must be 'auto', 'numpy', 'numba' or 'numba-wheels'")
    if not (isinstance(step_s, float | int) and 1e-5 <= step_s <= 0.1):
        raise InputError("step_s", step_s, "must be in [1e-5, 0.1] s")
    if not (isinstance(relaxation_length, float | int) and 0 <= relaxation_length <= 5):
        raise InputError("relaxation_length", relaxation_length, "must be in [0, 5] m")
    if relaxation_length > 0 and step_s > 2.0 * relaxation_length / abs(float(speed)):
        raise InputError(
            "step_s", step_s,
            f"too long for the tyre lag sigma/u = {relaxation_length / abs(float(speed)):.4g} s "
            "(explicit RK4 needs step_s <= 2 sigma/u); use a shorter step or a longer "
            "relaxation length",
        )
    nv = NonlinearVehicle.from_vehicle(vehicle, speed, relaxation_length)
    shape = nv.lm.shape
    if len(shape) > 1:
        raise InputError("vehicle", shape, "designs must form a 1-D batch")
    t = steer.time()
    if t.size > 2 and not np.allclose(np.diff(t), t[1] - t[0], rtol=1e-9):
        raise InputError("steer.time()", "non-uniform", "output times must be uniformly spaced")
    n = shape[0] if shape else 1
    kernel = None
    if path != "numpy":
        kernel = _compiled_integration(nv, steer, t, lanes=path != "numba-wheels")
        if kernel is None and path in ("numba", "numba-wheels"):
            raise InputError("path", path, "needs numba, scalar Magic Formula tyres and "
                             "no Mz-based compliance steer")
    if workers is None:
        workers = 1
    if kernel is not None:
        out = kernel(float(step_s), progress)
    elif workers > 1 and n >= 2 * workers:
        from concurrent.futures import ThreadPoolExecutor

        bounds = np.linspace(0, n, workers + 1).astype(int)
        parts = [
            _slice_vehicle(vehicle, i0, i1) for i0, i1 in zip(bounds[:-1], bounds[1:], strict=True)
        ]
        with ThreadPoolExecutor(workers) as ex:
            futs = [
                ex.submit(time_response, pv, steer, speed, step_s, relaxation_length, 1,
                          progress if k == 0 else None)
                for k, pv in enumerate(parts)
            ]
            res = [f.result() for f in futs]
        cat = {
            k: np.concatenate([getattr(r, k) for r in res], axis=0)
            for k in ("lateral_velocity", "yaw_rate", "roll", "roll_rate",
                      "lateral_acceleration", "sideslip")
        }
        return SimulationResult(time=t, steer=res[0].steer, **cat)
    else:  # (T, 5, N...) → (5, N..., T)
        out = np.moveaxis(_integrate(nv, steer, t, float(step_s), progress), 0, -1)
    u = nv.lm.speed
    if not np.all(np.isfinite(out)):
        bad = ~np.all(np.isfinite(out), axis=(0, -1))
        raise InputError("simulation", f"{int(np.sum(bad))} design(s)", "diverged (non-finite)")
    v, r, phi, p, ay = out
    return SimulationResult(
        time=t, steer=steer(t), lateral_velocity=v, yaw_rate=r, roll=phi, roll_rate=p,
        lateral_acceleration=ay, sideslip=v / u,
    )


def _slice_vehicle(vehicle, i0, i1):
    """The designs i0:i1 of a batched vehicle (array parameters sliced, scalars kept)."""
    return _slice_vehicle_index(vehicle, slice(i0, i1), None)


def _slice_vehicle_index(vehicle, index, n):
    """The batch elements ``index`` of a vehicle whose array parameters have length ``n``
    (any length if None; scalars kept)."""
    import dataclasses

    from rollmatch.inputs.vehicle import Axle

    def cut(obj):
        changes = {}
        for f in dataclasses.fields(obj):
            val = getattr(obj, f.name)
            if isinstance(val, Axle):
                changes[f.name] = cut(val)
            elif isinstance(val, np.ndarray) and val.ndim == 1 and n in (None, val.shape[0]):
                changes[f.name] = val[index]
        return dataclasses.replace(obj, **changes)

    return cut(vehicle)


def _compiled_integration(nv, steer, t, lanes=True):
    """``run(h, progress) -> (5, N..., T)`` through the compiled kernel, or None where numba
    is missing or the model is one it does not cover (then the numpy path runs)."""
    from rollmatch.physics.tires.base import kernel_family

    if np.ndim(nv.lm.speed):
        return None
    tires = (nv.tire_front, nv.tire_rear)
    if not all(kernel_family(tr) == "magic-formula" for tr in tires):
        return None
    w = nv.wheel
    for rows, ax, tr in ((slice(0, 2), nv.front, tires[0]), (slice(2, 4), nv.rear, tires[1])):
        if np.any(w["st"][rows] != 0) and ax.pneumatic_trail is None and tr.mz_given:
            return None  # aligning torque from the tyre file's Mz: numpy only
    lm = nv.lm
    shape = lm.shape
    n = int(np.prod(shape)) if shape else 1
    probe = np.shape(steer(t[:2]))
    if probe not in ((2,), (n, 2)):
        return None  # neither one steer for all designs nor one per design
    funcs = compiled("nonlinear", "integrate", "integrate_lanes", "pack_inputs")
    if funcs is None:
        return None
    integrate, integrate_lanes, pack_inputs = funcs
    from rollmatch.physics.tires import _EPS_K

    W, B, P, v61, PW, var, var_rear = pack_inputs(nv, tires, _EPS_K)
    u = float(lm.speed)
    relax = nv.relaxation_length
    ns = 8 if relax > 0 else 4
    # the four wheels in SIMD lanes: without relaxation, both tyres of one formula variant
    lanes = lanes and ns == 4 and var == var_rear

    def run(h, progress):
        # the numpy path's step times and sample placement, exactly
        T = t.size
        n_steps = int(np.ceil((t[-1] - t[0]) / h - 1e-9))
        half = np.empty(2 * n_steps + 1)
        step_of = np.full(T, -1, dtype=np.int64)
        theta = np.zeros(T)
        tk, j = t[0], 1
        half[0] = tk
        for k in range(n_steps):
            half[2 * k + 1], half[2 * k + 2] = tk + 0.5 * h, tk + h
            j1 = j
            while j1 < T and t[j1] <= tk + h + 1e-12:
                j1 += 1
            step_of[j:j1] = k
            theta[j:j1] = (t[j:j1] - tk) / h
            j = j1
            tk = tk + h
        delta = np.ascontiguousarray(np.asarray(steer(half), dtype=float).reshape(-1, half.size))
        out = np.empty((5, n, T))
        chunk = n if progress is None else max(64, -(-n // 20))
        for i0 in range(0, n, chunk):
            i1 = min(n, i0 + chunk)
            d = delta if delta.shape[0] == 1 else delta[i0:i1]
            if lanes:
                integrate_lanes(W[i0:i1], B[i0:i1], PW, var, u, GRAVITY, bool(nv.compliance), h,
                                d, step_of, theta, out[:, i0:i1])
            else:
                integrate(W[i0:i1], B[i0:i1], P, v61, u, GRAVITY, bool(nv.compliance),
                          abs(u) / relax if relax > 0 else 0.0, ns, h, d, step_of, theta,
                          out[:, i0:i1])
            if progress is not None:
                progress(i1 / n)
        return out.reshape((5,) + shape + (T,))

    run.lanes = lanes
    return run


def _integrate(nv, steer, t, h, progress):
    """RK4 with Hermite dense output: returns (T, 5, N...) of v, r, φ, p, a_y."""
    shape = nv.lm.shape
    u = nv.lm.speed
    n_states = 8 if nv.relaxation_length > 0 else 4
    x = np.zeros((n_states,) + shape)
    ay = np.zeros(shape)
    T = t.size
    out = np.zeros((T, 5) + shape)
    n_steps = int(np.ceil((t[-1] - t[0]) / h - 1e-9))
    tk = t[0]
    f0, ay = nv.derivatives(x, steer(tk), ay)
    j = 1  # next output sample to fill (sample 0 is the rest state)
    out[0, 4] = ay
    every = max(n_steps // 50, 1)
    for k in range(n_steps):
        dm, d1 = steer(tk + 0.5 * h), steer(tk + h)
        k1 = f0
        k2, ay2 = nv.derivatives(x + 0.5 * h * k1, dm, ay)
        k3, ay3 = nv.derivatives(x + 0.5 * h * k2, dm, ay2)
        k4, ay4 = nv.derivatives(x + h * k3, d1, ay3)
        x1 = x + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        f1, ay = nv.derivatives(x1, d1, ay4)
        # dense output at the samples in (tk, tk + h]
        j1 = j
        while j1 < T and t[j1] <= tk + h + 1e-12:
            j1 += 1
        if j1 > j:
            th = ((t[j:j1] - tk) / h).reshape((-1,) + (1,) * (x.ndim))
            h00 = 2 * th**3 - 3 * th**2 + 1
            h10 = th**3 - 2 * th**2 + th
            h01 = -2 * th**3 + 3 * th**2
            h11 = th**3 - th**2
            xs = h00 * x[:4] + h10 * h * f0[:4] + h01 * x1[:4] + h11 * h * f1[:4]
            dvs = ((6 * th**2 - 6 * th) * (x[0] - x1[0]) / h + (3 * th**2 - 4 * th + 1) * f0[0]
                   + (3 * th**2 - 2 * th) * f1[0])[:, 0]
            out[j:j1, :4] = xs
            out[j:j1, 4] = dvs + u * xs[:, 1]
            j = j1
        x, f0, tk = x1, f1, tk + h
        if progress is not None and k % every == 0:
            progress(k / n_steps)
    if progress is not None:
        progress(1.0)
    return out


def with_speed(nv, speed):
    """``nv`` at another forward speed (an array over its designs allowed) [m/s]: only the
    speed enters the equations, the per-wheel coefficients are kept."""
    import dataclasses

    out = dataclasses.replace(nv, lm=dataclasses.replace(nv.lm, speed=speed))
    out.__dict__["wheel"] = nv.wheel  # the cached per-wheel coefficients do not depend on u
    # nor the compiled solver's packed inputs: one cache shared by all speeds
    out.__dict__["_shared"] = nv.__dict__.setdefault("_shared", {})
    return out


@dataclass(frozen=True)
class SteadyTurn:
    """Steady turns of the nonlinear model, arrays (N,) over designs (SI units).

    Attributes
    ----------
    lateral_velocity, yaw_rate, roll, steer_sw : ndarray
        v [m/s], r [rad/s], φ [rad], steering-wheel angle [rad].
    speed : ndarray
        Forward speed u [m/s].
    converged : ndarray of bool
        Newton converged to a turn on the branch of small lateral accelerations (the sign of
        the Jacobian's determinant is that of straight running: not past the limit).
    """

    lateral_velocity: np.ndarray
    yaw_rate: np.ndarray
    roll: np.ndarray
    steer_sw: np.ndarray
    speed: np.ndarray
    converged: np.ndarray

    @property
    def lateral_acceleration(self):
        """a_y = u·r [m/s²]."""
        return self.speed * self.yaw_rate

    @property
    def unknowns(self):
        """(v, φ, δ_sw) stacked (3, N): a start for the next solve."""
        return np.stack([self.lateral_velocity, self.roll, self.steer_sw])


#: Newton: iterations, step tolerance on (v [m/s], φ [rad], δ_sw [rad]), finite-difference steps
STEADY_MAX_ITER = 12
STEADY_TOL = 1e-11
_FD_STEP = np.array([1e-6, 1e-7, 1e-6])
#: the largest Newton step in roll and steer [rad]: longer ones are shortened to it
_DAMP = np.array([0.1, 0.3])
#: the same for the turns at a given steer: roll [rad] and lateral acceleration [m/s²]
_DAMP_AT_STEER = np.array([0.1, 2.0])


def steady_turns(nv, yaw_rate, start=None, reference_sign=None, active=None, path="numpy",
                 jacobian=None, reuse_jacobian=False, tol=None):
    """Steady turns at given yaw rates: solve v' = r' = p' = 0 (p = 0, a_y = u·r) for
    (v, φ, δ_sw) by Newton's method, batched over designs.

    Parameters
    ----------
    nv : NonlinearVehicle
        The model (its speed may be an array over designs, :func:`with_speed`).
    yaw_rate : ndarray (N,)
        Yaw rate r [rad/s] of each design's turn (a_y = u·r).
    start : ndarray (3, N), optional
        Starting (v [m/s], φ [rad], δ_sw [rad]); default: the kinematic steer of the turn.
    reference_sign : ndarray (N,), optional
        Sign of the Jacobian's determinant on the branch of small turns (from a solve at a
        small yaw rate); a solution of the other sign is past the limit (not converged).
    active : ndarray (N,) of bool, optional
        The designs to solve; the others keep their start and are not converged.
    path : {"auto", "numpy", "numba", "numba-scalar"}
        The compiled solver (:mod:`rollmatch._kernels.nonlinear`, the same iteration: four
        designs' wheels in SIMD lanes where both tyres are of one formula variant,
        ``"numba-scalar"`` one design at a time) or this numpy one.
    jacobian : ndarray (N, 3, 3), optional
        Receives each active design's last Jacobian (Broyden's, at its solution).
    reuse_jacobian : bool
        Start from ``jacobian``'s contents (a nearby solve's) instead of forward differences:
        three evaluations fewer per design, for a start close to the solution.
    tol : float, optional
        The Newton step's relative size at which a solve has converged [-]; default
        :data:`STEADY_TOL`.

    Returns
    -------
    SteadyTurn, ndarray
        The turns and the sign of the Jacobian's determinant at each.
    """
    if path not in ("auto", "numpy", "numba", "numba-scalar"):
        raise InputError("path", path, "must be 'auto', 'numpy', 'numba' or 'numba-scalar'")
    lm = nv.lm
    u = np.broadcast_to(np.asarray(lm.speed, dtype=float), np.shape(yaw_rate))
    r = np.asarray(yaw_rate, dtype=float)
    n = r.shape
    if start is None:
        z = np.stack([np.zeros(n), np.zeros(n),
                      np.broadcast_to(lm.steering_ratio * (lm.a + lm.b) * r / u, n)])
    else:
        z = np.array(start, dtype=float, copy=True)
    ok, sign = _solve_turns(nv, 0, u, r, None, 0.0, z, active, path, jacobian,
                            reuse_jacobian, tol)
    if reference_sign is not None:
        ok &= sign == reference_sign
    turn = SteadyTurn(lateral_velocity=z[0], yaw_rate=r, roll=z[1], steer_sw=z[2], speed=u,
                      converged=ok)
    return turn, sign


def steady_turns_at_steer(nv, steer_sw, start, radius=None, active=None, path="numpy",
                          jacobian=None, reuse_jacobian=False, tol=None):
    """Steady turns at given steering-wheel angles: solve v' = r' = p' = 0 (p = 0) for
    (v, φ, a_y) by the Newton iteration of :func:`steady_turns`, on a circle of constant
    radius (u = √(a_y R), r = u/R) or at ``nv``'s constant speed (r = a_y/u).

    Near the maximum lateral acceleration, where the turn at a given a_y is a fold of
    the equations in (v, φ, δ_sw) (its Jacobian singular), the turn at a given steer is
    regular: the maximum is a smooth maximum of a_y(δ_sw).

    Parameters
    ----------
    nv : NonlinearVehicle
        The model (its speed is the constant speed of ``radius=None``).
    steer_sw : ndarray (N,)
        Steering-wheel angle of each design's turn [rad].
    start : ndarray (3, N)
        Starting (v [m/s], φ [rad], a_y [m/s²]).
    radius : float, optional
        Turn radius [m]; None: constant speed.
    active, path, jacobian, reuse_jacobian, tol
        As :func:`steady_turns`.

    Returns
    -------
    SteadyTurn
        The turns (``converged``: the Newton step fell below ``tol``).
    """
    if path not in ("auto", "numpy", "numba", "numba-scalar"):
        raise InputError("path", path, "must be 'auto', 'numpy', 'numba' or 'numba-scalar'")
    steer = np.asarray(steer_sw, dtype=float)
    n = steer.shape
    z = np.array(start, dtype=float, copy=True)
    u0 = np.broadcast_to(np.asarray(nv.lm.speed, dtype=float), n)
    R = 0.0 if radius is None else float(radius)
    ok, _ = _solve_turns(nv, 1, u0, np.zeros(n), steer, R, z, active, path, jacobian,
                         reuse_jacobian, tol)
    u, r = _speed_of(z[2], R, u0)
    return SteadyTurn(lateral_velocity=z[0], yaw_rate=r, roll=z[1], steer_sw=steer, speed=u,
                      converged=ok)


def _speed_of(ay, radius, u):
    """Speed [m/s] and yaw rate [rad/s] of turns at lateral acceleration ``ay`` on a circle
    of ``radius`` (0: at the speed ``u``)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        if radius > 0:
            uu = np.sqrt(np.maximum(ay, 0.0) * radius)
            return uu, uu / radius
        return u, ay / u


def _solve_turns(nv, mode, u, r, steer, radius, z, active, path, jacobian, reuse, tol):
    """The Newton iteration of the steady turns (mode 0: unknowns (v, φ, δ_sw) at yaw rate
    ``r`` and speed ``u``; mode 1: (v, φ, a_y) at ``steer``), compiled or numpy; ``z`` in
    place: (converged, sign of the Jacobian's determinant)."""
    n = z.shape[1:]

    def residual(z):
        if mode == 0:
            uu, rr, dsw, nvu = u, r, z[2], nv
        else:
            uu, rr = _speed_of(z[2], radius, u)
            dsw, nvu = steer, with_speed(nv, uu)
        x = np.stack([z[0], rr, z[1], np.zeros(n)])
        d, _ = nvu.derivatives(x, dsw, uu * rr)
        return np.stack([d[0], d[1], d[3]])

    active = np.ones(n, bool) if active is None else np.broadcast_to(active, n)
    tol = STEADY_TOL if tol is None else float(tol)
    if reuse and jacobian is None:
        raise InputError("reuse_jacobian", True, "needs the jacobian to start from")
    jac = np.zeros(n + (3, 3)) if jacobian is None else jacobian
    kernel = None if path == "numpy" else _compiled_turns(nv, n, path,
                                                          lanes_off=path == "numba-scalar")
    if kernel is not None:
        st = np.zeros(n) if steer is None else steer
        return kernel(r, u, z, active, jac, reuse, tol, mode, st, radius)
    return _newton_turns(residual, z, active, jac, reuse, tol,
                         _DAMP if mode == 0 else _DAMP_AT_STEER, early_fail=mode == 0)


def _newton_turns(residual, z, active, jac_out, reuse=False, tol=STEADY_TOL, damp=_DAMP,
                  early_fail=True):
    """Newton's method with Broyden's updates on ``residual`` from ``z`` (3, N), in place,
    for the ``active`` designs: (converged, sign of the Jacobian's determinant); ``jac_out``
    (N, 3, 3) receives the last Jacobians (with ``reuse``, its contents are the start).

    The Jacobian is taken by forward differences at the start (or reused), then updated by
    Broyden's
    rank-one formula after each step; a step longer than :data:`_DAMP` is shortened; a solve
    stops as failed when its step is not finite or, from the third step on, does not shrink
    to 0.9 of the one before (no turn there: past the limit)."""
    n = active.shape
    done = ~active
    ok = np.zeros(n, bool)
    with np.errstate(all="ignore"):
        f = residual(z)
        jac = np.empty(n + (3, 3))
        for j in range(3):
            if reuse:
                jac[..., :, j] = jac_out[..., :, j]
                continue
            zj = z.copy()
            zj[j] += _FD_STEP[j]
            jac[..., :, j] = np.moveaxis((residual(zj) - f) / _FD_STEP[j], 0, -1)
        prev = np.full(n, np.inf)
        det = np.where(active, np.linalg.det(jac), 0.0)
        for it in range(STEADY_MAX_ITER):
            good = np.isfinite(det) & (det != 0) & np.all(np.isfinite(f), axis=0)
            done |= ~good
            jn = np.where(good[..., None, None], jac, np.eye(3))
            dz = -np.linalg.solve(jn, np.moveaxis(f, 0, -1)[..., None])[..., 0]
            dz = np.moveaxis(dz, -1, 0)
            # a step of more than ``damp`` in roll or steer is shortened (far from the solution)
            big = np.maximum(np.abs(dz[1]) / damp[0], np.abs(dz[2]) / damp[1])
            dz = np.where(done, 0.0, dz / np.maximum(1.0, big))
            z += dz
            size = np.max(np.abs(dz) / (1.0 + np.abs(z)), axis=0)
            small = size <= tol
            ok |= small & ~done & np.all(np.isfinite(z), axis=0)
            done |= small | ~np.isfinite(size) | (early_fail & (it >= 2) & (size > 0.9 * prev))
            prev = size
            if done.all():
                break
            f_new = residual(z)
            # Broyden: J += (Δf − J·Δz) Δzᵀ / (Δzᵀ Δz)
            dzt = np.moveaxis(dz, 0, -1)
            corr = np.moveaxis(f_new - f, 0, -1) - np.einsum("...ij,...j->...i", jac, dzt)
            nrm = np.sum(dzt * dzt, axis=-1)
            upd = corr[..., :, None] * dzt[..., None, :] / np.where(nrm > 0, nrm, 1.0)[..., None, None]
            jac = np.where(done[..., None, None], jac, jac + upd)
            f = np.where(done, f, f_new)
            det = np.where(done, det, np.linalg.det(jac))
    jac_out[active] = jac[active]
    return ok, np.sign(det)


def _pack_turns(nv):
    """The compiled steady-turn kernels and their packed inputs, or None where numba is
    missing or the model is one they do not cover."""
    from rollmatch.physics.tires import _EPS_K
    from rollmatch.physics.tires.base import kernel_family

    tires = (nv.tire_front, nv.tire_rear)
    w = nv.wheel
    fits = all(kernel_family(tr) == "magic-formula" for tr in tires) and not any(
        np.any(w["st"][rows] != 0) and ax.pneumatic_trail is None and tr.mz_given
        for rows, ax, tr in ((slice(0, 2), nv.front, tires[0]), (slice(2, 4), nv.rear, tires[1])))
    funcs = (compiled("nonlinear", "steady_turns", "steady_turns_lanes", "turn_slips",
                      "pack_inputs") if fits else None)
    if funcs is None:
        return None
    scalar, lanes, slips, pack_inputs = funcs
    return (scalar, lanes, slips), pack_inputs(nv, tires, _EPS_K)


def _compiled_turns(nv, n, path, lanes_off=False):
    """``run(r, u, z, active, jac, reuse, tol, mode, steer, radius) -> (ok, sign)`` through
    the compiled Newton solver (``z``, ``jac`` in place), or None where numba is missing, the batch is below the policy's threshold (``path="auto"``) or the model is
    one it does not cover (then the numpy path runs)."""
    from rollmatch._kernels.policy import NUMBA_MIN

    size = int(np.prod(n)) if n else 1
    if path == "auto" and size < NUMBA_MIN["nonlinear.steady_turns"]:
        return None
    shared = nv.__dict__.setdefault("_shared", {})
    if "packed" not in shared:  # (the checks and packing once per vehicle, not per solve)
        shared["packed"] = _pack_turns(nv)
    packed = shared["packed"]
    if packed is None:
        if path in ("numba", "numba-scalar"):
            raise InputError("path", path, "needs numba, Magic Formula tyres and no Mz-based "
                             "compliance steer")
        return None
    (scalar, lanes, _), (W, B, P, v61, PW, var, var_rear) = packed
    # four designs' wheels in SIMD lanes where both tyres are of one formula variant
    use_lanes = var == var_rear and not lanes_off

    def run(r, u, z, active, jac, reuse, tol, mode, steer, radius):
        zz = np.ascontiguousarray(np.moveaxis(z, 0, -1).reshape(size, 3))
        jj = np.ascontiguousarray(jac.reshape(size, 3, 3))
        ok = np.zeros(size, bool)
        sign = np.zeros(size)
        args = (GRAVITY, bool(nv.compliance),
                np.ascontiguousarray(np.broadcast_to(u, n).reshape(size)),
                np.ascontiguousarray(np.broadcast_to(r, n).reshape(size)), zz,
                np.ascontiguousarray(active.reshape(size)),
                STEADY_MAX_ITER, tol, _FD_STEP, _DAMP if mode == 0 else _DAMP_AT_STEER, ok,
                sign, jj, bool(reuse), int(mode),
                np.ascontiguousarray(np.broadcast_to(steer, n).reshape(size)), float(radius))
        if use_lanes:
            lanes(W, B, PW, var, *args)
        else:
            scalar(W, B, P, v61, *args)
        z[...] = np.moveaxis(zz.reshape(n + (3,)), -1, 0)
        jac[...] = jj.reshape(n + (3, 3))
        return ok.reshape(n), sign.reshape(n)

    return run


def turn_slip_angles(nv, turn, path="numpy"):
    """The tyre slip angles (4, ...) [rad] of fl, fr, rl, rr (with their compliance steer)
    of steady turns (p = 0, a_y = u·r), compiled (the wheels of blocks of turns in SIMD
    lanes, where :func:`steady_turns`' lanes kernel runs) or numpy.

    Parameters
    ----------
    nv : NonlinearVehicle
        The model of N designs (its speed is replaced by the turns').
    turn : SteadyTurn
        The turns, arrays (N,) or (K, N) (K turns of each design).
    path : {"auto", "numpy", "numba", "numba-scalar"}
        As :func:`steady_turns` (``"numba-scalar"`` runs the numpy evaluation).
    """
    shape = np.shape(turn.speed)
    n = shape[-1:] if shape else ()
    size = int(np.prod(shape)) if shape else 1
    if path in ("auto", "numba"):
        from rollmatch._kernels.policy import NUMBA_MIN

        shared = nv.__dict__.setdefault("_shared", {})
        if "packed" not in shared:
            shared["packed"] = _pack_turns(nv)
        packed = shared["packed"]
        big = path == "numba" or size >= NUMBA_MIN["nonlinear.steady_turns"]
        if packed is not None and big and packed[1][5] == packed[1][6]:
            (_, _, slips), (W, B, _, _, PW, var, _) = packed
            k = int(np.prod(shape[:-1])) if len(shape) > 1 else 1
            m = n[0] if n else 1
            out = np.zeros((k, m, 4))
            z = np.stack([turn.lateral_velocity, turn.roll, turn.steer_sw], axis=-1)
            slips(W, B, PW, var, GRAVITY, bool(nv.compliance),
                  np.ascontiguousarray(np.broadcast_to(turn.speed, shape).reshape(k, m)),
                  np.ascontiguousarray(np.broadcast_to(turn.yaw_rate, shape).reshape(k, m)),
                  np.ascontiguousarray(z.reshape(k, m, 3)), out)
            return np.moveaxis(out.reshape(shape + (4,)), -1, 0)
    out = []
    rows = [turn] if len(shape) <= 1 else [
        SteadyTurn(**{k: getattr(turn, k)[j] for k in SteadyTurn.__dataclass_fields__})
        for j in range(shape[0])]
    for t in rows:
        out.append(turn_wheels(nv, t)[1])
    return out[0] if len(shape) <= 1 else np.stack(out, axis=1)


def turn_wheels(nv, turn):
    """Per-wheel lateral forces [N], tyre slip angles (with their compliance steer) [rad],
    loads [N] and inclinations [rad] of steady turns (arrays (N,)), each (4, N), numpy.

    Parameters
    ----------
    nv : NonlinearVehicle
        The model (its speed is replaced by the turns').
    turn : SteadyTurn
        The turns.
    """
    nvu = with_speed(nv, turn.speed)
    x = np.stack([turn.lateral_velocity, turn.yaw_rate, turn.roll,
                  np.zeros(np.shape(turn.speed))])
    fy, td, _, fz, dc, gam = nvu.wheel_forces(x, turn.steer_sw, turn.speed * turn.yaw_rate)
    w = nv.wheel
    q = (x[0] + w["x"] * x[1]) / (turn.speed - w["y"] * x[1])
    alpha = np.arctan((td - q) / (1.0 + q * td))
    return fy, (alpha if dc is None else alpha + dc), fz, gam


def steady_state(vehicle, steer_sw, speed):
    """Steady-state (v, r, φ) of the nonlinear model at a constant steering-wheel angle.

    Solves derivatives = 0 (with a_y = u·r consistent) by :func:`scipy.optimize.root` for one
    design.

    Parameters
    ----------
    vehicle : Vehicle
        A single design.
    steer_sw : float
        Steering-wheel angle [rad].
    speed : float
        Forward speed [m/s].

    Returns
    -------
    dict
        ``lateral_velocity`` [m/s], ``yaw_rate`` [rad/s], ``roll`` [rad], ``lateral_acceleration``
        [m/s²].
    """
    from scipy.optimize import root

    nv = NonlinearVehicle.from_vehicle(vehicle, speed)
    u = float(nv.lm.speed)

    def f(z):
        v, r, phi = z
        x = np.array([v, r, phi, 0.0])
        d, _ = nv.derivatives(x, steer_sw, u * r)
        return [d[0], d[1], d[3]]

    lin = linear_model(vehicle, speed)
    from rollmatch.models.linear import transfer_functions

    ss = transfer_functions(lin).steady_state()
    z0 = [float(ss["sideslip"]) * u * steer_sw, float(ss["yaw_rate"]) * steer_sw,
          float(ss["roll"]) * steer_sw]
    sol = root(f, z0, tol=1e-12)
    if not sol.success:
        raise InputError("steer_sw", steer_sw, f"no steady state found ({sol.message})")
    v, r, phi = sol.x
    return {"lateral_velocity": v, "yaw_rate": r, "roll": phi, "lateral_acceleration": u * r}


def wheel_slip_angles(vehicle, sim, speed):
    """Slip angles of the four wheels (fl, fr, rl, rr) along a simulated record [rad].

    Parameters
    ----------
    vehicle : Vehicle
        The simulated vehicle (designs as in the simulation).
    sim : SimulationResult
        Its time series.
    speed : float
        Forward speed u [m/s].

    Returns
    -------
    ndarray, shape (4, N, T) or (4, T)
        α = δ − atan2(v + x·r, u − y·r) per wheel (eq. 51), as in the model.
    """
    nv = NonlinearVehicle.from_vehicle(vehicle, speed)
    w, lm = nv.wheel, nv.lm
    v, r, phi = sim.lateral_velocity, sim.yaw_rate, sim.roll
    extra = (None,) * np.ndim(v)
    x, y, rs = w["x"][(..., *extra)], w["y"][(..., *extra)], w["roll_steer"][(..., *extra)]
    i_s = np.asarray(lm.steering_ratio, dtype=float)
    if i_s.ndim:  # a batch of designs: one ratio per row of the (N, T) record
        i_s = i_s[:, None]
    steer = np.stack([sim.steer / i_s + 0.0 * phi, 0.0 * phi]) + rs * phi
    td = np.tan(steer)[w["steer_rows"]]
    q = (v + x * r) / (float(lm.speed) - y * r)
    return np.arctan((td - q) / (1.0 + q * td))


def time_outside_slip_range(vehicle, sim, speed):
    """Time [s] during which any wheel's slip angle lies outside the tyre model's slip range
    (a ``.tir`` file's ``ALPMIN``–``ALPMAX``) per design, or None where it has none.

    Parameters
    ----------
    vehicle : Vehicle
        The simulated vehicle.
    sim : SimulationResult
        Its time series.
    speed : float
        Forward speed u [m/s].
    """
    from rollmatch.physics.tires.base import model_of

    tire = vehicle.tire
    rng = None if tire is None else model_of(tire).slip_range
    lo, hi = (None, None) if rng is None else rng(tire)
    if lo is None and hi is None:
        return None
    lo = -np.inf if lo is None else lo
    hi = np.inf if hi is None else hi
    alpha = wheel_slip_angles(vehicle, sim, speed)
    out = np.any((alpha < lo) | (alpha > hi), axis=0)
    dt = float(sim.time[1] - sim.time[0])
    return out.sum(axis=-1) * dt
