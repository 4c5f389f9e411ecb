"""Suspension kinematics at design height as metrics, per axle and batched over designs: the
kinematic objectives and constraints of a study whose variables move hardpoints (a study
file's ``[constraints]`` bounds any of them, e.g. ``front_roll_center_height_mm = [60, 90]``:
a target is a narrow band).

Values (``<axle>_`` + key), from the axle's lumped values, which an axle with hardpoints
derives from them in every design (:func:`rollmatch.physics.kinematics.lumped_kinematics`):

* ``roll_center_height_mm``: the roll centre's height h_rc [mm];
* ``camber_gain_deg_per_m``: dγ/dz per metre of bump travel [deg/m], γ + top of the wheel
  out, from the roll camber ε = 1 + (dγ/dz)·t/2 (a double wishbone's is negative: negative
  camber in bump);
* ``toe_gain_deg_per_m``: the bump steer dδ/dz [deg/m], from the roll steer (front
  ε_s = −(dδ/dz)·t/2, rear +(dδ/dz)·t/2, toe-in positive);
* ``spring_motion_ratio``: spring travel per wheel travel [-];
* ``roll_center_migration_mm_per_mm``: |dh_rc/dz|, the roll centre's height change per
  wheel travel in heave (both wheels), by central differences over ±``travel_mm`` of the
  re-solved corner [mm/mm]: needs the axle's hardpoints (NaN with a note without them).

References
----------
.. [1] Milliken, W. F. and Milliken, D. L., Race Car Vehicle Dynamics, SAE 1995, ch. 17
   (roll centre, camber and toe gains).
"""

from __future__ import annotations

import numpy as np

from rollmatch.core.errors import InputError, Range, check_settings, setting_defaults
from rollmatch.core.registry import MetricSpec, ProcedureSpec, register_metric, register_procedure
from rollmatch.core.results import TestResult

__all__ = ["kinematic_metrics", "KINEMATICS_SETTINGS"]

#: the procedure's settings, their defaults and ranges (file units)
KINEMATICS_SETTINGS = {
    "travel_mm": (5.0, Range(0.5, 50.0, "heave of the roll-centre migration's central "
                                        "difference [mm]")),
}


def kinematic_metrics(vehicle, designs=None, *, travel_mm=5.0, strict=True):
    """Roll-centre height and migration, camber and toe gains and the spring motion ratio of
    both axles at design height (module docstring), batched over designs.

    Parameters
    ----------
    vehicle : Vehicle
        From :func:`rollmatch.load_vehicle` (a batch of vehicles allowed: hardpoints moved
        per design, :meth:`~rollmatch.inputs.vehicle.Vehicle.with_params`).
    designs : array_like, shape (N, 4), optional
        Design rows (front/rear spring [N/mm], front/rear bar [N·m/rad]); they do not move
        the kinematics, only the batch.
    travel_mm : float
        Half the heave of the migration's central difference [mm].
    strict : bool
        Accepted for the procedure's signature (a value that cannot be computed is NaN with
        a note either way).

    Returns
    -------
    TestResult
        ``procedure="kinematics"``, ``values`` ``{front,rear}_roll_center_height_mm``,
        ``_camber_gain_deg_per_m``, ``_toe_gain_deg_per_m``, ``_spring_motion_ratio``,
        ``_roll_center_migration_mm_per_mm`` (N,).
    """
    from rollmatch.inputs.vehicle import as_batch
    from rollmatch.physics.kinematics import solve_kinematics

    st = check_settings(KINEMATICS_SETTINGS, travel_mm=travel_mm)
    veh, scalar = as_batch(vehicle, designs)
    n = veh.batch_shape[0]
    values, notes = {}, {}
    h = st["travel_mm"] * 1e-3
    for ax, sign in (("front", -1.0), ("rear", 1.0)):
        a = getattr(veh, ax)
        half = 0.5 * np.asarray(a.track, dtype=float)
        full = np.ones(n)
        values[f"{ax}_roll_center_height_mm"] = full * a.roll_center_height * 1e3
        values[f"{ax}_camber_gain_deg_per_m"] = full * np.rad2deg((a.roll_camber - 1.0) / half)
        values[f"{ax}_toe_gain_deg_per_m"] = full * np.rad2deg(sign * a.roll_steer / half)
        values[f"{ax}_spring_motion_ratio"] = full * a.spring_motion_ratio
        key = f"{ax}_roll_center_migration_mm_per_mm"
        corner = (veh.hardpoints or {}).get(ax)
        if corner is None:
            values[key] = np.full(n, np.nan)
            notes[key] = np.full(n, f"needs [{ax}.hardpoints] (the axle's kinematics are "
                                    "typed in)", dtype=object)
            continue
        if n == 0:  # an empty batch: nothing to solve
            values[key] = np.zeros(0)
            continue
        k = solve_kinematics(corner, np.array([-h, 0.0, h]), path="numpy")
        rc = np.asarray(k.roll_center_height, dtype=float)
        values[key] = full * np.abs(rc[..., 2] - rc[..., 0]) / (2 * h)

    def squeeze(v):
        return v[0] if scalar else v

    return TestResult(procedure="kinematics", model="kinematics",
                      values={k: squeeze(v) for k, v in values.items()},
                      settings=st, notes={k: squeeze(v) for k, v in notes.items()})


def _run(vehicle, designs=None, model="kinematics", strict=True, **settings):
    if model not in ("kinematics", "linear", "quasi-linear", "nonlinear"):
        raise InputError("model", model, "the suspension kinematics have no fidelity")
    return kinematic_metrics(vehicle, designs, strict=strict, **settings)


register_procedure(ProcedureSpec(
    "kinematics", "Suspension kinematics at design height", _run,
    settings=setting_defaults(KINEMATICS_SETTINGS), models=("kinematics",),
    description="roll-centre height and migration, camber and toe gains, motion ratio",
    check=lambda **kw: check_settings(KINEMATICS_SETTINGS,
                                      **(setting_defaults(KINEMATICS_SETTINGS) | kw)),
    standard=False))
for _ax in ("front", "rear"):
    for _key, _unit, _label, _desc in (
        ("roll_center_height_mm", "mm", "roll-centre height [mm]",
         "height of the axle's roll centre at design height"),
        ("camber_gain_deg_per_m", "deg/m", "camber gain [deg/m]",
         "camber change per metre of wheel travel at design height"),
        ("toe_gain_deg_per_m", "deg/m", "toe gain (bump steer) [deg/m]",
         "toe change per metre of wheel travel at design height (toe-in positive)"),
        ("spring_motion_ratio", "-", "spring motion ratio [-]",
         "spring travel per wheel travel at design height"),
        ("roll_center_migration_mm_per_mm", "mm/mm", "roll-centre migration [mm/mm]",
         "magnitude of d(roll-centre height)/d(wheel travel) in heave, from the hardpoints"),
    ):
        register_metric(MetricSpec(f"{_ax}_{_key}", _unit, f"{_ax} {_label}", 1.0,
                                   "kinematics", None, _desc))
