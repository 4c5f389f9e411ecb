"""Tests of rollmatch.physics.tires.

Expected values are written out here from the numbers printed in the reference file
(Pacejka 2006, Table A3.1, 205/60R15) and from the book's equations, never taken from the code
under test.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest
from _describing_reference import effective_axle_cornering_stiffness
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate, optimize

from rollmatch.core.errors import InputError
from rollmatch.physics.tires import (
    LinearTire,
    MagicFormulaTire,
    read_tir,
)

_TIR_NAME = "pacejka2006_205_60R15.tir"
REFERENCE_TIR = Path(__file__).resolve().parents[1] / "src" / "rollmatch" / "presets" / _TIR_NAME


def _peak(tire, fz, gamma=0.0):
    """The peak of the symmetric curve, |D| = |mu_y|·Fz (4.E22), loads clipped at 0."""
    return tire.friction_coefficient(fz, gamma) * np.maximum(np.asarray(fz, dtype=float), 0.0)

# The numbers printed in the reference file (book signs).
P = {
    "FNOMIN": 4000.0,
    "UNLOADED_RADIUS": 0.313,
    "PCY1": 1.193,
    "PDY1": -0.990,
    "PDY2": 0.145,
    "PDY3": -11.23,
    "PEY1": -1.003,
    "PEY2": -0.537,
    "PEY3": -0.083,
    "PEY4": -4.787,
    "PKY1": -14.95,
    "PKY2": 2.130,
    "PKY3": -0.028,
    "PKY4": 2.0,
    "PKY5": 0.0,
    "PHY1": 0.003,
    "PHY2": -0.001,
    "PHY3": 0.075,
    "PVY1": 0.045,
    "PVY2": -0.024,
    "PVY3": -0.532,
    "PVY4": 0.039,
}
LOADS = (2000.0, 3000.0, 4000.0, 5000.0, 6000.0, 7000.0)


def kya_ref(fz, lky=1.0):
    """Cornering stiffness written out: |PKY1| Fz0 sin(2 atan(Fz/(PKY2 Fz0))) (rollmatch sign)."""
    return (
        abs(P["PKY1"]) * P["FNOMIN"] * math.sin(2 * math.atan(fz / (P["PKY2"] * P["FNOMIN"]))) * lky
    )


def fy_ref(fz, alpha, gamma=0.0, offsets=True):
    """Independent scalar Magic Formula (book eqs. 4.E19-4.E28, all lambda = 1), rollmatch sign."""
    fz0 = P["FNOMIN"]
    dfz = (fz - fz0) / fz0
    g = math.sin(gamma)
    c = P["PCY1"]
    mu = (P["PDY1"] + P["PDY2"] * dfz) * (1 - P["PDY3"] * g * g)
    d = mu * fz
    kya = (
        P["PKY1"]
        * fz0
        * math.sin(P["PKY4"] * math.atan(fz / ((P["PKY2"] + P["PKY5"] * g * g) * fz0)))
        * (1 - P["PKY3"] * abs(g))
    )
    b = kya / (c * d)
    if offsets:
        shy = P["PHY1"] + P["PHY2"] * dfz + P["PHY3"] * g
        svy = fz * ((P["PVY1"] + P["PVY2"] * dfz) + (P["PVY3"] + P["PVY4"] * dfz) * g)
        ay = math.tan(alpha) + shy
        sgn = math.copysign(1.0, ay) if ay != 0 else 0.0
        e = (P["PEY1"] + P["PEY2"] * dfz) * (1 - (P["PEY3"] + P["PEY4"] * g) * sgn)
    else:  # symmetric tyre: only the camber shifts remain
        svy = fz * (P["PVY3"] + P["PVY4"] * dfz) * g
        ay = math.tan(alpha) + P["PHY3"] * g
        e = P["PEY1"] + P["PEY2"] * dfz
    e = min(e, 1.0)
    x = b * ay
    fy_book = d * math.sin(c * math.atan(x - e * (x - math.atan(x)))) + svy
    return -fy_book


@pytest.fixture(scope="module")
def tire() -> MagicFormulaTire:
    return read_tir(REFERENCE_TIR)


def write_tir(tmp_path, text, name="t.tir"):
    path = tmp_path / name
    path.write_text(text)
    return path


MINIMAL = """[VERTICAL]
FNOMIN = 4000
[LATERAL_COEFFICIENTS]
PCY1 = 1.3
PDY1 = -1.0
PKY1 = -15
PKY2 = 2
"""


# ------------------------------------------------------------------------------- reading
def test_reads_reference_file(tire):
    assert tire.source == _TIR_NAME
    for key, value in P.items():
        assert getattr(tire, key.lower()) == pytest.approx(value, rel=0, abs=0), key
    assert tire.scaling() == {
        k: 1.0 for k in ("LFZO", "LCY", "LMUY", "LEY", "LKY", "LHY", "LVY", "LGAY", "LKYC",
                         "LTR", "LRES", "LKZC")
    }
    assert tire.mf_version == "5.2" and not tire.mz_given and tire.limits == ()


def test_cornering_stiffness_at_nominal_load(tire):
    expected = 14.95 * 4000 * math.sin(2 * math.atan(1 / 2.130))  # file's printed check
    assert tire.cornering_stiffness(4000.0) == pytest.approx(expected, rel=1e-12)
    assert tire.cornering_stiffness(4000.0) == pytest.approx(46.0e3, abs=0.05e3)


def test_read_tir_format_details(tmp_path):
    text = """$----- a comment line
! another comment
[MDI_HEADER]
FILE_TYPE = 'tir'    $ quoted string, ignored
TIRE_VERSION = 'PAC $ 2006'
[UNITS]
LENGTH = 'meter'
FORCE = 'newton'
ANGLE = 'radian'
[DIMENSION]
unloaded_radius = 0.3d0        $ lower-case key, Fortran exponent
[SHAPE]
{radial width}
 1.0    0.0
 1.0    0.4
[vertical]
Fnomin = +4.0E+003 $ nominal load
[LATERAL_COEFFICIENTS]
pcy1 = 1.3
PDY1 = -1.0   $ comment
PKY1 = -15
PKY2 = 2
PKY6 = -0.9   $ unused key
"""
    t = read_tir(write_tir(tmp_path, text))
    assert (t.fnomin, t.unloaded_radius, t.pcy1, t.pdy1, t.pky1, t.pky2) == (
        4000.0,
        0.3,
        1.3,
        -1.0,
        -15.0,
        2.0,
    )
    # defaults
    assert (t.pdy2, t.pey1, t.phy3, t.pvy4, t.pky4, t.pky5) == (0.0, 0.0, 0.0, 0.0, 2.0, 0.0)
    assert t.source == "t.tir"


def test_minimal_file_defaults(tmp_path):
    t = read_tir(write_tir(tmp_path, MINIMAL))
    assert t.unloaded_radius == 0.3
    assert t.lky == 1.0 and t.lgay == 1.0
    # without offsets coefficients the force is odd and the shifts vanish (at zero camber)
    assert t.lateral_force(4000.0, 0.0) == 0.0


@pytest.mark.parametrize("key", ["FNOMIN", "PCY1", "PDY1", "PKY1", "PKY2"])
def test_read_tir_missing_required_key(tmp_path, key):
    text = "\n".join(line for line in MINIMAL.splitlines() if not line.startswith(key))
    with pytest.raises(InputError) as info:
        read_tir(write_tir(tmp_path, text, "m.tir"))
    assert info.value.field == f"m.tir: {key}"
    assert key in str(info.value)


def test_read_tir_bad_number(tmp_path):
    text = MINIMAL.replace("PDY1 = -1.0", "PDY1 = -1.0.3")
    with pytest.raises(InputError) as info:
        read_tir(write_tir(tmp_path, text, "bad.tir"))
    assert info.value.field == "bad.tir: PDY1"
    assert info.value.value == "-1.0.3"


def test_read_tir_quoted_number_is_not_a_number(tmp_path):
    text = MINIMAL.replace("PKY2 = 2", "PKY2 = '2'")
    with pytest.raises(InputError, match="PKY2"):
        read_tir(write_tir(tmp_path, text))


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf"])
def test_read_tir_non_finite(tmp_path, bad):
    text = MINIMAL.replace("PCY1 = 1.3", f"PCY1 = {bad}")
    with pytest.raises(InputError) as info:
        read_tir(write_tir(tmp_path, text))
    assert info.value.field.endswith("PCY1")


@pytest.mark.parametrize("fnomin", ["0", "-4000"])
def test_read_tir_fnomin_not_positive(tmp_path, fnomin):
    text = MINIMAL.replace("FNOMIN = 4000", f"FNOMIN = {fnomin}")
    with pytest.raises(InputError) as info:
        read_tir(write_tir(tmp_path, text))
    assert info.value.field.endswith("FNOMIN")


def test_read_tir_missing_file(tmp_path):
    with pytest.raises(InputError) as info:
        read_tir(tmp_path / "nothere.tir")
    assert "nothere.tir" in info.value.field


def test_read_tir_duplicate_key(tmp_path):
    with pytest.raises(InputError, match="PKY1"):
        read_tir(write_tir(tmp_path, MINIMAL + "PKY1 = -16\n"))


def test_read_tir_non_si_units(tmp_path):
    with pytest.raises(InputError, match="FORCE"):
        read_tir(write_tir(tmp_path, "[UNITS]\nFORCE = 'kN'\n" + MINIMAL))


def test_direct_construction_validation():
    base = dict(fnomin=4000.0, pcy1=1.3, pdy1=-1.0, pky1=-15.0, pky2=2.0)
    MagicFormulaTire(**base)
    with pytest.raises(InputError, match="FNOMIN"):
        MagicFormulaTire(**{**base, "fnomin": 0.0})
    with pytest.raises(InputError, match="PEY1"):
        MagicFormulaTire(**base, pey1=float("nan"))
    with pytest.raises(InputError, match="LKY"):
        MagicFormulaTire(**base, lky=float("inf"))


# ------------------------------------------------------------------------------- scaling
def test_with_scaling(tire):
    scaled = tire.with_scaling(LKY=1.1, lmuy=0.9)
    assert scaled.lky == 1.1 and scaled.lmuy == 0.9
    assert tire.lky == 1.0 and tire.lmuy == 1.0  # original unchanged
    assert scaled.cornering_stiffness(4000.0) == pytest.approx(kya_ref(4000.0, lky=1.1), rel=1e-12)
    assert _peak(scaled, 4000.0) == pytest.approx(0.9 * 0.990 * 4000.0, rel=1e-12)
    assert scaled.scaling()["LKY"] == 1.1


@pytest.mark.parametrize("bad", [{"LKX": 1.0}, {"pky1": 2.0}, {"LKY": float("nan")}, {"LFZO": 0.0}])
def test_with_scaling_rejects(tire, bad):
    with pytest.raises(InputError) as info:
        tire.with_scaling(**bad)
    assert info.value.field == next(iter(bad))


# ------------------------------------------------------------------------------- the formula
@pytest.mark.parametrize("fz", [1500.0, 4000.0, 7500.0])
@pytest.mark.parametrize("gamma", [-0.05, 0.0, 0.03])
def test_lateral_force_matches_independent_formula(tire, fz, gamma):
    alphas = np.array([-0.3, -0.08, -0.01, 0.0, 0.004, 0.05, 0.2, 0.6])
    for offsets in (True, False):
        got = tire.lateral_force(fz, alphas, gamma, offsets=offsets)
        want = [fy_ref(fz, a, gamma, offsets) for a in alphas]
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("fz", LOADS)
def test_slope_at_zero_slip_is_cornering_stiffness(tire, fz):
    h = 1e-6
    k = tire.cornering_stiffness(fz)
    assert k == pytest.approx(kya_ref(fz), rel=1e-12)
    slope = (
        tire.lateral_force(fz, h, offsets=False) - tire.lateral_force(fz, -h, offsets=False)
    ) / (2 * h)
    assert slope == pytest.approx(k, rel=1e-4)
    # full tyre: around alpha_y = 0, i.e. tan(alpha) = -S_Hy with S_Hy from the printed numbers
    shy = P["PHY1"] + P["PHY2"] * (fz - 4000.0) / 4000.0
    a0 = -math.atan(shy)
    slope = (tire.lateral_force(fz, a0 + h) - tire.lateral_force(fz, a0 - h)) / (2 * h)
    assert slope == pytest.approx(kya_ref(fz), rel=1e-4)


@pytest.mark.parametrize("fz", LOADS)
def test_peak_force(tire, fz):
    dfz = (fz - 4000.0) / 4000.0
    expected = abs(P["PDY1"] + P["PDY2"] * dfz) * fz
    alpha = np.linspace(0.0, 0.5, 20001)
    f = tire.lateral_force(fz, alpha, offsets=False)
    assert f.max() == pytest.approx(expected, rel=1e-3)
    i = int(np.argmax(f))
    res = optimize.minimize_scalar(
        lambda a: -tire.lateral_force(fz, a, offsets=False),
        bounds=(alpha[max(i - 1, 0)], alpha[min(i + 1, alpha.size - 1)]),
        method="bounded",
        options={"xatol": 1e-10},
    )
    assert -res.fun == pytest.approx(expected, rel=1e-6)
    assert _peak(tire, fz) == pytest.approx(expected, rel=1e-12)
    assert tire.friction_coefficient(fz) == pytest.approx(expected / fz, rel=1e-12)


def test_sign_convention(tire):
    for fz in LOADS:
        assert tire.cornering_stiffness(fz) > 0
        assert tire.camber_stiffness(fz) > 0
        assert _peak(tire, fz) > 0
        for offsets in (True, False):
            assert tire.lateral_force(fz, 0.02, offsets=offsets) > 0
            assert tire.lateral_force(fz, 0.3, offsets=offsets) > 0
            assert tire.lateral_force(fz, -0.02, offsets=offsets) < 0
        # positive camber at zero slip: positive force (and more force than without camber)
        assert tire.lateral_force(fz, 0.0, 0.05) > 0
        assert tire.lateral_force(fz, 0.0, 0.05) > tire.lateral_force(fz, 0.0, 0.0)


@pytest.mark.parametrize("fz", LOADS)
def test_camber_stiffness(tire, fz):
    h = 1e-5
    ref = (fy_ref(fz, 0.0, h) - fy_ref(fz, 0.0, -h)) / (2 * h)
    assert tire.camber_stiffness(fz) == pytest.approx(ref, rel=1e-6)
    # rough cross-check: -(PHY3 * K_book + PVY3 * Fz) for small S_Hy (book signs)
    dfz = (fz - 4000.0) / 4000.0
    rough = P["PHY3"] * kya_ref(fz) - (P["PVY3"] + P["PVY4"] * dfz) * fz
    assert tire.camber_stiffness(fz) == pytest.approx(rough, rel=0.02)


def test_camber_stiffness_at_nominal_load_value(tire):
    # 0.075 * 46009 + 0.532 * 4000 = 5578 N/rad (+ a small curvature correction from S_Hy)
    assert tire.camber_stiffness(4000.0) == pytest.approx(5578.0, rel=1e-3)


@settings(max_examples=200, deadline=None)
@given(
    fz=st.floats(0.0, 12000.0),
    alpha=st.floats(0.0, 1.2),
    gamma=st.floats(-0.1, 0.1),
)
def test_odd_without_offsets(fz, alpha, gamma):
    t = read_tir(REFERENCE_TIR)
    pos = t.lateral_force(fz, alpha, gamma, offsets=False)
    neg = t.lateral_force(fz, -alpha, -gamma, offsets=False)
    assert neg == -pos


def test_offsets_break_the_symmetry(tire):
    assert tire.lateral_force(4000.0, 0.1) != -tire.lateral_force(4000.0, -0.1)


def test_cornering_stiffness_concave_in_load(tire):
    fz = np.linspace(1000.0, 8000.0, 71)
    k = tire.cornering_stiffness(fz)
    assert np.all(np.diff(k, 2) < 0)
    assert np.all(np.diff(k) > 0)  # and still rising up to 8 kN for this tyre


def test_zero_and_negative_load_give_zero_force_smoothly(tire):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fz = np.array([-1000.0, -1e-9, 0.0])
        for offsets in (True, False):
            f = tire.lateral_force(fz, np.array([[0.0], [0.1], [-0.4]]), 0.02, offsets=offsets)
            assert np.all(f == 0.0)
        assert np.all(tire.cornering_stiffness(fz) == 0.0)
        assert np.all(tire.camber_stiffness(fz) == 0.0)
        assert np.all(_peak(tire, fz) == 0.0)
        small = np.array([1e-300, 1e-6, 1e-3, 1.0])
        f = tire.lateral_force(small, 0.1, 0.02)
        assert np.all(np.isfinite(f))
        # continuity: |F| <= (|mu| + shifts) * Fz, which -> 0
        assert np.all(np.abs(f) <= 2.0 * small)


# ------------------------------------------------------------------------------- linear tyre
def test_linear_tire():
    lt = LinearTire(50_000.0, 3_000.0)
    assert lt.lateral_force(4000.0, 0.01, 0.02) == pytest.approx(50_000 * 0.01 + 3_000 * 0.02)
    assert lt.lateral_force(123.0, -0.01) == pytest.approx(-500.0)
    assert lt.cornering_stiffness(np.zeros((2, 3))).shape == (2, 3)
    assert np.all(lt.camber_stiffness(np.ones(4)) == 3_000.0)
    assert LinearTire(1.0).camber_stiffness_n_per_rad == 0.0
    with pytest.raises(InputError, match="cornering_stiffness_n_per_rad"):
        LinearTire(float("nan"))


def test_linear_tire_array_parameters_are_frozen():
    c = np.array([40e3, 50e3])
    lt = LinearTire(c)
    c[0] = 0.0
    assert lt.cornering_stiffness_n_per_rad[0] == 40e3
    with pytest.raises(ValueError):
        lt.cornering_stiffness_n_per_rad[0] = 1.0


# ------------------------------------------------------------------------------- axle DF
def test_axle_df_small_amplitude_limit(tire):
    for fz in (2500.0, 4000.0, 6000.0):
        two_k = 2 * kya_ref(fz)
        assert effective_axle_cornering_stiffness(tire, fz, 0.0, 1e-7) == pytest.approx(
            two_k, rel=1e-6
        )
        assert effective_axle_cornering_stiffness(tire, fz, 0.0, 0.0) == pytest.approx(
            two_k, rel=1e-12
        )


def test_axle_df_load_transfer_reference(tire):
    fz, dfz = 4000.0, 1500.0

    def integrand(theta):
        s = math.sin(theta)
        return (kya_ref(fz + dfz * s) + kya_ref(fz - dfz * s)) * s * s

    ref = 4 / math.pi * integrate.quad(integrand, 0.0, math.pi / 2, epsabs=0, epsrel=1e-13)[0]
    for amp in (0.0, 1e-7):
        got = effective_axle_cornering_stiffness(tire, fz, dfz, amp)
        assert got < 2 * kya_ref(fz)
        assert got == pytest.approx(ref, rel=1e-6)


def test_axle_df_linear_tire_is_exactly_two_c():
    lt = LinearTire(45_000.0, 2_000.0)
    for amp in (0.0, 1e-4, 0.05, 0.3):
        for dfz in (0.0, 1000.0, 5000.0):
            got = effective_axle_cornering_stiffness(lt, 4000.0, dfz, amp)
            assert got == pytest.approx(90_000.0, rel=1e-12)


def test_axle_df_decreases_with_amplitude(tire):
    amps = np.linspace(0.0, 0.4, 81)
    for dfz in (0.0, 1000.0, 2500.0):
        c = effective_axle_cornering_stiffness(tire, 4000.0, dfz, amps, n=16)
        assert np.all(np.diff(c) < 0)
    c8 = effective_axle_cornering_stiffness(tire, 4000.0, 1000.0, amps[amps <= 0.15])
    assert np.all(np.diff(c8) < 0)


@pytest.mark.parametrize("dfz", [0.0, 1500.0, 4500.0])  # 4500 N: the inner wheel lifts
def test_axle_df_matches_fft_first_harmonic(tire, dfz):
    fz, amp, m = 4000.0, 0.05, 4096
    theta = 2 * np.pi * np.arange(m) / m
    s = np.sin(theta)
    fz_up = np.maximum(fz + dfz * s, 0.0)
    fz_down = np.maximum(fz - dfz * s, 0.0)
    g = tire.lateral_force(fz_up, amp * s, offsets=False) + tire.lateral_force(
        fz_down, amp * s, offsets=False
    )
    b1 = -2.0 * np.fft.rfft(g)[1].imag / m  # g = sum b_k sin(k theta) + ...
    got = effective_axle_cornering_stiffness(tire, fz, dfz, amp)
    assert got == pytest.approx(b1 / amp, rel=1e-4)


def test_axle_df_wheel_lift_clipped(tire):
    # with dfz = fz the inner wheel just lifts; more transfer cannot give negative load
    lifted = effective_axle_cornering_stiffness(tire, 4000.0, 6000.0, 0.0)

    def integrand(theta):
        s = math.sin(theta)
        return (kya_ref(4000 + 6000 * s) + kya_ref(max(4000 - 6000 * s, 0.0))) * s * s

    ref = 4 / math.pi * integrate.quad(integrand, 0, math.pi / 2, points=[math.asin(2 / 3)])[0]
    assert lifted == pytest.approx(ref, rel=1e-8)
    # mixed batch: lifting and non-lifting designs in one call agree with one-by-one calls
    dfz = np.array([0.0, 2000.0, 6000.0])
    batch = effective_axle_cornering_stiffness(tire, 4000.0, dfz, 0.08)
    single = [effective_axle_cornering_stiffness(tire, 4000.0, d, 0.08) for d in dfz]
    np.testing.assert_allclose(batch, single, rtol=1e-13)


def test_axle_df_rejects_bad_n(tire):
    for n in (0, -1, 2.5, True):
        with pytest.raises(InputError):
            effective_axle_cornering_stiffness(tire, 4000.0, 0.0, 0.01, n=n)


# ------------------------------------------------------------------------------- broadcasting
def test_broadcasting(tire):
    fz = np.linspace(2000.0, 6000.0, 5)  # (5,)
    alpha = np.array([[0.01], [0.05], [0.1]])  # (3, 1)
    assert tire.lateral_force(fz, alpha).shape == (3, 5)
    assert tire.lateral_force(fz, alpha, np.zeros((3, 1)), offsets=False).shape == (3, 5)
    assert tire.cornering_stiffness(fz, alpha).shape == (3, 5)
    assert tire.camber_stiffness(fz).shape == (5,)
    assert _peak(tire, fz, alpha).shape == (3, 5)
    assert tire.friction_coefficient(fz).shape == (5,)
    f = tire.lateral_force(fz, alpha)
    for i in range(3):
        for j in range(5):
            assert f[i, j] == pytest.approx(fy_ref(float(fz[j]), float(alpha[i, 0])), rel=1e-12)
    c = effective_axle_cornering_stiffness(tire, fz, np.array([[0.0], [500.0], [1000.0]]), 0.05)
    assert c.shape == (3, 5)
    assert c[1, 2] == pytest.approx(effective_axle_cornering_stiffness(tire, fz[2], 500.0, 0.05))
    amp = np.array([[0.0], [1e-3], [0.1]])
    c = effective_axle_cornering_stiffness(tire, fz, 0.0, amp)
    assert c.shape == (3, 5)
    np.testing.assert_allclose(c[0], 2 * np.array([kya_ref(x) for x in fz]), rtol=1e-12)
    lt = LinearTire(np.array([40e3, 50e3, 60e3, 70e3, 80e3]))
    assert lt.lateral_force(fz, alpha).shape == (3, 5)
    c = effective_axle_cornering_stiffness(lt, np.array([[3000.0], [4000.0], [5000.0]]), 800.0, 0.1)
    assert c.shape == (3, 5)
    np.testing.assert_allclose(c, np.broadcast_to(2 * lt.cornering_stiffness_n_per_rad, (3, 5)))


def test_scalar_in_scalar_out(tire):
    assert np.ndim(tire.lateral_force(4000.0, 0.01)) == 0
    assert np.ndim(tire.cornering_stiffness(4000.0)) == 0
    assert np.ndim(effective_axle_cornering_stiffness(tire, 4000.0, 0.0, 0.01)) == 0


@pytest.mark.parametrize("fz", [2000.0, 4000.0, 6500.0])
def test_symmetric_camber_stiffness_is_slope(tire, fz):
    h = 1e-6
    slope = (
        tire.lateral_force(fz, 0.0, h, offsets=False)
        - tire.lateral_force(fz, 0.0, -h, offsets=False)
    ) / (2 * h)
    assert tire.camber_stiffness(fz, offsets=False) == pytest.approx(slope, rel=1e-6)
    assert tire.camber_stiffness(fz, offsets=False) > 0
