"""Tyre lateral force: Magic Formula (Pacejka 2006) and linear tyres, and the axle's
describing-function cornering stiffness.

Axis and sign convention of rollmatch
-------------------------------------
Every force, stiffness and angle this module returns or accepts is in **rollmatch's
convention**:

* the slip angle ``alpha`` [rad] is the wheel heading minus the direction of travel of the wheel
  centre;
* the inclination (camber) angle ``gamma`` [rad] is the lean of the wheel towards the side of
  positive lateral force;
* a positive ``alpha`` and a positive ``gamma`` both give a **positive** lateral force, so the
  cornering stiffness ``K_ya``, the peak factor ``D`` and the camber stiffness are positive for a
  normal tyre.

The Magic Formula coefficients are used **with the signs printed in Pacejka, "Tyre and Vehicle
Dynamics", 2nd ed. (2006), Table A3.1** (the book's adapted axis system, in which ``PDY1`` and
``PKY1`` are negative). The formulae below are evaluated exactly as in the book, giving the
book's force ``F_book``, and the conversion is one sign flip of the output:

    F_rollmatch(alpha, gamma) = -F_book(alpha, gamma)

with the same ``alpha`` and ``gamma`` inserted on both sides. For the 205/60R15 reference tyre
this gives ``K_ya = -PKY1*Fz0'*sin(2*atan(Fz/(PKY2*Fz0')))`` > 0 (46.0 kN/rad at 4 kN), a positive
peak ``|D|`` and a positive camber stiffness (about 5.6 kN/rad at 4 kN). A coefficient set in
another axis system (e.g. a TYDEX/ISO MF-Tyre file) must be brought to the book's signs before
it is used here; check that :meth:`MagicFormulaTire.cornering_stiffness` and
:meth:`MagicFormulaTire.camber_stiffness` come out positive.

Magic Formula, lateral force in pure side slip (book eqs. 4.E1-4.E4, 4.E19-4.E28)
------------------------------------------------------------------------------------
Turn slip, pressure and speed effects are left out (all zeta = 1, lambda*_muy = lambda_muy)::

    Fz0'  = FNOMIN * LFZO                                                   (4.E1)
    dfz   = (Fz - Fz0') / Fz0'                                              (4.E2a)
    a*    = tan(alpha)                                                      (4.E3, Vcx > 0)
    g*    = sin(gamma)                                                      (4.E4)
    Fy    = D sin[C atan{B ay - E (B ay - atan(B ay))}] + SVy               (4.E19)
    ay    = a* + SHy                                                        (4.E20)
    C     = PCY1 * LCY                                                      (4.E21)
    D     = mu_y * Fz                                                       (4.E22)
    mu_y  = (PDY1 + PDY2 dfz) (1 - PDY3 g*^2) LMUY                          (4.E23)
    E     = (PEY1 + PEY2 dfz) {1 - (PEY3 + PEY4 g*) sgn(ay)} LEY  (<= 1)    (4.E24)
    K_ya  = PKY1 Fz0' sin[PKY4 atan{Fz / ((PKY2 + PKY5 g*^2) Fz0')}]
            (1 - PKY3 |g*|) LKY                                             (4.E25)
    B     = K_ya / (C D)                                                    (4.E26)
    SHy   = (PHY1 + PHY2 dfz) LHY + PHY3 g* LGAY                            (4.E27)
    SVy   = Fz {(PVY1 + PVY2 dfz) LVY + (PVY3 + PVY4 dfz) g* LGAY} LMUY     (4.E28)

The 2006 book has ``PKY4 = 2`` and no ``PKY5`` (the MF 6.1 form of 4.E25 is used; with the
defaults ``PKY4 = 2``, ``PKY5 = 0`` it is the book's). ``LGAY`` is the book's lambda_Kyg: it
scales the camber terms of SHy and SVy only (MF-Tyre 5.2 multiplies gamma by it everywhere;
the two agree for ``LGAY = 1``). The slip enters through ``a* = tan(alpha)`` as in the book,
so ``|alpha| < pi/2`` (forward rolling) is assumed; for the small angles of handling
``tan(alpha) = alpha`` to within ``alpha^2/3``.

A wheel with ``Fz <= 0`` (lifted) gives zero force: the load is clipped at 0, where ``D``,
``K_ya`` and ``SVy`` all vanish continuously; ``B`` is guarded where ``C D = 0``.

``offsets=False`` gives the symmetric tyre that the linearised models use: SHy = SVy = 0 and
the sign-dependent part of E (``PEY3``, ``PEY4``) dropped, so that ``Fy(-alpha) = -Fy(alpha)``
exactly. Its slope at ``alpha = 0`` is ``K_ya`` and its peak ``|D|``; it has no camber thrust.

References
----------
.. [1] H. B. Pacejka, *Tyre and Vehicle Dynamics*, 2nd ed. Oxford: Butterworth-Heinemann,
   2006, ch. 4 (eqs. 4.E1-4.E28, 4.E31-4.E49) and Table A3.1.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from rollmatch.core.errors import InputError, Range

__all__ = ["MagicFormulaTire", "REQUIRED_COEFFICIENTS", "SCALING_FACTORS", "TIR_RANGES",
           "FITTYP_VERSIONS", "LIMIT_KEYS", "RESIDUAL_FORMS"]

#: the residual torque's forms of :meth:`MagicFormulaTire.aligning_moment`: the book's pure
#: slip (4.E36, the models'), MFeval 4.3.1's output at zero longitudinal slip
RESIDUAL_FORMS = ("book", "mfeval")

#: Coefficients that a .tir file must give (upper-case .tir names).
REQUIRED_COEFFICIENTS = ("FNOMIN", "PCY1", "PDY1", "PKY1", "PKY2")

#: Optional coefficients and their defaults when a .tir file does not give them.
_OPTIONAL_COEFFICIENTS = {
    "UNLOADED_RADIUS": 0.3,
    "PDY2": 0.0,
    "PDY3": 0.0,
    "PEY1": 0.0,
    "PEY2": 0.0,
    "PEY3": 0.0,
    "PEY4": 0.0,
    "PKY3": 0.0,
    "PKY4": 2.0,
    "PKY5": 0.0,
    "PHY1": 0.0,
    "PHY2": 0.0,
    "PHY3": 0.0,
    "PVY1": 0.0,
    "PVY2": 0.0,
    "PVY3": 0.0,
    "PVY4": 0.0,
    # MF 6.1 / 6.2 lateral: camber stiffness, curvature with camber, inflation pressure
    "PKY6": 0.0,
    "PKY7": 0.0,
    "PEY5": 0.0,
    "PPY1": 0.0,
    "PPY2": 0.0,
    "PPY3": 0.0,
    "PPY4": 0.0,
    "PPY5": 0.0,
    # aligning moment (pure slip), MF 5.2 and 6.x; QBZ1 absent: no Mz in the file
    **{k: 0.0 for k in ("QBZ1", "QBZ2", "QBZ3", "QBZ4", "QBZ5", "QBZ9", "QBZ10", "QCZ1",
                        "QDZ1", "QDZ2", "QDZ3", "QDZ4", "QDZ6", "QDZ7", "QDZ8", "QDZ9", "QDZ10",
                        "QDZ11", "QEZ1", "QEZ2", "QEZ3", "QEZ4", "QEZ5", "QHZ1", "QHZ2", "QHZ3",
                        "QHZ4", "PPZ1", "PPZ2")},
    # operating conditions (MF 6.x): nominal and inflation pressure [Pa]
    "NOMPRES": 0.0,
    "INFLPRES": 0.0,
}
#: validity ranges of the fit (absent: unlimited)
LIMIT_KEYS = ("FZMIN", "FZMAX", "ALPMIN", "ALPMAX", "CAMMIN", "CAMMAX", "PRESMIN", "PRESMAX")
#: FITTYP values and the Magic Formula version they stand for (MF 6.2's pure lateral slip and
#: aligning moment are MF 6.1's)
FITTYP_VERSIONS = {6: "5.2", 21: "5.2", 52: "5.2", 61: "6.1", 62: "6.2"}

#: The user scaling factors (lambda) of the lateral force, all 1 by default.
SCALING_FACTORS = ("LFZO", "LCY", "LMUY", "LEY", "LKY", "LHY", "LVY", "LGAY", "LKYC", "LTR",
                   "LRES", "LKZC")

#: Physical range of every coefficient the reader takes (book signs, SI). Generous: the
#: published MF 5.2 lateral fits of passenger-car, truck and racing tyres lie well inside; a
#: mistyped exponent or unit (1e308, a load in kN) is caught here, not as an overflow deep in
#: the model.
TIR_RANGES = {
    "FNOMIN": Range(100, 1e5, "nominal load [N]: 0.1 kN (kart) to 100 kN (truck)"),
    "UNLOADED_RADIUS": Range(0.1, 2.0, "free tyre radius [m]"),
    "PCY1": Range(0.1, 10, "shape factor C, typically 1.2-1.8"),
    "PDY1": Range(-10, 10, "friction coefficient at the nominal load (book sign: negative)"),
    "PDY2": Range(-10, 10, "load dependence of friction"),
    "PDY3": Range(-100, 100, "camber dependence of friction"),
    "PEY1": Range(-100, 100, "curvature factor"),
    "PEY2": Range(-100, 100, "load dependence of curvature"),
    "PEY3": Range(-100, 100, "asymmetry of curvature"),
    "PEY4": Range(-100, 100, "camber dependence of curvature asymmetry"),
    "PKY1": Range(-1000, 1000, "cornering stiffness / nominal load (book sign: negative)"),
    "PKY2": Range(0.01, 100, "load at the cornering-stiffness maximum / nominal load"),
    "PKY3": Range(-10, 10, "camber dependence of cornering stiffness"),
    "PKY4": Range(0.1, 10, "curvature of the stiffness-load curve (MF 6.1; book 2)"),
    "PKY5": Range(-100, 100, "camber dependence of the load at the maximum (MF 6.1)"),
    "PHY1": Range(-1, 1, "horizontal shift [rad]"),
    "PHY2": Range(-1, 1, "load dependence of the horizontal shift [rad]"),
    "PHY3": Range(-10, 10, "camber dependence of the horizontal shift"),
    "PVY1": Range(-10, 10, "vertical shift / load"),
    "PVY2": Range(-10, 10, "load dependence of the vertical shift"),
    "PVY3": Range(-100, 100, "camber dependence of the vertical shift"),
    "PVY4": Range(-100, 100, "load-camber dependence of the vertical shift"),
    **{k: Range(0.01, 100, "a scaling factor: 1 = as fitted")
       for k in ("LFZO", "LCY", "LMUY", "LKY")},
    "LEY": Range(0, 100, "a scaling factor: 1 = as fitted, 0 = no curvature"),
    **{k: Range(0, 100, "a scaling factor: 1 = as fitted, 0 = off")
       for k in ("LHY", "LVY", "LGAY", "LKYC", "LTR", "LRES", "LKZC")},
    "PKY6": Range(-100, 100, "camber stiffness / load (MF 6.x)"),
    "PKY7": Range(-100, 100, "load dependence of the camber stiffness (MF 6.x)"),
    "PEY5": Range(-1000, 1000, "camber-squared dependence of curvature (MF 6.x)"),
    **{k: Range(-100, 100, "inflation-pressure dependence (MF 6.x)")
       for k in ("PPY1", "PPY2", "PPY3", "PPY4", "PPY5", "PPZ1", "PPZ2")},
    **{k: Range(-1000, 1000, "aligning-moment coefficient")
       for k in ("QBZ1", "QBZ2", "QBZ3", "QBZ4", "QBZ5", "QBZ9", "QBZ10", "QDZ1", "QDZ2",
                 "QDZ3", "QDZ4", "QDZ6", "QDZ7", "QDZ8", "QDZ9", "QDZ10", "QDZ11", "QEZ1", "QEZ2",
                 "QEZ3", "QEZ4", "QEZ5", "QHZ1", "QHZ2", "QHZ3", "QHZ4")},
    "QCZ1": Range(0, 10, "shape factor of the pneumatic trail"),
    "NOMPRES": Range(0, 2e6, "nominal inflation pressure [Pa] (0: not given)"),
    "INFLPRES": Range(0, 2e6, "inflation pressure [Pa] (0: not given)"),
    "FITTYP": Range(0, 1000, "Magic Formula version number"),
    **{k: Range(-1e7, 1e7, "validity range of the fit (SI)") for k in LIMIT_KEYS},
}

#: the epsilon of 4.E27/4.E38 that keeps S_Hy finite where K_ya = 0 [N/rad]
_EPS_K = 1e-6

_KNOWN_KEYS = (*REQUIRED_COEFFICIENTS, *_OPTIONAL_COEFFICIENTS, *SCALING_FACTORS, *LIMIT_KEYS,
               "FITTYP")


def _as_float_array(x) -> np.ndarray:
    return np.asarray(x, dtype=float)


def _out(x: np.ndarray):
    """0-d arrays become numpy scalars, everything else stays an array."""
    return x[()]


# ---------------------------------------------------------------------------------------------
# Magic Formula tyre
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True, kw_only=True)
class MagicFormulaTire:
    """Magic Formula lateral pure-slip tyre (Pacejka 2006), forces in rollmatch's convention.

    The coefficients carry the signs of the book's Table A3.1 (see the module docstring); the
    methods return forces and stiffnesses in rollmatch's convention (``-F_book``). All methods
    broadcast over array arguments of any shape.

    Parameters
    ----------
    fnomin : float
        Nominal wheel load FNOMIN [N], > 0.
    unloaded_radius : float
        Unloaded tyre radius [m], > 0.
    pcy1 : float
        Shape factor C [-], > 0.
    pdy1, pdy2 : float
        Peak friction mu_y at Fz0' and its variation with dfz [-].
    pdy3 : float
        Variation of mu_y with camber squared [1/rad^2].
    pey1, pey2 : float
        Curvature factor E at Fz0' and its variation with dfz [-].
    pey3 : float
        Asymmetry of E with the sign of the slip [-].
    pey4 : float
        Variation of the asymmetry of E with camber [1/rad].
    pky1 : float
        Maximum of K_ya / Fz0' [-] (negative in the book's signs).
    pky2 : float
        Load (in units of Fz0') at which K_ya peaks when ``pky4 = 2`` [-], > 0.
    pky3 : float
        Variation of K_ya with |camber| [1/rad].
    pky4 : float
        Curvature of K_ya(Fz) [-] (2 in the book).
    pky5 : float
        Variation of the peak load of K_ya with camber squared [1/rad^2].
    phy1, phy2 : float
        Horizontal shift S_Hy at Fz0' [rad] and its variation with dfz [rad].
    phy3 : float
        Variation of S_Hy with camber [-].
    pvy1, pvy2 : float
        Vertical shift S_Vy / Fz at Fz0' and its variation with dfz [-].
    pvy3, pvy4 : float
        Variation of S_Vy / Fz with camber, and of that with dfz [1/rad].
    pky6, pky7 : float
        MF 6.x camber stiffness K_yg0 / Fz at Fz0' and its variation with dfz [1/rad].
    pey5 : float
        MF 6.x variation of E with camber squared [1/rad^2].
    ppy1, ppy2, ppy3, ppy4, ppy5 : float
        MF 6.x inflation-pressure dependence of K_ya, of its peak load, of mu_y (linear,
        quadratic) and of K_yg0 [-].
    qbz1, qbz2, qbz3, qbz4, qbz5, qbz9, qbz10, qcz1, qdz1, qdz2, qdz3, qdz4, qdz6, qdz7, qdz8, qdz9, qdz10, qdz11, qez1, qez2, qez3, qez4, qez5, qhz1, qhz2, qhz3, qhz4 : float
        Aligning-moment coefficients (pneumatic trail B_t, C_t, D_t, E_t, S_Ht; residual
        torque B_r, D_r) [-], as printed in the file (4.E31-4.E49).
    ppz1, ppz2 : float
        MF 6.x inflation-pressure dependence of the trail and of the residual torque [-].
    nompres, inflpres : float
        MF 6.x nominal and operating inflation pressure [Pa] (0: not given; the operating
        pressure defaults to the nominal one).
    lfzo, lcy, lmuy, ley, lky, lhy, lvy, lgay, lkyc, ltr, lres, lkzc : float
        User scaling factors [-] of Fz0, C, mu_y, E, K_ya, S_Hy, S_Vy, the MF 5.2 camber terms,
        the MF 6.x camber stiffness, the pneumatic trail, the residual torque and its camber
        part; ``lfzo`` > 0.
    mf_version : {"5.2", "6.1", "6.2"}
        Magic Formula version of the equations (from the file's ``FITTYP``).
    limits : tuple of (str, float)
        The file's validity ranges (``FZMIN``, ``FZMAX``, ``ALPMIN``, ... in SI) that it gives.
    mz_given : bool
        Whether the file gives aligning-moment coefficients (QBZ1, QCZ1, QDZ1).
    source : str
        Where the coefficients came from (file name), used in error messages.
    """

    fnomin: float
    unloaded_radius: float = 0.3
    pcy1: float
    pdy1: float
    pdy2: float = 0.0
    pdy3: float = 0.0
    pey1: float = 0.0
    pey2: float = 0.0
    pey3: float = 0.0
    pey4: float = 0.0
    pky1: float
    pky2: float
    pky3: float = 0.0
    pky4: float = 2.0
    pky5: float = 0.0
    phy1: float = 0.0
    phy2: float = 0.0
    phy3: float = 0.0
    pvy1: float = 0.0
    pvy2: float = 0.0
    pvy3: float = 0.0
    pvy4: float = 0.0
    pky6: float = 0.0
    pky7: float = 0.0
    pey5: float = 0.0
    ppy1: float = 0.0
    ppy2: float = 0.0
    ppy3: float = 0.0
    ppy4: float = 0.0
    ppy5: float = 0.0
    qbz1: float = 0.0
    qbz2: float = 0.0
    qbz3: float = 0.0
    qbz4: float = 0.0
    qbz5: float = 0.0
    qbz9: float = 0.0
    qbz10: float = 0.0
    qcz1: float = 0.0
    qdz1: float = 0.0
    qdz2: float = 0.0
    qdz3: float = 0.0
    qdz4: float = 0.0
    qdz6: float = 0.0
    qdz7: float = 0.0
    qdz8: float = 0.0
    qdz9: float = 0.0
    qdz10: float = 0.0
    qdz11: float = 0.0
    qez1: float = 0.0
    qez2: float = 0.0
    qez3: float = 0.0
    qez4: float = 0.0
    qez5: float = 0.0
    qhz1: float = 0.0
    qhz2: float = 0.0
    qhz3: float = 0.0
    qhz4: float = 0.0
    ppz1: float = 0.0
    ppz2: float = 0.0
    nompres: float = 0.0
    inflpres: float = 0.0
    lfzo: float = 1.0
    lcy: float = 1.0
    lmuy: float = 1.0
    ley: float = 1.0
    lky: float = 1.0
    lhy: float = 1.0
    lvy: float = 1.0
    lgay: float = 1.0
    lkyc: float = 1.0
    ltr: float = 1.0
    lres: float = 1.0
    lkzc: float = 1.0
    mf_version: str = "5.2"
    limits: tuple = ()
    mz_given: bool = False
    source: str = "<memory>"

    def __post_init__(self):
        if self.mf_version not in ("5.2", "6.1", "6.2"):
            raise InputError(f"{self.source}: FITTYP", self.mf_version,
                             "unknown Magic Formula version (rollmatch reads 5.2, 6.1, 6.2)")
        object.__setattr__(self, "limits", tuple((str(k), float(v)) for k, v in self.limits))
        for f in dataclasses.fields(self):
            if f.name in ("source", "mf_version", "limits", "mz_given"):
                continue
            value = getattr(self, f.name)
            field = f"{self.source}: {f.name.upper()}"
            if f.name.upper() in SCALING_FACTORS and np.ndim(value) == 1:
                # a scaling factor over a batch of designs (a study's tyre variable)
                arr = np.asarray(value, dtype=float)
                if not np.all(np.isfinite(arr)):
                    raise InputError(field, value, "must be finite")
                object.__setattr__(self, f.name, arr)
                continue
            try:
                number = float(value)
            except (TypeError, ValueError):
                raise InputError(field, value, "must be a real number") from None
            if not math.isfinite(number):
                raise InputError(field, value, "must be finite")
            object.__setattr__(self, f.name, number)
        for name, rule in (
            ("fnomin", "nominal load must be > 0 [N]"),
            ("unloaded_radius", "must be > 0 [m]"),
            ("pcy1", "shape factor C must be > 0"),
            ("pky2", "must be > 0"),
            ("lfzo", "must be > 0"),
        ) + ((("nompres", "NOMPRES (nominal inflation pressure) must be > 0 for MF 6.x [Pa]"),)
             if self.mf_version != "5.2" and self.inflpres else ()):
            if not np.all(getattr(self, name) > 0):
                raise InputError(f"{self.source}: {name.upper()}", getattr(self, name), rule)

    # -- scaling ----------------------------------------------------------------------------
    def scaling(self) -> dict[str, float]:
        """The user scaling factors, ``{"LFZO": 1.0, "LCY": 1.0, ...}`` [-]."""
        return {name: getattr(self, name.lower()) for name in SCALING_FACTORS}

    @property
    def inflation_pressure(self) -> float:
        """Operating inflation pressure [Pa] (MF 6.x; the nominal one unless set; 0 for 5.2)."""
        return self.inflpres or self.nompres

    @property
    def dpi(self) -> float:
        """Normalised pressure change (p − p0)/p0 (4.E2b) [-]; 0 for MF 5.2."""
        if self.mf_version == "5.2" or not self.nompres:
            return 0.0
        return (self.inflation_pressure - self.nompres) / self.nompres

    def limit(self, key: str):
        """The file's validity limit ``key`` (e.g. ``"FZMAX"``) [SI], or None if not given.

        Parameters
        ----------
        key : str
            One of :data:`LIMIT_KEYS`.
        """
        return dict(self.limits).get(key.upper())

    def with_pressure(self, pressure_pa: float) -> MagicFormulaTire:
        """A copy at another inflation pressure (MF 6.x only).

        Parameters
        ----------
        pressure_pa : float
            Inflation pressure [Pa].
        """
        if self.mf_version == "5.2":
            raise InputError(f"{self.source}: INFLPRES", pressure_pa,
                             "an MF 5.2 tyre has no pressure terms; use an MF 6.1/6.2 file")
        if not (np.isfinite(pressure_pa) and pressure_pa > 0):
            raise InputError(f"{self.source}: INFLPRES", pressure_pa, "must be > 0 [Pa]")
        return dataclasses.replace(self, inflpres=float(pressure_pa))

    def with_scaling(self, **factors: float) -> MagicFormulaTire:
        """A copy with some scaling factors replaced.

        Parameters
        ----------
        **factors : float
            New values [-], by .tir name in either case, e.g. ``LKY=1.1`` or ``lmuy=0.9``.

        Returns
        -------
        MagicFormulaTire
            The modified copy (this tyre is unchanged).

        Raises
        ------
        InputError
            For a name that is not one of :data:`SCALING_FACTORS` (field: that name) or a value
            that is not a finite number (or ``LFZO <= 0``).
        """
        changes = {}
        for name, value in factors.items():
            if name.upper() not in SCALING_FACTORS:
                raise InputError(
                    name, value, f"unknown scaling factor (allowed: {', '.join(SCALING_FACTORS)})"
                )
            try:
                number = np.asarray(value, dtype=float)
            except (TypeError, ValueError):
                raise InputError(name, value, "must be a real number") from None
            if number.ndim > 1:
                raise InputError(name, value, "must be a number or a 1-D array over designs")
            if not np.all(np.isfinite(number)):
                raise InputError(name, value, "must be finite")
            if name.upper() == "LFZO" and not np.all(number > 0):
                raise InputError(name, value, "must be > 0")
            changes[name.lower()] = float(number) if number.ndim == 0 else number
        return dataclasses.replace(self, **changes)

    # -- the formula ------------------------------------------------------------------------
    def _load_terms(self, fz, gamma):
        """Clipped load, dfz, g* and the book-signed C, mu_y, D, K_ya (4.E1-4.E4, 4.E21-4.E25)."""
        fz = np.maximum(_as_float_array(fz), 0.0)  # wheel lift: no load (NaN propagates)
        gs = np.sin(_as_float_array(gamma))  # (4.E4)
        gs2 = gs * gs
        fz0 = self.fnomin * self.lfzo  # (4.E1)
        dfz = (fz - fz0) / fz0  # (4.E2a)
        c = self.pcy1 * self.lcy  # (4.E21)
        mu = (self.pdy1 + self.pdy2 * dfz) * ((1.0 - self.pdy3 * gs2) * self.lmuy)  # (4.E23)
        dpi = self.dpi
        if dpi:  # MF 6.x pressure terms (4.E23, 4.E25)
            mu = mu * (1.0 + self.ppy3 * dpi + self.ppy4 * dpi * dpi)
        d = mu * fz  # (4.E22)
        fz0p = fz0 * (1.0 + self.ppy2 * dpi) if dpi else fz0
        # (4.E25); atan2(Fz, x) = atan(Fz/x) for x > 0 without a division
        if self.pky4 == 2.0:  # sin(2·atan(q)) = 2q/(1 + q²): the same value, no transcendental
            q = fz / ((self.pky2 + self.pky5 * gs2) * fz0p)
            sin_term = (2.0 * q) / (1.0 + q * q)
        else:
            sin_term = np.sin(self.pky4 * np.arctan2(fz, (self.pky2 + self.pky5 * gs2) * fz0p))
        k1 = self.pky1 * fz0 * self.lky * ((1.0 + self.ppy1 * dpi) if dpi else 1.0)
        kya = k1 * sin_term * (1.0 - self.pky3 * np.abs(gs))
        return fz, dfz, gs, c, mu, d, kya

    @staticmethod
    def _stiffness_factor(kya, c, d):
        """B = K_ya / (C D) (4.E26), 0 where C D = 0 (then D = 0 and the force is S_Vy)."""
        cd = c * d
        return np.divide(kya, cd, out=np.zeros(np.broadcast_shapes(np.shape(kya), np.shape(cd))),
                         where=cd != 0)

    def lateral_force(self, fz, alpha, gamma=0.0, offsets: bool = True):
        """Lateral force of the tyre in pure side slip, rollmatch's sign convention.

        Parameters
        ----------
        fz : array_like
            Vertical wheel load [N]; ``<= 0`` (lifted wheel) gives zero force.
        alpha : array_like
            Slip angle [rad], ``|alpha| < pi/2``; positive gives a positive force.
        gamma : array_like, optional
            Inclination (camber) angle [rad]; positive (leaning towards positive force) gives a
            positive camber thrust. Default 0.
        offsets : bool, optional
            True (default): the full formula with the shifts S_Hy, S_Vy and the asymmetry of E.
            False: the symmetric tyre (without the zero-camber shifts PHY1, PHY2, PVY1, PVY2
            and without the sgn terms of E; the camber shifts PHY3, PVY3, PVY4 stay), odd in
            (``alpha``, ``gamma``), as used by the linearised and nonlinear vehicle models.

        Returns
        -------
        numpy.ndarray or numpy.float64
            Lateral force [N], broadcast shape of the arguments.
        """
        return self.lateral_force_from_tangent(fz, np.tan(_as_float_array(alpha)), gamma, offsets)

    def lateral_force_from_tangent(self, fz, tan_alpha, gamma=0.0, offsets: bool = True):
        """:meth:`lateral_force` with the slip given as tan α (the formula's α*, 4.E3) [-].

        The vehicle model has tan α in closed form from the wheel velocities, which saves two
        transcendental functions per wheel and step.
        """
        fz, dfz, gs, c, mu, d, kya = self._load_terms(fz, gamma)
        b = self._stiffness_factor(kya, c, d)
        alpha_star = _as_float_array(tan_alpha)  # (4.E3)
        e0 = (self.pey1 + self.pey2 * dfz) * self.ley
        fy = self._fy52 if self.mf_version == "5.2" else self._fy61
        fy_book = fy(fz, dfz, gs, c, d, kya, b, alpha_star, e0, offsets)[0]
        return _out(np.asarray(0.0 - fy_book, dtype=float))  # 0.0 - x: no -0.0

    def _fy52(self, fz, dfz, gs, c, d, kya, b, alpha_star, e0, offsets):
        """MF 5.2 lateral force (4.E19-4.E28) in the file's signs, and S_Hy, S_Vy."""
        if offsets:
            shy = (self.phy1 + self.phy2 * dfz) * self.lhy + self.phy3 * gs * self.lgay  # (4.E27)
            svy_load = (self.pvy1 + self.pvy2 * dfz) * self.lvy
            svy_camber = (self.pvy3 + self.pvy4 * dfz) * gs * self.lgay
            svy = fz * (svy_load + svy_camber) * self.lmuy  # (4.E28)
            alpha_y = alpha_star + shy  # (4.E20)
            e = e0 * (1.0 - (self.pey3 + self.pey4 * gs) * np.sign(alpha_y))  # (4.E24)
        else:  # symmetric tyre: camber shifts kept, the zero-camber offsets and sgn(E) dropped
            shy = (self.phy3 * self.lgay) * gs
            svy = (fz * gs) * (
                self.pvy3 * self.lgay * self.lmuy + (self.pvy4 * self.lgay * self.lmuy) * dfz
            )
            alpha_y = alpha_star + shy
            e = e0
        e = np.minimum(e, 1.0)  # (4.E24): E <= 1
        x = b * alpha_y
        fy = d * np.sin(c * np.arctan(x - e * (x - np.arctan(x)))) + svy  # (4.E19)
        return fy, shy, svy

    def _shifts61(self, fz, dfz, gs, kya, offsets):
        """MF 6.x S_Hy, S_Vy, S_Vyg and K_yg0 (4.E27-4.E30), book/file signs."""
        svyg = fz * (self.pvy3 + self.pvy4 * dfz) * gs * (self.lkyc * self.lmuy)  # (4.E28)
        kyg0 = fz * (self.pky6 + self.pky7 * dfz) * (1.0 + self.ppy5 * self.dpi) * self.lkyc
        kya_e = kya + _EPS_K * np.where(kya >= 0, 1.0, -1.0)
        shy = (kyg0 * gs - svyg) / kya_e  # (4.E27), camber part
        svy = svyg
        if offsets:
            shy = (self.phy1 + self.phy2 * dfz) * self.lhy + shy
            svy = fz * (self.pvy1 + self.pvy2 * dfz) * (self.lvy * self.lmuy) + svyg  # (4.E29)
        return shy, svy, svyg, kyg0

    def _fy61(self, fz, dfz, gs, c, d, kya, b, alpha_star, e0, offsets):
        """MF 6.x lateral force (4.E19-4.E30) in the file's signs, and S_Hy, S_Vy."""
        shy, svy, _, _ = self._shifts61(fz, dfz, gs, kya, offsets)
        alpha_y = alpha_star + shy  # (4.E20)
        e = e0 * (1.0 + self.pey5 * gs * gs)
        if offsets:
            e = e - e0 * (self.pey3 + self.pey4 * gs) * np.sign(alpha_y)  # (4.E24)
        e = np.minimum(e, 1.0)
        x = b * alpha_y
        fy = d * np.sin(c * np.arctan(x - e * (x - np.arctan(x)))) + svy  # (4.E19)
        return fy, shy, svy

    def cornering_stiffness(self, fz, gamma=0.0):
        """Cornering stiffness K_ya = B C D (4.E25), positive in rollmatch's convention.

        It is the slope dFy/d(tan alpha) at ``alpha_y = 0`` (``tan(alpha) = -S_Hy``); for the
        symmetric tyre (``offsets=False``) the slope dFy/dalpha at ``alpha = 0``.

        Parameters
        ----------
        fz : array_like
            Vertical wheel load [N]; ``<= 0`` gives 0.
        gamma : array_like, optional
            Inclination angle [rad] (enters through PKY3 and PKY5). Default 0.

        Returns
        -------
        numpy.ndarray or numpy.float64
            Cornering stiffness [N/rad].
        """
        kya = self._load_terms(fz, gamma)[6]
        return _out(np.asarray(-kya, dtype=float))

    def camber_stiffness(self, fz, offsets: bool = True):
        """Camber stiffness dFy/dgamma at ``alpha = 0``, ``gamma = 0`` (analytic).

        The derivative of 4.E19 through S_Hy (PHY3), S_Vy (PVY3, PVY4) and E (PEY4)::

            dFy/dg = D C cos(C atan(phi)) / (1 + phi^2) * dphi/dg + dSVy/dg,
            dphi/dg = B PHY3 LGAY (1 - E x^2/(1+x^2)) - dE/dg (x - atan x),  x = B SHy,

        evaluated at ``alpha_y = S_Hy(gamma=0)``. The terms in ``g*^2`` (PDY3, PKY5) have zero
        derivative at 0; the ``|g*|`` of PKY3 has a kink there, and its one-sided derivatives
        are equal and opposite, so the symmetric derivative used here drops it. This is exactly
        the limit of a central difference of :meth:`lateral_force`; the analytic form is
        preferred because it has no step-size error and no cancellation (a 1e-6 step loses
        about half the digits), at the cost of one evaluation.

        For small S_Hy it is close to ``-(PHY3 K_ya_book + PVY3 Fz)`` (book signs).

        Parameters
        ----------
        fz : array_like
            Vertical wheel load [N]; ``<= 0`` gives 0.
        offsets : bool, optional
            False: the camber stiffness of the symmetric tyre of ``lateral_force(...,
            offsets=False)`` (the one the vehicle models use).

        Returns
        -------
        numpy.ndarray or numpy.float64
            Camber stiffness [N/rad], positive in rollmatch's convention for a normal tyre.
        """
        fz, dfz, _, c, _, d, kya = self._load_terms(fz, 0.0)
        if self.mf_version != "5.2":
            return _out(np.asarray(-self._camber_slope61(fz, dfz, c, d, kya, offsets), float))
        if not offsets:  # symmetric tyre: slope K_ya*dS_Hy/dg + dS_Vy/dg at alpha_y = 0
            dsvy = fz * (self.pvy3 + self.pvy4 * dfz) * self.lgay * self.lmuy
            return _out(np.asarray(-(kya * self.phy3 * self.lgay + dsvy), dtype=float))
        b = self._stiffness_factor(kya, c, d)
        alpha_y = (self.phy1 + self.phy2 * dfz) * self.lhy  # (4.E20, 4.E27) at alpha = gamma = 0
        sg = np.sign(alpha_y)
        e0 = (self.pey1 + self.pey2 * dfz) * self.ley
        e_raw = e0 * (1.0 - self.pey3 * sg)  # (4.E24)
        clipped = e_raw > 1.0
        e = np.minimum(e_raw, 1.0)
        de = np.where(clipped, 0.0, -e0 * self.pey4 * sg)
        dshy = self.phy3 * self.lgay  # d(4.E27)/dg
        dsvy = fz * (self.pvy3 + self.pvy4 * dfz) * self.lgay * self.lmuy  # d(4.E28)/dg
        x = b * alpha_y
        phi = x - e * (x - np.arctan(x))
        dphi = b * dshy * (1.0 - e * x**2 / (1.0 + x**2)) - de * (x - np.arctan(x))
        dfy_book = d * c * np.cos(c * np.arctan(phi)) / (1.0 + phi**2) * dphi + dsvy
        return _out(np.asarray(-dfy_book, dtype=float))

    def _camber_slope61(self, fz, dfz, c, d, kya, offsets):
        """dFy/dg at alpha = gamma = 0 for MF 6.x (file signs): through S_Hy (K_yg0, S_Vyg),
        S_Vy and E (PEY4); the symmetric tyre's slope is K_yg0 exactly."""
        kyg0 = fz * (self.pky6 + self.pky7 * dfz) * (1.0 + self.ppy5 * self.dpi) * self.lkyc
        if not offsets:
            return kyg0
        kya_e = kya + _EPS_K * np.where(kya >= 0, 1.0, -1.0)
        dsvyg = fz * (self.pvy3 + self.pvy4 * dfz) * (self.lkyc * self.lmuy)
        dshy = (kyg0 - dsvyg) / kya_e
        b = self._stiffness_factor(kya, c, d)
        alpha_y = (self.phy1 + self.phy2 * dfz) * self.lhy
        sg = np.sign(alpha_y)
        e0 = (self.pey1 + self.pey2 * dfz) * self.ley
        e_raw = e0 * (1.0 - self.pey3 * sg)
        e = np.minimum(e_raw, 1.0)
        de = np.where(e_raw > 1.0, 0.0, -e0 * self.pey4 * sg)
        x = b * alpha_y
        phi = x - e * (x - np.arctan(x))
        dphi = b * dshy * (1.0 - e * x**2 / (1.0 + x**2)) - de * (x - np.arctan(x))
        return d * c * np.cos(c * np.arctan(phi)) / (1.0 + phi**2) * dphi + dsvyg

    # -- aligning moment --------------------------------------------------------------------
    def aligning_moment(self, fz, alpha, gamma=0.0, offsets: bool = True, residual="book"):
        """Aligning moment in pure side slip, Mz = −t·Fy + Mzr (4.E31-4.E47), rollmatch's
        convention (z up: a normal tyre's moment is negative for a positive slip angle — it
        turns the wheel back towards its direction of travel).

        The residual torque is the book's pure-slip form (4.E36), Mzr = Dr·cos(arctan(Br·αr))
        ·cos α, which every rollmatch model uses. ``residual="mfeval"`` gives instead what
        MFeval 4.3.1 (the TNO reference implementation in MATLAB) outputs at zero longitudinal
        slip: its combined-slip residual torque, without the last cos α (a difference of up to
        about 1 N·m, 15 % of Mzr, at 4° camber and large slip; none at α = 0).

        MF 5.2: the pneumatic trail multiplies Fy at the same camber angle (the 2006 book's
        4.E31 as printed); MF 6.x: Fy at zero camber (4.E32, as the TNO solver). B_t and D_t
        take the TNO solver's camber terms (Besselink et al. 2010, A58, A60) for both.

        Parameters
        ----------
        fz : array_like
            Vertical wheel load [N]; ``<= 0`` gives 0.
        alpha : array_like
            Slip angle [rad].
        gamma : array_like, optional
            Inclination angle [rad]. Default 0.
        offsets : bool, optional
            False: the symmetric tyre (no S_Ht, S_Hy, S_Vy offsets at zero camber), odd in
            ``alpha``.
        residual : {"book", "mfeval"}, optional
            The residual torque's form (above). Default ``"book"``.

        Returns
        -------
        numpy.ndarray or numpy.float64
            Aligning moment [N·m].
        """
        if residual not in RESIDUAL_FORMS:
            raise InputError("residual", residual, f"must be one of {', '.join(RESIDUAL_FORMS)}")
        if not self.mz_given:
            raise InputError(f"{self.source}: QBZ1", None, "the tyre file has no aligning-moment "
                             "coefficients (QBZ*, QCZ1, QDZ*); give pneumatic_trail_mm instead")
        alpha = _as_float_array(alpha)
        fz, dfz, gs, c, mu, d, kya = self._load_terms(fz, gamma)
        b = self._stiffness_factor(kya, c, d)
        alpha_star = np.tan(alpha)
        e0 = (self.pey1 + self.pey2 * dfz) * self.ley
        fy_of = self._fy52 if self.mf_version == "5.2" else self._fy61
        fy, shy, svy = fy_of(fz, dfz, gs, c, d, kya, b, alpha_star, e0, offsets)
        fz0 = self.fnomin * self.lfzo
        r0 = self.unloaded_radius
        dpi = self.dpi
        cos_a = np.cos(alpha)
        sht = (self.qhz3 + self.qhz4 * dfz) * gs  # (4.E35)
        if offsets:
            sht = self.qhz1 + self.qhz2 * dfz + sht
        at = alpha_star + sht  # (4.E34)
        bt_load = self.qbz1 + self.qbz2 * dfz + self.qbz3 * dfz * dfz
        # (4.E40, 4.E42-43) in the form of the TNO MF-Tyre solver for both versions (Besselink
        # et al. 2010, A58 and A60: signed QBZ4·γ and QDZ3·γ; no QBZ6)
        bt = bt_load * (1.0 + self.qbz4 * gs + self.qbz5 * np.abs(gs)) * self.lky / self.lmuy
        dt = (fz * (r0 / fz0) * (self.qdz1 + self.qdz2 * dfz)
              * (1.0 + self.qdz3 * gs + self.qdz4 * gs * gs) * self.ltr)
        if self.mf_version != "5.2":
            dt = dt * (1.0 - self.ppz1 * dpi)
            # MF 6.x: the trail multiplies the lateral force at zero camber (4.E32)
            _, _, gs0, c0, _, d0, kya0 = self._load_terms(fz, 0.0)
            b0 = self._stiffness_factor(kya0, c0, d0)
            fy = self._fy61(fz, dfz, gs0, c0, d0, kya0, b0, alpha_star, e0, offsets)[0]
        ct = self.qcz1  # (4.E41)
        et = self.qez1 + self.qez2 * dfz + self.qez3 * dfz * dfz
        if offsets:  # the asymmetric part (odd in the slip); dropped for the symmetric tyre
            et = et * (1.0 + (self.qez4 + self.qez5 * gs) * (2.0 / np.pi) * np.arctan(bt * ct * at))
        et = np.minimum(et, 1.0)  # (4.E44)
        xt = bt * at
        t = dt * np.cos(ct * np.arctan(xt - et * (xt - np.arctan(xt)))) * cos_a  # (4.E33)
        kya_e = kya + _EPS_K * np.where(kya >= 0, 1.0, -1.0)
        ar = alpha_star + shy + svy / kya_e  # (4.E37, 4.E38)
        br = self.qbz9 * self.lky / self.lmuy + self.qbz10 * b * c  # (4.E45)
        if self.mf_version == "5.2":
            dr = (fz * r0 * ((self.qdz6 + self.qdz7 * dfz) * self.lres
                             + (self.qdz8 + self.qdz9 * dfz) * gs) * self.lmuy * cos_a)
        else:  # (4.E47)
            dr = (fz * r0 * ((self.qdz6 + self.qdz7 * dfz) * self.lres
                             + ((self.qdz8 + self.qdz9 * dfz) * (1.0 + self.ppz2 * dpi)
                                + (self.qdz10 + self.qdz11 * dfz) * np.abs(gs)) * gs * self.lkzc)
                  * self.lmuy * cos_a)
        if not offsets:
            dr = dr - fz * r0 * (self.qdz6 + self.qdz7 * dfz) * self.lres * self.lmuy * cos_a
        mzr = dr * np.cos(np.arctan(br * ar))
        if residual == "book":
            mzr = mzr * cos_a  # (4.E36)
        mz_file = -t * fy + mzr  # (4.E31)
        return _out(np.asarray(0.0 - mz_file, dtype=float))

    def aligning_stiffness(self, fz):
        """Aligning stiffness −dMz/dα at α = 0, γ = 0 of the symmetric tyre [N·m/rad] (positive
        for a normal tyre): the pneumatic trail at zero slip times the cornering stiffness,
        t(0)·K_ya (the residual torque of the symmetric tyre is 0 at zero camber).

        Parameters
        ----------
        fz : array_like
            Vertical wheel load [N].
        """
        if not self.mz_given:
            raise InputError(f"{self.source}: QBZ1", None, "the tyre file has no aligning-moment "
                             "coefficients (QBZ*, QCZ1, QDZ*)")
        fz, dfz, _, _, _, _, kya = self._load_terms(fz, 0.0)
        fz0 = self.fnomin * self.lfzo
        dt = fz * (self.unloaded_radius / fz0) * (self.qdz1 + self.qdz2 * dfz) * self.ltr
        if self.mf_version != "5.2":
            dt = dt * (1.0 - self.ppz1 * self.dpi)
        return _out(np.asarray(dt * kya, dtype=float) * -1.0 + 0.0)

    def pneumatic_trail(self, fz):
        """Pneumatic trail at zero slip t(0) = D_t [m] (4.E42) of the symmetric tyre.

        Parameters
        ----------
        fz : array_like
            Vertical wheel load [N].
        """
        fz = np.maximum(_as_float_array(fz), 0.0)
        return _out(np.asarray(self.aligning_stiffness(fz)) / np.maximum(
            np.asarray(self.cornering_stiffness(fz)), 1e-300))

    def friction_coefficient(self, fz, gamma=0.0):
        """Peak lateral friction coefficient |mu_y| (4.E23).

        Parameters
        ----------
        fz : array_like
            Vertical wheel load [N] (clipped at 0).
        gamma : array_like, optional
            Inclination angle [rad]. Default 0.

        Returns
        -------
        numpy.ndarray or numpy.float64
            |mu_y| [-].
        """
        mu = self._load_terms(fz, gamma)[4]
        return _out(np.abs(np.asarray(mu, dtype=float)))
