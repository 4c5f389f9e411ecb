"""Compliance (deformation) steer, paper §6.2: closed forms, fidelities, errors."""

from __future__ import annotations

import re
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

import rollmatch as rm
from rollmatch.core.errors import InputError

PRESETS = Path(str(resources.files("rollmatch.presets")))
MF61 = "rollmatch-example-mf61.tir"
DEG_PER_KN = np.pi / 180 / 1e3


def car(tmp_path, front="", rear="", mf61=False) -> str:
    """paper-sedan with lines added to [front] / [rear] (and the MF 6.1 example tyre)."""
    text = (PRESETS / "paper-sedan.toml").read_text(encoding="utf-8")
    text = re.sub(r"^lateral_force_steer_deg_per_kn = .*\n", "", text, flags=re.M)  # start at 0
    if mf61:
        (tmp_path / MF61).write_text((PRESETS / MF61).read_text(encoding="utf-8"))
        text = re.sub(r'file = "pacejka2006_205_60R15.tir".*', f'file = "{MF61}"', text)
        text = re.sub(r"\[tire.scaling\][^\[]*$", "", text, flags=re.S)
    text = text.replace("[front]\n", f"[front]\n{front}\n").replace("[rear]\n", f"[rear]\n{rear}\n")
    p = tmp_path / "car.toml"
    p.write_text(text, encoding="utf-8")
    return str(p)


def no_roll_terms(veh):
    """Roll steer and roll camber off: the understeer gradient is tyres and compliance only."""
    return veh.with_params({"front.roll_steer": 0.0, "rear.roll_steer": 0.0,
                            "front.roll_camber": 0.0, "rear.roll_camber": 0.0})


def closed_form_understeer_deg_per_g(veh, trail_f=None, trail_r=None):
    """K of the road-wheel angle from the bicycle model with steer compliance, written out here
    (Gillespie 1992 eq. 6-43 with compliance steer; Milliken & Milliken 1995 ch. 7): per axle
    the slip F/C and the steer D·F_w + T·C_M·α that the wheel makes, + understeer."""
    from rollmatch.physics.suspension import GRAVITY, static_wheel_loads

    fzf, fzr = static_wheel_loads(veh)
    m, l_ = veh.mass, veh.wheelbase
    a = veh.cg_to_front_axle
    b = l_ - a
    out = 0.0
    for fz, axle, share, trail in ((fzf, veh.front, b / l_, trail_f), (fzr, veh.rear, a / l_, trail_r)):
        c = float(veh.tire.cornering_stiffness(fz))  # one tyre
        cm = trail * c if trail is not None else float(veh.tire.aligning_stiffness(fz))
        fw = m * GRAVITY * share / 2  # lateral force on each wheel at 1 g [N]
        alpha = fw / c
        steer = axle.lateral_force_steer * fw + axle.aligning_torque_steer * cm * alpha
        out += (alpha if axle is veh.front else -alpha) + steer
    return np.rad2deg(out)


def model_understeer_deg_per_g(veh, model="linear"):
    m = rm.handling_metrics(veh, model=model, amplitude_deg=0.01)
    return float(m.extra["understeer_gradient_deg_per_g"])


@pytest.mark.parametrize("d_f, t_f, d_r, t_r", [
    (0.2, 0.0, 0.0, 0.0),
    (0.0, 3.0, 0.0, 0.0),
    (0.15, 2.0, 0.1, -1.5),
    (0.0, 0.0, -0.1, 0.0),
])
def test_understeer_gradient_equals_its_closed_form(tmp_path, d_f, t_f, d_r, t_r):
    veh = rm.load_vehicle(car(tmp_path,
                              f"lateral_force_steer_deg_per_kn = {d_f}\n"
                              f"aligning_torque_steer_deg_per_knm = {t_f}\npneumatic_trail_mm = 30",
                              f"lateral_force_steer_deg_per_kn = {d_r}\n"
                              f"aligning_torque_steer_deg_per_knm = {t_r}\npneumatic_trail_mm = 25"))
    veh = no_roll_terms(veh)
    want = closed_form_understeer_deg_per_g(veh, 0.030, 0.025)
    assert model_understeer_deg_per_g(veh) == pytest.approx(want, rel=1e-9)
    (tmp_path / "base").mkdir()
    base_car = no_roll_terms(rm.load_vehicle(car(tmp_path / "base")))
    base = closed_form_understeer_deg_per_g(base_car, 0, 0)
    # the sign convention: + adds understeer at either axle
    if d_f > 0 and d_r >= 0 and t_r >= 0:
        assert want > base
    if d_r < 0 and d_f == t_f == 0:
        assert want < base


def test_mz_of_the_tyre_file_gives_the_aligning_torque(tmp_path):
    veh = rm.load_vehicle(car(tmp_path, "aligning_torque_steer_deg_per_knm = 4.0", mf61=True))
    assert veh.tire.mz_given
    veh = no_roll_terms(veh)
    want = closed_form_understeer_deg_per_g(veh)  # C_M from the file's aligning stiffness
    assert model_understeer_deg_per_g(veh) == pytest.approx(want, rel=1e-9)
    (tmp_path / "plain").mkdir()
    plain = model_understeer_deg_per_g(no_roll_terms(rm.load_vehicle(car(tmp_path / "plain",
                                                                         mf61=True))))
    assert want > plain


def test_quasi_linear_tends_to_linear_with_compliance(tmp_path):
    veh = rm.load_vehicle(car(tmp_path, "lateral_force_steer_deg_per_kn = 0.2\n"
                              "aligning_torque_steer_deg_per_knm = 2\npneumatic_trail_mm = 30"))
    lin = rm.handling_metrics(veh, model="linear").as_array()
    ql = rm.handling_metrics(veh, model="quasi-linear", amplitude_deg=0.01).as_array()
    assert np.allclose(ql, lin, rtol=2e-4)
    # and compliance steer changes the answer (it is not ignored)
    (tmp_path / "plain").mkdir()
    plain = rm.handling_metrics(rm.load_vehicle(car(tmp_path / "plain")), model="linear").as_array()
    assert np.max(np.abs(lin / plain - 1)) > 0.02


@pytest.mark.parametrize("mf61", [False, True])
def test_nonlinear_at_small_amplitude_is_the_linear_frf(tmp_path, mf61):
    """The time-domain compliance steer (a Newton step per evaluation) linearises to the
    effective stiffnesses of the linear model: stepped sine at 0.5 deg vs the linear FRF."""
    lines = "lateral_force_steer_deg_per_kn = 0.2\naligning_torque_steer_deg_per_knm = 3"
    rear = "lateral_force_steer_deg_per_kn = 0.08"
    if not mf61:
        lines += "\npneumatic_trail_mm = 30"
    veh = rm.load_vehicle(car(tmp_path, lines, rear, mf61=mf61))
    f = [0.3, 0.8, 1.5]
    st = rm.stepped_sine(veh, f, amplitude_deg=0.5)
    lin = rm.frequency_response(veh, f, model="linear")
    for k in ("yaw_rate", "roll", "lateral_acceleration"):
        assert np.allclose(np.abs(getattr(st, k)), np.abs(getattr(lin, k)), rtol=2e-3), k
        dphi = np.angle(getattr(st, k) / getattr(lin, k))
        assert np.all(np.abs(np.rad2deg(dphi)) < 0.2), k


def test_nonlinear_steady_state_with_and_without_relaxation(tmp_path):
    """Relaxation adds a lag, not a steady-state change, also with compliance steer."""
    veh = rm.load_vehicle(car(tmp_path, "lateral_force_steer_deg_per_kn = 0.2\n"
                              "aligning_torque_steer_deg_per_knm = 2\npneumatic_trail_mm = 30"))
    steer = rm.ConstantSteer(amplitude_deg=20, duration_s=8.0)
    a = rm.simulate(veh, steer, step_s=0.01)
    b = rm.simulate(veh, steer, step_s=0.01, relaxation_length_mm=400)
    # (the relaxed model's steady state is the exact fixed point of the compliance loop; the
    # unrelaxed one solves it by two secant-Newton steps per force evaluation)
    assert float(b.yaw_rate[..., -1]) == pytest.approx(float(a.yaw_rate[..., -1]), rel=5e-5)
    # and the compliance steer reduces the steady yaw rate of an understeering car
    (tmp_path / "plain").mkdir()
    plain = rm.simulate(rm.load_vehicle(car(tmp_path / "plain")), steer, step_s=0.01)
    assert float(a.yaw_rate[..., -1]) < float(plain.yaw_rate[..., -1])


def test_aligning_torque_steer_needs_a_torque(tmp_path):
    with pytest.raises(InputError, match="pneumatic_trail_mm") as e:
        rm.load_vehicle(car(tmp_path, "aligning_torque_steer_deg_per_knm = 2"))
    assert "front.aligning_torque_steer_deg_per_knm" in e.value.field


def test_pneumatic_trail_beside_a_file_with_mz_is_refused(tmp_path):
    with pytest.raises(InputError, match="gives the aligning") as e:
        rm.load_vehicle(car(tmp_path, "pneumatic_trail_mm = 30", mf61=True))
    assert "front.pneumatic_trail_mm" in e.value.field


def test_a_runaway_rear_compliance_is_refused(tmp_path):
    with pytest.raises(InputError, match="runs away") as e:
        rm.load_vehicle(car(tmp_path, rear="lateral_force_steer_deg_per_kn = 1.9"))
    assert "rear.lateral_force_steer_deg_per_kn" in e.value.field


def test_compliance_keys_round_trip_through_dump(tmp_path):
    veh = rm.load_vehicle(car(tmp_path, "lateral_force_steer_deg_per_kn = 0.2\n"
                              "aligning_torque_steer_deg_per_knm = 2\npneumatic_trail_mm = 30"))
    text = rm.dump_vehicle(veh, tire_file="pacejka2006_205_60R15.tir")
    p = tmp_path / "again.toml"
    p.write_text(text)
    again = rm.load_vehicle(str(p))
    assert again.front.lateral_force_steer == pytest.approx(0.2 * DEG_PER_KN)
    assert again.front.pneumatic_trail == pytest.approx(0.030)
    assert np.allclose(rm.handling_metrics(again).as_array(), rm.handling_metrics(veh).as_array())
