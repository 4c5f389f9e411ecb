"""Quasi-linear fidelity: the linear 3-DOF model with each axle's *effective* cornering
stiffness at the manoeuvre's operating point (paper §5, eq. 14–24).

Definition (the contract's ``quasi-linear``): for a sinusoidal steering-wheel input of amplitude
A at the metric frequency f, each axle's cornering stiffness is replaced by its describing-
function (first-harmonic, secant) value ``C_eff = b1/α̂``: the fundamental of the axle's lateral
force over one cycle, divided by the slip-angle amplitude α̂. Over the cycle the outer wheel's
load is F_z0 + ΔF̂_z·sin θ and the inner wheel's F_z0 − ΔF̂_z·sin θ, with the slip angle
α̂·sin θ on both (:func:`rollmatch.tires.effective_axle_cornering_stiffness`). The slip amplitude
α̂ (incl. roll steer) and the load-transfer amplitude ΔF̂_z (elastic K_axle·φ̂ plus geometric
and unsprung parts, :func:`rollmatch.suspension.axle_load_transfer`, taken as the modulus of the
complex sum) come from the linear response at f with the current stiffnesses, so the
stiffnesses are a fixed point, found by iteration. The load-sensitivity (K_yα(F_z) concave) and
the saturation of the Magic Formula both lower C_eff; the front/rear split of roll stiffness
moves load transfer between the axles and so changes the answer, which in the pure linear model
it does not (only the total roll stiffness enters there).

The same effective stiffnesses are used for the whole FRF curve of the quasi-linear model
(they are evaluated at the metric frequency). Camber thrust stays linear (camber stiffness at
the static load). As A → 0 the quasi-linear model tends to the linear one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .linear import LinearModel, linear_model
from .polynomials import polyval
from .suspension import axle_parameters
from .tires import effective_axle_cornering_stiffness

__all__ = [
    "OperatingPoint",
    "QuasiLinearAnalysis",
    "quasi_linear_analysis",
    "quasi_linear_model",
    "quasi_linear_response",
    "single_frequency_response",
]


def _det3(m):
    return (
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    )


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
    from dataclasses import replace

    cfe, gfe = front.with_compliance(0.5 * cf, front.camber_stiffness)
    cre, gre = rear.with_compliance(0.5 * cr, rear.camber_stiffness)
    return replace(lm, cf=2.0 * cfe, cr=2.0 * cre, gf=2.0 * gfe, gr=2.0 * gre)


#: Gauss-Legendre nodes of the describing-function integral (a quarter cycle): 1e-7 relative
#: at the manoeuvre's slip and load-transfer amplitudes (8 nodes: 1e-10), for 3/4 of the cost
DF_NODES = 6


class _Problem:
    """What the describing-function map needs, computed once per batch of designs."""

    def __init__(self, vehicle, speed, amplitude_sw):
        self.front, self.rear = axle_parameters(vehicle)
        self.lm = linear_model(vehicle, speed, axles=(self.front, self.rear))
        self.a = vehicle.cg_to_front_axle
        self.b = vehicle.wheelbase - self.a
        self.amp = np.asarray(amplitude_sw, dtype=float)
        self.shape = self.lm.shape
        self.c0 = (np.broadcast_to(2.0 * self.front.cornering_stiffness, self.shape).astype(float),
                   np.broadcast_to(2.0 * self.rear.cornering_stiffness, self.shape).astype(float))  # fmt: skip

    def evaluate(self, frequency_hz, cf, cr):
        """One pass of the map (C_F, C_R) → describing-function stiffnesses at ``frequency_hz``.

        Returns the new stiffnesses and the phasors of the response with the given ones.
        """
        front, rear, lm = self.front, self.rear, self.lm
        model = _with_tires(lm, front, rear, cf, cr)
        V, R, P = single_frequency_response(model, frequency_hz)
        s = 2j * np.pi * np.asarray(frequency_hz, dtype=float)
        u = lm.speed
        ay = s * V + u * R
        # kinematic slip phasors and the tyres' own slip through the compliance steer (§6.2)
        theta_f = 1.0 / lm.steering_ratio - (V + self.a * R) / u - front.roll_steer * P
        theta_r = rear.roll_steer * P - (V - self.b * R) / u
        alpha_f = np.abs(front.tire_slip(theta_f, -front.roll_camber * P, 0.5 * cf)) * self.amp
        alpha_r = np.abs(rear.tire_slip(theta_r, -rear.roll_camber * P, 0.5 * cr)) * self.amp
        # load transfer of the roll angle, the roll rate (the dampers' moment C·jω·Φ) and a_y
        dfz_f = np.abs(front.load_transfer(P, ay, s * P)) * self.amp
        dfz_r = np.abs(rear.load_transfer(P, ay, s * P)) * self.amp
        cf_new = effective_axle_cornering_stiffness(front.tire, front.static_load, dfz_f, alpha_f,
                                                     n=DF_NODES)
        cr_new = effective_axle_cornering_stiffness(rear.tire, rear.static_load, dfz_r, alpha_r,
                                                     n=DF_NODES)  # fmt: skip
        phasors = dict(V=V, R=R, P=P, ay=ay, alpha_f=alpha_f, alpha_r=alpha_r, dfz_f=dfz_f,
                       dfz_r=dfz_r)  # fmt: skip
        return cf_new, cr_new, phasors

    def solve(self, frequency_hz, start=None, tol=1e-9, max_iter=60):
        """The fixed point C = DF(C) at ``frequency_hz`` (broadcast against the batch).

        Anderson-accelerated (:func:`_anderson`, in stiffnesses relative to the static ones). A design that has converged is frozen, so its result does not depend on
        the rest of the batch.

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
        c0f, c0r = (np.broadcast_to(c, shape) for c in self.c0)
        x = np.stack([np.broadcast_to(c, shape) for c in (start or self.c0)]) / np.stack([c0f, c0r])
        converged = np.zeros(shape, dtype=bool)
        hist = []  # (r, g) of the last passes
        it = 0
        for it in range(1, max_iter + 1):  # noqa: B007
            cf_new, cr_new, ph = self.evaluate(frequency_hz, x[0] * c0f, x[1] * c0r)
            g = np.stack([cf_new / c0f, cr_new / c0r])
            r = g - x
            change = np.max(np.abs(r) / x, axis=0)
            done = converged | (change < tol)
            step = g
            if hist:
                step = _anderson(r, g, hist)
            hist = [(r, g)]
            x = np.where(converged, x, step)
            converged = done
            if np.all(converged):
                break
        return x[0] * c0f, x[1] * c0r, ph, it, converged


def _anderson(r, g, hist):
    """Anderson mixing of the map g = G(x), r = g − x, for two unknowns per design.

    With two previous passes, the 2×2 secant system ΔR·γ = r is solved exactly (Anderson(2),
    in two unknowns a secant method); with one, or where that system is ill-conditioned,
    Anderson(1) (γ = ΔR·r/ΔR·ΔR); where neither is well-defined, or the mixed step would leave
    positive stiffnesses, the plain step g. Returns x_next = g − ΔG·γ.
    """
    r1, g1 = hist[0]
    dr1, dg1 = r - r1, g - g1
    with np.errstate(divide="ignore", invalid="ignore"):
        gam1 = np.sum(dr1 * r, axis=0) / np.sum(dr1 * dr1, axis=0)
    ok1 = np.isfinite(gam1) & (np.abs(gam1) < 10.0)
    step = np.where(ok1, g - gam1 * dg1, g)
    if len(hist) > 1:
        r2, g2 = hist[1]
        dr2, dg2 = r1 - r2, g1 - g2
        det = dr1[0] * dr2[1] - dr1[1] * dr2[0]
        scale = np.hypot(*dr1) * np.hypot(*dr2)
        with np.errstate(divide="ignore", invalid="ignore"):
            a = (r[0] * dr2[1] - r[1] * dr2[0]) / det
            b = (dr1[0] * r[1] - dr1[1] * r[0]) / det
        ok2 = (np.abs(det) > 1e-6 * scale) & np.isfinite(a) & np.isfinite(b) \
            & (np.abs(a) < 10.0) & (np.abs(b) < 10.0)  # fmt: skip
        step = np.where(ok2, g - a * dg1 - b * dg2, step)
    return np.where(np.all(step > 0.05, axis=0), step, g)


def quasi_linear_model(vehicle, speed, amplitude_sw, frequency_hz=0.5, tol=1e-9, max_iter=60):
    """Linear model with the effective cornering stiffness at the operating point.

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle (parameters may be arrays over designs).
    speed : float
        Forward speed u [m/s].
    amplitude_sw : float
        Steering-wheel angle amplitude A [rad].
    frequency_hz : float or array_like
        Frequency of the operating point (the metric frequency) [Hz]; an array broadcasts
        against the designs.
    tol : float
        Convergence tolerance on the relative change of C_F and C_R [-].
    max_iter : int
        Iteration limit.

    Returns
    -------
    model : LinearModel
        With the effective axle cornering stiffnesses.
    op : OperatingPoint
        The converged operating point.
    """
    pb = _Problem(vehicle, speed, amplitude_sw)
    return _model_and_point(pb, *pb.solve(frequency_hz, tol=tol, max_iter=max_iter))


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
        With the describing-function stiffnesses at the metric frequency.
    op : OperatingPoint
        That operating point.
    yaw_resonance_hz : ndarray
        f4 [Hz]: the maximum of \\|r/δ_sw\\|(f) where every frequency has its own operating point
        (NaN where the metric-frequency model has no peak, or the search did not settle).
    peak_gain : ndarray
        \\|r/δ_sw\\| at f4 [1/s].
    steady : dict
        Complex steady-state (f → 0) responses at the manoeuvre's amplitude: ``yaw_rate``
        [1/s], ``roll`` [-], ``lateral_acceleration`` [m/s²] per rad of steering-wheel angle.
    """

    model: LinearModel
    op: OperatingPoint
    yaw_resonance_hz: np.ndarray
    peak_gain: np.ndarray
    steady: dict


def _yaw_peak(pb, f_start, start, tol_hz=1e-7, tol_final=1e-9, max_iter=12):
    """Maximum of g(f) = \|R(f, C(f))\| near ``f_start``, C(f) the fixed point at each f.

    Newton's method on g' = 0 with central differences: each step solves the describing
    function at f − h, f, f + h and moves to the vertex of the parabola through them (at most
    4 h; towards the larger end where the three points are not concave). h follows the step,
    between 0.2 % and 2 % of f. The three solves are warm-started from the stiffnesses of the
    previous step extrapolated along their slope dC/df (from its f ± h), so that each needs
    only a few passes of the map.

    Returns
    -------
    f4 : ndarray
        [Hz]; NaN where ``f_start`` is NaN or the search did not settle in ``max_iter`` steps.
    gain : ndarray
        g(f4) [1/s].
    c_slope : tuple of ndarray
        (C_F, C_R) at f4 and their slopes dC/df [N/rad/Hz] (to warm-start other solves).
    """
    f = np.asarray(f_start, dtype=float).copy()
    good = np.isfinite(f)
    f = np.where(good, f, 1.0)
    cf, cr = (np.broadcast_to(c, f.shape) for c in start)
    sf = sr = np.zeros(f.shape)  # dC/df
    h = 0.02 * f
    done = ~good
    offsets = np.array([-1.0, 0.0, 1.0]).reshape((3,) + (1,) * f.ndim)
    gain = np.full(f.shape, np.nan)
    tol = np.full(f.shape, 1e-6)  # loose while far from the peak, then the caller's
    for _ in range(max_iter):
        F = f + offsets * h
        guess = (cf + offsets * h * sf, cr + offsets * h * sr)
        c3f, c3r, ph, _, conv = pb.solve(F, start=guess, tol=tol)
        g = np.abs(ph["R"])
        g0, g1, g2 = g
        den = g0 - 2 * g1 + g2
        with np.errstate(divide="ignore", invalid="ignore"):
            vertex = np.where(den < 0, 0.5 * (g0 - g2) / den, np.sign(g2 - g0) * 4.0)
        shift = np.clip(np.nan_to_num(vertex), -4.0, 4.0) * h
        shift = np.where(done, 0.0, np.maximum(f + shift, 0.02) - f)
        sf = np.where(done, sf, (c3f[2] - c3f[0]) / (2 * h))
        sr = np.where(done, sr, (c3r[2] - c3r[0]) / (2 * h))
        cf = np.where(done, cf, c3f[1] + shift * sf)
        cr = np.where(done, cr, c3r[1] + shift * sr)
        gain = np.where(done, gain, g1 - 0.25 * (g0 - g2) * shift / h)
        # a step below 1e-4·f from a stencil solved to the final tolerance: the vertex is f4
        # (its error is of the order of the step squared)
        settled = ((np.abs(shift) <= max(tol_hz, 0.0)) | (np.abs(shift) <= 1e-4 * f)) \
            & (den < 0) & np.all(conv, axis=0) & (tol <= tol_final)  # fmt: skip
        tol = np.where(np.abs(shift) <= 1e-2 * f, tol_final, tol)
        h = np.where(done, h, np.clip(np.abs(shift), 2e-3 * f, 0.02 * f))
        f = f + shift
        done = done | settled
        if np.all(done):
            break
    ok = good & done
    return np.where(ok, f, np.nan), np.where(ok, gain, np.nan), ((cf, cr), (sf, sr))


def quasi_linear_analysis(vehicle, speed, amplitude_sw, frequency_hz=0.5, f_max=4.0, tol=1e-9):
    """The quasi-linear model's pieces of the metrics (what :func:`rollmatch.handling_metrics`
    uses).

    The five metrics at the metric frequency come from the describing function at that
    frequency (:func:`quasi_linear_model`). f4 is the maximum of the *per-frequency* describing
    function's yaw-rate gain: every frequency has its own operating point (smaller slip and
    load-transfer amplitudes above the metric frequency, so stiffer tyres), as a stepped sine
    of the nonlinear model has. The search starts at the exact peak of the metric-frequency
    model and converges to 1e-7 Hz. The steady state is the describing function at f → 0 (the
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

    Returns
    -------
    QuasiLinearAnalysis
    """
    from .linear import transfer_functions
    from .metrics import yaw_resonance

    pb = _Problem(vehicle, speed, amplitude_sw)
    cf, cr, ph, it, conv = pb.solve(frequency_hz, tol=tol)
    model, op = _model_and_point(pb, cf, cr, ph, it, conv)
    tf = transfer_functions(model)
    f_start = yaw_resonance(tf.yaw_rate, tf.den, f_max=f_max)
    f4, g4, ((c4f, c4r), (sf, sr)) = _yaw_peak(pb, f_start, (cf, cr))
    f4 = np.where(f4 <= f_max, f4, np.nan)
    # the quasi-static end, warm-started from the stiffnesses at f4 along their slope
    lo = np.isfinite(f4)
    guess = (np.where(lo, c4f - f4 * sf, cf), np.where(lo, c4r - f4 * sr, cr))
    guess = tuple(np.where(g > 0, g, c) for g, c in zip(guess, (cf, cr), strict=True))
    _, _, ph0, _, _ = pb.solve(0.0, start=guess, tol=tol)
    steady = {"yaw_rate": ph0["R"], "roll": ph0["P"], "lateral_acceleration": ph0["ay"]}
    return QuasiLinearAnalysis(model=model, op=op, yaw_resonance_hz=f4, peak_gain=g4,
                               steady=steady)  # fmt: skip


def quasi_linear_response(vehicle, speed, amplitude_sw, frequencies_hz, tol=1e-9):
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

    Returns
    -------
    dict
        ``yaw_rate`` [1/s], ``roll`` [-], ``sideslip`` [-], ``lateral_acceleration`` [m/s²]
        per rad of steering-wheel angle, complex, shape ``B + (F,)``.
    """
    pb = _Problem(vehicle, speed, amplitude_sw)
    f = np.asarray(frequencies_hz, dtype=float).reshape((-1,) + (1,) * len(pb.shape))
    _, _, ph, _, _ = pb.solve(f, tol=tol)
    out = {"yaw_rate": ph["R"], "roll": ph["P"], "sideslip": ph["V"] / pb.lm.speed,
           "lateral_acceleration": ph["ay"]}  # fmt: skip
    return {k: np.moveaxis(np.broadcast_to(v, f.shape[:1] + pb.shape), 0, -1)
            for k, v in out.items()}  # fmt: skip
