"""Batched real polynomials: coefficient arrays (..., degree+1) in increasing powers.

The transfer functions of :mod:`rollmatch.models.linear` and the exact peak search of
:mod:`rollmatch.metrics.handling` hold their polynomials this way, so that any number of designs
evaluates without a Python loop over designs.
"""

from __future__ import annotations

import numpy as np

__all__ = ["polymul", "polyadd", "polyval", "polyder", "pad_to"]


def polymul(p, q):
    """Product of batched polynomials.

    Parameters
    ----------
    p, q : array_like
        Coefficients along the last axis, increasing powers [-]; batch axes broadcast.

    Returns
    -------
    ndarray
        Coefficients of p·q.
    """
    p, q = np.asarray(p), np.asarray(q)
    shape = np.broadcast_shapes(p.shape[:-1], q.shape[:-1])
    out = np.zeros(shape + (p.shape[-1] + q.shape[-1] - 1,), dtype=np.result_type(p, q))
    for i in range(p.shape[-1]):
        out[..., i : i + q.shape[-1]] += p[..., i : i + 1] * q
    return out


def pad_to(p, n):
    """Coefficients ``p`` padded with zeros (higher powers) to length ``n``.

    Parameters
    ----------
    p : array_like
        Coefficients, increasing powers [-].
    n : int
        Length of the result (>= the length of ``p``) [-].
    """
    p = np.asarray(p)
    return np.concatenate([p, np.zeros(p.shape[:-1] + (n - p.shape[-1],))], axis=-1)


def polyadd(p, q):
    """Sum of batched polynomials of possibly different degree.

    Parameters
    ----------
    p, q : array_like
        Coefficients, increasing powers [-].
    """
    p, q = np.asarray(p), np.asarray(q)
    n = max(p.shape[-1], q.shape[-1])
    return pad_to(p, n) + pad_to(q, n)


def polyval(p, x):
    """Evaluate batched polynomials ``p`` (..., d+1) at ``x`` (..., F) → (..., F) (Horner).

    Parameters
    ----------
    p : array_like
        Coefficients, increasing powers [-].
    x : array_like
        Arguments (real or complex) [-]; a scalar gives the batch shape of ``p``.
    """
    p = np.asarray(p)
    x = np.asarray(x)
    if x.ndim == 0:  # scalar argument: result has the batch shape
        return polyval(p, x[None])[..., 0]
    out = np.broadcast_to(p[..., -1:], np.broadcast_shapes(p.shape[:-1] + (1,), x.shape))
    out = out.astype(np.result_type(p, x))  # a copy
    for k in range(p.shape[-1] - 2, -1, -1):
        out *= x
        out += p[..., k : k + 1]
    return out


def polyder(p):
    """Derivative of batched polynomials.

    Parameters
    ----------
    p : array_like
        Coefficients, increasing powers [-].
    """
    p = np.asarray(p)
    return p[..., 1:] * np.arange(1, p.shape[-1])
