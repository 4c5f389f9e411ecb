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

__all__ = ["OperatingPoint", "quasi_linear_model", "single_frequency_response"]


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


def quasi_linear_model(
    vehicle, speed, amplitude_sw, frequency_hz=0.5, tol=1e-9, max_iter=60, relax=1.0
):
    """Linear model with the effective cornering stiffness at the operating point.

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle (parameters may be arrays over designs).
    speed : float
        Forward speed u [m/s].
    amplitude_sw : float
        Steering-wheel angle amplitude A [rad].
    frequency_hz : float
        Frequency of the operating point (the metric frequency) [Hz].
    tol : float
        Convergence tolerance on the relative change of C_F and C_R [-].
    max_iter : int
        Iteration limit.
    relax : float
        Under-relaxation factor of the fixed-point update (1 = plain iteration) [-].

    Returns
    -------
    model : LinearModel
        With the effective axle cornering stiffnesses.
    op : OperatingPoint
        The converged operating point.
    """
    front, rear = axle_parameters(vehicle)
    lm = linear_model(vehicle, speed, axles=(front, rear))
    shape = lm.shape
    a = vehicle.cg_to_front_axle
    b = vehicle.wheelbase - a
    s = 2j * np.pi * frequency_hz
    u = lm.speed
    amp = np.asarray(amplitude_sw, dtype=float)
    # the iterate is each axle's tyre stiffness (two tyres, before compliance steer)
    cf = np.broadcast_to(2.0 * front.cornering_stiffness, shape).astype(float)
    cr = np.broadcast_to(2.0 * rear.cornering_stiffness, shape).astype(float)
    gam_f, gam_r = -front.roll_camber, -rear.roll_camber  # camber per roll angle
    converged = np.zeros(shape, dtype=bool)
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007
        model = _with_tires(lm, front, rear, cf, cr)
        V, R, P = single_frequency_response(model, frequency_hz)
        ay = s * V + u * R
        # kinematic slip phasors and the tyres' own slip through the compliance steer (§6.2)
        theta_f = 1.0 / lm.steering_ratio - (V + a * R) / u - front.roll_steer * P
        theta_r = rear.roll_steer * P - (V - b * R) / u
        alpha_f = np.abs(front.tire_slip(theta_f, gam_f * P, 0.5 * cf)) * amp
        alpha_r = np.abs(rear.tire_slip(theta_r, gam_r * P, 0.5 * cr)) * amp
        # load transfer of the roll angle and a_y phasors (the roll-damper share, roll rate
        # jω·Φ, is not taken into the operating point yet)
        dfz_f = np.abs(front.load_transfer(P, ay)) * amp
        dfz_r = np.abs(rear.load_transfer(P, ay)) * amp
        cf_new = effective_axle_cornering_stiffness(front.tire, front.static_load, dfz_f, alpha_f)
        cr_new = effective_axle_cornering_stiffness(rear.tire, rear.static_load, dfz_r, alpha_r)
        change = np.maximum(np.abs(cf_new / cf - 1), np.abs(cr_new / cr - 1))
        # a converged design is frozen: its result does not depend on the rest of the batch
        cf = np.where(converged, cf, cf + relax * (cf_new - cf))
        cr = np.where(converged, cr, cr + relax * (cr_new - cr))
        converged = converged | (change < tol)
        if np.all(converged):
            break
    model = _with_tires(lm, front, rear, cf, cr)
    op = OperatingPoint(
        front_cornering_stiffness=model.cf,
        rear_cornering_stiffness=model.cr,
        front_slip_amplitude=alpha_f,
        rear_slip_amplitude=alpha_r,
        front_load_transfer=dfz_f,
        rear_load_transfer=dfz_r,
        lateral_acceleration=np.abs(ay) * amp,
        iterations=it,
        converged=converged,
    )
    return model, op
