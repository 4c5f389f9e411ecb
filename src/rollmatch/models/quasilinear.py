"""Quasi-linear fidelity: the linear 3-DOF model with each axle's cornering stiffness replaced
by its describing function at the manoeuvre's amplitude, at every frequency its own operating
point (paper §5, eq. 14–24; docs/quasi-linear.md).

Definition (``quasi-linear`` in ``docs/interfaces.md``): for a sinusoidal steering-wheel input of amplitude
A at frequency f, the slip angle, the inclination and the load transfer of each axle are
sinusoids with their own phases, taken from the linear response at f with the current
stiffnesses; the axle's lateral force over one cycle, through the Magic Formula of both wheels
(outer F_z0 + ΔF_z(θ), inner F_z0 − ΔF_z(θ); :func:`rollmatch.physics.tires.axle_force_harmonic`), has
a first harmonic whose part beyond the static camber stiffness's, over the slip's, is the
axle's (complex) stiffness C. The load transfer is the elastic K_axle·φ, the dampers' C·jω·φ
and the geometric and unsprung parts ∝ a_y (:func:`rollmatch.physics.suspension.axle_load_transfer`);
the slip is the tyre's own, through the compliance steer (§6.2). The stiffnesses are the fixed
point of that map. Load sensitivity (K_yα(F_z) concave) and saturation lower the in-phase part;
a load transfer or camber lagging the slip gives a quadrature part (a force that lags), and the
front/rear split of roll stiffness moves load transfer between the axles, which in the pure
linear model changes nothing (only the total roll stiffness enters there).

:func:`quasi_linear_analysis` gives what the metrics need: the response at the metric
frequency, f4 as the maximum of the per-frequency gain (Newton on central differences,
:func:`_yaw_peak`) and the steady state (f → 0). :func:`quasi_linear_response` gives the FRF.
As A → 0 the model tends to the linear one; with linear tyres it is the linear one.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from rollmatch._kernels.constants import (  # shared with the compiled twin
    H_PEAK,
    PEAK_TOL,
    PEAK_TOL_FIRST,
    STOP_FACTOR,
    STOP_RATE,
)
from rollmatch._kernels.loader import compiled
from rollmatch._kernels.policy import NUMBA_MIN
from rollmatch.core.conditions import FREQUENCY_HZ
from rollmatch.core.errors import InputError
from rollmatch.core.polynomials import polyval
from rollmatch.models.linear import LinearModel, linear_model
from rollmatch.physics.suspension import GRAVITY, axle_parameters
from rollmatch.physics.tires import axle_force_harmonic
from rollmatch.physics.tires.base import kernel_family, model_of

__all__ = [
    "OperatingPoint",
    "QuasiLinearAnalysis",
    "in_phase_model",
    "quasi_linear_analysis",
    "quasi_linear_response",
    "single_frequency_response",
]


def _det3(m):
    return (
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    )




def _response_kernel(model, shape):
    """The compiled response for a large batch without tyre lag states, else None."""
    if float(np.asarray(model.relaxation_time)) or int(np.prod(shape)) < NUMBA_MIN["linear.response"]:
        return None
    return compiled("linear", "response")


def single_frequency_response(model: LinearModel, frequency_hz):
    """Complex (V, R, Φ) per rad of steering-wheel angle at one frequency, batched.

    Parameters
    ----------
    model : LinearModel
        The lumped model.
    frequency_hz : float
        Frequency [Hz].

    Returns
    -------
    tuple of ndarray
        Lateral velocity [m/s per rad], yaw rate [1/s], roll angle [-].
    """
    shape = np.broadcast_shapes(model.shape, np.shape(frequency_hz))
    kernel = _response_kernel(model, shape)
    if kernel is not None:
        from rollmatch._kernels.linear import FIELDS

        n = int(np.prod(shape))
        flat = lambda x, dt=float: np.ascontiguousarray(  # noqa: E731
            np.broadcast_to(np.asarray(x, dtype=dt), shape)).reshape(n)
        real = np.stack([flat(getattr(model, k)) for k in FIELDS])
        out = kernel(real, *(flat(getattr(model, k), complex) for k in ("cf", "cr", "gf", "gr")),
                     flat(frequency_hz), GRAVITY)
        return tuple(x.reshape(shape) for x in out)
    s = np.asarray(2j * np.pi * frequency_hz)
    A, B = model.matrix()
    Ae = [[polyval(e, s[..., None])[..., 0] for e in row] for row in A]
    Be = [polyval(e, s[..., None])[..., 0] / model.steering_ratio for e in B]
    d = _det3(Ae)
    out = []
    for col in range(3):
        Ai = [[Be[i] if j == col else Ae[i][j] for j in range(3)] for i in range(3)]
        out.append(_det3(Ai) / d)
    return tuple(out)


@dataclass(frozen=True)
class OperatingPoint:
    """What the quasi-linear fixed point converged to (arrays over designs).

    Attributes
    ----------
    front_cornering_stiffness, rear_cornering_stiffness : ndarray
        Effective axle cornering stiffness C_F, C_R [N/rad] (through the compliance steer).
    front_slip_amplitude, rear_slip_amplitude : ndarray
        Slip-angle amplitudes [rad].
    front_load_transfer, rear_load_transfer : ndarray
        Per-wheel load-transfer amplitudes [N].
    lateral_acceleration : ndarray
        Lateral-acceleration amplitude [m/s²].
    iterations : int
        Fixed-point iterations used.
    converged : ndarray of bool
        Per design.
    """

    front_cornering_stiffness: np.ndarray
    rear_cornering_stiffness: np.ndarray
    front_slip_amplitude: np.ndarray
    rear_slip_amplitude: np.ndarray
    front_load_transfer: np.ndarray
    rear_load_transfer: np.ndarray
    lateral_acceleration: np.ndarray
    iterations: int
    converged: np.ndarray


def _with_tires(lm, front, rear, cf, cr):
    """The linear model with axle tyre stiffnesses ``cf``, ``cr`` [N/rad] (two tyres) seen
    through the compliance steer."""
    cfe, gfe = front.with_compliance(0.5 * cf, front.camber_stiffness)
    cre, gre = rear.with_compliance(0.5 * cr, rear.camber_stiffness)
    return dataclasses.replace(lm, cf=2.0 * cfe, cr=2.0 * cre, gf=2.0 * gfe, gr=2.0 * gre)


#: midpoint nodes of the describing-function integral on the half cycle
#: (:func:`rollmatch.physics.tires.axle_force_harmonic`): 2e-7 relative at the manoeuvre's slip and
#: load-transfer amplitudes without camber (8 nodes: 3e-10), 2-3e-6 with roll camber (the
#: |sin γ| term of K_yα, PKY3, has a kink where γ changes sign; more nodes gain little)
DF_NODES = 6


#: most Newton steps of the yaw-peak search before a design's f4 is NaN (:func:`_yaw_peak`)
PEAK_MAX_STEPS = 20


class _Problem:
    """What the describing-function map needs, computed once per batch of designs."""

    def __init__(self, vehicle, speed, amplitude_sw, relaxation_length=0.0):
        self.relaxation_time = float(relaxation_length) / float(np.abs(speed))  # σ/u [s]
        self.front, self.rear = axle_parameters(vehicle)
        self.lm = linear_model(vehicle, speed, axles=(self.front, self.rear))
        self.a = vehicle.cg_to_front_axle
        self.b = vehicle.wheelbase - self.a
        self.amp = np.asarray(amplitude_sw, dtype=float)
        self.shape = self.lm.shape
        self.c0 = (np.broadcast_to(2.0 * self.front.cornering_stiffness, self.shape).astype(float),
                   np.broadcast_to(2.0 * self.rear.cornering_stiffness, self.shape).astype(float))

    def evaluate(self, frequency_hz, cf, cr):
        """One pass of the map (C_F, C_R) → describing-function stiffnesses at ``frequency_hz``.

        Returns the new stiffnesses and the phasors of the response with the given ones.
        """
        front, rear, lm = self.front, self.rear, self.lm
        s = 2j * np.pi * np.asarray(frequency_hz, dtype=float)
        lag = self._lag(s)
        cf, cr = cf * lag, cr * lag
        V, R, P = single_frequency_response(_with_tires(lm, front, rear, cf, cr), frequency_hz)
        u = lm.speed
        ay = s * V + u * R
        # kinematic slip phasors and the tyres' own slip through the compliance steer (§6.2)
        theta_f = 1.0 / lm.steering_ratio - (V + self.a * R) / u - front.roll_steer * P
        theta_r = rear.roll_steer * P - (V - self.b * R) / u
        gam_f, gam_r = -front.roll_camber * P, -rear.roll_camber * P
        alpha_f = front.tire_slip(theta_f, gam_f, 0.5 * cf) * lag
        alpha_r = rear.tire_slip(theta_r, gam_r, 0.5 * cr) * lag
        # load transfer of the roll angle, the roll rate (the dampers' moment C·jω·Φ) and a_y
        dfz_f = front.load_transfer(P, ay, s * P)
        dfz_r = rear.load_transfer(P, ay, s * P)
        amp = self.amp
        new = []
        for ax, alpha, gam, dfz in ((front, alpha_f, gam_f, dfz_f), (rear, alpha_r, gam_r, dfz_r)):
            f1 = axle_force_harmonic(ax.tire, ax.static_load, dfz * amp, alpha * amp, gam * amp,
                                     n=DF_NODES)
            # the model's tyre force is C·α + G·γ with G the static camber stiffness: the
            # rest of the first harmonic, over the slip, is the (complex) stiffness C
            new.append((f1 / amp - 2.0 * ax.camber_stiffness * gam) / alpha)
        phasors = dict(V=V, R=R, P=P, ay=ay, alpha_f=np.abs(alpha_f) * amp,
                       alpha_r=np.abs(alpha_r) * amp, dfz_f=np.abs(dfz_f) * amp,
                       dfz_r=np.abs(dfz_r) * amp)
        return new[0], new[1], phasors

    def take(self, idx):
        """The problem of the designs ``idx`` of a one-dimensional batch."""
        n = self.shape[0]
        sub = object.__new__(_Problem)
        for k, v in vars(self).items():
            setattr(sub, k, _take(v, idx, n))
        sub.shape = (len(idx),)
        return sub

    def _lag(self, s):
        """Tyre relaxation: the force follows the slip through σ/u·α' + α = α_tyre, so the
        model sees C/(1 + s σ/u) and the describing function the lagged slip (1 without)."""
        return 1.0 / (1.0 + s * self.relaxation_time) if self.relaxation_time else 1.0

    def response(self, frequency_hz, cf, cr):
        """The linear response with axle tyre stiffnesses ``cf``, ``cr`` (no tyre evaluation):
        dict of complex V, R, P per rad of steering-wheel angle."""
        lag = self._lag(2j * np.pi * np.asarray(frequency_hz, dtype=float))
        V, R, P = single_frequency_response(
            _with_tires(self.lm, self.front, self.rear, cf * lag, cr * lag), frequency_hz)
        return {"V": V, "R": R, "P": P}

    def solve(self, frequency_hz, start=None, tol=1e-9, max_iter=60):
        """The fixed point C = DF(C) at ``frequency_hz`` (broadcast against the batch).

        Anderson-accelerated (:func:`_anderson`, in stiffnesses relative to the static ones,
        real and imaginary parts). A design stops after a pass whose change (the largest part
        of the residual over the smaller stiffness) is below ``tol``, or below
        :data:`STOP_FACTOR`·``tol`` at a rate of convergence of :data:`STOP_RATE` or better
        (the change over the pass before's); its result is the accelerated step after that pass
        and the linear response there, and it is frozen, so that its result does not depend on
        the rest of the batch. The slip and load-transfer amplitudes are the stopping pass's.

        Returns
        -------
        cf, cr : ndarray
            Converged axle tyre stiffnesses (two tyres, before compliance steer) [N/rad].
        phasors : dict
            The response at them (from the last pass).
        iterations : int
        converged : ndarray of bool
        """
        shape = np.broadcast_shapes(self.shape, np.shape(frequency_hz))
        c0 = np.stack([np.broadcast_to(c, shape) for c in self.c0])
        x = np.stack([np.broadcast_to(c, shape) for c in (start or self.c0)]) / c0
        x = _real_rows(x.astype(complex))
        converged = np.zeros(shape, dtype=bool)
        last_change = np.full(shape, np.inf)
        hist = []  # (r, g) of the last pass
        amps = {}
        it = 0
        for it in range(1, max_iter + 1):  # noqa: B007
            xc = x[0::2] + 1j * x[1::2]
            cf_new, cr_new, ph = self.evaluate(frequency_hz, xc[0] * c0[0], xc[1] * c0[1])
            g = _real_rows(np.stack([cf_new, cr_new]) / c0)
            r = g - x
            change = np.max(np.abs(r), axis=0) / np.min(np.abs(xc), axis=0)
            stop = (change < tol) | ((change < STOP_FACTOR * tol)
                                     & (change < STOP_RATE * last_change))
            last_change = change
            step = _anderson(r, g, hist[0]) if hist else g
            hist = [(r, g)]
            # a design that stops takes the step after its last pass and keeps it, and the
            # amplitudes of that pass, whatever the rest of the batch does
            amps = {k: np.where(converged, amps[k], ph[k]) if amps else ph[k] for k in _AMPS}
            x = np.where(converged, x, step)
            converged = converged | stop
            if np.all(converged):
                break
        x = x[0::2] + 1j * x[1::2]
        cf, cr = x[0] * c0[0], x[1] * c0[1]
        # the response at the stiffnesses returned (a design that did not converge: its last
        # pass's, made before its last step)
        at = self.response(frequency_hz, cf, cr)
        s = 2j * np.pi * np.asarray(frequency_hz, dtype=float)
        at["ay"] = s * at["V"] + self.lm.speed * at["R"]
        out = {k: np.where(converged, at[k], ph[k]) for k in ("V", "R", "P", "ay")}
        return cf, cr, {**out, **amps}, it, converged


#: the phasors of :meth:`_Problem.evaluate` that are amplitudes of the pass's own point
_AMPS = ("alpha_f", "alpha_r", "dfz_f", "dfz_r")


def _take(x, idx, n):
    """``x`` with its batch arrays (shape (n,)) indexed by ``idx``, through dataclasses and
    tuples; anything else unchanged."""
    if isinstance(x, np.ndarray):
        return x[idx] if x.shape == (n,) else x
    if isinstance(x, tuple):
        return tuple(_take(v, idx, n) for v in x)
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        changes = {}
        for f in dataclasses.fields(x):
            v = getattr(x, f.name)
            t = _take(v, idx, n)
            if t is not v:
                changes[f.name] = t
        return dataclasses.replace(x, **changes) if changes else x
    return x


def _real_rows(z):
    """(k, ...) complex → (2k, ...) real: real and imaginary parts interleaved."""
    out = np.empty((2 * z.shape[0],) + z.shape[1:])
    out[0::2], out[1::2] = z.real, z.imag
    return out


def _anderson(r, g, last):
    """Anderson(1) mixing of the map g = G(x), r = g − x (unknowns on axis 0, designs after):
    x_next = g − γ·Δg with γ = Δr·r/(Δr·Δr) from the last pass ``(r, g)``; the plain step g
    where γ is ill-defined or the in-phase stiffnesses (even rows) would fall below 5 % of the
    static ones."""
    r1, g1 = last
    dr, dg = r - r1, g - g1
    with np.errstate(divide="ignore", invalid="ignore"):
        gam = np.sum(dr * r, axis=0) / np.sum(dr * dr, axis=0)
    ok = np.isfinite(gam) & (np.abs(gam) < 10.0)
    step = np.where(ok, g - np.where(ok, gam, 0.0) * dg, g)
    return np.where(np.all(step[0::2] > 0.05, axis=0), step, g)




def in_phase_model(vehicle, speed, amplitude_sw, frequency_hz=FREQUENCY_HZ, tol=1e-9):
    """The real linear model with the in-phase part of the describing function at one
    frequency (one operating point for the whole curve): for transfer functions and poles.

    Parameters
    ----------
    vehicle, speed, amplitude_sw, tol
        As :func:`quasi_linear_analysis` (SI: [m/s], [rad], [-]).
    frequency_hz : float
        Frequency of the operating point [Hz].

    Returns
    -------
    model : LinearModel
        Real stiffnesses: the tyres' in-phase describing function through the compliance steer.
    op : OperatingPoint
        The operating point.
    """
    pb = _Problem(vehicle, speed, amplitude_sw)
    cf, cr, ph, it, conv = pb.solve(frequency_hz, tol=tol)
    return _in_phase(pb, cf, cr), _model_and_point(pb, cf, cr, ph, it, conv)[1]


def _in_phase(pb, cf, cr):
    """The linear model with the real (in-phase) parts of the tyre stiffnesses."""
    return _with_tires(pb.lm, pb.front, pb.rear, np.real(cf), np.real(cr))


def _model_and_point(pb, cf, cr, ph, it, converged):
    model = _with_tires(pb.lm, pb.front, pb.rear, cf, cr)
    op = OperatingPoint(
        front_cornering_stiffness=model.cf,
        rear_cornering_stiffness=model.cr,
        front_slip_amplitude=ph["alpha_f"],
        rear_slip_amplitude=ph["alpha_r"],
        front_load_transfer=ph["dfz_f"],
        rear_load_transfer=ph["dfz_r"],
        lateral_acceleration=np.abs(ph["ay"]) * pb.amp,
        iterations=it,
        converged=converged,
    )
    return model, op


@dataclass(frozen=True)
class QuasiLinearAnalysis:
    """The quasi-linear model of a batch of designs: the operating point at the metric
    frequency, the yaw-rate peak of the per-frequency describing function and its steady state.

    Attributes
    ----------
    model : LinearModel
        With the describing-function stiffnesses at the metric frequency (complex where the
        load transfer or camber is out of phase with the slip).
    in_phase_model : LinearModel
        With their real (in-phase) parts: a real model, for its poles and transfer functions.
    op : OperatingPoint
        The operating point at the metric frequency.
    response : dict
        Complex ``yaw_rate`` [1/s], ``roll`` [-], ``sideslip`` [-], ``lateral_acceleration``
        [m/s²] per rad of steering-wheel angle at the metric frequency.
    yaw_resonance_hz : ndarray
        f4 [Hz]: the maximum of |r/δ_sw|(f) where every frequency has its own operating point
        (NaN where the in-phase model has no peak, or the search did not settle).
    peak_gain : ndarray
        |r/δ_sw| at f4 [1/s].
    steady : dict
        The same responses as ``response`` in the steady state (f → 0) at the manoeuvre's
        amplitude.
    transfer_functions : TransferFunctions, optional
        Those of ``in_phase_model`` (computed on the way to f4; None: compute them).
    in_phase_metrics : dict, optional
        The six metrics of ``transfer_functions`` at the metric frequency (f4 their exact
        peak, the search's start), where the compiled analysis computed them on the way (None:
        compute them).
    """

    model: LinearModel
    in_phase_model: LinearModel
    op: OperatingPoint
    response: dict
    yaw_resonance_hz: np.ndarray
    peak_gain: np.ndarray
    steady: dict
    transfer_functions: object = None
    in_phase_metrics: dict | None = None


def _outputs(ph, u):
    return {"yaw_rate": ph["R"], "roll": ph["P"], "sideslip": ph["V"] / u,
            "lateral_acceleration": ph["ay"]}


def _yaw_peak(pb, f_start, start, tol_final=PEAK_TOL, max_iter=PEAK_MAX_STEPS):
    """Maximum of g(f) = |R(f, C(f))| near ``f_start``, C(f) the fixed point at each f.

    Newton's method on g' = 0 by central differences: every step solves the describing function
    at f − h, f, f + h (h = :data:`H_PEAK`·f; one batched solve, warm-started on the Taylor
    parabola of the stiffnesses, their slope dC/df and curvature d²C/df² from the previous
    step's three fixed points: 20 % fewer passes than the slope alone) and moves to the vertex
    of the parabola through the three gains (at most 8 % of f; uphill by 4 % where they are not
    concave). The first step solves the fixed points to :data:`PEAK_TOL_FIRST`, the others to
    ``tol_final`` (:data:`PEAK_TOL`). A design stops after a step below 10⁻⁵ f (Newton
    converges quadratically: its next step would be of the order of 10⁻¹⁰ f). What f4 cannot
    resolve is the fixed points' noise through the central differences, h·δg/(g0 − 2g1 + g2):
    about 1e-8 f on a flat peak. Measured on 3000–4000 random designs, changes of the search
    alone moved f4 by at most 2.9e-9 (the curvature in the warm start), 5e-9 (the stopping
    rule) and 1.2e-8 (``tol_final`` 10⁻¹² → 10⁻¹¹); f4 is smooth in the design to that level
    (tests: fourth differences at steps of 1e-3). Typically three steps from the start's 3–8 %.
    A design whose fixed point does not converge at one of a step's frequencies stops there
    with f4 = NaN: the describing function jumps near the peak (the tyres saturate; two fixed
    points at one frequency), so the gain has no smooth maximum to report, and where a
    non-converged iteration ends depends on rounding (hypothesis found a car whose search then
    wandered to different ends alone and inside a batch). The differences' truncation is about
    (h/f)²/6 relative (tests compare f4 with a golden-section search).

    Returns
    -------
    f4 : ndarray
        [Hz]; NaN where ``f_start`` is NaN or the search did not settle in ``max_iter`` steps.
    gain : ndarray
        g(f4) [1/s].
    stiffnesses : tuple
        (C_F, C_R) at f4 [N/rad], to warm-start other solves.
    """
    f = np.asarray(f_start, dtype=float).copy()
    good = np.isfinite(f)
    f = np.where(good, f, 1.0)
    cf, cr = (np.array(np.broadcast_to(c, f.shape), dtype=complex) for c in start)
    sf = np.zeros(f.shape, complex)
    sr = np.zeros(f.shape, complex)
    qf = np.zeros(f.shape, complex)  # curvature d²C/df² from the last step's fixed points
    qr = np.zeros(f.shape, complex)
    last = np.zeros(f.shape)  # the last step [Hz]
    offsets = np.array([-1.0, 0.0, 1.0]).reshape((3,) + (1,) * f.ndim)
    done = np.array(~good)
    lost = np.zeros(f.shape, dtype=bool)
    gain = np.full(f.shape, np.nan)
    # the designs still searching; a one-dimensional batch is compacted to them (each design's
    # search is its own: the result does not depend on the rest of the batch)
    compact = f.ndim == 1 and pb.shape == f.shape
    idx = np.flatnonzero(~done) if compact else Ellipsis
    sub = pb.take(idx) if compact and idx.size < f.size else pb
    for k in range(max_iter):
        fa, cfa, cra, sfa, sra = f[idx], cf[idx], cr[idx], sf[idx], sr[idx]
        qfa, qra, la = qf[idx], qr[idx], last[idx]
        h = H_PEAK * fa
        e = 0.5 * (la + offsets * h) ** 2  # Taylor's second-order term from the last centre
        c3f, c3r, ph, _, conv3 = sub.solve(fa + offsets * h,
                                           start=(cfa + offsets * h * sfa + e * qfa,
                                                  cra + offsets * h * sra + e * qra),
                                           tol=PEAK_TOL_FIRST if k == 0 else tol_final)
        g0, g1, g2 = np.abs(ph["R"])
        den = g0 - 2 * g1 + g2
        with np.errstate(divide="ignore", invalid="ignore"):
            vertex = np.where(den < 0, 0.5 * (g0 - g2) / den, np.sign(g2 - g0) * 0.04 * fa / h)
        step = np.clip(np.nan_to_num(vertex) * h, -0.08 * fa, 0.08 * fa)
        step = np.where(done[idx], 0.0, np.maximum(fa + step, 0.02) - fa)
        # a design stops after a step below 1e-5 f from fixed points solved to tol_final: the
        # next (Newton, quadratic) step would be of the order of 1e-10 f
        converged = np.all(conv3, axis=0)
        settled = ~done[idx] & (k > 0) & (np.abs(step) <= 1e-5 * fa) & converged & (den < 0)
        live = ~done[idx]
        lost[idx] |= live & ~converged  # a jump of the describing function: no smooth peak
        gain[idx] = np.where(live, g1 - 0.25 * (g0 - g2) * step / h, gain[idx])
        sfa = np.where(live, (c3f[2] - c3f[0]) / (2 * h), sfa)
        sra = np.where(live, (c3r[2] - c3r[0]) / (2 * h), sra)
        cf[idx] = np.where(live, c3f[1] + step * sfa, cfa)
        cr[idx] = np.where(live, c3r[1] + step * sra, cra)
        sf[idx], sr[idx] = sfa, sra
        qf[idx] = np.where(live, (c3f[0] - 2 * c3f[1] + c3f[2]) / (h * h), qfa)
        qr[idx] = np.where(live, (c3r[0] - 2 * c3r[1] + c3r[2]) / (h * h), qra)
        last[idx] = np.where(live, step, la)
        f[idx] = fa + step
        d = done[idx] | settled | lost[idx]
        done[idx] = d
        if np.all(done):
            break
        if compact and np.count_nonzero(~d) < 0.7 * d.size:
            keep = ~d
            sub = sub.take(np.flatnonzero(keep))
            idx = idx[keep] if isinstance(idx, np.ndarray) else np.flatnonzero(keep)
    ok = good & done & ~lost
    return np.where(ok, f, np.nan), np.where(ok, gain, np.nan), (cf, cr)


def quasi_linear_analysis(vehicle, speed, amplitude_sw, frequency_hz=FREQUENCY_HZ, f_max=4.0, tol=1e-9,
                          relaxation_length=0.0, path="auto"):
    """The quasi-linear model's pieces of the metrics (what :func:`rollmatch.handling_metrics`
    uses).

    The five metrics at the metric frequency come from the describing function at that
    frequency. f4 is the maximum of the *per-frequency* describing
    function's yaw-rate gain: every frequency has its own operating point (smaller slip and
    load-transfer amplitudes above the metric frequency, so stiffer tyres), as a stepped sine
    of the nonlinear model has. The search (:func:`_yaw_peak`) starts at the exact peak of the
    metric-frequency model; a golden-section search on the same gain agrees within 2e-6
    (tests). The steady state is the describing function at f → 0 (the
    quasi-static end of a stepped sine at the same amplitude).

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle (parameters may be arrays over designs).
    speed : float
        Forward speed u [m/s].
    amplitude_sw : float
        Steering-wheel angle amplitude A [rad].
    frequency_hz : float
        Metric frequency [Hz].
    f_max : float
        Upper end of the yaw-resonance search [Hz].
    tol : float
        Fixed-point tolerance [-].
    relaxation_length : float
        Tyre relaxation length σ [m]: each tyre's force lags its slip by 1/(1 + jω σ/u) (the
        first-order lag of the nonlinear model's option); 0 for none.
    path : {"auto", "numpy", "numba"}, optional
        The compiled analysis (:mod:`rollmatch._kernels.quasilinear`: the same algorithm, one
        design per iteration, designs in parallel) or this module's numpy path, its reference
        (the six metrics agree to 1e-9, tests). "auto" (default) takes the compiled one for a
        one-dimensional batch of at least ``NUMBA_MIN["quasilinear.metric_point"]`` designs on scalar Magic
        Formula tyres when numba is installed.

    Returns
    -------
    QuasiLinearAnalysis
    """
    if path not in ("auto", "numpy", "numba"):
        raise InputError("path", path, "must be 'auto', 'numpy' or 'numba'")

    from rollmatch.metrics.handling import yaw_resonance
    from rollmatch.models.linear import transfer_functions

    pb = _Problem(vehicle, speed, amplitude_sw, relaxation_length)
    kernel = _analysis_kernel(pb, frequency_hz) if path != "numpy" else None
    if kernel is None and path == "numba":
        raise InputError("path", path, "needs numba, scalar Magic Formula tyres (both "
                         "of one formula variant) and a one-dimensional batch of designs")
    if kernel is not None:
        return _compiled_analysis(pb, kernel, float(frequency_hz), float(f_max), float(tol))
    cf, cr, ph, it, conv = pb.solve(frequency_hz, tol=tol)
    model, op = _model_and_point(pb, cf, cr, ph, it, conv)
    in_phase = _in_phase(pb, cf, cr)
    tf = transfer_functions(in_phase)
    f_start = yaw_resonance(tf.yaw_rate, tf.den, f_max=f_max)
    if all(model_of(ax.tire).kernel == "linear" for ax in (pb.front, pb.rear)):
        # a linear tyre's describing function is its stiffness at every frequency: the
        # per-frequency gain is the transfer function's, whose peak is exact
        f4, c4f, c4r = f_start, cf, cr
        g4 = np.abs(pb.response(np.nan_to_num(f_start), cf, cr)["R"])
    else:
        f4, g4, (c4f, c4r) = _yaw_peak(pb, f_start, (cf, cr))
    f4 = np.where(f4 <= f_max, f4, np.nan)
    # the quasi-static end, warm-started on the line through the stiffnesses at f and f4
    lo = np.isfinite(f4) & (np.abs(f4 - frequency_hz) > 0.05)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = frequency_hz / (f4 - frequency_hz)
    guess = (np.where(lo, cf - t * (c4f - cf), cf), np.where(lo, cr - t * (c4r - cr), cr))
    guess = tuple(np.where(g.real > 0, g, c) for g, c in zip(guess, (cf, cr), strict=True))
    _, _, ph0, _, _ = pb.solve(0.0, start=guess, tol=max(tol, 1e-8))
    u = pb.lm.speed
    return QuasiLinearAnalysis(model=model, in_phase_model=in_phase, op=op,
                               response=_outputs(ph, u), yaw_resonance_hz=f4, peak_gain=g4,
                               steady=_outputs(ph0, u), transfer_functions=tf)




def _analysis_kernel(pb, frequency_hz, minimum=None, rows=None):
    """The compiled analysis's functions for this problem, or None where it does not apply
    (``rows``: the fixed points asked for, default one per design)."""
    minimum = NUMBA_MIN["quasilinear.metric_point"] if minimum is None else minimum
    rows = pb.shape[0] if rows is None and len(pb.shape) == 1 else rows
    if len(pb.shape) != 1 or rows < minimum or np.ndim(frequency_hz) or pb.amp.ndim:
        return None
    if np.ndim(pb.lm.speed) or not all(kernel_family(ax.tire) == "magic-formula"
                                       for ax in (pb.front, pb.rear)):
        return None
    ft, rt = pb.front.tire, pb.rear.tire
    if (ft.mf_version == "5.2") != (rt.mf_version == "5.2") or (ft.pky4 == 2) != (rt.pky4 == 2):
        return None  # the kernel runs both axles' nodes in one loop: one formula variant
    return compiled("quasilinear", "metric_point", "peak_and_steady", "pack_inputs")


def _exact_peak(tf, f_max, frequency_hz):
    """The in-phase model's exact yaw-rate peak (the search's start) and its six metrics at
    ``frequency_hz`` (None without the compiled ones), through the compiled six metrics where
    they apply."""
    from rollmatch.metrics.handling import _compiled_metrics, yaw_resonance

    out = _compiled_metrics(tf, frequency_hz, f_max, 8, None)
    f = out["yaw_resonance_hz"] if out is not None else yaw_resonance(tf.yaw_rate, tf.den,
                                                                       f_max=f_max)
    return np.ascontiguousarray(f, dtype=float), out


def _compiled_analysis(pb, kernel, frequency_hz, f_max, tol):
    """:func:`quasi_linear_analysis` through the compiled kernels (same result object)."""
    from rollmatch.models.linear import transfer_functions
    from rollmatch.physics.tires import _EPS_K

    metric_point, peak_and_steady, pack_inputs = kernel
    lm = pb.lm
    real, A, P, var = pack_inputs(lm, pb.front, pb.rear, _EPS_K)
    amp, tau = float(pb.amp), float(pb.relaxation_time)
    stiff, resp, amps, iters, conv = metric_point(real, A, P, var, amp, tau,
                                                  np.full(real.shape[1], frequency_hz), tol,
                                                  60, DF_NODES, GRAVITY)
    cf, cr = stiff
    ph = dict(V=resp[0], R=resp[1], P=resp[2], ay=resp[3], alpha_f=amps[0], alpha_r=amps[1],
              dfz_f=amps[2], dfz_r=amps[3])
    model, op = _model_and_point(pb, cf, cr, ph, int(iters.max()), conv)
    in_phase = _in_phase(pb, cf, cr)
    tf = transfer_functions(in_phase)
    f_start, tf_metrics = _exact_peak(tf, f_max, frequency_hz)
    f4, g4, steady = peak_and_steady(real, A, P, var, amp, tau, frequency_hz, f_start, stiff, tol,
                                     f_max, DF_NODES, GRAVITY, PEAK_MAX_STEPS, 60)
    u = lm.speed
    ph0 = dict(V=steady[0], R=steady[1], P=steady[2], ay=steady[3])
    return QuasiLinearAnalysis(model=model, in_phase_model=in_phase, op=op,
                               response=_outputs(ph, u), yaw_resonance_hz=f4, peak_gain=g4,
                               steady=_outputs(ph0, u), transfer_functions=tf,
                               in_phase_metrics=tf_metrics)


def _compiled_response(pb, kernel, f, tol):
    """:func:`quasi_linear_response` of a 1-D batch through the compiled fixed point: each
    design repeated over the frequencies ``f`` (F,), one row per pair."""
    from rollmatch.physics.tires import _EPS_K

    metric_point, _, pack_inputs = kernel
    real, A, P, var = pack_inputs(pb.lm, pb.front, pb.rear, _EPS_K)
    n, F = real.shape[1], f.size
    _, resp, _, _, _ = metric_point(
        np.ascontiguousarray(np.repeat(real, F, axis=1)),
        np.ascontiguousarray(np.repeat(A, F, axis=0)), P, var, float(pb.amp),
        float(pb.relaxation_time), np.tile(f, n), tol, 60, DF_NODES, GRAVITY)
    resp = resp.reshape(4, n, F)
    ph = dict(V=resp[0], R=resp[1], P=resp[2], ay=resp[3])
    return _outputs(ph, pb.lm.speed)  # (one speed: _analysis_kernel)


def quasi_linear_response(vehicle, speed, amplitude_sw, frequencies_hz, tol=1e-9,
                          relaxation_length=0.0):
    """FRFs of the per-frequency describing function: at each frequency, the linear model with
    the stiffnesses of that frequency's own operating point.

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle (parameters may be arrays over designs, batch shape ``B``).
    speed : float
        Forward speed u [m/s].
    amplitude_sw : float
        Steering-wheel angle amplitude A [rad].
    frequencies_hz : array_like, shape (F,)
        Frequencies [Hz].
    tol : float
        Fixed-point tolerance [-].
    relaxation_length : float
        Tyre relaxation length σ [m] (:func:`quasi_linear_analysis`).

    Returns
    -------
    dict
        ``yaw_rate`` [1/s], ``roll`` [-], ``sideslip`` [-], ``lateral_acceleration`` [m/s²]
        per rad of steering-wheel angle, complex, shape ``B + (F,)``.
    """
    pb = _Problem(vehicle, speed, amplitude_sw, relaxation_length)
    f = np.asarray(frequencies_hz, dtype=float).reshape((-1,) + (1,) * len(pb.shape))
    kernel = _analysis_kernel(pb, 0.0, rows=f.size * int(np.prod(pb.shape)))
    if kernel is not None:  # one fixed point per (design, frequency) row of the kernel
        return _compiled_response(pb, kernel, f.ravel(), float(tol))
    _, _, ph, _, _ = pb.solve(f, tol=tol)
    out = _outputs(ph, pb.lm.speed)
    return {k: np.moveaxis(np.broadcast_to(v, f.shape[:1] + pb.shape), 0, -1)
            for k, v in out.items()}
