"""Choosing the compromise ("relatively optimal") solution from a Pareto front.

The paper does not say how it picked its Solution 1. rollmatch offers three documented,
tested rules, all on the front normalised by its own ideal and nadir points
(F_n = (F − ideal)/(nadir − ideal), every objective minimised, so 0 is best and 1 worst):

``minmax`` (default)
    Tchebycheff / achievement scalarising with weights w: argmin_i max_k w_k·F_n[i, k]; ties
    broken by the weighted sum. The design whose worst normalised objective is best: no metric
    is sacrificed more than necessary.
``topsis``
    TOPSIS with the ideal (0) and anti-ideal (1) points: argmax d⁻/(d⁺ + d⁻) with weighted
    Euclidean distances d⁺ to the ideal and d⁻ to the anti-ideal.
``knee``
    The point farthest on the ideal side of the hyperplane through the front's extreme points
    (Das 1999; Deb & Gupta 2011): the "bulge" of the front. Falls back to the hyperplane
    Σ F_n = 1 when the extreme points are degenerate.

pymoo's ``CompromiseProgramming`` (0.6.2) is broken; these are rollmatch's own.
"""

from __future__ import annotations

import numpy as np

from rollmatch.core.errors import InputError

__all__ = ["METHODS", "normalize_front", "select", "minmax", "topsis", "knee"]

METHODS = ("minmax", "topsis", "knee")


def normalize_front(F):
    """Normalise a front (N, M) to [0, 1] per objective by its ideal and nadir points.

    Parameters
    ----------
    F : array_like, shape (N, M)
        Objective values, all minimised.

    Returns
    -------
    ndarray
        Normalised front; an objective with zero range maps to 0.
    """
    F = np.asarray(F, dtype=float)
    if F.ndim != 2 or F.shape[0] == 0 or not np.all(np.isfinite(F)):
        raise InputError("front", F.shape, "must be a finite (N, M) array with N >= 1")
    lo, hi = F.min(axis=0), F.max(axis=0)
    rng = np.where(hi > lo, hi - lo, 1.0)
    return (F - lo) / rng


def _weights(w, m):
    if w is None:
        return np.ones(m)
    w = np.asarray(w, dtype=float)
    if w.shape != (m,) or not np.all(np.isfinite(w)) or np.any(w < 0) or not np.any(w > 0):
        raise InputError(
            "weights", w.tolist() if w.ndim else w, f"must be {m} numbers >= 0, not all 0"
        )
    return w / w.sum() * m


def minmax(F, weights=None, reference=None) -> int:
    """Index of the Tchebycheff (min–max) compromise of front ``F`` (N, M); with a
    ``reference`` point (aspiration levels, objective units) the achievement scalarising
    function max_k w_k·(F_n − z_n)_k (Wierzbicki 1980): the design closest to the reference
    in the weighted worst objective."""
    Fn = normalize_front(F)
    w = _weights(weights, Fn.shape[1])
    if reference is not None:
        F = np.asarray(F, dtype=float)
        z = np.asarray(reference, dtype=float)
        if z.shape != (Fn.shape[1],) or not np.all(np.isfinite(z)):
            raise InputError("reference", z.tolist() if z.ndim else z,
                             f"must be {Fn.shape[1]} finite numbers")
        lo, hi = F.min(axis=0), F.max(axis=0)
        Fn = Fn - (z - lo) / np.where(hi > lo, hi - lo, 1.0)
    score = np.max(Fn * w, axis=1)
    tie = np.sum(Fn * w, axis=1)
    order = np.lexsort((tie, np.round(score, 12)))
    return int(order[0])


def topsis(F, weights=None) -> int:
    """Index of the TOPSIS compromise of front ``F`` (N, M)."""
    Fn = normalize_front(F)
    w = _weights(weights, Fn.shape[1])
    dp = np.sqrt(np.sum((w * Fn) ** 2, axis=1))
    dm = np.sqrt(np.sum((w * (1.0 - Fn)) ** 2, axis=1))
    with np.errstate(invalid="ignore"):
        c = np.where(dp + dm > 0, dm / (dp + dm), 0.0)
    return int(np.argmax(c))


def knee(F, weights=None) -> int:
    """Index of the knee point of front ``F`` (N, M): farthest below the extreme-point plane."""
    Fn = normalize_front(F)
    m = Fn.shape[1]
    w = _weights(weights, m)
    Fw = Fn * w
    ext = Fw[np.argmin(Fw + 1e-9 * Fw.sum(axis=1, keepdims=True), axis=0)]  # (M, M) extremes
    try:
        normal = np.linalg.solve(ext, np.ones(m))  # plane n·x = 1 through the extremes
        if not np.all(np.isfinite(normal)) or np.any(normal <= 0):
            raise np.linalg.LinAlgError
    except np.linalg.LinAlgError:
        normal = np.ones(m)
    dist = (1.0 - Fw @ normal) / np.linalg.norm(normal)  # > 0 on the ideal side
    return int(np.argmax(dist))


def select(F, method="minmax", weights=None, reference=None) -> int:
    """Index of the compromise of front ``F`` (N, M) by ``method`` (see module docstring).

    Parameters
    ----------
    F : array_like, shape (N, M)
        Objective values, all minimised [units of each objective].
    method : {"minmax", "topsis", "knee"}
        Selection rule.
    weights : array_like, shape (M,), optional
        Relative importance of the objectives [-] (default equal).
    reference : array_like, shape (M,), optional
        Reference point (aspiration levels) in objective units, ``minmax`` only [units of
        each objective].
    """
    if method not in METHODS:
        raise InputError("method", method, f"must be one of {', '.join(METHODS)}")
    if reference is not None:
        if method != "minmax":
            raise InputError("reference", list(np.ravel(reference)),
                             f"applies to the minmax method, not {method}")
        return minmax(F, weights, reference)
    return {"minmax": minmax, "topsis": topsis, "knee": knee}[method](F, weights)
