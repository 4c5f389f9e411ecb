"""Linear 3-DOF lateral / yaw / roll model (paper §8, eq. 44–49, derived anew — paper-notes item 7).

States: lateral velocity v at the centre of mass, yaw rate r, body roll φ and roll rate p.
Input: steering-wheel angle δ_sw; road-wheel angle δ = δ_sw / i_s. Constant forward speed u.

Equations of motion (ISO axes; φ > 0 = roll out of the turn)::

    m (v' + u r) − m_s h_s p'                       = F_f + F_r
    I_z r' − I_xz p'                                 = a F_f − b F_r
    I_xo p' − I_xz r' − m_s h_s (v' + u r) + C_φ p + (K_φ − m_s g h_s) φ = 0

with I_xo = I_x + m_s h_s² and the axle forces (two tyres each, C_F = 2·C_f, G_f = 2·C_γf)::

    F_f = C_F (δ − ε_f φ − (v + a r)/u) + G_f γ_f,   γ_f = −κ_f φ
    F_r = C_R (ε_r φ − (v − b r)/u)     + G_r γ_r,   γ_r = −κ_r φ

(ε roll steer, κ roll camber, see :mod:`rollmatch.physics.suspension`). Laplace-transformed this is the
polynomial matrix system A(s)·[V, R, Φ]ᵀ = [C_F, a·C_F, 0]ᵀ·δ (the paper's eq. 46, corrected:
2(a²K_f0 + b²K_r0), /u, K_r0). The transfer functions are ratios of polynomials in s obtained by
Cramer's rule (eq. 47–49) with the polynomial coefficients held as arrays over a batch axis of
designs, so that any number of designs and frequencies evaluate without a Python loop over
designs. Lateral acceleration a_y = v' + u·r (at the centre of mass, body-fixed), β = v/u.

References
----------
.. [1] The paper (cited in full in ``docs/paper-notes.md``), §8, eqs. (35)-(49), derived anew
   (``docs/paper-notes.md#item-7``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rollmatch._kernels.loader import compiled
from rollmatch._kernels.policy import NUMBA_MIN
from rollmatch.core.polynomials import polyadd, polymul, polyval
from rollmatch.physics.suspension import GRAVITY, axle_parameters

__all__ = [
    "LinearModel",
    "linear_model",
    "TransferFunctions",
    "transfer_functions",
    "is_stable",
    "understeer_gradient",
]


# -- the model ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class LinearModel:
    """Lumped parameters of the 3-DOF model, SI units, each broadcast over the design batch.

    Parameters
    ----------
    mass : ndarray
        Total mass m [kg].
    sprung_mass : ndarray
        Sprung mass m_s [kg].
    h_s : ndarray
        Sprung mass centre above the roll axis [m].
    a, b : ndarray
        Centre of mass to front / rear axle [m].
    yaw_inertia : ndarray
        I_z [kg·m²].
    roll_inertia_axis : ndarray
        Sprung-mass roll inertia about the roll axis I_x + m_s·h_s² [kg·m²].
    roll_yaw_product : ndarray
        I_xz [kg·m²].
    roll_stiffness : ndarray
        Total roll stiffness incl. tyres K_φ [N·m/rad].
    roll_damping : ndarray
        Total roll damping C_φ [N·m·s/rad].
    cf, cr : ndarray
        Axle cornering stiffness (two tyres) C_F, C_R [N/rad].
    gf, gr : ndarray
        Axle camber stiffness (two tyres) [N/rad].
    roll_steer_f, roll_steer_r : ndarray
        ε_f, ε_r [rad/rad].
    roll_camber_f, roll_camber_r : ndarray
        κ_f, κ_r [rad/rad].
    steering_ratio : ndarray
        i_s [-].
    speed : float or ndarray
        Forward speed u [m/s].
    relaxation_time : float
        Tyre lag τ = σ/u [s] (relaxation length over speed; 0: none): each tyre's slip follows
        its input slip through τ·α' + α = α_in, two more states. With compliance steer the
        input slip contains the steer of the lagged force, so each axle's force is
        F = [C_e·θ + (G_e + s·τ_e·G)·γ]/(1 + s·τ_e) with τ_e = τ·C_e/C (:func:`linear_model`).
    lag_f, lag_r : float or ndarray
        τ_e of each axle [s] (= ``relaxation_time`` without compliance steer).
    camber_lag_f, camber_lag_r : float or ndarray
        τ_e·G of each axle (two tyres, G the tyres' own camber stiffness) [N·s/rad].
    """

    mass: np.ndarray
    sprung_mass: np.ndarray
    h_s: np.ndarray
    a: np.ndarray
    b: np.ndarray
    yaw_inertia: np.ndarray
    roll_inertia_axis: np.ndarray
    roll_yaw_product: np.ndarray
    roll_stiffness: np.ndarray
    roll_damping: np.ndarray
    cf: np.ndarray
    cr: np.ndarray
    gf: np.ndarray
    gr: np.ndarray
    roll_steer_f: np.ndarray
    roll_steer_r: np.ndarray
    roll_camber_f: np.ndarray
    roll_camber_r: np.ndarray
    steering_ratio: np.ndarray
    speed: np.ndarray
    relaxation_time: float = 0.0
    lag_f: np.ndarray = 0.0
    lag_r: np.ndarray = 0.0
    camber_lag_f: np.ndarray = 0.0
    camber_lag_r: np.ndarray = 0.0

    @property
    def shape(self):
        """Batch shape of the model."""
        return np.broadcast_shapes(*(np.shape(getattr(self, f)) for f in self.__annotations__))

    def with_cornering_stiffness(self, cf, cr):
        """Copy with other axle cornering stiffnesses [N/rad] (quasi-linear fixed point)."""
        from dataclasses import replace

        return replace(self, cf=cf, cr=cr)

    def matrix(self):
        """Polynomial matrix A(s) and input vector B of A·[V, R, Φ] = B·δ (road-wheel angle).

        Returns
        -------
        A : list of list of ndarray
            3×3 entries, coefficient arrays (batch..., 3) in increasing powers of s (the two
            force rows (batch..., 4) with tyre relaxation).
        B : list of ndarray
            Right-hand side (constant polynomials).
        """
        sh = self.shape
        u = np.asarray(self.speed, dtype=float)
        z = np.zeros(sh)

        dtype = np.result_type(self.cf, self.cr, self.gf, self.gr, float)  # complex: a DF

        def poly(*c):
            return np.stack([np.broadcast_to(np.asarray(x, dtype=dtype), sh) for x in c], -1)

        m, ms, hs = self.mass, self.sprung_mass, self.h_s
        a, b, cf, cr = self.a, self.b, self.cf, self.cr
        ef, er, kf, kr, gf, gr = (
            self.roll_steer_f,
            self.roll_steer_r,
            self.roll_camber_f,
            self.roll_camber_r,
            self.gf,
            self.gr,
        )
        ixz = self.roll_yaw_product
        k_eff = self.roll_stiffness - ms * GRAVITY * hs
        tau = float(np.asarray(self.relaxation_time))
        if not tau:
            y_phi = cf * ef - cr * er + gf * kf + gr * kr
            n_phi = a * cf * ef + b * cr * er + a * gf * kf - b * gr * kr
            y_r = m * u + (a * cf - b * cr) / u
            n_r = (a * a * cf + b * b * cr) / u
            A = [
                [poly((cf + cr) / u, m, z), poly(y_r, z, z), poly(y_phi, z, -ms * hs)],
                [poly((a * cf - b * cr) / u, z, z), poly(n_r, self.yaw_inertia, z),
                 poly(n_phi, z, -ixz)],
                [poly(z, -ms * hs, z), poly(-ms * hs * u, -ixz, z),
                 poly(k_eff, self.roll_damping, self.roll_inertia_axis)],
            ]
            return A, [poly(cf), poly(a * cf), poly(z)]
        # with tyre relaxation, the two force rows term by term: the front force carries
        # 1/(1 + τ_f s), the rear 1/(1 + τ_r s); both rows are multiplied through by
        # q = (1 + τ_f s)(1 + τ_r s) (the transfer functions divide it out again)
        lf, lr = poly(1.0, self.lag_f), poly(1.0, self.lag_r)
        q = polymul(lf, lr)
        # the camber forces (G_e + s·τ_e·G)·γ over the same lag, times the other factor
        gfs = polymul(polyadd(poly(gf), poly(z, self.camber_lag_f)), lr)
        grs = polymul(polyadd(poly(gr), poly(z, self.camber_lag_r)), lf)

        def tyres(cf_coef, cr_coef):  # C_F·x + C_R·y, each over its own lag
            return polyadd(polymul(lr, poly(cf_coef)), polymul(lf, poly(cr_coef)))

        def lin(*c):
            return polymul(q, poly(*c))

        A = [
            [polyadd(tyres(cf / u, cr / u), lin(z, m)),
             polyadd(tyres(a * cf / u, -b * cr / u), lin(m * u)),
             polyadd(polyadd(tyres(cf * ef, -cr * er), gfs * kf[..., None] + grs * kr[..., None]),
                     lin(z, z, -ms * hs))],
            [tyres(a * cf / u, -b * cr / u),
             polyadd(tyres(a * a * cf / u, b * b * cr / u), lin(z, self.yaw_inertia)),
             polyadd(polyadd(tyres(a * cf * ef, b * cr * er),
                             gfs * (a * kf)[..., None] - grs * (b * kr)[..., None]),
                     lin(z, z, -ixz))],
            [poly(z, -ms * hs, z), poly(-ms * hs * u, -ixz, z),
             poly(k_eff, self.roll_damping, self.roll_inertia_axis)],
        ]
        return A, [polymul(lr, poly(cf)), polymul(lr, poly(a * cf)), poly(z)]


def linear_model(vehicle, speed, axles=None, relaxation_length=0.0) -> LinearModel:
    """Lump a :class:`~rollmatch.inputs.vehicle.Vehicle` into the 3-DOF model at ``speed`` [m/s].

    The tyres act with their cornering and camber stiffness at the static wheel loads (for a
    Magic Formula tyre: the slope at zero slip from the tyre file), seen through the axle's
    compliance steer (:func:`rollmatch.physics.suspension.compliance_stiffness`, paper §6.2).

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle (parameters may be arrays over designs).
    speed : float
        Forward speed u [m/s].
    axles : tuple of AxleParameters, optional
        ``suspension.axle_parameters(vehicle)`` if the caller has it already.
    relaxation_length : float, optional
        Tyre relaxation length σ [m] (0: none): a first-order lag of each tyre's slip with
        time constant σ/u.
    """
    front, rear = axle_parameters(vehicle) if axles is None else axles
    hs = vehicle.sprung_cg_above_roll_axis
    # compliance steer (paper §6.2) in the linear range: effective tyre stiffnesses
    cf, gf = front.with_compliance(front.cornering_stiffness, front.camber_stiffness)
    cr, gr = rear.with_compliance(rear.cornering_stiffness, rear.camber_stiffness)
    tau = float(relaxation_length) / abs(float(speed)) if relaxation_length else 0.0
    # the lag inside the compliance loop: τ_e = τ·C_e/C per axle
    lag_f = tau * np.asarray(cf, float) / np.asarray(front.cornering_stiffness, float)
    lag_r = tau * np.asarray(cr, float) / np.asarray(rear.cornering_stiffness, float)
    arr = np.asarray
    return LinearModel(
        mass=arr(vehicle.mass, float),
        sprung_mass=arr(vehicle.sprung_mass, float),
        h_s=arr(hs, float),
        a=arr(vehicle.cg_to_front_axle, float),
        b=arr(vehicle.cg_to_rear_axle, float),
        yaw_inertia=arr(vehicle.yaw_inertia, float),
        roll_inertia_axis=arr(vehicle.roll_inertia + vehicle.sprung_mass * hs**2, float),
        roll_yaw_product=arr(vehicle.roll_yaw_product, float),
        roll_stiffness=arr(front.roll_stiffness + rear.roll_stiffness, float),
        roll_damping=arr(front.roll_damping + rear.roll_damping, float),
        cf=2 * arr(cf, float),
        cr=2 * arr(cr, float),
        gf=2 * arr(gf, float),
        gr=2 * arr(gr, float),
        roll_steer_f=arr(front.roll_steer, float),
        roll_steer_r=arr(rear.roll_steer, float),
        roll_camber_f=arr(front.roll_camber, float),
        roll_camber_r=arr(rear.roll_camber, float),
        steering_ratio=arr(vehicle.steering_ratio, float),
        speed=arr(speed, float),
        relaxation_time=tau,
        lag_f=lag_f,
        lag_r=lag_r,
        camber_lag_f=2 * lag_f * arr(front.camber_stiffness, float),
        camber_lag_r=2 * lag_r * arr(rear.camber_stiffness, float),
    )


@dataclass(frozen=True)
class TransferFunctions:
    """Transfer functions from the steering-wheel angle, as batched polynomials in s.

    Every output is ``num / den`` with coefficient arrays (batch..., degree+1) in increasing
    powers of s, per rad of steering-wheel angle: ``yaw_rate`` [1/s], ``roll`` [-],
    ``sideslip`` [-] (β at the centre of mass), ``lateral_acceleration`` [m/s² per rad].
    """

    den: np.ndarray
    yaw_rate: np.ndarray
    roll: np.ndarray
    sideslip: np.ndarray
    lateral_acceleration: np.ndarray
    speed: np.ndarray

    OUTPUTS = ("yaw_rate", "roll", "sideslip", "lateral_acceleration")

    def evaluate(self, s):
        """Complex responses at Laplace variable(s) ``s`` [rad/s]: dict of (batch..., F)."""
        s = np.asarray(s)
        d = polyval(self.den, s)
        return {k: polyval(getattr(self, k), s) / d for k in self.OUTPUTS}

    def steady_state(self):
        """DC gains per rad of steering-wheel angle: dict of (batch...)."""
        d = self.den[..., 0]
        return {k: getattr(self, k)[..., 0] / d for k in self.OUTPUTS}


def transfer_functions(model: LinearModel) -> TransferFunctions:
    """Cramer's rule on the polynomial system of :meth:`LinearModel.matrix` (paper eq. 47–49).

    Parameters
    ----------
    model : LinearModel
        The lumped model.

    Returns
    -------
    TransferFunctions
        Per rad of steering-wheel angle (the road-wheel input divided by i_s).
    """
    kernel = _coefficient_kernel(model)
    if kernel is not None:
        from rollmatch._kernels.linear import FIELDS

        shape = model.shape
        n = int(np.prod(shape))
        flat = [np.ascontiguousarray(np.broadcast_to(np.asarray(getattr(model, k), dtype=float),
                                                     shape)).reshape(n)
                for k in (*FIELDS, "cf", "cr", "gf", "gr")]
        den, *nums = (x.reshape(shape + x.shape[1:])
                      for x in kernel(np.stack(flat[:16]), *flat[16:], GRAVITY))
        return _assemble(model, den, nums)
    A, B = model.matrix()

    def cof2(a, b, c, d):  # a·d − b·c of polynomials
        return polyadd(polymul(a, d), -polymul(b, c))

    # cofactors of rows 0 and 1 (the input vector B = [b0, b1, 0] has no third entry):
    # column j replaced by B gives det = b0·C_0j + b1·C_1j (Cramer's rule, eq. 47–49)
    c00 = cof2(A[1][1], A[1][2], A[2][1], A[2][2])
    c01 = -cof2(A[1][0], A[1][2], A[2][0], A[2][2])
    c02 = cof2(A[1][0], A[1][1], A[2][0], A[2][1])
    c10 = -cof2(A[0][1], A[0][2], A[2][1], A[2][2])
    c11 = cof2(A[0][0], A[0][2], A[2][0], A[2][2])
    c12 = -cof2(A[0][0], A[0][1], A[2][0], A[2][1])
    den = polyadd(polyadd(polymul(A[0][0], c00), polymul(A[0][1], c01)), polymul(A[0][2], c02))
    # quartic: m·s · I_z·s · I_xo·s² (higher terms are exact zeros); with tyre relaxation
    # the rows were multiplied by q = (1 + τ_f s)(1 + τ_r s): the determinants carry q once
    # more than the system's two lag states, divided out exactly (ascending division)
    lagged = bool(float(np.asarray(model.relaxation_time)))
    extra = 4 if lagged else 0
    den = den[..., : 5 + extra]
    b0, b1 = B[0], B[1]
    nums = [
        polyadd(polymul(b0, c0), polymul(b1, c1))[..., : degree + 1 + extra]
        for c0, c1, degree in ((c00, c10, 3), (c01, c11, 3), (c02, c12, 2))
    ]
    if lagged:
        q = (np.ones(np.shape(model.lag_f)), np.asarray(model.lag_f) + model.lag_r,
             np.asarray(model.lag_f) * model.lag_r)
        den = _divide_out(den, q)
        nums = [_divide_out(n, q) for n in nums]
    return _assemble(model, den, nums)




def _coefficient_kernel(model):
    """The compiled coefficients for a large real batch without tyre lag, else None."""
    if (float(np.asarray(model.relaxation_time))
            or any(np.iscomplexobj(getattr(model, k)) for k in ("cf", "cr", "gf", "gr"))
            or int(np.prod(model.shape)) < NUMBA_MIN["linear.coefficients"]):
        return None
    return compiled("linear", "coefficients")


def _assemble(model, den, nums):
    """The transfer functions per rad of steering-wheel angle from the denominator and the
    numerators of V, R, Φ per rad of road-wheel angle."""
    i_s = np.asarray(model.steering_ratio, dtype=float)[..., None]
    u = np.asarray(model.speed, dtype=float)[..., None]
    n_v, n_r, n_phi = (n / i_s for n in nums)
    # a_y = s V + u R
    s_nv = np.concatenate([np.zeros(n_v.shape[:-1] + (1,)), n_v], axis=-1)
    n_ay = polyadd(s_nv, u * n_r)
    return TransferFunctions(
        den=den,
        yaw_rate=n_r,
        roll=n_phi,
        sideslip=n_v / u,
        lateral_acceleration=n_ay,
        speed=np.asarray(model.speed, dtype=float),
    )


def _divide_out(p, q):
    """p / q for a batched polynomial p that q = 1 + q1·s + q2·s² divides exactly (ascending
    long division, stable for q's roots far from the origin); the quotient's degree is 2 less.
    """
    q0, q1, q2 = (np.asarray(c, dtype=float)[..., None] for c in q)
    p = np.asarray(p)
    n = p.shape[-1] - 2
    out = np.zeros(np.broadcast_shapes(p.shape[:-1], q1.shape[:-1]) + (n,), dtype=p.dtype)
    for k in range(n):
        acc = p[..., k : k + 1].copy()
        if k >= 1:
            acc = acc - q1 * out[..., k - 1 : k]
        if k >= 2:
            acc = acc - q2 * out[..., k - 2 : k - 1]
        out[..., k : k + 1] = acc / q0
    return out


def is_stable(den):
    """Routh–Hurwitz test of a denominator (batch..., n+1): all poles in the left half-plane
    (closed form for the quartic, the Routh array otherwise).

    Parameters
    ----------
    den : ndarray
        Coefficients d0..dn in increasing powers of s.

    Returns
    -------
    ndarray of bool
    """
    den = np.asarray(den)
    sign = np.sign(den[..., -1:])
    if den.shape[-1] != 5:
        return _routh_stable(den * sign)
    d0, d1, d2, d3, d4 = np.moveaxis(den * sign, -1, 0)[:5]
    pos = (d0 > 0) & (d1 > 0) & (d2 > 0) & (d3 > 0) & (d4 > 0)
    return pos & (d3 * d2 > d4 * d1) & (d3 * d2 * d1 > d4 * d1 * d1 + d3 * d3 * d0)


def _routh_stable(den):
    """The Routh array's first column all positive (leading coefficient > 0)."""
    c = den[..., ::-1]  # decreasing powers
    n = c.shape[-1]
    width = (n + 1) // 2
    r0 = np.zeros(c.shape[:-1] + (width,))
    r1 = np.zeros(c.shape[:-1] + (width,))
    r0[..., : len(range(0, n, 2))] = c[..., 0::2]
    r1[..., : len(range(1, n, 2))] = c[..., 1::2]
    ok = (r0[..., 0] > 0) & (r1[..., 0] > 0)
    with np.errstate(all="ignore"):
        for _ in range(n - 2):
            new = np.zeros_like(r0)
            new[..., :-1] = (r1[..., :1] * r0[..., 1:] - r0[..., :1] * r1[..., 1:]) / r1[..., :1]
            r0, r1 = r1, new
            ok &= r1[..., 0] > 0
    return ok


def understeer_gradient(model: LinearModel):
    """Understeer gradient K [rad/(m/s²)] of the road-wheel angle, closed form.

    K = m/l·(b/C_F − a/C_R) + (dφ/da_y)·(ε_f + ε_r + G_f·κ_f/C_F − G_r·κ_r/C_R), with the roll
    gradient dφ/da_y = m_s·h_s/(K_φ − m_s·g·h_s): steady-state δ = l·r/u + K·a_y.
    """
    m = model
    wb = m.a + m.b
    k0 = m.mass / wb * (m.b / m.cf - m.a / m.cr)
    grad = m.sprung_mass * m.h_s / (m.roll_stiffness - m.sprung_mass * GRAVITY * m.h_s)
    roll_terms = (
        m.roll_steer_f
        + m.roll_steer_r
        + m.gf * m.roll_camber_f / m.cf
        - m.gr * m.roll_camber_r / m.cr
    )
    return k0 + grad * roll_terms
