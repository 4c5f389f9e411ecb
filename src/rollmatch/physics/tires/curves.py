"""Tables of what a tyre does (``rollmatch tire``): Fy and Mz against slip, stiffnesses and
friction against load."""

from __future__ import annotations

import numpy as np

__all__ = ["tire_curves"]

def tire_curves(tire, loads=None, slips_deg=None):
    """Tables of what a tyre does, for ``rollmatch tire``.

    Parameters
    ----------
    tire : MagicFormulaTire
        The tyre.
    loads : array_like, optional
        Wheel loads of the slip curves [N]; default four loads across the file's FZMIN–FZMAX
        (else 0.5–2 × FNOMIN).
    slips_deg : array_like, optional
        Slip angles [deg]; default across ALPMIN–ALPMAX (else ±15°).

    Returns
    -------
    curves : pandas.DataFrame
        ``fz_n, alpha_deg, fy_n, mz_nm, mz_mfeval_nm`` (Mz with the book's and MFeval's residual
        torque, :meth:`~rollmatch.physics.tires.MagicFormulaTire.aligning_moment`; NaN where the
        file has no Mz coefficients).
    load : pandas.DataFrame
        Against load: ``fz_n, cornering_stiffness_n_per_rad, friction_coefficient,
        camber_stiffness_n_per_rad, aligning_stiffness_nm_per_rad, pneumatic_trail_mm``.
    """
    import pandas as pd

    fz0 = tire.fnomin * tire.lfzo
    lo = tire.limit("FZMIN") or 0.25 * fz0
    hi = tire.limit("FZMAX") or 2.0 * fz0
    lo, hi = max(lo, 0.1 * fz0), min(hi, 3.0 * fz0)
    if loads is None:
        loads = np.linspace(max(lo, 0.5 * fz0), min(hi, 2.0 * fz0), 4)
    if slips_deg is None:
        amax = np.rad2deg(min(abs(tire.limit("ALPMIN") or np.deg2rad(15)),
                              abs(tire.limit("ALPMAX") or np.deg2rad(15))))
        slips_deg = np.linspace(-amax, amax, 121)
    fz, a = np.meshgrid(np.asarray(loads, float), np.asarray(slips_deg, float), indexing="ij")
    alpha = np.deg2rad(a)
    nan = np.full(fz.shape, np.nan)
    mz = tire.aligning_moment(fz, alpha) if tire.mz_given else nan
    mz_mfeval = tire.aligning_moment(fz, alpha, residual="mfeval") if tire.mz_given else nan
    curves = pd.DataFrame({"fz_n": fz.ravel(), "alpha_deg": a.ravel(),
                           "fy_n": np.asarray(tire.lateral_force(fz, alpha)).ravel(),
                           "mz_nm": np.asarray(mz).ravel(),
                           "mz_mfeval_nm": np.asarray(mz_mfeval).ravel()})
    f = np.linspace(lo, hi, 60)
    ks = np.asarray(tire.aligning_stiffness(f)) if tire.mz_given else np.full(f.shape, np.nan)
    load = pd.DataFrame({
        "fz_n": f,
        "cornering_stiffness_n_per_rad": tire.cornering_stiffness(f),
        "friction_coefficient": tire.friction_coefficient(f),
        "camber_stiffness_n_per_rad": tire.camber_stiffness(f, offsets=False),
        "aligning_stiffness_nm_per_rad": ks,
        "pneumatic_trail_mm": ks / np.asarray(tire.cornering_stiffness(f)) * 1e3,
    })
    return curves, load
