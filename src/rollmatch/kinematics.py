"""Suspension kinematics from hardpoints (paper §3): a double wishbone solved in 3-D over
wheel travel, batched over geometries and travel points.

Axes ISO 8855 (x forward, y left, z up), the left wheel (y > 0), z from the ground at design
ride height; SI inside ([m]; :meth:`DoubleWishbone.from_mm` takes millimetres).

The linkage. The lower and upper arms turn about their chassis pivots (``lower_front``,
``lower_rear``; ``upper_front``, ``upper_rear``); the upright is a rigid body carried by the
ball joints (``lower_ball``, ``upper_ball``) and steered by the tie rod (``tie_rod_inner`` on
the chassis, ``tie_rod_outer`` on the upright); it carries the wheel centre and a point on the
spin axis inboard of it (``spindle``). The spring acts between ``spring_lower`` (on the lower
arm) and ``spring_upper`` (chassis).

The solution. Unknowns: the upright's triangle lower_ball, upper_ball, tie_rod_outer (9
coordinates). Constraints: the two distances of each ball joint to its arm's pivots, the
triangle's three sides, the tie rod's length, and the wheel centre's height = design + travel
— 9 equations. A point carried by a rigid body (the wheel centre and spindle by the upright,
spring_lower by the lower arm) is o + a·u + b·v + c·(u × v) in the body's triangle (u = p − o,
v = q − o; a, b, c from the design), exact for any rigid motion, so the height equation is
bilinear and every row of the Jacobian analytic (distance rows 2(p − q)). Newton's method from
the design points translated by the travel, all geometries and travel points in one batched
solve (no per-point loop), to 1e-12 m.

Outputs (:class:`KinematicCurves`) per geometry and travel: camber and toe of the spin axis,
track change and wheel-centre path, the spring's length and motion ratio (d length / d travel,
by differentiating the solved motion), and the front-view construction: each arm's plane (its
pivot axis and ball joint) cut by the transverse plane of the wheel centre gives a line; the
two lines meet at the instant centre; the line from the contact point (below the wheel centre,
on the ground, which moves up with the wheel) through it crosses the centre plane y = 0 at the
roll centre.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError

__all__ = ["DOUBLE_WISHBONE_POINTS", "DoubleWishbone", "KinematicCurves", "solve_double_wishbone"]

#: hardpoint names of the double wishbone, in the order of :attr:`DoubleWishbone.points`
DOUBLE_WISHBONE_POINTS = (
    "lower_front", "lower_rear", "lower_ball", "upper_front", "upper_rear", "upper_ball",
    "tie_rod_inner", "tie_rod_outer", "wheel_center", "spindle", "spring_lower", "spring_upper",
)  # fmt: skip

#: the moving points that are unknowns of the solve (the upright's triangle)
_MOVING = ("lower_ball", "upper_ball", "tie_rod_outer")
#: rigid distances (pairs of names) that the motion keeps
_LINKS = (
    ("lower_ball", "lower_front"), ("lower_ball", "lower_rear"),
    ("upper_ball", "upper_front"), ("upper_ball", "upper_rear"),
    ("tie_rod_outer", "tie_rod_inner"),
    ("upper_ball", "lower_ball"), ("tie_rod_outer", "lower_ball"),
    ("tie_rod_outer", "upper_ball"),
)  # fmt: skip
#: points carried by a rigid body, and the body's three defining points (origin, u, v)
_CARRIED = {
    "wheel_center": ("lower_ball", "upper_ball", "tie_rod_outer"),
    "spindle": ("lower_ball", "upper_ball", "tie_rod_outer"),
    "spring_lower": ("lower_front", "lower_rear", "lower_ball"),
}
#: a point closer than this to another is "coincident" [m]
COINCIDENT_M = 1e-4


@dataclass(frozen=True)
class DoubleWishbone:
    """Hardpoints of a double-wishbone corner (left wheel), [m], each an array (..., 3)
    (a leading batch of geometries allowed).

    Attributes
    ----------
    points : dict
        ``{name: ndarray (..., 3)}`` for every name of :data:`DOUBLE_WISHBONE_POINTS` [m].
    """

    points: dict

    def __post_init__(self):
        missing = [k for k in DOUBLE_WISHBONE_POINTS if k not in self.points]
        if missing:
            raise InputError("hardpoints", ", ".join(missing),
                             "missing (a double wishbone needs " + ", ".join(DOUBLE_WISHBONE_POINTS)
                             + ")")  # fmt: skip
        extra = sorted(set(self.points) - set(DOUBLE_WISHBONE_POINTS))
        if extra:
            raise InputError("hardpoints", ", ".join(extra), "unknown point names")
        pts = {}
        for k in DOUBLE_WISHBONE_POINTS:
            p = np.asarray(self.points[k], dtype=float)
            if p.shape[-1:] != (3,) or not np.all(np.isfinite(p)):
                raise InputError(f"hardpoints.{k}", self.points[k], "must be finite [x, y, z]")
            pts[k] = p
        object.__setattr__(self, "points", pts)
        for a, b in [*_LINKS, ("lower_front", "lower_rear"), ("upper_front", "upper_rear")]:
            d = np.linalg.norm(pts[a] - pts[b], axis=-1)
            if np.any(d < COINCIDENT_M):
                raise InputError(f"hardpoints.{a}", pts[a].tolist(),
                                 f"coincides with {b} (closer than {COINCIDENT_M * 1e3:g} mm)")  # fmt: skip

    @classmethod
    def from_mm(cls, points_mm):
        """From ``{name: [x, y, z]}`` in millimetres (a vehicle file's table)."""
        return cls({k: np.asarray(v, dtype=float) * 1e-3 for k, v in points_mm.items()})

    @property
    def batch_shape(self):
        """Broadcast batch shape of the points."""
        return np.broadcast_shapes(*(p.shape[:-1] for p in self.points.values()))


@dataclass(frozen=True)
class KinematicCurves:
    """Curves of one corner over wheel travel, arrays (batch..., T).

    Attributes
    ----------
    travel : ndarray (T,)
        Wheel-centre travel, + bump [m].
    camber : ndarray
        Camber of the spin axis [rad], + top of the wheel out.
    toe : ndarray
        Toe [rad], + toe-in (front of the wheel towards the centre plane).
    track_change : ndarray
        Change of the wheel centre's y (half-track) [m], + outwards.
    wheel_center : ndarray (..., T, 3)
        Wheel-centre path [m].
    spring_length : ndarray
        Distance spring_lower–spring_upper [m].
    spring_motion_ratio : ndarray
        −d spring length / d travel [-] (+ the spring compresses in bump).
    instant_center : ndarray (..., T, 2)
        Front-view instant centre (y, z) [m] (±inf where the arm lines are parallel).
    roll_center_height : ndarray
        Roll-centre height above the ground under the wheel [m].
    points : dict
        The solved moving points, ``{name: ndarray (..., T, 3)}`` [m].
    """

    travel: np.ndarray
    camber: np.ndarray
    toe: np.ndarray
    track_change: np.ndarray
    wheel_center: np.ndarray
    spring_length: np.ndarray
    spring_motion_ratio: np.ndarray
    instant_center: np.ndarray
    roll_center_height: np.ndarray
    points: dict


def _frame_coefficients(o, p, q, x):
    """(a, b, c) with x − o = a·u + b·v + c·(u × v), u = p − o, v = q − o (design)."""
    u, v = p - o, q - o
    m = np.stack([u, v, np.cross(u, v)], axis=-1)
    return np.linalg.solve(m, (x - o)[..., None])[..., 0]


def _carried(o, p, q, abc):
    """A point fixed to the rigid body of o, p, q: o + a·u + b·v + c·(u × v). Exact for any
    rigid motion of the body, since its triangle keeps its shape (so u × v turns with it)."""
    u, v = p - o, q - o
    w = np.cross(u, v)
    return o + abc[..., 0:1] * u + abc[..., 1:2] * v + abc[..., 2:3] * w


def _solve(geom, travel, tol=1e-12, max_iter=30):
    """Newton on the 9 constraints of the upright's triangle; returns every moving point
    (batch..., T, 3)."""
    P = {k: v[..., None, :] for k, v in geom.points.items()}  # (batch..., 1, 3)
    shape = np.broadcast_shapes(geom.batch_shape + (1,), travel.shape) + (3,)
    lift = np.zeros(shape)
    lift[..., 2] = travel
    x = {k: np.broadcast_to(P[k], shape) + lift for k in _MOVING}  # the start: translated
    length2 = [np.sum((P[a] - P[b]) ** 2, axis=-1) for a, b in _LINKS]
    abc = {k: _frame_coefficients(*(P[n] for n in body), P[k]) for k, body in _CARRIED.items()}
    a, b, c = (abc["wheel_center"][..., i] for i in range(3))
    z_target = P["wheel_center"][..., 2] + travel
    idx = {k: 3 * i for i, k in enumerate(_MOVING)}
    n = 3 * len(_MOVING)
    batch = shape[:-1]
    ok = False
    for _ in range(max_iter):
        res = np.empty(batch + (n,))
        jac = np.zeros(batch + (n, n))
        for row, ((pa_name, pb_name), l2) in enumerate(zip(_LINKS, length2, strict=True)):
            pa = x[pa_name] if pa_name in x else np.broadcast_to(P[pa_name], shape)
            pb = x[pb_name] if pb_name in x else np.broadcast_to(P[pb_name], shape)
            d = pa - pb
            res[..., row] = np.sum(d * d, axis=-1) - l2
            if pa_name in idx:
                jac[..., row, idx[pa_name] : idx[pa_name] + 3] = 2 * d
            if pb_name in idx:
                jac[..., row, idx[pb_name] : idx[pb_name] + 3] = -2 * d
        # the wheel centre's height, a bilinear function of the triangle (analytic Jacobian)
        o, p, q = x["lower_ball"], x["upper_ball"], x["tie_rod_outer"]
        u, v = p - o, q - o
        row = len(_LINKS)
        res[..., row] = _carried(o, p, q, abc["wheel_center"])[..., 2] - z_target
        ez = np.array([0.0, 0.0, 1.0])
        d_u = a[..., None] * ez + c[..., None] * np.stack([v[..., 1], -v[..., 0], 0 * v[..., 0]], -1)
        d_v = b[..., None] * ez + c[..., None] * np.stack([-u[..., 1], u[..., 0], 0 * u[..., 0]], -1)
        jac[..., row, idx["upper_ball"] : idx["upper_ball"] + 3] = d_u
        jac[..., row, idx["tie_rod_outer"] : idx["tie_rod_outer"] + 3] = d_v
        jac[..., row, idx["lower_ball"] : idx["lower_ball"] + 3] = ez - d_u - d_v
        with np.errstate(all="ignore"):
            try:
                step = np.linalg.solve(jac, -res[..., None])[..., 0]
            except np.linalg.LinAlgError:
                break
        if not np.all(np.isfinite(step)):
            break
        for k in _MOVING:
            x[k] = x[k] + step[..., idx[k] : idx[k] + 3]
        if np.max(np.abs(step)) < tol:
            ok = True
            break
    for k, body in _CARRIED.items():
        pts = [x[nm] if nm in x else np.broadcast_to(P[nm], shape) for nm in body]
        x[k] = _carried(*pts, abc[k])
    return x, ok


def _front_view_line(p1, p2, ball, x_cut):
    """The arm plane (pivots p1, p2 and the ball joint) cut by the plane x = x_cut: a line in
    (y, z) as homogeneous coefficients (a, b, c) of a·y + b·z + c = 0."""
    nrm = np.cross(p2 - p1, ball - p1)  # plane normal
    # plane: nrm·(p − p1) = 0 at x = x_cut: n_y y + n_z z + (n_x (x_cut − x1) − n_y y1 − n_z z1)
    c = nrm[..., 0] * (x_cut - p1[..., 0]) - nrm[..., 1] * p1[..., 1] - nrm[..., 2] * p1[..., 2]
    return np.stack([nrm[..., 1], nrm[..., 2], c], axis=-1)


def solve_double_wishbone(geom: DoubleWishbone, travel) -> KinematicCurves:
    """Camber, toe, track change, spring motion ratio and roll centre over wheel travel.

    Parameters
    ----------
    geom : DoubleWishbone
        Hardpoints [m] (batch of geometries allowed).
    travel : array_like, shape (T,)
        Wheel-centre travel from design height, + bump [m].

    Returns
    -------
    KinematicCurves

    Raises
    ------
    InputError
        If the linkage cannot close at some travel (names the largest travel reached).
    """
    travel = np.asarray(travel, dtype=float).reshape(-1)
    if not np.all(np.isfinite(travel)):
        raise InputError("travel", travel.tolist(), "must be finite [m]")
    x, ok = _solve(geom, travel)
    if not ok or not all(np.all(np.isfinite(v)) for v in x.values()):
        bad = travel[np.argmax(np.abs(travel))]
        raise InputError("travel", f"{bad * 1e3:g} mm",
                         "the linkage does not close (a link too short for this wheel travel): "
                         "ask for less travel or check the hardpoints")  # fmt: skip
    P = {k: v[..., None, :] for k, v in geom.points.items()}
    wc, sp = x["wheel_center"], x["spindle"]
    axis = wc - sp  # outwards along the spin axis
    camber = np.arctan2(-axis[..., 2], np.hypot(axis[..., 0], axis[..., 1]))
    toe = np.arctan2(axis[..., 0], axis[..., 1])
    track = wc[..., 1] - P["wheel_center"][..., 1]
    spring = np.linalg.norm(x["spring_lower"] - P["spring_upper"], axis=-1)
    # motion ratio: d length / d travel from the solved motion (a second-order difference on
    # the travel grid; the grid must be ordered)
    mr = -np.gradient(spring, travel, axis=-1) if travel.size > 1 else np.full(spring.shape, np.nan)
    # front view: instant centre of the two arm lines in the wheel centre's transverse plane
    lo = _front_view_line(P["lower_front"], P["lower_rear"], x["lower_ball"], wc[..., 0])
    up = _front_view_line(P["upper_front"], P["upper_rear"], x["upper_ball"], wc[..., 0])
    ic_h = np.cross(lo, up)  # homogeneous (y, z, w)
    ground_z = wc[..., 2] - P["wheel_center"][..., 2]  # the ground under the wheel moves with it
    cp = np.stack([wc[..., 1], ground_z], axis=-1)
    w = ic_h[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        ic = np.stack([ic_h[..., 0] / w, ic_h[..., 1] / w], axis=-1)
    # direction from the contact point to the instant centre (also at infinity: the lines'
    # common direction)
    far = np.abs(w) <= 1e-12 * np.hypot(ic_h[..., 0], ic_h[..., 1])
    d = np.where(far[..., None], np.stack([ic_h[..., 0], ic_h[..., 1]], axis=-1),
                 np.stack([ic_h[..., 0] - w * cp[..., 0], ic_h[..., 1] - w * cp[..., 1]],
                          axis=-1))  # fmt: skip
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -cp[..., 0] / d[..., 0]
    rc_z = cp[..., 1] + t * d[..., 1]
    return KinematicCurves(travel=travel, camber=camber, toe=toe, track_change=track,
                           wheel_center=wc, spring_length=spring, spring_motion_ratio=mr,
                           instant_center=ic, roll_center_height=rc_z - ground_z,
                           points=x)  # fmt: skip
