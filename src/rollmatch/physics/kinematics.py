"""Suspension kinematics from hardpoints (paper §3): a double wishbone and a five-link multilink
solved in 3-D over wheel travel and opposite-wheel roll, batched over geometries and travel
points.

Axes ISO 8855 (x forward, y left, z up), the left wheel (y > 0), z from the ground at design
ride height; SI inside ([m]; :func:`corner_from_mm` and ``from_mm`` take millimetres).

The linkage. Both corners are an upright (knuckle) held by five rods, each a fixed distance
between a chassis point and a point of the upright:

- :class:`DoubleWishbone`: each A-arm is two rods from its chassis pivots (``lower_front``,
  ``lower_rear``; ``upper_front``, ``upper_rear``) to its ball joint (``lower_ball``,
  ``upper_ball``), and the tie rod (``tie_rod_inner`` → ``tie_rod_outer``). The spring and
  damper sit on the lower arm (``spring_lower``, ``damper_lower``; the arm is the rigid body of
  its pivots and ball joint) and on the chassis (``spring_upper``, ``damper_upper``).
- :class:`Multilink`: five rods ``<link>_inner`` (chassis) → ``<link>_outer`` (upright) for
  ``upper_front``, ``upper_rear``, ``lower_front``, ``lower_rear`` and ``toe_link``; spring and
  damper from the upright (``spring_lower``, ``damper_lower``) to the chassis.

Both carry the wheel centre (``wheel_center``) and a point inboard of it on the spin axis
(``spindle``). A damper not given acts along the spring.

The solution. Unknowns: the upright's triangle wheel_center, spindle and the outer point of the
steering rod (tie rod or toe link) — 9 coordinates. A point fixed to a rigid body with triangle
(o, p, q) is o + a·u + b·v + c·(u × v) (u = p − o, v = q − o; a, b, c from the design), exact
for any rigid motion, so every rod's outer point is bilinear in the unknowns. Equations: the
triangle's three sides, the five rod lengths, the wheel centre's height = design + travel — 9,
with analytic Jacobians. Newton's method to 1e-12 m, all geometries and travel points in one
batched solve (no per-point Python loop); with numba installed, large batches go through a
compiled kernel that continues each geometry from one travel point to the next (the numpy
solve stays the reference; they agree to 1e-12 m). Derivatives with respect to travel are exact:
the implicit function theorem gives d(triangle)/ds = J⁻¹·e_height at the solution.

Outputs (:class:`KinematicCurves`) per geometry and travel: camber and toe of the spin axis and
their gains, track change, the wheel-centre path, the spring's and damper's lengths and motion
ratios (−d length / d travel), the upright's instantaneous screw axis (its angular velocity per
unit travel and the axis point and pitch, paper §3.2), and the front-view instant centre and
roll-centre height: for the double wishbone by the classical construction (each arm's plane cut
by the transverse plane of the wheel centre gives a line; they meet at the instant centre), for
the multilink where the screw axis pierces that plane (the paper's construction, Fig. 9); the
line from the contact point (below the wheel centre, on the ground, which moves up with the
wheel) through the instant centre crosses the centre plane y = 0 at the roll centre.

:func:`lumped_kinematics` turns a corner into the vehicle file's lumped values at design height
(spring and damper motion ratios, roll-centre height, roll steer, roll camber);
:func:`roll_kinematics` gives the axle in opposite-wheel roll; :func:`eq5_motion_ratio` is the
paper's planar lever formula (eq. 5) for the double wishbone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rollmatch._kernels.loader import compiled
from rollmatch._kernels.policy import NUMBA_MIN
from rollmatch.core.errors import InputError

__all__ = [
    "DOUBLE_WISHBONE_POINTS",
    "MULTILINK_POINTS",
    "SUSPENSION_TYPES",
    "DoubleWishbone",
    "Eq5Levers",
    "KinematicCurves",
    "Multilink",
    "RollCurves",
    "corner_from_mm",
    "eq5_motion_ratio",
    "lumped_kinematics",
    "roll_kinematics",
    "solve_kinematics",
]

#: hardpoint names of the double wishbone (``damper_lower``, ``damper_upper`` optional)
DOUBLE_WISHBONE_POINTS = (
    "lower_front", "lower_rear", "lower_ball", "upper_front", "upper_rear", "upper_ball",
    "tie_rod_inner", "tie_rod_outer", "wheel_center", "spindle", "spring_lower", "spring_upper",
)
_ML_LINKS = ("upper_front", "upper_rear", "lower_front", "lower_rear", "toe_link")
#: hardpoint names of the five-link multilink (``damper_lower``, ``damper_upper`` optional)
MULTILINK_POINTS = (
    *(f"{k}_{e}" for k in _ML_LINKS for e in ("inner", "outer")),
    "wheel_center", "spindle", "spring_lower", "spring_upper",
)
_OPTIONAL = ("damper_lower", "damper_upper")
#: a point closer than this to another is "coincident" [m]
COINCIDENT_M = 1e-4
#: travel points per chunk of the output computation
CHUNK_POINTS = 8192


class _Corner:
    """Validation shared by the corner types (frozen dataclasses with a ``points`` dict)."""

    TYPE = ""
    POINTS: tuple = ()
    LINKS: tuple = ()  # (chassis point, upright point) of the five rods
    STEER = ""  # the steering rod's outer point: the triangle's third vertex
    #: points carried by another body than the upright: {point: (o, p, q) of that body}
    ARM_POINTS: dict = {}

    def __post_init__(self):
        given = dict(self.points)
        missing = [k for k in self.POINTS if k not in given]
        if missing:
            raise InputError("hardpoints", ", ".join(missing),
                             f"missing (a {self.TYPE} needs " + ", ".join(self.POINTS) + ")")
        extra = sorted(set(given) - set(self.POINTS) - set(_OPTIONAL))
        if extra:
            raise InputError("hardpoints", ", ".join(extra),
                             f"unknown point names for a {self.TYPE} (allowed: "
                             + ", ".join(self.POINTS + _OPTIONAL) + ")")
        if ("damper_lower" in given) != ("damper_upper" in given):
            raise InputError("hardpoints", "damper_lower/damper_upper",
                             "give both damper mounts or neither (then the damper acts along "
                             "the spring)")
        pts = {}
        for k, v in given.items():
            p = np.asarray(v, dtype=float)
            if p.shape[-1:] != (3,) or not np.all(np.isfinite(p)):
                raise InputError(f"hardpoints.{k}", _show(v), "must be finite [x, y, z]")
            pts[k] = p
        pts.setdefault("damper_lower", pts["spring_lower"])
        pts.setdefault("damper_upper", pts["spring_upper"])
        object.__setattr__(self, "points", pts)
        pairs = [*self.LINKS, ("wheel_center", "spindle"), ("wheel_center", self.STEER),
                 ("spindle", self.STEER), ("spring_lower", "spring_upper"),
                 ("damper_lower", "damper_upper"), *self._extra_pairs()]
        for a, b in pairs:
            d = np.linalg.norm(pts[a] - pts[b], axis=-1)
            if np.any(d < COINCIDENT_M):
                raise InputError(f"hardpoints.{a}", _show(pts[a] * 1e3),
                                 f"coincides with {b} (closer than {COINCIDENT_M * 1e3:g} mm)")
        axis = pts["wheel_center"] - pts["spindle"]
        off = np.cross(axis, pts[self.STEER] - pts["spindle"])
        if np.any(np.linalg.norm(off, axis=-1) < COINCIDENT_M * np.linalg.norm(axis, axis=-1)):
            raise InputError(f"hardpoints.{self.STEER}", _show(pts[self.STEER] * 1e3),
                             "lies on the spin axis (wheel_center–spindle): it must be off it "
                             "to steer the upright")

    def _extra_pairs(self):
        return []

    @classmethod
    def from_mm(cls, points_mm):
        """From ``{name: [x, y, z]}`` in millimetres (a vehicle file's table)."""
        return cls({k: np.asarray(v, dtype=float) * 1e-3 for k, v in points_mm.items()})

    @property
    def batch_shape(self):
        """Broadcast batch shape of the points."""
        return np.broadcast_shapes(*(p.shape[:-1] for p in self.points.values()))

    def to_mm(self) -> dict:
        """``{name: [x, y, z]}`` in millimetres (a single geometry), rounded to 1 nm so that
        values read from millimetres come back as written."""
        return {k: [float(x) for x in np.round(v * 1e3, 6)] for k, v in self.points.items()}


def _same(geom, a, b):
    return a in geom.points and b in geom.points and geom.points[a] is geom.points[b]


def _show(v):
    try:
        return np.round(np.asarray(v, dtype=float), 3).tolist()
    except (TypeError, ValueError):
        return v


@dataclass(frozen=True)
class DoubleWishbone(_Corner):
    """Hardpoints of a double-wishbone corner (left wheel), [m], each an array (..., 3)
    (a leading batch of geometries allowed).

    Attributes
    ----------
    points : dict
        ``{name: ndarray (..., 3)}`` for every name of :data:`DOUBLE_WISHBONE_POINTS` [m]
        (and optionally ``damper_lower``, ``damper_upper``).
    """

    points: dict
    TYPE = "double-wishbone"
    POINTS = DOUBLE_WISHBONE_POINTS
    LINKS = (("lower_front", "lower_ball"), ("lower_rear", "lower_ball"),
             ("upper_front", "upper_ball"), ("upper_rear", "upper_ball"),
             ("tie_rod_inner", "tie_rod_outer"))
    STEER = "tie_rod_outer"
    ARM_POINTS = {"spring_lower": ("lower_front", "lower_rear", "lower_ball"),
                  "damper_lower": ("lower_front", "lower_rear", "lower_ball")}

    def _extra_pairs(self):
        return [("lower_front", "lower_rear"), ("upper_front", "upper_rear"),
                ("upper_ball", "lower_ball"), ("tie_rod_outer", "lower_ball"),
                ("tie_rod_outer", "upper_ball")]


@dataclass(frozen=True)
class Multilink(_Corner):
    """Hardpoints of a five-link corner (left wheel), [m], each an array (..., 3).

    Attributes
    ----------
    points : dict
        ``{name: ndarray (..., 3)}`` for every name of :data:`MULTILINK_POINTS` [m] (and
        optionally ``damper_lower``, ``damper_upper``); the spring and damper act between the
        upright and the chassis.
    """

    points: dict
    TYPE = "multilink"
    POINTS = MULTILINK_POINTS
    LINKS = tuple((f"{k}_inner", f"{k}_outer") for k in _ML_LINKS)
    STEER = "toe_link_outer"
    ARM_POINTS = {}


#: ``type`` of a vehicle file's ``[front.hardpoints]`` table → class
SUSPENSION_TYPES = {"double-wishbone": DoubleWishbone, "multilink": Multilink}


def corner_from_mm(table: dict, where: str = "hardpoints"):
    """A corner from a vehicle file's hardpoint table: ``type`` and ``{name: [x, y, z]}`` [mm].

    Raises
    ------
    InputError
        Naming ``where.type`` or ``where.<point>`` for a missing/unknown type, a missing,
        unknown, malformed or coincident point.
    """
    if not isinstance(table, dict):
        raise InputError(where, table, "must be a table of hardpoints")
    kind = table.get("type")
    if kind not in SUSPENSION_TYPES:
        raise InputError(f"{where}.type", kind,
                         f"must be one of {', '.join(map(repr, SUSPENSION_TYPES))}")
    pts = {}
    for k, v in table.items():
        if k == "type":
            continue
        ok = (isinstance(v, list) and len(v) == 3
              and all(isinstance(x, int | float) and not isinstance(x, bool) for x in v))
        if not ok:
            raise InputError(f"{where}.{k}", v, "must be [x, y, z] in mm (numbers)")
        pts[k] = v
    try:
        return SUSPENSION_TYPES[kind].from_mm(pts)
    except InputError as exc:
        raise InputError(exc.field.replace("hardpoints", where, 1), exc.value, exc.rule) from None


@dataclass(frozen=True)
class KinematicCurves:
    """Curves of one corner over wheel travel, arrays (batch..., T).

    Attributes
    ----------
    travel : ndarray (T,)
        Wheel-centre travel, + bump [m].
    camber : ndarray
        Camber of the spin axis [rad], + top of the wheel out.
    camber_gain : ndarray
        d camber / d travel [rad/m].
    toe : ndarray
        Toe [rad], + toe-in (front of the wheel towards the centre plane).
    toe_gain : ndarray
        d toe / d travel [rad/m] (bump steer).
    track_change : ndarray
        Change of the wheel centre's y (half-track) [m], + outwards.
    wheel_center : ndarray (..., T, 3)
        Wheel-centre path [m].
    spring_length, damper_length : ndarray
        Distance between the lower and upper mounts [m].
    spring_motion_ratio, damper_motion_ratio : ndarray
        −d length / d travel [-] (+ the spring compresses in bump).
    angular_velocity : ndarray (..., T, 3)
        The upright's rotation per unit travel [rad/m] (direction of the screw axis).
    screw_axis_point : ndarray (..., T, 3)
        The point of the instantaneous screw axis nearest the wheel centre [m] (NaN where the
        upright translates).
    screw_pitch : ndarray
        Translation along the screw axis per rotation [m/rad] (inf where it translates).
    instant_center : ndarray (..., T, 2)
        Front-view instant centre (y, z) [m] of the type's construction (±inf/NaN where the
        lines are parallel): the double wishbone's from its arms' planes, the multilink's
        :attr:`motion_instant_center`.
    motion_instant_center : ndarray (..., T, 2)
        Where the normals to the front-view velocities of the wheel centre and the contact
        point meet (y, z) [m]: the front-view instant centre of the solved motion.
    axis_instant_center : ndarray (..., T, 2)
        Where the screw axis pierces the transverse plane of the wheel centre (y, z) [m] (the
        paper's §3.2 construction; far away when the axis is nearly parallel to the plane, as
        it is with caster change or bump steer).
    contact_point : ndarray (..., T, 3)
        The upright's point at the design contact patch [m].
    roll_center_height : ndarray
        Roll-centre height above the ground under the wheel [m]: the line from the contact
        point through the instant centre, at y = 0.
    points : dict
        The solved moving points, ``{name: ndarray (..., T, 3)}`` [m].
    """

    travel: np.ndarray
    camber: np.ndarray
    camber_gain: np.ndarray
    toe: np.ndarray
    toe_gain: np.ndarray
    track_change: np.ndarray
    wheel_center: np.ndarray
    spring_length: np.ndarray
    spring_motion_ratio: np.ndarray
    damper_length: np.ndarray
    damper_motion_ratio: np.ndarray
    angular_velocity: np.ndarray
    screw_axis_point: np.ndarray
    screw_pitch: np.ndarray
    instant_center: np.ndarray
    motion_instant_center: np.ndarray
    axis_instant_center: np.ndarray
    contact_point: np.ndarray
    roll_center_height: np.ndarray
    points: dict

    def to_frame(self):
        """A single geometry's curves as a DataFrame in file units (mm, deg), one row per
        travel point."""
        import pandas as pd

        if self.camber.ndim != 1:
            raise InputError("curves", self.camber.shape, "to_frame needs a single geometry")
        deg = np.degrees
        return pd.DataFrame({
            "travel_mm": self.travel * 1e3,
            "camber_deg": deg(self.camber),
            "camber_gain_deg_per_mm": deg(self.camber_gain) * 1e-3,
            "toe_deg": deg(self.toe),
            "toe_gain_deg_per_mm": deg(self.toe_gain) * 1e-3,
            "track_change_mm": self.track_change * 1e3,
            "wheel_center_x_mm": self.wheel_center[:, 0] * 1e3,
            "wheel_center_y_mm": self.wheel_center[:, 1] * 1e3,
            "wheel_center_z_mm": self.wheel_center[:, 2] * 1e3,
            "spring_length_mm": self.spring_length * 1e3,
            "spring_motion_ratio": self.spring_motion_ratio,
            "damper_length_mm": self.damper_length * 1e3,
            "damper_motion_ratio": self.damper_motion_ratio,
            "instant_center_y_mm": self.instant_center[:, 0] * 1e3,
            "instant_center_z_mm": self.instant_center[:, 1] * 1e3,
            "roll_center_height_mm": self.roll_center_height * 1e3,
            "screw_axis_x_mm": self.screw_axis_point[:, 0] * 1e3,
            "screw_axis_y_mm": self.screw_axis_point[:, 1] * 1e3,
            "screw_axis_z_mm": self.screw_axis_point[:, 2] * 1e3,
            "screw_direction_x": _unit(self.angular_velocity)[:, 0],
            "screw_direction_y": _unit(self.angular_velocity)[:, 1],
            "screw_direction_z": _unit(self.angular_velocity)[:, 2],
            "screw_pitch_mm_per_rad": self.screw_pitch * 1e3,
        })


def _unit(w):
    n = np.linalg.norm(w, axis=-1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(n > 0, w / n, np.nan)


# -- rigid-body helpers ---------------------------------------------------------------------
def _cross(a, b):
    """a × b over the last axis (numpy's cross without its axis juggling)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    np.subtract(a1 * b2, a2 * b1, out=out[..., 0])
    np.subtract(a2 * b0, a0 * b2, out=out[..., 1])
    np.subtract(a0 * b1, a1 * b0, out=out[..., 2])
    return out


def _dot(a, b):
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _frame_coefficients(o, p, q, x):
    """(a, b, c) with x − o = a·u + b·v + c·(u × v), u = p − o, v = q − o (design)."""
    u, v = p - o, q - o
    m = np.stack([u, v, np.cross(u, v)], axis=-1)
    return np.linalg.solve(m, (x - o)[..., None])[..., 0]


class _Frame:
    """A rigid body's triangle (o, p, q) and its rates: the points it carries, o + a·u + b·v +
    c·(u × v) (u = p − o, v = q − o), exact for any rigid motion since the triangle keeps its
    shape (so u × v turns with it), and their rates (u × v computed once per body)."""

    def __init__(self, o, p, q, do=None, dp=None, dq=None):
        self.o, self.u, self.v = o, p - o, q - o
        self.w = _cross(self.u, self.v)
        if do is not None:
            self.do, self.du, self.dv = do, dp - do, dq - do
            self.dw = _cross(self.du, self.v) + _cross(self.u, self.dv)

    def point(self, abc):
        return self.o + abc[..., 0:1] * self.u + abc[..., 1:2] * self.v + abc[..., 2:3] * self.w

    def rate(self, abc):
        return (self.do + abc[..., 0:1] * self.du + abc[..., 1:2] * self.dv
                + abc[..., 2:3] * self.dw)


# -- the constraint system ------------------------------------------------------------------
@dataclass(frozen=True)
class _System:
    """The corner's constraints in arrays over the batch of geometries (G = product of the
    batch shape, flattened)."""

    x0: np.ndarray  # (G, 3, 3) design triangle wheel_center, spindle, steering-rod outer
    chassis: np.ndarray  # (G, 5, 3) the rods' chassis points
    abc: np.ndarray  # (G, 5, 3) the rods' upright points in the triangle's frame
    rod2: np.ndarray  # (G, 5) squared rod lengths
    side2: np.ndarray  # (G, 3) squared sides |p-o|², |q-o|², |q-p|²


def _system(geom) -> _System:
    shape = geom.batch_shape
    P = {k: np.broadcast_to(v, shape + (3,)).reshape(-1, 3) for k, v in geom.points.items()}
    tri = [P["wheel_center"], P["spindle"], P[geom.STEER]]
    x0 = np.stack(tri, axis=1)
    chassis = np.stack([P[c] for c, _ in geom.LINKS], axis=1)
    outer = np.stack([P[u] for _, u in geom.LINKS], axis=1)
    abc = _frame_coefficients(*(t[:, None, :] for t in tri), outer)
    rod2 = np.sum((outer - chassis) ** 2, axis=-1)
    o, p, q = tri
    side2 = np.stack([np.sum((p - o) ** 2, -1), np.sum((q - o) ** 2, -1),
                      np.sum((q - p) ** 2, -1)], axis=-1)
    return _System(np.ascontiguousarray(x0), np.ascontiguousarray(chassis),
                   np.ascontiguousarray(abc), rod2, side2)


def _residual_jacobian(sys_, X, s):
    """Residuals (N, 9) and Jacobian (N, 9, 9) at triangles X (N, 3, 3), N = G·T broadcast as
    (G, T); unknown order (o, p, q) × (x, y, z)."""
    o, p, q = X[..., 0, :], X[..., 1, :], X[..., 2, :]
    u, v, w = p - o, q - o, q - p
    abc = sys_.abc[:, None]  # (G, 1, 5, 3)
    a, b, c = abc[..., 0:1], abc[..., 1:2], abc[..., 2:3]
    uu, vv = u[..., None, :], v[..., None, :]
    pts = o[..., None, :] + a * uu + b * vv + c * np.cross(uu, vv)
    d = pts - sys_.chassis[:, None]  # (G, T, 5, 3)
    batch = X.shape[:-2]
    res = np.empty(batch + (9,))
    jac = np.zeros(batch + (9, 9))
    res[..., 0] = np.sum(u * u, -1) - sys_.side2[:, None, 0]
    res[..., 1] = np.sum(v * v, -1) - sys_.side2[:, None, 1]
    res[..., 2] = np.sum(w * w, -1) - sys_.side2[:, None, 2]
    res[..., 3:8] = np.sum(d * d, -1) - sys_.rod2[:, None]
    res[..., 8] = o[..., 2] - sys_.x0[:, None, 0, 2] - s
    jac[..., 0, 0:3], jac[..., 0, 3:6] = -2 * u, 2 * u
    jac[..., 1, 0:3], jac[..., 1, 6:9] = -2 * v, 2 * v
    jac[..., 2, 3:6], jac[..., 2, 6:9] = -2 * w, 2 * w
    # d/dp of the carried point: a·I − c·[v]×, d/dq: b·I + c·[u]×; dᵀ[v]× = (d × v)ᵀ
    jp = a * d - c * np.cross(d, vv)
    jq = b * d + c * np.cross(d, uu)
    jac[..., 3:8, 3:6] = 2 * jp
    jac[..., 3:8, 6:9] = 2 * jq
    jac[..., 3:8, 0:3] = 2 * (d - jp - jq)
    jac[..., 8, 2] = 1.0
    return res, jac


def _solve_numpy(sys_, travel, tol=1e-12, max_iter=30):
    """Newton from the design triangle translated by the travel, all points at once. Returns
    X (G, T, 3, 3), dX/ds (G, T, 3, 3) and the per-point convergence (G, T)."""
    G, T = sys_.x0.shape[0], travel.size
    lift = np.zeros((T, 3, 3))
    lift[:, :, 2] = travel[:, None]
    X = sys_.x0[:, None] + lift  # (G, T, 3, 3)
    s = travel[None, :]
    ok = np.zeros((G, T), dtype=bool)
    failed = np.zeros((G, T), dtype=bool)
    for _ in range(max_iter):
        res, jac = _residual_jacobian(sys_, X, s)
        step = _batched_solve(jac, -res)
        failed |= ~np.all(np.isfinite(step), axis=-1)
        step = np.where((ok | failed)[..., None], 0.0, step)  # converged or lost: held
        X = X + step.reshape(G, T, 3, 3)
        ok |= ~failed & (np.max(np.abs(step), axis=-1) < tol)
        if np.all(ok | failed):
            break
    res, jac = _residual_jacobian(sys_, X, s)
    rhs = np.zeros((G, T, 9))
    rhs[..., 8] = 1.0
    dX = _batched_solve(jac, rhs).reshape(G, T, 3, 3)
    ok &= np.all(np.isfinite(dX), axis=(-1, -2)) & np.all(np.abs(res) < 1e-9, axis=-1)
    return X, dX, ok


def _batched_solve(a, b):
    """a⁻¹ b over a batch; NaN where a matrix is singular or not finite (the others solved)."""
    with np.errstate(all="ignore"):
        good = np.all(np.isfinite(a), axis=(-1, -2)) & np.all(np.isfinite(b), axis=-1)
        a = np.where(good[..., None, None], a, np.eye(a.shape[-1]))
        try:
            x = np.linalg.solve(a, np.where(good[..., None], b, 0.0)[..., None])[..., 0]
        except np.linalg.LinAlgError:  # some singular: one at a time
            x = np.full(b.shape, np.nan)
            for i in np.ndindex(b.shape[:-1]):
                try:
                    x[i] = np.linalg.solve(a[i], b[i])
                except np.linalg.LinAlgError:
                    pass
    return np.where(good[..., None], x, np.nan)


def _worst_rod(sys_, g, s, links):
    """The rod furthest from its length after Newton's failed attempt at one point."""
    one = _System(*(x[g : g + 1] for x in (sys_.x0, sys_.chassis, sys_.abc, sys_.rod2,
                                             sys_.side2)))
    X = one.x0[:, None].copy()
    X[..., 2] += s
    for _ in range(30):
        res, jac = _residual_jacobian(one, X, np.array([[s]]))
        with np.errstate(all="ignore"):
            try:
                step = np.linalg.lstsq(jac[0, 0], -res[0, 0], rcond=None)[0]
            except np.linalg.LinAlgError:
                break
        if not np.all(np.isfinite(step)):
            break
        X = X + step.reshape(1, 1, 3, 3)
    err = np.abs(res[0, 0, 3:8]) / one.rod2[0]
    inner, outer = links[int(np.argmax(err))]
    return f"{inner}–{outer}"


def _solve(geom, travel, path="auto"):
    sys_ = _system(geom)
    n = sys_.x0.shape[0] * travel.size
    kernel = None
    if path == "numba" or (path == "auto" and n >= NUMBA_MIN["kinematics.solve_corners"]):
        kernel = compiled("kinematics", "solve_corners")
        if kernel is None and path == "numba":
            raise InputError("path", path, "needs numba installed (pip install numba)")
    if path not in ("auto", "numpy", "numba"):
        raise InputError("path", path, "must be 'auto', 'numpy' or 'numba'")
    if kernel is not None:
        X, dX, W, ok = kernel(sys_.x0, sys_.chassis, sys_.abc, sys_.rod2, sys_.side2, travel)
    else:
        X, dX, ok = _solve_numpy(sys_, travel)
        W = None
    return sys_, X, dX, W, ok


# -- outputs --------------------------------------------------------------------------------
def _front_view_line(p1, p2, ball, x_cut):
    """The arm plane (pivots p1, p2 and the ball joint) cut by the plane x = x_cut: a line in
    (y, z) as homogeneous coefficients (a, b, c) of a·y + b·z + c = 0."""
    nrm = _cross(p2 - p1, ball - p1)  # plane normal
    c = nrm[..., 0] * (x_cut - p1[..., 0]) - nrm[..., 1] * p1[..., 1] - nrm[..., 2] * p1[..., 2]
    return np.stack([nrm[..., 1], nrm[..., 2], c], axis=-1)


def _angular_velocity(o, p, q, do, dp, dq):
    """ω with du = ω × u, dv = ω × v (least squares, exact for a rigid motion): the normal
    equations M ω = u × du + v × dv, M = (|u|² I − u uᵀ) + (|v|² I − v vᵀ), solved by the
    adjugate (M is symmetric positive definite for a triangle)."""
    u, v, du, dv = p - o, q - o, dp - do, dq - do
    rhs = _cross(u, du) + _cross(v, dv)
    tr = _dot(u, u) + _dot(v, v)
    m = [[None] * 3 for _ in range(3)]
    for i in range(3):
        for j in range(i, 3):
            m[i][j] = m[j][i] = (tr if i == j else 0.0) - u[..., i] * u[..., j] - v[..., i] * v[..., j]
    c00 = m[1][1] * m[2][2] - m[1][2] * m[2][1]
    c01 = m[1][2] * m[2][0] - m[1][0] * m[2][2]
    c02 = m[1][0] * m[2][1] - m[1][1] * m[2][0]
    c11 = m[0][0] * m[2][2] - m[0][2] * m[2][0]
    c12 = m[0][1] * m[2][0] - m[0][0] * m[2][1]
    c22 = m[0][0] * m[1][1] - m[0][1] * m[1][0]
    det = m[0][0] * c00 + m[0][1] * c01 + m[0][2] * c02
    r0, r1, r2 = rhs[..., 0], rhs[..., 1], rhs[..., 2]
    return np.stack([c00 * r0 + c01 * r1 + c02 * r2, c01 * r0 + c11 * r1 + c12 * r2,
                     c02 * r0 + c12 * r1 + c22 * r2], axis=-1) / det[..., None]


def _roll_center(ic_h, wc_y, ground_z):
    """Roll-centre height above the point (wc_y, ground_z) from the homogeneous front-view
    instant centre (y, z, w): the line from that point through it, at y = 0."""
    w = ic_h[..., 2]
    far = np.abs(w) <= 1e-12 * np.hypot(ic_h[..., 0], ic_h[..., 1])
    d = np.where(far[..., None], ic_h[..., :2],
                 np.stack([ic_h[..., 0] - w * wc_y, ic_h[..., 1] - w * ground_z], axis=-1))
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -wc_y / d[..., 0]
    return t * d[..., 1]


def solve_kinematics(geom, travel, path: str = "auto") -> KinematicCurves:
    """Camber, toe, track change, motion ratios, screw axis and roll centre over wheel travel.

    Parameters
    ----------
    geom : DoubleWishbone or Multilink
        Hardpoints [m] (a batch of geometries allowed).
    travel : array_like, shape (T,)
        Wheel-centre travel from design height, + bump [m].
    path : {"auto", "numpy", "numba"}, optional
        The solve: the compiled kernel ("numba"), the numpy reference, or the kernel for
        batches of at least ``NUMBA_MIN["kinematics.solve_corners"]`` points when numba is installed (default).

    Returns
    -------
    KinematicCurves

    Raises
    ------
    InputError
        If the linkage cannot close at some travel (names the travel and, for a batch, the
        geometry).
    """
    if not isinstance(geom, _Corner):
        raise InputError("geometry", type(geom).__name__, "must be a DoubleWishbone or Multilink")
    travel = np.asarray(travel, dtype=float).reshape(-1)
    if travel.size == 0 or not np.all(np.isfinite(travel)):
        raise InputError("travel", travel.tolist(), "must be finite [m], at least one point")
    shape = geom.batch_shape
    sys_, X, dX, W, ok = _solve(geom, travel, path)
    if not np.all(ok):
        bad = np.argwhere(~ok)  # (geometry, travel) pairs
        g, t = bad[np.argmin(np.abs(travel[bad[:, 1]]))]  # the smallest travel that fails
        where = f" (geometry {tuple(int(i) for i in np.unravel_index(g, shape))})" if shape else ""
        rod = _worst_rod(sys_, g, travel[t], geom.LINKS)
        raise InputError("travel", f"{travel[t] * 1e3:g} mm",
                         f"the linkage does not close{where}: the rod {rod} cannot keep its "
                         "length at this wheel travel; ask for less travel or check the "
                         "hardpoints")
    G, T = sys_.x0.shape[0], travel.size
    flat = {k: np.broadcast_to(v, shape + (3,)).reshape(G, 1, 3) for k, v in geom.points.items()}
    step = max(1, CHUNK_POINTS // T)  # outputs chunk by chunk: the temporaries stay in cache
    out = None
    for i in range(0, G, step):
        cut = slice(i, i + step)
        part = _curves(geom, {k: v[cut] for k, v in flat.items()}, X[cut], dX[cut],
                       None if W is None else W[cut])
        if out is None:  # the result arrays, written chunk by chunk
            out = {k: np.empty((G,) + v.shape[1:]) for k, v in part.items() if k != "points"}
            out["points"] = {n: np.empty((G,) + v.shape[1:]) for n, v in part["points"].items()}
        for k, v in part.items():
            if k == "points":
                for n, pt in v.items():
                    out[k][n][cut] = pt
            else:
                out[k][cut] = v
    out = {k: ({n: a.reshape(shape + a.shape[1:]) for n, a in v.items()} if k == "points"
               else v.reshape(shape + v.shape[1:])) for k, v in out.items()}
    return KinematicCurves(travel=travel, **out)


def _curves(geom, P, X, dX, W):
    """The output curves of geometries (G, ...) from the solved triangles X (G, T, 3, 3), their
    rates dX and (from the kernel) the angular velocity W; P: {name: (G, 1, 3)}."""
    o, p, q = X[..., 0, :], X[..., 1, :], X[..., 2, :]
    do, dp, dq = dX[..., 0, :], dX[..., 1, :], dX[..., 2, :]
    tri0 = [P["wheel_center"], P["spindle"], P[geom.STEER]]
    moving, rates = {"wheel_center": o, "spindle": p, geom.STEER: q}, {}
    upright = _Frame(o, p, q, do, dp, dq)
    on_arms = {n for body in geom.ARM_POINTS.values() for n in body}
    for _, name in geom.LINKS:
        if name not in moving:
            abc = _frame_coefficients(*tri0, P[name])
            moving[name] = upright.point(abc)
            if name in on_arms:
                rates[name] = upright.rate(abc)
    arms = {}
    for name in ("spring_lower", "damper_lower"):
        body = geom.ARM_POINTS.get(name)
        if name == "damper_lower" and _same(geom, "damper_lower", "spring_lower"):
            moving[name], rates[name] = moving["spring_lower"], rates["spring_lower"]
            continue
        if body is None:  # on the upright
            frame, abc = upright, _frame_coefficients(*tri0, P[name])
        else:  # on an arm: two chassis pivots and a ball joint of the upright
            if body not in arms:
                pts = [moving.get(n, np.broadcast_to(P[n], o.shape)) for n in body]
                zero = np.zeros_like(o)
                arms[body] = _Frame(*pts, *(rates.get(n, zero) for n in body))
            frame, abc = arms[body], _frame_coefficients(*(P[n] for n in body), P[name])
        moving[name], rates[name] = frame.point(abc), frame.rate(abc)
    axis, daxis = o - p, do - dp  # outwards along the spin axis
    h = np.hypot(axis[..., 0], axis[..., 1])
    dh = (axis[..., 0] * daxis[..., 0] + axis[..., 1] * daxis[..., 1]) / h
    camber = np.arctan2(-axis[..., 2], h)
    camber_gain = (-h * daxis[..., 2] + axis[..., 2] * dh) / (h * h + axis[..., 2] ** 2)
    toe = np.arctan2(axis[..., 0], axis[..., 1])
    toe_gain = (axis[..., 1] * daxis[..., 0] - axis[..., 0] * daxis[..., 1]) / (h * h)
    lengths, ratios = {}, {}
    for kind in ("spring", "damper"):
        d = moving[f"{kind}_lower"] - P[f"{kind}_upper"]
        lengths[kind] = np.linalg.norm(d, axis=-1)
        ratios[kind] = -_dot(d, rates[f"{kind}_lower"]) / lengths[kind]
    if W is None:  # the reference: from the triangle's rates
        omega = _angular_velocity(o, p, q, do, dp, dq)
    else:  # the kernel solves for it
        omega = W
    w2 = _dot(omega, omega)
    with np.errstate(divide="ignore", invalid="ignore"):
        turning = w2 > 1e-18
        screw_point = np.where(turning[..., None], o + _cross(omega, do) / w2[..., None], np.nan)
        pitch = np.where(turning, _dot(omega, do) / w2, np.inf)
        # the screw axis through the transverse plane of the wheel centre (homogeneous y, z, w)
        t_cut = (o[..., 0] - screw_point[..., 0])
        ax_h = np.stack([screw_point[..., 1] * omega[..., 0] + t_cut * omega[..., 1],
                         screw_point[..., 2] * omega[..., 0] + t_cut * omega[..., 2],
                         omega[..., 0]], axis=-1)
    # the contact point: the upright's point at the design contact patch (below the wheel
    # centre on the ground); the front-view instant centre of the motion: where the normals to
    # the front-view velocities of the wheel centre and the contact point meet
    cp_abc = _frame_coefficients(*tri0, P["wheel_center"] * np.array([1.0, 1.0, 0.0]))
    cp, dcp = upright.point(cp_abc), upright.rate(cp_abc)

    def normal(x, v):  # the front-view line through x perpendicular to v (homogeneous)
        return np.stack([v[..., 1], v[..., 2], -(v[..., 1] * x[..., 1] + v[..., 2] * x[..., 2])],
                        axis=-1)

    motion_h = _cross(normal(o, do), normal(cp, dcp))
    if isinstance(geom, DoubleWishbone):  # the classical construction from the arms' planes
        lo = _front_view_line(P["lower_front"], P["lower_rear"], moving["lower_ball"], o[..., 0])
        up = _front_view_line(P["upper_front"], P["upper_rear"], moving["upper_ball"], o[..., 0])
        ic_h = _cross(lo, up)
    else:
        ic_h = motion_h
    with np.errstate(divide="ignore", invalid="ignore"):
        ic = ic_h[..., :2] / ic_h[..., 2:3]
        motion_ic = motion_h[..., :2] / motion_h[..., 2:3]
        axis_ic = ax_h[..., :2] / ax_h[..., 2:3]
    ground_z = o[..., 2] - P["wheel_center"][..., 2]  # the ground under the wheel moves with it
    rc = _roll_center(ic_h, cp[..., 1], cp[..., 2]) + (cp[..., 2] - ground_z)
    return dict(
        camber=camber, camber_gain=camber_gain, toe=toe, toe_gain=toe_gain,
        track_change=o[..., 1] - P["wheel_center"][..., 1], wheel_center=o,
        spring_length=lengths["spring"], spring_motion_ratio=ratios["spring"],
        damper_length=lengths["damper"], damper_motion_ratio=ratios["damper"],
        angular_velocity=omega, screw_axis_point=screw_point, screw_pitch=pitch,
        instant_center=ic, motion_instant_center=motion_ic, axis_instant_center=axis_ic,
        contact_point=cp, roll_center_height=rc, points=moving,
    )




# -- the axle in roll and the lumped values ---------------------------------------------------
@dataclass(frozen=True)
class RollCurves:
    """An axle of two mirrored corners in opposite-wheel roll, arrays (batch..., R).

    Attributes
    ----------
    roll_angle : ndarray (R,)
        Body roll relative to the axle [rad], + right side down (ISO 8855; a left turn): the
        right wheel moves up by (t/2)·tan φ relative to the body, the left one down.
    steer : ndarray
        Mean road-wheel steer of the two wheels [rad], + to the left.
    roll_steer : ndarray
        The model's roll steer of this axle, steer per roll [rad/rad] with its sign: + adds
        understeer (front: −steer/φ, rear: +steer/φ; NaN at φ = 0).
    inclination : ndarray
        Mean inclination of the wheels to the road [rad], + leaning left (the lean of the body
        in a left turn is negative).
    roll_camber : ndarray
        −inclination/φ [rad/rad]: the fraction of the body's roll the wheels follow (NaN at 0).
    roll_center : ndarray (..., R, 2)
        Where the two wheels' force lines (contact point → instant centre) meet, in the body's
        transverse plane (y, z) [m], z above the design ground.
    """

    roll_angle: np.ndarray
    steer: np.ndarray
    roll_steer: np.ndarray
    inclination: np.ndarray
    roll_camber: np.ndarray
    roll_center: np.ndarray


def roll_kinematics(geom, track, roll_deg, axle: str = "front", path="auto") -> RollCurves:
    """The axle of ``geom`` and its mirror image in opposite-wheel roll.

    Parameters
    ----------
    geom : DoubleWishbone or Multilink
        The left corner [m] (the right one is its mirror in y = 0).
    track : float or array_like
        Track width [m] (the lever of the roll: wheel travel ±(t/2)·tan φ).
    roll_deg : array_like, shape (R,)
        Body roll angles [deg].
    axle : {"front", "rear"}
        Which axle (the sign of the roll steer that adds understeer).
    path : str, optional
        As :func:`solve_kinematics`.

    Returns
    -------
    RollCurves
    """
    if axle not in ("front", "rear"):
        raise InputError("axle", axle, "must be 'front' or 'rear'")
    phi = np.radians(np.asarray(roll_deg, dtype=float).reshape(-1))
    z = 0.5 * np.asarray(track, dtype=float)[..., None] * np.tan(phi)
    if z.ndim > 1 or np.ndim(track):
        raise InputError("track", track, "must be a scalar here (one axle)")
    k = solve_kinematics(geom, np.concatenate([-z, z]), path)
    n = phi.size
    left = slice(0, n)  # the left wheel in rebound for φ > 0
    right = slice(n, 2 * n)  # the right wheel: the mirror of the left corner at +z
    # steer: left wheel toe-in turns it right (−), right wheel toe-in turns it left (+)
    steer = 0.5 * (-k.toe[..., left] + k.toe[..., right])
    # lean (+ left): left wheel top out = left; right wheel top out = right; the body −φ
    incl = 0.5 * (k.camber[..., left] - k.camber[..., right]) - phi
    with np.errstate(divide="ignore", invalid="ignore"):
        sign = -1.0 if axle == "front" else 1.0
        rs = np.where(phi != 0, sign * steer / phi, np.nan)
        rcam = np.where(phi != 0, -incl / phi, np.nan)
    # force lines in the body frame: the left contact point (y_L, −z), the right (−y_R, +z)
    ic_l, ic_r = k.instant_center[..., left, :], k.instant_center[..., right, :]
    ic_r = np.stack([-ic_r[..., 0], ic_r[..., 1]], axis=-1)
    cp_l = np.stack([k.wheel_center[..., left, 1], -z + 0 * ic_l[..., 0]], axis=-1)
    cp_r = np.stack([-k.wheel_center[..., right, 1], z + 0 * ic_r[..., 0]], axis=-1)

    def line(a, b):  # homogeneous line through two points
        return np.cross(np.concatenate([a, np.ones(a.shape[:-1] + (1,))], -1),
                        np.concatenate([b, np.ones(b.shape[:-1] + (1,))], -1))

    m = np.cross(line(cp_l, ic_l), line(cp_r, ic_r))
    with np.errstate(divide="ignore", invalid="ignore"):
        rc = m[..., :2] / m[..., 2:3]
    return RollCurves(roll_angle=phi, steer=steer, roll_steer=rs, inclination=incl,
                      roll_camber=rcam, roll_center=rc)


def lumped_kinematics(geom, track, axle: str) -> dict:
    """The vehicle file's lumped suspension values of a corner at design height.

    Parameters
    ----------
    geom : DoubleWishbone or Multilink
        The left corner [m] (one geometry, or a batch: points (N, 3)).
    track : float or array_like
        Track width [m] (the lever of body roll: wheel travel ±(t/2)·φ).
    axle : {"front", "rear"}
        Which axle (the sign convention of the roll steer).

    Returns
    -------
    dict
        SI values under the :class:`~rollmatch.inputs.vehicle.Axle` attribute names (floats, or
        arrays (N,) for a batch):
        ``spring_motion_ratio``, ``damper_motion_ratio`` (−d length / d travel),
        ``roll_center_height`` [m], ``roll_steer`` [rad/rad] (front −toe gain·t/2, rear
        +toe gain·t/2: + adds understeer) and ``roll_camber`` [rad/rad] (1 + camber gain·t/2:
        1 is a wheel fixed to the body), the derivatives exact at zero travel.
    """
    if axle not in ("front", "rear"):
        raise InputError("axle", axle, "must be 'front' or 'rear'")
    k = solve_kinematics(geom, np.array([0.0]), path="numpy")
    half = 0.5 * np.asarray(track, dtype=float)
    sign = -1.0 if axle == "front" else 1.0

    def out(x):  # a float for one geometry, an array over a batch of them
        return float(x) if np.ndim(x) == 0 else np.asarray(x, dtype=float)

    return {
        "spring_motion_ratio": out(k.spring_motion_ratio[..., 0]),
        "damper_motion_ratio": out(k.damper_motion_ratio[..., 0]),
        "roll_center_height": out(k.roll_center_height[..., 0]),
        "roll_steer": out(sign * k.toe_gain[..., 0] * half),
        "roll_camber": out(1.0 + k.camber_gain[..., 0] * half),
    }


@dataclass(frozen=True)
class Eq5Levers:
    """The levers of the paper's eq. 5 for a double wishbone at design height.

    Attributes
    ----------
    c : float
        Distance of the spring's lower mount from the lower arm's pivot axis [m].
    p : float
        Distance of the lower ball joint from that axis [m].
    n1 : float
        Front-view distance from the instant centre to the lower ball joint [m].
    n2 : float
        Lateral distance from the instant centre to the wheel centre [m].
    gamma : float
        Angle between the spring's axis and the path of its lower mount [rad].
    motion_ratio : float
        c·n1/(p·n2)·cos γ [-]; the spring's roll stiffness is ½·K_s·(motion_ratio·t)² (eq. 5).
    """

    c: float
    p: float
    n1: float
    n2: float
    gamma: float
    motion_ratio: float


def eq5_motion_ratio(geom: DoubleWishbone) -> Eq5Levers:
    """The spring motion ratio of the paper's eq. 5, K_φ = ½·K_s·(c·n₁·t/(p·n₂)·cos γ)².

    The planar lever construction (the paper's Fig. 3): the spring mount turns with the lower
    arm about its pivot axis (radius c), the ball joint too (radius p); the upright turns about
    the front-view instant centre M', so the ball joint moves n₁/n₂ as far as the wheel centre
    vertically; the spring takes the part cos γ of its mount's motion. Exact for a linkage that
    moves in the transverse plane (pivot axes along x); for inclined axes it is the front-view
    approximation (compare :attr:`KinematicCurves.spring_motion_ratio`).

    Parameters
    ----------
    geom : DoubleWishbone
        A single geometry [m].

    Returns
    -------
    Eq5Levers
    """
    if not isinstance(geom, DoubleWishbone):
        raise InputError("geometry", type(geom).__name__, "eq. 5 is the double wishbone's")
    P = geom.points
    a = P["lower_rear"] - P["lower_front"]
    a = a / np.linalg.norm(a)

    def radius(x):
        r = x - P["lower_front"]
        return r - np.dot(r, a) * a

    rc, rp = radius(P["spring_lower"]), radius(P["lower_ball"])
    c, p = float(np.linalg.norm(rc)), float(np.linalg.norm(rp))
    path = np.cross(a, rc)  # the mount's motion direction
    spring = P["spring_upper"] - P["spring_lower"]
    cos_g = abs(float(np.dot(path, spring))) / (np.linalg.norm(path) * np.linalg.norm(spring))
    k = solve_kinematics(geom, np.array([0.0]), path="numpy")
    ic = k.instant_center[0]
    n1 = float(np.hypot(*(P["lower_ball"][1:] - ic)))
    n2 = float(abs(P["wheel_center"][1] - ic[0]))
    return Eq5Levers(c=c, p=p, n1=n1, n2=n2, gamma=float(np.arccos(min(cos_g, 1.0))),
                     motion_ratio=c * n1 / (p * n2) * cos_g)
