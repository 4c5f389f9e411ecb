"""Parts: an anti-roll bar and a coil spring from their geometry, their rates and stresses.

The anti-roll bar is a round bar, solid or tubular, twisted over its active length L between
two rigid lever arms of length a, whose ends the drop links move; the links sit a lateral
distance s apart. A body roll φ moves the link ends ±φ·s/2 (a bar motion ratio of 1: the
links move as the body at the wheels' lateral position s), which twists the bar by
θ = φ·s/a. The torque is T = G·J·θ/L, each link carries F = T/a, and the roll moment of the
two is F·s, so the bar's roll stiffness at the links is

    K_φ = G·J·s² / (L·a²),   J = π (d⁴ − dᵢ⁴) / 32,   dᵢ = d − 2t  (solid: dᵢ = 0),

and its largest shear stress, at the outer fibre of the twisted section, τ = T·(d/2)/J =
G·θ·d/(2L). The coil spring (helical compression, round wire d, mean coil diameter D, n active
coils) has the rate k = G·d⁴/(8·D³·n) and, at a force F, the largest shear stress
τ = K_W·8·F·D/(π·d³) with Wahl's factor K_W = (4C − 1)/(4C − 4) + 0.615/C, C = D/d (the
direct-shear and curvature correction of the inner fibre).

All SI: lengths [m], G [Pa], angles [rad], forces [N]; arrays broadcast over designs.

References
----------
Budynas, R. G., Nisbett, J. K. (2015). *Shigley's Mechanical Engineering Design*, 10th ed.,
McGraw-Hill: ch. 3 (torsion of round bars, solid and hollow: θ = T·L/(G·J), τ = T·r/J) and
ch. 10 (helical compression springs: the rate and the corrected shear stress).
Wahl, A. M. (1963). *Mechanical Springs*, 2nd ed., McGraw-Hill (the stress correction
factor).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "STEEL_SHEAR_MODULUS",
    "bar_polar_moment",
    "antiroll_bar_roll_stiffness",
    "antiroll_bar_stress",
    "coil_spring_rate",
    "wahl_factor",
    "coil_spring_stress",
    "spring_stress_at_travel",
]

#: spring steel's shear modulus G [Pa] (79.3 GPa: Shigley, ch. 10's table of spring wires)
STEEL_SHEAR_MODULUS = 79.3e9


def bar_polar_moment(diameter, wall=None):
    """Polar moment of area J of a round bar, solid or tubular [m⁴].

    Parameters
    ----------
    diameter : array_like
        Outer diameter d [m].
    wall : array_like, optional
        Wall thickness t of a tube [m]; None (or t >= d/2): solid.
    """
    d = np.asarray(diameter, dtype=float)
    if wall is None:
        inner = 0.0
    else:
        inner = np.clip(d - 2.0 * np.asarray(wall, dtype=float), 0.0, None)
    return np.pi * (d**4 - inner**4) / 32.0


def antiroll_bar_roll_stiffness(diameter, active_length, lever_arm, link_spacing,
                                shear_modulus=STEEL_SHEAR_MODULUS, wall=None):
    """Roll stiffness of an anti-roll bar at its links, K_φ = G·J·s²/(L·a²) [N·m/rad]
    (module docstring: the vehicle file's ``antiroll_bar_nm_per_rad``).

    Parameters
    ----------
    diameter : array_like
        Outer diameter d [m].
    active_length : array_like
        Length L of the twisted section [m].
    lever_arm : array_like
        Arm length a from the bar's axis to the link [m].
    link_spacing : array_like
        Lateral distance s between the two links [m].
    shear_modulus : array_like
        G [Pa] (default spring steel).
    wall : array_like, optional
        Wall thickness of a tubular bar [m]; None: solid.
    """
    J = bar_polar_moment(diameter, wall)
    a = np.asarray(lever_arm, dtype=float)
    s = np.asarray(link_spacing, dtype=float)
    return np.asarray(shear_modulus, dtype=float) * J * s**2 / (
        np.asarray(active_length, dtype=float) * a**2)


def antiroll_bar_stress(roll_angle, diameter, active_length, lever_arm, link_spacing,
                        shear_modulus=STEEL_SHEAR_MODULUS):
    """Largest shear stress of the bar's twisted section at a body roll angle,
    τ = G·θ·d/(2L) with θ = φ·s/a [Pa] (the same for a tube of that outer diameter).

    Parameters
    ----------
    roll_angle : array_like
        Body roll φ [rad].
    diameter, active_length, lever_arm, link_spacing : array_like
        As :func:`antiroll_bar_roll_stiffness` [m].
    shear_modulus : array_like
        G [Pa].
    """
    theta = np.asarray(roll_angle, dtype=float) * np.asarray(link_spacing, dtype=float) / \
        np.asarray(lever_arm, dtype=float)
    return np.asarray(shear_modulus, dtype=float) * np.abs(theta) * \
        np.asarray(diameter, dtype=float) / (2.0 * np.asarray(active_length, dtype=float))


def coil_spring_rate(wire_diameter, coil_diameter, active_coils,
                     shear_modulus=STEEL_SHEAR_MODULUS):
    """Rate of a helical compression spring, k = G·d⁴/(8·D³·n) [N/m].

    Parameters
    ----------
    wire_diameter : array_like
        Wire diameter d [m].
    coil_diameter : array_like
        Mean coil diameter D [m].
    active_coils : array_like
        Active coils n [-].
    shear_modulus : array_like
        G [Pa].
    """
    d = np.asarray(wire_diameter, dtype=float)
    D = np.asarray(coil_diameter, dtype=float)
    return np.asarray(shear_modulus, dtype=float) * d**4 / (
        8.0 * D**3 * np.asarray(active_coils, dtype=float))


def wahl_factor(index):
    """Wahl's stress correction factor K_W = (4C − 1)/(4C − 4) + 0.615/C [-].

    Parameters
    ----------
    index : array_like
        Spring index C = D/d [-] (> 1).
    """
    C = np.asarray(index, dtype=float)
    return (4.0 * C - 1.0) / (4.0 * C - 4.0) + 0.615 / C


def coil_spring_stress(force, wire_diameter, coil_diameter):
    """Largest shear stress of a helical spring's wire at a force,
    τ = K_W·8·F·D/(π·d³) [Pa].

    Parameters
    ----------
    force : array_like
        Axial spring force F [N].
    wire_diameter : array_like
        d [m].
    coil_diameter : array_like
        Mean coil diameter D [m].
    """
    d = np.asarray(wire_diameter, dtype=float)
    D = np.asarray(coil_diameter, dtype=float)
    return wahl_factor(D / d) * 8.0 * np.abs(np.asarray(force, dtype=float)) * D / (np.pi * d**3)


def spring_stress_at_travel(rate, static_force, travel, motion_ratio, wire_diameter,
                            coil_diameter):
    """The spring's largest shear stress at a wheel travel in bump from design height: the
    force F = F_static + k·(travel·MR) through :func:`coil_spring_stress` [Pa].

    Parameters
    ----------
    rate : array_like
        Spring rate k [N/m].
    static_force : array_like
        Spring force at design height [N] (the corner's sprung load / MR).
    travel : array_like
        Wheel travel [m].
    motion_ratio : array_like
        Spring travel per wheel travel MR [-].
    wire_diameter, coil_diameter : array_like
        d, D [m].
    """
    force = np.asarray(static_force, float) + np.asarray(rate, float) * np.asarray(
        travel, float) * np.asarray(motion_ratio, float)
    return coil_spring_stress(force, wire_diameter, coil_diameter)
