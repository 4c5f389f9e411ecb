"""The companion metrics of the linear and quasi-linear models (yaw_peak_ratio, understeer and
roll gradients, yaw mode) against closed forms written here: the 2-DOF bicycle model, the
steady-state balance, and a dense frequency grid."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

import rollmatch as rm

G = 9.80665
U = 100 / 3.6


def linear_car(veh, cf=55000.0, cr=50000.0, roll_camber=0.0, roll_steer=0.0):
    front = dataclasses.replace(veh.front, tire_cornering_stiffness=cf, camber_stiffness=0.0,
                                roll_camber=roll_camber, roll_steer=roll_steer,
                                lateral_force_steer=0.0)
    rear = dataclasses.replace(veh.rear, tire_cornering_stiffness=cr, camber_stiffness=0.0,
                               roll_camber=roll_camber, roll_steer=0.0)
    return dataclasses.replace(veh, tire=None, front=front, rear=rear)


def test_stiff_roll_gives_the_bicycle_yaw_mode_and_understeer(veh):
    v = linear_car(veh)
    v = v.with_params({"front.antiroll_bar_nm_per_rad": 1e7, "rear.antiroll_bar_nm_per_rad": 1e7,
                       "front.tire_vertical_stiffness_n_per_mm": 20000.0,
                       "rear.tire_vertical_stiffness_n_per_mm": 20000.0})
    m = rm.handling_metrics(v, model="linear").extra
    mass, iz, a, b = v.mass, v.yaw_inertia, v.cg_to_front_axle, v.cg_to_rear_axle
    cf, cr, wb = 2 * 55000.0, 2 * 50000.0, v.wheelbase
    # 2-DOF bicycle: m·Iz·s² + ((a²Cf + b²Cr)m + (Cf + Cr)Iz)/u·s + CfCr l²/u² + m(bCr − aCf)
    c2 = mass * iz
    c1 = ((a * a * cf + b * b * cr) * mass + (cf + cr) * iz) / U
    c0 = cf * cr * wb * wb / U**2 + mass * (b * cr - a * cf)
    wn = np.sqrt(c0 / c2)
    assert float(m["yaw_mode_hz"]) == pytest.approx(wn / (2 * np.pi), rel=2e-3)
    assert float(m["yaw_mode_damping"]) == pytest.approx(c1 / c2 / (2 * wn), rel=2e-3)
    k = mass / wb * (b / cf - a / cr)  # understeer gradient [rad/(m/s²)], no roll effects
    assert float(m["understeer_gradient_deg_per_g"]) == pytest.approx(np.rad2deg(k) * G, rel=2e-3)


def test_roll_gradient_is_the_closed_form(veh):
    for model in ("linear", "quasi-linear"):
        m = rm.handling_metrics(veh, model=model).extra
        k = rm.roll_stiffness(veh).total
        ms, hs = veh.sprung_mass, veh.sprung_cg_above_roll_axis
        grad = ms * hs / (k - ms * G * hs)  # rad per m/s²
        assert float(m["roll_gradient_deg_per_g"]) == pytest.approx(np.rad2deg(grad) * G,
                                                                    rel=1e-9)


def test_understeer_gradient_with_roll_steer_closed_form(veh):
    eps = 0.1
    v = linear_car(veh, roll_steer=eps)
    m = rm.handling_metrics(v, model="linear").extra
    mass, a, b, wb = v.mass, v.cg_to_front_axle, v.cg_to_rear_axle, v.wheelbase
    k_phi = rm.roll_stiffness(v).total
    ms, hs = v.sprung_mass, v.sprung_cg_above_roll_axis
    grad = ms * hs / (k_phi - ms * G * hs)
    k = mass / wb * (b / 110000.0 - a / 100000.0) + grad * eps  # front roll steer adds understeer
    assert float(m["understeer_gradient_deg_per_g"]) == pytest.approx(np.rad2deg(k) * G, rel=1e-9)


def test_yaw_peak_ratio_is_the_peak_over_the_static_gain(veh):
    X = np.stack([veh.design(), 0.7 * veh.design()])
    for model in ("linear", "quasi-linear"):
        M = rm.handling_metrics(veh, designs=X, model=model)
        f = np.linspace(0.05, 3.0, 30001)
        H = rm.frequency_response(veh, np.concatenate([[1e-7], f]), designs=X, model=model)
        g = np.abs(H.yaw_rate)
        want = g[:, 1:].max(axis=1) / g[:, 0]
        np.testing.assert_allclose(M.extra["yaw_peak_ratio"], want, rtol=1e-6)


def test_metrics_json_prints_the_companions():
    proc = subprocess.run([sys.executable, "-m", "rollmatch.cli", "metrics", "--json"],
                          capture_output=True, text=True)
    m = json.loads(proc.stdout)
    for k in ("yaw_peak_ratio", "understeer_gradient_deg_per_g", "roll_gradient_deg_per_g",
              "yaw_mode_hz", "yaw_mode_damping"):
        assert isinstance(m[k], float), k
