"""Double-wishbone kinematics (issue 14, first part): closed forms and limits."""

from __future__ import annotations

import numpy as np
import pytest

import rollmatch as rm
from rollmatch.kinematics import _LINKS, DoubleWishbone, solve_double_wishbone

TRAVEL = np.linspace(-0.08, 0.08, 41)


def corner(**over):
    """A typical mid-size double wishbone, left wheel, mm (z from the ground)."""
    p = {
        "lower_front": [200, 350, 180], "lower_rear": [-200, 350, 180],
        "lower_ball": [0, 720, 160],
        "upper_front": [150, 450, 520], "upper_rear": [-150, 450, 520],
        "upper_ball": [0, 680, 500],
        "tie_rod_inner": [-150, 360, 250], "tie_rod_outer": [-140, 700, 260],
        "wheel_center": [0, 750, 300], "spindle": [0, 650, 300],
        "spring_lower": [0, 600, 175], "spring_upper": [0, 560, 600],
    }  # fmt: skip
    p.update(over)
    return DoubleWishbone.from_mm(p)


def parallel_equal():
    """Equal, parallel, horizontal arms with pivot axes along x, a parallel tie rod."""
    return corner(lower_front=[200, 400, 150], lower_rear=[-200, 400, 150], lower_ball=[0, 700, 150],
                  upper_front=[200, 400, 450], upper_rear=[-200, 400, 450], upper_ball=[0, 700, 450],
                  tie_rod_inner=[-150, 400, 300], tie_rod_outer=[-150, 700, 300],
                  spring_lower=[0, 600, 150])  # fmt: skip


def test_links_keep_their_lengths():
    g = corner()
    k = solve_double_wishbone(g, TRAVEL)
    pts = {n: k.points.get(n, g.points[n][None, :]) for n in g.points}
    for a, b in _LINKS:
        d = np.linalg.norm(pts[a] - pts[b], axis=-1)
        d0 = np.linalg.norm(g.points[a] - g.points[b])
        assert np.max(np.abs(d - d0)) < 1e-9, (a, b)
    assert np.allclose(k.wheel_center[:, 2] - 0.300, TRAVEL, atol=1e-12)


def test_parallel_equal_arms_translate_the_upright():
    k = solve_double_wishbone(parallel_equal(), TRAVEL)
    assert np.max(np.abs(k.camber)) < 1e-9 and np.max(np.abs(k.toe)) < 1e-9
    # the wheel centre moves on a circle of the arm length (0.3 m, pivots level with the arms)
    r = 0.300
    assert np.allclose(k.track_change, np.sqrt(r**2 - TRAVEL**2) - r, atol=1e-12)
    i0 = np.argmin(np.abs(TRAVEL))
    assert abs(k.roll_center_height[i0]) < 1e-12  # arms parallel to the ground: RC on it


def test_swing_axle_roll_centre_from_its_construction():
    """Both arm lines through P = (−200, 250) mm in the front view: the instant centre is P and
    the roll centre lies on the line from the contact point (750, 0) through P."""
    P = np.array([-200.0, 250.0])
    lb, ub = np.array([700.0, 150.0]), np.array([700.0, 450.0])
    lp, up = P + 0.5 * (lb - P), P + 0.5 * (ub - P)
    g = corner(lower_front=[200, *lp], lower_rear=[-200, *lp], lower_ball=[0, *lb],
               upper_front=[200, *up], upper_rear=[-200, *up], upper_ball=[0, *ub],
               tie_rod_inner=[-150, 350, 300], tie_rod_outer=[-150, 700, 300],
               spring_lower=[0, 500, 175])  # fmt: skip
    k = solve_double_wishbone(g, np.array([-0.001, 0.0, 0.001]))
    assert k.instant_center[1] * 1e3 == pytest.approx(P, abs=1e-9)
    rc = (0 - 750.0) * (P[1] - 0) / (P[0] - 750.0)
    assert k.roll_center_height[1] * 1e3 == pytest.approx(rc, abs=1e-9)


def test_instant_centre_from_the_construction_is_that_of_the_motion():
    """Pivot axes along x (a planar linkage at design, no toe): the wheel centre's velocity is
    perpendicular to its radius from the instant centre, and the camber gain is the upright's
    rotation about it, dγ/dz = 1/(y_IC − y_W) (+ x rotation tilts the spin axis up: top in)."""
    g = corner(lower_front=[200, 350, 170], lower_rear=[-200, 350, 170],
               upper_front=[150, 450, 520], upper_rear=[-150, 450, 520],
               tie_rod_inner=[-150, 380, 300], tie_rod_outer=[-150, 700, 300])  # fmt: skip
    t = np.linspace(-0.002, 0.002, 41)
    k = solve_double_wishbone(g, t)
    i = 20  # design
    v = np.gradient(k.wheel_center[:, 1:], t, axis=0, edge_order=2)[i]
    rad = k.wheel_center[i, 1:] - k.instant_center[i]
    assert abs(v @ rad) / (np.linalg.norm(v) * np.linalg.norm(rad)) < 1e-6
    gain = np.gradient(k.camber, t, edge_order=2)[i]
    assert gain == pytest.approx(1 / (k.instant_center[i, 0] - k.wheel_center[i, 1]), rel=1e-6)


def test_batched_geometries_equal_one_at_a_time():
    gs = [corner(), parallel_equal()]
    both = DoubleWishbone({n: np.stack([g.points[n] for g in gs]) for n in gs[0].points})
    kb = solve_double_wishbone(both, TRAVEL)
    for i, g in enumerate(gs):
        k = solve_double_wishbone(g, TRAVEL)
        assert np.allclose(kb.camber[i], k.camber, atol=1e-12, rtol=0)
        assert np.allclose(kb.roll_center_height[i], k.roll_center_height, atol=1e-12, rtol=0)


def test_a_typical_corner_has_a_plausible_spring_motion_ratio():
    k = solve_double_wishbone(corner(), TRAVEL)
    assert np.all((k.spring_motion_ratio > 0.3) & (k.spring_motion_ratio < 1.0))
    # the spring on the lower arm at about 0.68 of the arm's span: a ratio near that
    assert 0.55 < k.spring_motion_ratio[20] < 0.8


def test_bad_geometry_names_the_point_and_the_travel():
    with pytest.raises(rm.InputError, match="upper_ball"):
        corner(upper_ball=[0, 720, 160])  # on the lower ball joint
    with pytest.raises(rm.InputError, match="missing"):
        DoubleWishbone.from_mm({"lower_front": [0, 0, 0]})
    with pytest.raises(rm.InputError, match="travel.*does not close"):
        solve_double_wishbone(corner(), np.array([0.0, 0.5]))
