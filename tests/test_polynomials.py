"""The batched polynomial helpers against numpy.polynomial, one row at a time."""

from __future__ import annotations

import numpy as np
import numpy.polynomial.polynomial as P
import pytest

from rollmatch.core.polynomials import pad_to, polyadd, polyder, polymul, polyval

RNG = np.random.default_rng(7)
A = RNG.normal(size=(5, 4))  # five cubics
B = RNG.normal(size=(5, 3))  # five quadratics


def test_polymul_is_numpys_product_per_row():
    got = polymul(A, B)
    assert got.shape == (5, 6)
    for i in range(5):
        assert np.allclose(got[i], P.polymul(A[i], B[i]), rtol=1e-13, atol=1e-13)


def test_polyadd_pads_the_shorter():
    got = polyadd(A, B)
    for i in range(5):
        assert np.allclose(got[i], P.polyadd(A[i], B[i]), rtol=1e-14)
    assert np.array_equal(polyadd(B, A), got)


def test_pad_to_adds_zero_high_powers():
    got = pad_to(B, 6)
    assert got.shape == (5, 6) and np.array_equal(got[:, :3], B) and not got[:, 3:].any()


def test_polyval_is_numpys_horner_at_complex_points():
    x = np.array([0.0, 0.5, -2.0, 3j, 1 + 1j])
    got = polyval(A, x)
    assert got.shape == (5, 5)
    for i in range(5):
        assert np.allclose(got[i], P.polyval(x, A[i]), rtol=1e-13)


def test_polyder_is_numpys_derivative():
    got = polyder(A)
    for i in range(5):
        assert np.allclose(got[i], P.polyder(A[i]), rtol=1e-14)


@pytest.mark.parametrize("shape", [(), (3,), (2, 3)])
def test_batch_shapes_broadcast(shape):
    p = np.broadcast_to(A[0], shape + (4,))
    q = np.broadcast_to(B[0], shape + (3,))
    assert polymul(p, q).shape == shape + (6,)
    assert np.allclose(polymul(p, q), P.polymul(A[0], B[0]))
