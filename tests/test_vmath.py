"""The kernels' vectorisable transcendentals (:mod:`rollmatch._kernels.vmath`) against numpy's libm
over the whole line: a few ulp, NaN where numpy gives NaN, libm's quadrants for atan2."""

import numpy as np
import pytest

nb = pytest.importorskip("numba")


def _looped(func, n_args):
    """``func`` over arrays in a compiled loop (the way the kernels call it)."""
    if n_args == 1:
        @nb.njit(error_model="numpy")
        def run(a, out):
            for i in range(a.size):
                out[i] = func(a[i])
    else:
        @nb.njit(error_model="numpy")
        def run(a, b, out):
            for i in range(a.size):
                out[i] = func(a[i], b[i])
    return run


def _arguments():
    rng = np.random.default_rng(3)
    return np.concatenate([rng.uniform(-1e5, 1e5, 20000), rng.uniform(-10, 10, 20000),
                           rng.normal(0, 1e-3, 2000), np.linspace(-7, 7, 20001),
                           [0.0, -0.0, 1e-300, 0.66, 2.414213562373095, np.pi / 4, np.pi / 2,
                            np.inf, -np.inf, np.nan]])


@pytest.mark.parametrize("name, ref, ulps", [("vatan", np.arctan, 1), ("vsin", np.sin, 2),
                                             ("vtan", np.tan, 4)])
def test_against_numpy(name, ref, ulps):
    from rollmatch._kernels import vmath as _vmath
    x = _arguments()
    got = np.empty_like(x)
    _looped(getattr(_vmath, name), 1)(x, got)
    with np.errstate(invalid="ignore"):
        want = ref(x)
    assert np.array_equal(np.isnan(got), np.isnan(want))
    ok = np.isfinite(want)
    err = np.abs(got[ok] - want[ok]) / np.spacing(np.maximum(np.abs(want[ok]), 1e-300))
    assert err.max() <= ulps


def test_atan2_quadrants_and_signed_zeros():
    from rollmatch._kernels.vmath import vatan2

    rng = np.random.default_rng(4)
    y = np.concatenate([rng.normal(size=20000) * 10, [0.0, -0.0, 0.0, -0.0, 1, -1, 1, -1, np.inf]])
    x = np.concatenate([rng.normal(size=20000) * 10, [0.0, 0.0, -0.0, -0.0, 0.0, 0.0, -0.0, -0.0,
                                                      1]])
    got = np.empty_like(y)
    _looped(vatan2, 2)(y, x, got)
    want = np.arctan2(y, x)
    assert np.max(np.abs(got - want)) <= 4 * np.spacing(np.pi)
    assert np.array_equal(np.signbit(got[-9:]), np.signbit(want[-9:]))


def test_the_kernels_tuple_of_tyre_coefficients_holds_every_one():
    """_tires_numba._constants copies the packed array element by element: it must cover
    PARAMS, in order (a coefficient added to PARAMS and not to the copy would read as 0 or
    out of range)."""
    from rollmatch._kernels.tires import PARAMS, _constants

    P = np.arange(len(PARAMS), dtype=float) + 1.0
    assert _constants.py_func(P) == tuple(P)


def test_the_wheel_lanes_tuple_of_tyre_coefficients_holds_every_one():
    """_tires_numba.lane_constants reads lane j's column of the (PARAMS, lanes) array element
    by element: every coefficient, in order, of that column only."""
    from rollmatch._kernels.tires import PARAMS, lane_constants

    PW = np.arange(len(PARAMS) * 8, dtype=float).reshape(len(PARAMS), 8)
    for j in range(8):
        assert lane_constants.py_func(PW, j) == tuple(PW[:, j])
