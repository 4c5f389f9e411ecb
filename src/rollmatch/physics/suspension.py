"""Suspension physics (paper §2–7): the roll-stiffness chain, roll damping, roll gradient, load
transfer, ride frequency, roll steer and roll camber.

All functions are pure and broadcast over numpy arrays (a leading batch axis of designs).
The ``vehicle``-level helpers at the bottom only pick the arguments out of a
:class:`~rollmatch.inputs.vehicle.Vehicle`; the physics lives in the array functions.

Sign conventions (ISO 8855, x forward, y left, z up): a left turn has positive steer, yaw rate
and lateral acceleration; body roll φ > 0 is roll out of the turn (towards the outside wheel).

References
----------
.. [1] The paper (cited in full in ``docs/paper-notes.md``), §2-§7, eqs. (1)-(34).
.. [2] T. D. Gillespie, *Fundamentals of Vehicle Dynamics*. Warrendale: SAE, 1992, ch. 6.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

GRAVITY = 9.80665  # [m/s^2]

__all__ = [
    "spring_roll_stiffness",
    "tire_roll_stiffness",
    "series_stiffness",
    "roll_damping",
    "roll_gradient",
    "ride_frequency",
    "axle_load_transfer",
    "roll_steer_angles",
    "roll_camber_angles",
    "RollStiffness",
    "roll_stiffness",
    "total_roll_stiffness",
    "static_wheel_loads",
    "sprung_masses",
    "unsprung_masses",
    "unsprung_heights",
    "AxleParameters",
    "axle_parameters",
    "compliance_steer",
    "compliance_stiffness",
    "ride_frequencies",
    "ride_damping_ratio",
    "ride_damping_ratios",
]


def spring_roll_stiffness(spring_rate, motion_ratio, track):
    """Roll stiffness a pair of coil springs gives the axle (paper eq. 9–10).

    K_spring = ½·k·MR²·t², with MR the spring travel per wheel travel (the paper's l2/l1).

    Parameters
    ----------
    spring_rate : array_like
        Coil spring rate [N/m].
    motion_ratio : array_like
        Spring travel per wheel travel [-].
    track : array_like
        Track width [m].

    Returns
    -------
    ndarray
        Roll stiffness [N·m/rad].
    """
    return 0.5 * np.asarray(spring_rate) * np.asarray(motion_ratio) ** 2 * np.asarray(track) ** 2




def tire_roll_stiffness(tire_vertical_stiffness, track):
    """Roll stiffness of a pair of tyres, K_tyre = ½·k_t·t².

    Parameters
    ----------
    tire_vertical_stiffness : array_like
        Vertical stiffness of one tyre [N/m].
    track : array_like
        Track width [m].

    Returns
    -------
    ndarray
        Roll stiffness [N·m/rad].
    """
    return 0.5 * np.asarray(tire_vertical_stiffness) * np.asarray(track) ** 2


def series_stiffness(k1, k2):
    """Two springs in series, k1·k2/(k1 + k2) [same unit as the inputs]."""
    k1, k2 = np.asarray(k1, dtype=float), np.asarray(k2, dtype=float)
    return k1 * k2 / (k1 + k2)


def roll_damping(damper_rate, motion_ratio, track):
    """Roll damping a pair of dampers gives the axle, C = ½·c·MR_d²·t².

    Parameters
    ----------
    damper_rate : array_like
        Damper rate at the damper [N·s/m].
    motion_ratio : array_like
        Damper travel per wheel travel [-].
    track : array_like
        Track width [m].

    Returns
    -------
    ndarray
        Roll damping [N·m·s/rad].
    """
    return 0.5 * np.asarray(damper_rate) * np.asarray(motion_ratio) ** 2 * np.asarray(track) ** 2


def roll_gradient(sprung_mass, h_s, roll_stiffness_total):
    """Steady-state body roll per lateral acceleration (paper eq. 8 without the unsprung term).

    dφ/da_y = m_s·h_s / (K_φ − m_s·g·h_s).

    Parameters
    ----------
    sprung_mass : array_like
        Sprung mass m_s [kg].
    h_s : array_like
        Height of the sprung mass centre above the roll axis [m].
    roll_stiffness_total : array_like
        Total roll stiffness K_φ = K_φf + K_φr [N·m/rad].

    Returns
    -------
    ndarray
        Roll gradient [rad/(m/s²)].
    """
    ms, hs = np.asarray(sprung_mass), np.asarray(h_s)
    return ms * hs / (np.asarray(roll_stiffness_total) - ms * GRAVITY * hs)


def ride_frequency(spring_rate, motion_ratio, tire_vertical_stiffness, corner_sprung_mass):
    """Undamped bounce frequency of one corner: wheel rate k·MR² in series with the tyre.

    Parameters
    ----------
    spring_rate : array_like
        Coil spring rate [N/m].
    motion_ratio : array_like
        Spring travel per wheel travel [-].
    tire_vertical_stiffness : array_like
        Vertical stiffness of the tyre [N/m].
    corner_sprung_mass : array_like
        Sprung mass carried by that corner [kg].

    Returns
    -------
    ndarray
        Ride frequency [Hz].
    """
    wheel_rate = np.asarray(spring_rate) * np.asarray(motion_ratio) ** 2
    k = series_stiffness(wheel_rate, tire_vertical_stiffness)
    return np.sqrt(k / np.asarray(corner_sprung_mass)) / (2 * np.pi)


def axle_load_transfer(
    axle_roll_stiffness,
    roll_angle,
    sprung_mass_on_axle,
    roll_center_height,
    unsprung_mass,
    unsprung_cg_height,
    lateral_acceleration,
    track,
    axle_roll_damping=0.0,
    roll_rate=0.0,
):
    """Lateral load transfer of one axle (paper eq. 14–17, with the unsprung part per axle).

    ΔF_z·t = K_axle·φ + m_s,axle·h_rc·a_y + m_u,axle·h_u·a_y: the elastic part through the
    springs, bars and tyres, the geometric part through the roll centre, and the unsprung mass's
    own inertia force. ΔF_z is what the outer wheel gains and the inner wheel loses.

    Parameters
    ----------
    axle_roll_stiffness : array_like
        Roll stiffness of the axle incl. tyres [N·m/rad].
    roll_angle : array_like
        Body roll angle [rad].
    sprung_mass_on_axle : array_like
        Part of the sprung mass carried by the axle [kg].
    roll_center_height : array_like
        Roll-centre height [m].
    unsprung_mass : array_like
        Unsprung mass of the axle [kg].
    unsprung_cg_height : array_like
        Height of the unsprung mass centre [m].
    lateral_acceleration : array_like
        Lateral acceleration [m/s²].
    track : array_like
        Track width [m].
    axle_roll_damping : array_like, optional
        Roll damping of the axle [N·m·s/rad]; with ``roll_rate`` its moment C·p transfers
        load too (dynamic manoeuvres).
    roll_rate : array_like, optional
        Body roll rate p [rad/s].

    Returns
    -------
    ndarray
        Load transfer per wheel [N] (outer wheel +ΔF_z, inner −ΔF_z).
    """
    ay = np.asarray(lateral_acceleration)
    moment = (
        np.asarray(axle_roll_damping) * np.asarray(roll_rate)
        + np.asarray(axle_roll_stiffness) * np.asarray(roll_angle)
        + np.asarray(sprung_mass_on_axle) * np.asarray(roll_center_height) * ay
        + np.asarray(unsprung_mass) * np.asarray(unsprung_cg_height) * ay
    )
    return moment / np.asarray(track)




def roll_steer_angles(roll_angle, front_roll_steer, rear_roll_steer):
    """Road-wheel steer angles caused by body roll (paper §6.1, eq. 26–29 roll terms).

    A positive coefficient adds understeer: δ_f = −ε_f·φ (front wheels out of the turn),
    δ_r = +ε_r·φ (rear wheels into the turn).

    Parameters
    ----------
    roll_angle : array_like
        Body roll angle φ [rad].
    front_roll_steer, rear_roll_steer : array_like
        Axle steer per body roll ε [rad/rad].

    Returns
    -------
    tuple of ndarray
        (front steer, rear steer) [rad], positive to the left.
    """
    phi = np.asarray(roll_angle)
    return -np.asarray(front_roll_steer) * phi, np.asarray(rear_roll_steer) * phi


def roll_camber_angles(roll_angle, roll_camber):
    """Wheel inclination to the road caused by body roll (paper eq. 31).

    Returns the lean γ towards +y (the side of positive lateral force): with a positive roll
    camber coefficient the wheels lean out of the turn with the body, γ = −κ·φ, and their camber
    thrust (camber stiffness × γ) opposes the cornering force.

    Parameters
    ----------
    roll_angle : array_like
        Body roll angle φ [rad].
    roll_camber : array_like
        Camber change to the road per body roll κ [rad/rad].

    Returns
    -------
    ndarray
        Inclination γ of both wheels of the axle towards +y [rad].
    """
    return -np.asarray(roll_camber) * np.asarray(roll_angle)


# -- vehicle-level helpers ----------------------------------------------------------------------
class RollStiffness(NamedTuple):
    """The roll-stiffness chain of a vehicle [N·m/rad] (arrays over designs)."""

    front_spring: np.ndarray
    rear_spring: np.ndarray
    front_bar: np.ndarray
    rear_bar: np.ndarray
    front_suspension: np.ndarray
    rear_suspension: np.ndarray
    front_tire: np.ndarray
    rear_tire: np.ndarray
    front: np.ndarray
    rear: np.ndarray
    total: np.ndarray

    @property
    def front_share(self):
        """Front share of the total roll stiffness [-]."""
        return self.front / self.total


def roll_stiffness(vehicle) -> RollStiffness:
    """The whole roll-stiffness chain of ``vehicle`` (paper eq. 2–4, 9–11; tyres in series).

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle (parameters may be arrays over designs).

    Returns
    -------
    RollStiffness
        Spring, bar, suspension, tyre and axle roll stiffness per axle and the total
        [N·m/rad].
    """
    out = {}
    for ax in ("front", "rear"):
        a = getattr(vehicle, ax)
        ks = spring_roll_stiffness(a.spring_rate, a.spring_motion_ratio, a.track)
        kb = np.asarray(a.antiroll_bar, dtype=float) * np.square(a.antiroll_bar_motion_ratio)
        kt = tire_roll_stiffness(a.tire_vertical_stiffness, a.track)
        out[f"{ax}_spring"], out[f"{ax}_bar"] = ks, kb
        out[f"{ax}_suspension"], out[f"{ax}_tire"] = ks + kb, kt
        out[ax] = series_stiffness(ks + kb, kt)
    out["total"] = out["front"] + out["rear"]
    return RollStiffness(**out)


def total_roll_stiffness(vehicle):
    """Total roll stiffness incl. tyres, K_φf + K_φr [N·m/rad] (paper eq. 2, 11)."""
    return roll_stiffness(vehicle).total


def static_wheel_loads(vehicle):
    """Static vertical load of one front and one rear wheel [N] (m·g·b/(2l), m·g·a/(2l))."""
    w = vehicle.mass * GRAVITY / (2 * vehicle.wheelbase)
    return w * vehicle.cg_to_rear_axle, w * vehicle.cg_to_front_axle


def sprung_masses(vehicle):
    """Sprung mass carried by the (front, rear) axle [kg] (m_s·b/l, m_s·a/l)."""
    ms, wb = vehicle.sprung_mass, vehicle.wheelbase
    return ms * vehicle.cg_to_rear_axle / wb, ms * vehicle.cg_to_front_axle / wb


def unsprung_masses(vehicle):
    """Unsprung mass of (front, rear) axle [kg]; default: m_u split like the static loads."""
    mu = vehicle.unsprung_mass
    share = vehicle.cg_to_rear_axle / vehicle.wheelbase
    f = vehicle.front.unsprung_mass
    r = vehicle.rear.unsprung_mass
    return (mu * share if f is None else f), (mu * (1 - share) if r is None else r)


def unsprung_heights(vehicle):
    """Height of the unsprung mass centre of (front, rear) [m]; default: the tyre radius."""
    radius = 0.3 if vehicle.tire is None else vehicle.tire.unloaded_radius
    f, r = vehicle.front.unsprung_cg_height, vehicle.rear.unsprung_cg_height
    return (radius if f is None else f), (radius if r is None else r)


def ride_damping_ratio(damper_rate, damper_motion_ratio, spring_rate, spring_motion_ratio,
                       corner_sprung_mass):
    """Ride damping ratio of one corner, ζ = c·MR_d² / (2·√(k·MR²·m)) (Gillespie 1992, ch. 6:
    the damper's wheel rate over the critical damping of the sprung corner on its suspension).

    Parameters
    ----------
    damper_rate : array_like
        Damper rate at the damper [N·s/m].
    damper_motion_ratio : array_like
        Damper travel per wheel travel [-].
    spring_rate : array_like
        Coil spring rate [N/m].
    spring_motion_ratio : array_like
        Spring travel per wheel travel [-].
    corner_sprung_mass : array_like
        Sprung mass carried by that corner [kg].
    """
    wheel_rate = np.asarray(spring_rate) * np.asarray(spring_motion_ratio) ** 2
    crit = 2.0 * np.sqrt(wheel_rate * np.asarray(corner_sprung_mass))
    return np.asarray(damper_rate) * np.asarray(damper_motion_ratio) ** 2 / crit


def ride_damping_ratios(vehicle):
    """(front, rear) ride damping ratio of a corner [-] (:func:`ride_damping_ratio`).

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle.
    """
    msf, msr = sprung_masses(vehicle)
    f, r = vehicle.front, vehicle.rear
    return (ride_damping_ratio(f.damper_rate, f.damper_motion_ratio, f.spring_rate,
                               f.spring_motion_ratio, msf / 2),
            ride_damping_ratio(r.damper_rate, r.damper_motion_ratio, r.spring_rate,
                               r.spring_motion_ratio, msr / 2))


def ride_frequencies(vehicle):
    """Ride frequency of a front and a rear corner [Hz] (:func:`ride_frequency` with half the
    axle's sprung mass)."""
    msf, msr = sprung_masses(vehicle)
    f, r = vehicle.front, vehicle.rear
    return (
        ride_frequency(f.spring_rate, f.spring_motion_ratio, f.tire_vertical_stiffness, msf / 2),
        ride_frequency(r.spring_rate, r.spring_motion_ratio, r.tire_vertical_stiffness, msr / 2),
    )


@dataclass(frozen=True)
class AxleParameters:
    """What the vehicle models need of one axle, assembled once (SI, arrays over designs).

    Attributes
    ----------
    track : ndarray
        Track width t [m].
    roll_stiffness : ndarray
        Axle roll stiffness incl. tyres K_axle [N·m/rad].
    roll_damping : ndarray
        Axle roll damping C_axle [N·m·s/rad].
    static_load : ndarray
        Static vertical load of one wheel [N].
    sprung_mass : ndarray
        Sprung mass carried by the axle [kg].
    unsprung_mass : ndarray
        Unsprung mass of the axle [kg].
    unsprung_cg_height : ndarray
        Height of the unsprung mass centre [m].
    roll_center_height : ndarray
        Roll-centre height [m].
    roll_steer : ndarray
        Axle steer per body roll ε [rad/rad] (+ adds understeer).
    roll_camber : ndarray
        Camber change per body roll κ [rad/rad].
    tire : object
        The tyre of the axle's wheels (Magic Formula or linear).
    cornering_stiffness : ndarray
        Cornering stiffness of one tyre at its static load [N/rad].
    camber_stiffness : ndarray
        Camber stiffness of one tyre at its static load [N/rad] (symmetric part).
    steer_sign : float
        σ of :func:`compliance_steer`: −1 front, +1 rear [-].
    lateral_force_steer : ndarray
        Road-wheel compliance steer per lateral force D [rad/N] (+ adds understeer).
    aligning_torque_steer : ndarray
        Road-wheel compliance steer per aligning torque T [rad/(N·m)] (+ adds understeer).
    pneumatic_trail : ndarray or None
        Pneumatic trail from the vehicle file [m] (None: the tyre file's Mz, or no torque).
    aligning_stiffness : ndarray
        Aligning stiffness of one tyre at its static load C_M [N·m/rad] (0 without a source).
    aligning_camber_stiffness : ndarray
        dM_a/dγ of one tyre at its static load, zero slip [N·m/rad].
    """

    track: np.ndarray
    roll_stiffness: np.ndarray
    roll_damping: np.ndarray
    static_load: np.ndarray
    sprung_mass: np.ndarray
    unsprung_mass: np.ndarray
    unsprung_cg_height: np.ndarray
    roll_center_height: np.ndarray
    roll_steer: np.ndarray
    roll_camber: np.ndarray
    tire: object
    cornering_stiffness: np.ndarray
    camber_stiffness: np.ndarray
    steer_sign: float = 1.0
    lateral_force_steer: np.ndarray = 0.0
    aligning_torque_steer: np.ndarray = 0.0
    pneumatic_trail: np.ndarray | None = None
    aligning_stiffness: np.ndarray = 0.0
    aligning_camber_stiffness: np.ndarray = 0.0

    @property
    def has_compliance(self) -> bool:
        """Whether any compliance steer acts on this axle."""
        return bool(np.any(np.asarray(self.lateral_force_steer) != 0)
                    or np.any(np.asarray(self.aligning_torque_steer) != 0))

    @property
    def compliance_factor(self):
        """1 − σ(D·C + T·C_M) at the static load [-]: tyre slip per kinematic slip."""
        return 1.0 - self.steer_sign * (self.lateral_force_steer * self.cornering_stiffness
                                        + self.aligning_torque_steer * self.aligning_stiffness)

    def with_compliance(self, cornering_stiffness, camber_stiffness):
        """Per-tyre cornering and camber stiffness seen through the compliance steer
        (:func:`compliance_stiffness`) [N/rad], from the tyre's own [N/rad].

        Parameters
        ----------
        cornering_stiffness : array_like
            The tyre's cornering stiffness (static, or a describing-function value) [N/rad].
        camber_stiffness : array_like
            The tyre's camber stiffness [N/rad].
        """
        if not self.has_compliance:
            return cornering_stiffness, camber_stiffness
        trail = self.aligning_stiffness / np.maximum(self.cornering_stiffness, 1e-300)
        return compliance_stiffness(cornering_stiffness, camber_stiffness,
                                    trail * cornering_stiffness, self.lateral_force_steer,
                                    self.aligning_torque_steer, self.steer_sign,
                                    self.aligning_camber_stiffness)

    def tire_slip(self, kinematic_slip, gamma, cornering_stiffness):
        """The tyre's own slip angle with the compliance steer, linear range [rad]:
        (θ + σ(D·G + T·M_γ)·γ) / (1 − σ(D·C + T·C_M)) (:func:`compliance_stiffness`).

        Parameters
        ----------
        kinematic_slip : array_like
            Slip angle θ of the wheel's kinematic steer [rad] (real or complex phasor).
        gamma : array_like
            Inclination angle [rad].
        cornering_stiffness : array_like
            The tyre's cornering stiffness C [N/rad] (C_M scales with it: constant trail).
        """
        sd = self.steer_sign * self.lateral_force_steer
        st = self.steer_sign * self.aligning_torque_steer
        trail = self.aligning_stiffness / np.maximum(self.cornering_stiffness, 1e-300)
        den = 1.0 - (sd * cornering_stiffness + st * trail * cornering_stiffness)
        return (kinematic_slip + (sd * self.camber_stiffness
                                  + st * self.aligning_camber_stiffness) * gamma) / den

    def aligning_torque(self, fz, alpha, gamma, lateral_force):
        """Aligning torque on one wheel M_a [N·m], positive when it turns the wheel towards
        less slip: −M_z of the tyre file where it has the coefficients, else t·F_y.

        Parameters
        ----------
        fz : array_like
            Wheel load [N].
        alpha : array_like
            Slip angle [rad].
        gamma : array_like
            Inclination angle [rad].
        lateral_force : array_like
            The wheel's lateral force [N].
        """
        if self.pneumatic_trail is not None:
            return self.pneumatic_trail * lateral_force
        if self.tire.mz_given:
            return -self.tire.aligning_moment(fz, alpha, gamma, offsets=False)
        return 0.0 * lateral_force

    def load_transfer(self, roll_angle=0.0, lateral_acceleration=0.0, roll_rate=0.0):
        """Per-wheel load transfer of this axle [N] (:func:`axle_load_transfer`).

        Parameters
        ----------
        roll_angle : array_like
            Body roll angle φ [rad].
        lateral_acceleration : array_like
            Lateral acceleration a_y [m/s²].
        roll_rate : array_like
            Body roll rate p [rad/s]; its damper moment transfers load too.
        """
        return axle_load_transfer(
            self.roll_stiffness, roll_angle, self.sprung_mass, self.roll_center_height,
            self.unsprung_mass, self.unsprung_cg_height, lateral_acceleration, self.track,
            axle_roll_damping=self.roll_damping, roll_rate=roll_rate,
        )


def compliance_steer(lateral_force, aligning_torque, lateral_force_steer, aligning_torque_steer,
                     sign):
    """Compliance (deformation) steer of a road wheel, δ_c = σ·(D·F_y + T·M_a) (paper §6.2,
    eq. 25–29: the lateral force and the aligning torque deflect the steering and the links).

    Parameters
    ----------
    lateral_force : array_like
        Lateral force on the wheel F_y [N].
    aligning_torque : array_like
        Aligning torque on the wheel M_a [N·m], positive towards less slip.
    lateral_force_steer : array_like
        D [rad/N], + adds understeer.
    aligning_torque_steer : array_like
        T [rad/(N·m)], + adds understeer.
    sign : float
        σ [-]: −1 front (understeer = steering out of the turn), +1 rear (into it).

    Returns
    -------
    ndarray
        Steer angle added to the wheel [rad].
    """
    return sign * (lateral_force_steer * lateral_force + aligning_torque_steer * aligning_torque)


def compliance_stiffness(cornering_stiffness, camber_stiffness, aligning_stiffness,
                         lateral_force_steer, aligning_torque_steer, sign,
                         aligning_camber_stiffness=0.0):
    """Cornering and camber stiffness of a tyre seen through its compliance steer (linear range).

    With F = C·α + G·γ, M_a = C_M·α + M_γ·γ and α = θ + σ(D·F + T·M_a) for a kinematic slip
    θ, F = [C·θ + (G + σ·T·(C·M_γ − G·C_M))·γ] / (1 − σ(D·C + T·C_M)): the effective cornering
    compliance is 1/C − σ(D + T·C_M/C) per tyre (Milliken & Milliken 1995, ch. 7; Gillespie
    1992, ch. 6). A torque t·F (pneumatic trail on the whole force) has M_γ = t·G.

    Parameters
    ----------
    cornering_stiffness : array_like
        C [N/rad].
    camber_stiffness : array_like
        G [N/rad].
    aligning_stiffness : array_like
        C_M [N·m/rad].
    lateral_force_steer : array_like
        D [rad/N].
    aligning_torque_steer : array_like
        T [rad/(N·m)].
    sign : float
        σ [-] of :func:`compliance_steer`.
    aligning_camber_stiffness : array_like
        M_γ [N·m/rad].

    Returns
    -------
    tuple of ndarray
        Effective (cornering, camber) stiffness [N/rad].
    """
    c, g, cm = cornering_stiffness, camber_stiffness, aligning_stiffness
    den = 1.0 - sign * (lateral_force_steer * c + aligning_torque_steer * cm)
    g_eff = g + sign * aligning_torque_steer * (c * aligning_camber_stiffness - g * cm)
    return c / den, g_eff / den


def axle_parameters(vehicle) -> tuple[AxleParameters, AxleParameters]:
    """The (front, rear) :class:`AxleParameters` of ``vehicle`` — the one place where the
    linear, quasi-linear and nonlinear models and the constraints get their axle data.

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle (parameters may be arrays over designs).
    """
    k = roll_stiffness(vehicle)
    loads = static_wheel_loads(vehicle)
    ms = sprung_masses(vehicle)
    mu = unsprung_masses(vehicle)
    hu = unsprung_heights(vehicle)
    tires = vehicle.axle_tires()
    out = []
    for i, (axle, k_axle) in enumerate(((vehicle.front, k.front), (vehicle.rear, k.rear))):
        tire = tires[i]
        c0 = tire.cornering_stiffness(loads[i])
        g0 = tire.camber_stiffness(loads[i], offsets=False)
        if axle.pneumatic_trail is not None:
            c_m, m_g = axle.pneumatic_trail * c0, axle.pneumatic_trail * g0
        elif tire.mz_given:
            c_m = tire.aligning_stiffness(loads[i])
            h = 1e-4  # dM_a/dγ at zero slip by a central difference (M_a = −M_z)
            m_g = (tire.aligning_moment(loads[i], 0.0, -h, offsets=False)
                   - tire.aligning_moment(loads[i], 0.0, h, offsets=False)) / (2 * h)
        else:
            c_m, m_g = 0.0 * c0, 0.0 * c0
        out.append(AxleParameters(
            track=axle.track,
            roll_stiffness=k_axle,
            roll_damping=roll_damping(axle.damper_rate, axle.damper_motion_ratio, axle.track),
            static_load=loads[i],
            sprung_mass=ms[i],
            unsprung_mass=mu[i],
            unsprung_cg_height=hu[i],
            roll_center_height=axle.roll_center_height,
            roll_steer=axle.roll_steer,
            roll_camber=axle.roll_camber,
            tire=tire,
            cornering_stiffness=c0,
            camber_stiffness=g0,
            steer_sign=-1.0 if i == 0 else 1.0,
            lateral_force_steer=axle.lateral_force_steer,
            aligning_torque_steer=axle.aligning_torque_steer,
            pneumatic_trail=axle.pneumatic_trail,
            aligning_stiffness=c_m,
            aligning_camber_stiffness=m_g,
        ))
    return out[0], out[1]
