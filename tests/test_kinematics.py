"""Suspension kinematics from hardpoints (issue 14): closed forms, limits, and agreement between
constructions, types and solvers."""

from __future__ import annotations

import numpy as np
import pytest

import rollmatch as rm
from rollmatch.physics.kinematics import (
    DoubleWishbone,
    Multilink,
    eq5_motion_ratio,
    lumped_kinematics,
    roll_kinematics,
    solve_kinematics,
)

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
    }
    p.update(over)
    return DoubleWishbone.from_mm(p)


def parallel_equal():
    """Equal, parallel, horizontal arms with pivot axes along x, a parallel tie rod."""
    return corner(lower_front=[200, 400, 150], lower_rear=[-200, 400, 150], lower_ball=[0, 700, 150],
                  upper_front=[200, 400, 450], upper_rear=[-200, 400, 450], upper_ball=[0, 700, 450],
                  tie_rod_inner=[-150, 400, 300], tie_rod_outer=[-150, 700, 300],
                  spring_lower=[0, 600, 150])


def planar():
    """Pivot axes along x, ball joints and wheel centre at x = 0, the spring in that plane and
    the tie rod parallel to the lower arm with its inner end on the lower pivot axis' level:
    the upright moves in the transverse plane (no toe change)."""
    return corner(lower_front=[200, 350, 170], lower_rear=[-200, 350, 170],
                  upper_front=[150, 450, 520], upper_rear=[-150, 450, 520],
                  tie_rod_inner=[-150, 350, 170], tie_rod_outer=[-150, 720, 160],
                  spring_lower=[0, 600, 165], spring_upper=[0, 540, 600])


def as_multilink(g: DoubleWishbone) -> Multilink:
    """The double wishbone's rods as a five-link: each A-arm's two rods end at its ball joint."""
    P = g.points
    pts = {
        "upper_front_inner": P["upper_front"], "upper_front_outer": P["upper_ball"],
        "upper_rear_inner": P["upper_rear"], "upper_rear_outer": P["upper_ball"],
        "lower_front_inner": P["lower_front"], "lower_front_outer": P["lower_ball"],
        "lower_rear_inner": P["lower_rear"], "lower_rear_outer": P["lower_ball"],
        "toe_link_inner": P["tie_rod_inner"], "toe_link_outer": P["tie_rod_outer"],
        "wheel_center": P["wheel_center"], "spindle": P["spindle"],
        # the spring on the upright at the lower ball joint moves as a spring there on the arm
        "spring_lower": P["lower_ball"], "spring_upper": P["spring_upper"],
    }
    return Multilink(pts)


def multilink(**over):
    """A typical five-link rear corner, left wheel, mm."""
    p = {
        "upper_front_inner": [80, 420, 480], "upper_front_outer": [60, 660, 450],
        "upper_rear_inner": [-180, 430, 470], "upper_rear_outer": [-40, 650, 460],
        "lower_front_inner": [300, 380, 200], "lower_front_outer": [40, 700, 160],
        "lower_rear_inner": [-120, 360, 180], "lower_rear_outer": [-60, 710, 150],
        "toe_link_inner": [-250, 350, 230], "toe_link_outer": [-170, 690, 220],
        "wheel_center": [0, 745, 300], "spindle": [0, 645, 300],
        "spring_lower": [-20, 640, 200], "spring_upper": [-30, 600, 560],
    }
    p.update(over)
    return Multilink.from_mm(p)


def _distances_hold(g, k):
    pts = {n: k.points.get(n, g.points[n][None, :]) for n in g.points}
    pairs = [*g.LINKS, ("wheel_center", "spindle"), ("wheel_center", g.STEER),
             ("spindle", g.STEER)]
    for a, b in pairs:
        d = np.linalg.norm(pts[a] - pts[b], axis=-1)
        d0 = np.linalg.norm(g.points[a] - g.points[b])
        assert np.max(np.abs(d - d0)) < 1e-9, (a, b)


@pytest.mark.parametrize("make", [corner, multilink])
def test_links_keep_their_lengths(make):
    g = make()
    k = solve_kinematics(g, TRAVEL)
    _distances_hold(g, k)
    assert np.allclose(k.wheel_center[:, 2] - 0.300, TRAVEL, atol=1e-12)


def test_parallel_equal_arms_translate_the_upright():
    k = solve_kinematics(parallel_equal(), TRAVEL)
    assert np.max(np.abs(k.camber)) < 1e-9 and np.max(np.abs(k.toe)) < 1e-9
    # the wheel centre moves on a circle of the arm length (0.3 m, pivots level with the arms)
    r = 0.300
    assert np.allclose(k.track_change, np.sqrt(r**2 - TRAVEL**2) - r, atol=1e-12)
    i0 = np.argmin(np.abs(TRAVEL))
    assert abs(k.roll_center_height[i0]) < 1e-12  # arms parallel to the ground: RC on it
    assert np.max(np.abs(k.angular_velocity)) < 1e-9  # a translation: no screw axis
    assert np.all(np.isinf(k.screw_pitch))


def test_swing_axle_roll_centre_from_its_construction():
    """Both arm lines through P = (−200, 250) mm in the front view: the instant centre is P and
    the roll centre lies on the line from the contact point (750, 0) through P."""
    P = np.array([-200.0, 250.0])
    lb, ub = np.array([700.0, 150.0]), np.array([700.0, 450.0])
    lp, up = P + 0.5 * (lb - P), P + 0.5 * (ub - P)
    g = corner(lower_front=[200, *lp], lower_rear=[-200, *lp], lower_ball=[0, *lb],
               upper_front=[200, *up], upper_rear=[-200, *up], upper_ball=[0, *ub],
               tie_rod_inner=[-150, 350, 300], tie_rod_outer=[-150, 700, 300],
               spring_lower=[0, 500, 175])
    k = solve_kinematics(g, np.array([-0.001, 0.0, 0.001]))
    assert k.instant_center[1] * 1e3 == pytest.approx(P, abs=1e-9)
    rc = (0 - 750.0) * (P[1] - 0) / (P[0] - 750.0)
    assert k.roll_center_height[1] * 1e3 == pytest.approx(rc, abs=1e-9)


def test_instant_centre_from_the_construction_is_that_of_the_motion():
    """Pivot axes along x (a planar linkage at design, no toe): the wheel centre's velocity is
    perpendicular to its radius from the instant centre, the camber gain is the upright's
    rotation about it, dγ/dz = 1/(y_IC − y_W), and the screw axis runs along x through it."""
    g = planar()
    t = np.linspace(-0.002, 0.002, 41)
    k = solve_kinematics(g, t)
    i = 20  # design
    v = np.gradient(k.wheel_center[:, 1:], t, axis=0, edge_order=2)[i]
    rad = k.wheel_center[i, 1:] - k.instant_center[i]
    assert abs(v @ rad) / (np.linalg.norm(v) * np.linalg.norm(rad)) < 1e-6
    gain = np.gradient(k.camber, t, edge_order=2)[i]
    assert gain == pytest.approx(1 / (k.instant_center[i, 0] - k.wheel_center[i, 1]), rel=1e-6)
    assert np.max(np.abs(k.toe)) < 1e-9
    assert k.axis_instant_center[i] == pytest.approx(k.instant_center[i], abs=1e-9)
    assert np.allclose(k.motion_instant_center, k.instant_center, atol=1e-9)
    w = k.angular_velocity[i]
    assert np.hypot(w[1], w[2]) < 1e-9 * abs(w[0])


@pytest.mark.parametrize("make", [corner, multilink])
def test_exact_rates_equal_differences_of_the_solved_motion(make):
    """The implicit-function derivatives against central differences of solved positions."""
    g = make()
    h = 1e-5
    k = solve_kinematics(g, np.array([-h, 0.0, h, 0.05]))
    d = lambda x: (x[..., 2] - x[..., 0]) / (2 * h)  # noqa: E731
    assert k.spring_motion_ratio[1] == pytest.approx(-d(k.spring_length), rel=1e-7)
    assert k.damper_motion_ratio[1] == pytest.approx(-d(k.damper_length), rel=1e-7)
    assert k.camber_gain[1] == pytest.approx(d(k.camber), rel=1e-6)
    assert k.toe_gain[1] == pytest.approx(d(k.toe), rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("make", [corner, multilink])
def test_screw_axis_moves_every_point_of_the_upright(make):
    """A rigid motion is a screw: each upright point's velocity is ω × (x − r) + pitch·ω."""
    g = make()
    h = 1e-5
    k = solve_kinematics(g, np.array([-h, 0.0, h]))
    w, r, pitch = k.angular_velocity[1], k.screw_axis_point[1], k.screw_pitch[1]
    for name in (g.STEER, g.LINKS[0][1], g.LINKS[2][1], "wheel_center", "spindle"):
        x = k.points[name]
        v = (x[2] - x[0]) / (2 * h)
        assert np.allclose(v, np.cross(w, x[1] - r) + pitch * w, atol=1e-7), name


def test_a_multilink_placed_as_a_double_wishbone_reproduces_it():
    dw = corner()
    k1 = solve_kinematics(dw, TRAVEL)
    k2 = solve_kinematics(as_multilink(dw), TRAVEL)
    for f in ("camber", "toe", "track_change", "wheel_center", "camber_gain", "toe_gain",
              "angular_velocity", "screw_axis_point", "screw_pitch", "axis_instant_center"):
        assert np.allclose(getattr(k1, f), getattr(k2, f), atol=1e-10, rtol=1e-9), f
    # the spring at the lower ball joint: on the arm (DW) or the upright (multilink), same path
    dw_b = corner(spring_lower=dw.points["lower_ball"] * 1e3)
    kb = solve_kinematics(dw_b, TRAVEL)
    assert np.allclose(kb.spring_motion_ratio, k2.spring_motion_ratio, atol=1e-10)
    # the multilink's instant centre is the motion's; its roll centre on the line from the
    # contact point through it
    assert np.allclose(k2.instant_center, k1.motion_instant_center, atol=1e-10, rtol=1e-9)
    ic, cp = k1.motion_instant_center, k1.contact_point
    rc = cp[:, 2] + (ic[:, 1] - cp[:, 2]) * (0 - cp[:, 1]) / (ic[:, 0] - cp[:, 1]) - TRAVEL
    assert np.allclose(k2.roll_center_height, rc, atol=1e-10)


def test_numba_kernel_equals_the_numpy_reference():
    pytest.importorskip("numba")
    rng = np.random.default_rng(3)
    for make in (corner, multilink):
        g0 = make()
        g = type(g0)({n: v + rng.normal(0, 0.004, (20, 3)) for n, v in g0.points.items()})
        a = solve_kinematics(g, TRAVEL, path="numpy")
        b = solve_kinematics(g, TRAVEL, path="numba")
        for f in ("camber", "toe", "spring_motion_ratio", "roll_center_height", "camber_gain",
                  "wheel_center", "angular_velocity", "screw_pitch"):
            assert np.allclose(getattr(a, f), getattr(b, f), atol=1e-11, rtol=1e-9), f


def test_batched_geometries_equal_one_at_a_time():
    gs = [corner(), parallel_equal()]
    both = DoubleWishbone({n: np.stack([g.points[n] for g in gs]) for n in gs[0].points})
    kb = solve_kinematics(both, TRAVEL)
    for i, g in enumerate(gs):
        k = solve_kinematics(g, TRAVEL)
        assert np.allclose(kb.camber[i], k.camber, atol=1e-12, rtol=0)
        assert np.allclose(kb.roll_center_height[i], k.roll_center_height, atol=1e-12, rtol=0)


def test_a_typical_corner_has_a_plausible_spring_motion_ratio():
    k = solve_kinematics(corner(), TRAVEL)
    assert np.all((k.spring_motion_ratio > 0.3) & (k.spring_motion_ratio < 1.0))
    # the spring on the lower arm at about 0.68 of the arm's span: a ratio near that
    assert 0.55 < k.spring_motion_ratio[20] < 0.8


def test_eq5_is_the_motion_ratio_of_a_planar_linkage():
    """The paper's lever formula equals the 3-D solution where the linkage moves in the
    transverse plane, and approximates it for the typical corner's inclined pivot axes."""
    g = planar()
    k = solve_kinematics(g, np.array([0.0]))
    e = eq5_motion_ratio(g)
    assert e.motion_ratio == pytest.approx(k.spring_motion_ratio[0], rel=1e-9)
    # the levers by hand: the mount 250 mm from the pivot axis, the ball joint 370.1 mm
    assert e.c == pytest.approx(np.hypot(250, 5) * 1e-3, rel=1e-12)
    assert e.p == pytest.approx(np.hypot(370, 10) * 1e-3, rel=1e-12)
    g = corner()
    assert eq5_motion_ratio(g).motion_ratio == pytest.approx(
        solve_kinematics(g, np.array([0.0])).spring_motion_ratio[0], rel=0.05)


def test_roll_of_mirrored_corners_gives_the_lumped_values():
    """Opposite-wheel roll of the corner and its mirror, at small roll, has the lumped roll
    steer and roll camber that the derivatives at design height give; steer is odd in roll."""
    for make, axle in ((corner, "front"), (multilink, "rear")):
        g = make()
        lump = lumped_kinematics(g, 1.5, axle)
        r = roll_kinematics(g, 1.5, [-0.01, 0.01], axle)
        assert r.roll_steer[1] == pytest.approx(lump["roll_steer"], rel=1e-4, abs=1e-7)
        assert r.roll_camber[1] == pytest.approx(lump["roll_camber"], rel=1e-4)
        assert r.steer[0] == pytest.approx(-r.steer[1], rel=1e-3, abs=1e-12)
        assert r.roll_center[0, 0] == pytest.approx(-r.roll_center[1, 0], rel=1e-3, abs=1e-9)
        # in small roll the two force lines meet at the roll centre of the corner's own
        # construction, on the centre line
        k = solve_kinematics(g, np.array([0.0]))
        assert r.roll_center[1, 1] == pytest.approx(k.roll_center_height[0], rel=1e-3)


def test_roll_camber_of_a_wheel_fixed_to_the_body_is_one():
    """Parallel equal arms translate the upright: the wheels keep the body's lean (1), and
    toe-free arms give no roll steer."""
    lump = lumped_kinematics(parallel_equal(), 1.5, "front")
    assert lump["roll_camber"] == pytest.approx(1.0, abs=1e-9)
    assert lump["roll_steer"] == pytest.approx(0.0, abs=1e-9)


def test_bad_geometry_names_the_point_and_the_travel():
    with pytest.raises(rm.InputError, match="upper_ball"):
        corner(upper_ball=[0, 720, 160])  # on the lower ball joint
    with pytest.raises(rm.InputError, match="missing"):
        DoubleWishbone.from_mm({"lower_front": [0, 0, 0]})
    with pytest.raises(rm.InputError, match="travel.*does not close.*rod"):
        solve_kinematics(corner(), np.array([0.0, 0.5]))
    with pytest.raises(rm.InputError, match="tie_rod_outer.*spin axis"):
        corner(tie_rod_outer=[0, 700, 300])
    with pytest.raises(rm.InputError, match="toe_link_inner"):
        multilink(toe_link_inner=[-170, 690, 220])


# -- hardpoints in the vehicle file ---------------------------------------------------------
def _preset_text(name="paper-sedan-hardpoints"):
    from importlib import resources

    return (resources.files("rollmatch.presets") / f"{name}.toml").read_text(encoding="utf-8")


def _without_hardpoints(text, veh):
    """The preset's text with its hardpoint tables replaced by the derived values typed in."""
    out, skip, section = [], False, None
    for line in text.splitlines():
        if line.startswith("["):
            skip = line.strip().endswith(".hardpoints]")
            section = line.strip()[1:-1]
            if not skip:
                out.append(line)
                if section in ("front", "rear"):
                    ax = getattr(veh, section)
                    out += [f"spring_motion_ratio = {ax.spring_motion_ratio!r}",
                            f"damper_motion_ratio = {ax.damper_motion_ratio!r}",
                            f"roll_center_height_mm = {ax.roll_center_height * 1e3!r}",
                            f"roll_steer = {ax.roll_steer!r}", f"roll_camber = {ax.roll_camber!r}"]
            continue
        if not skip:
            out.append(line)
    return "\n".join(out) + "\n"


def test_derived_values_give_the_metrics_of_the_same_values_typed_in(tmp_path):
    veh = rm.load_vehicle("paper-sedan-hardpoints")
    assert set(veh.hardpoints) == {"front", "rear"}
    path = tmp_path / "lumped.toml"
    path.write_text(_without_hardpoints(_preset_text(), veh), encoding="utf-8")
    typed = rm.load_vehicle(path)
    assert typed.hardpoints is None
    for model in ("linear", "quasi-linear"):
        a = rm.handling_metrics(veh, model=model)
        b = rm.handling_metrics(typed, model=model)
        for key in ("yaw_rate_gain", "roll_gain", "yaw_resonance_hz", "yaw_ay_delay_s"):
            assert float(getattr(a, key)) == pytest.approx(float(getattr(b, key)), rel=1e-12)
    # and they are the corners' own lumped values
    lump = lumped_kinematics(veh.hardpoints["rear"], veh.rear.track, "rear")
    assert veh.rear.roll_steer == lump["roll_steer"]


def test_a_typical_geometry_gives_typical_lumped_values():
    veh = rm.load_vehicle("paper-sedan-hardpoints")
    assert 0.55 < veh.front.spring_motion_ratio < 0.8
    assert 0.03 < veh.front.roll_center_height < 0.10 < veh.rear.roll_center_height < 0.15
    assert 0.5 < veh.front.roll_camber < 1.0 and 0.5 < veh.rear.roll_camber < 1.0
    assert 0 < veh.rear.roll_steer < 0.1  # toe-in in bump: roll understeer


def test_dumped_vehicle_keeps_its_hardpoints(tmp_path):
    from rollmatch.inputs.vehicle import dump_vehicle

    veh = rm.load_vehicle("paper-sedan-hardpoints")
    path = tmp_path / "rt.toml"
    path.write_text(dump_vehicle(veh, tire_file="pacejka2006_205_60R15.tir"), encoding="utf-8")
    back = rm.load_vehicle(path)
    assert back.hardpoints["front"].points.keys() == veh.hardpoints["front"].points.keys()
    assert back.front.roll_center_height == veh.front.roll_center_height
    assert back.rear.roll_steer == veh.rear.roll_steer
    # a derived value set by hand: that axle is no longer described by its geometry
    changed = veh.with_params({"rear.roll_steer": 0.0})
    assert set(changed.hardpoints) == {"front"}


@pytest.mark.parametrize(
    "edit, match",
    [
        (("track_mm = 1508.3", "track_mm = 1508.3\nroll_steer = 0.0"),
         r"front\.roll_steer.*must be absent with \[front\.hardpoints\]"),
        (("track_mm = 1508.3", "track_mm = 1608.3"), r"front\.hardpoints\.wheel_center.*track"),
        (("upper_ball = [0.0, 680.0, 490.0]", "upper_ball = [0.0, 720.0, 150.0]"),
         r"front\.hardpoints\.upper_ball.*coincides"),
        (('type = "multilink"', 'type = "mcpherson"'), r"rear\.hardpoints\.type"),
        (("toe_link_inner = [-260.0, 384.0, 234.0]\n", ""), r"rear\.hardpoints.*toe_link_inner"),
        (("spindle = [0.0, 654.15, 300.0]", "spindle = [0.0, 654.15]"),
         r"front\.hardpoints\.spindle"),
    ],
)
def test_bad_hardpoint_tables_name_the_field(tmp_path, edit, match):
    text = _preset_text()
    old, new = edit
    assert old in text
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(old, new, 1), encoding="utf-8")
    with pytest.raises(rm.InputError, match=match):
        rm.load_vehicle(path)
