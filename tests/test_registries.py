"""The declared extension points: contracts over every registered implementation, and the proof
that a new tyre model and a new metric, registered through the public API only, work at all
three fidelities, in the study and in the report without a change to any other module.

Each contract runs over every registered implementation (python-control's pattern): a tyre
model registered without an example here fails ``test_every_tire_model_has_an_example``.
"""

from __future__ import annotations

import dataclasses
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from _toml import to_toml

import rollmatch as rm
from rollmatch.core import registry
from rollmatch.manoeuvres.inputs import STEERING_INPUTS
from rollmatch.physics.tires import base as tire_base
from rollmatch.physics.tires.base import tire_model, tire_model_names

ROOT = Path(__file__).resolve().parents[1]


# -- a tyre model of the tests' own: linear up to its friction limit, smoothly saturating --------
@dataclasses.dataclass(frozen=True)
class SaturatingTire:
    """Fy = μ·Fz·tanh(c·α/μ) per tyre: cornering stiffness c·Fz (load-proportional), peak μ·Fz."""

    stiffness_per_load: float  # c [1/rad]
    friction: float  # μ [-]
    mz_given = False
    source = "tests: saturating linear tyre"
    unloaded_radius = 0.31

    def lateral_force(self, fz, alpha, gamma=0.0, offsets=True):
        fz = np.maximum(np.asarray(fz, dtype=float), 0.0)
        return self.friction * fz * np.tanh(self.stiffness_per_load * np.asarray(alpha)
                                            / self.friction)

    def lateral_force_from_tangent(self, fz, tan_alpha, gamma=0.0, offsets=True):
        return self.lateral_force(fz, np.arctan(tan_alpha), gamma, offsets)

    def cornering_stiffness(self, fz, gamma=0.0):
        return self.stiffness_per_load * np.maximum(np.asarray(fz, dtype=float), 0.0)

    def camber_stiffness(self, fz, offsets=True):
        return np.zeros(np.shape(fz))

    def friction_coefficient(self, fz, gamma=0.0):
        return np.full(np.shape(fz), self.friction)


def _read_saturating(t, where, folder):
    for k in t:
        if k not in ("stiffness_per_load_per_rad", "friction"):
            raise rm.InputError(f"{where}.{k}", t[k], "unknown key for model = 'saturating'")
    return SaturatingTire(float(t["stiffness_per_load_per_rad"]), float(t["friction"]))


def _dump_saturating(tire, tire_file=None):
    return [f"stiffness_per_load_per_rad = {tire.stiffness_per_load!r}",
            f"friction = {tire.friction!r}"]


SATURATING = rm.TireModel(name="saturating", cls=SaturatingTire, read=_read_saturating,
                          dump=_dump_saturating, description="tests: Fy = μ·Fz·tanh(c·α/μ)")
C_PER_LOAD, MU = 14.0, 1.0


@pytest.fixture
def isolated_registries(monkeypatch):
    """Registrations made in a test are undone after it (the registries are process-wide)."""
    monkeypatch.setattr(tire_base, "_MODELS", dict(tire_base._MODELS))
    monkeypatch.setattr(registry, "_METRICS", dict(registry._METRICS))


def _preset_table(name="paper-sedan") -> dict:
    text = (resources.files("rollmatch.presets") / f"{name}.toml").read_text(encoding="utf-8")
    return tomllib.loads(text)


@pytest.fixture
def saturating_car(isolated_registries, tmp_path):
    """The paper sedan on the saturating tyre, through a vehicle file like a user's."""
    rm.register_tire_model(SATURATING)
    table = _preset_table()
    table["tire"] = {"model": "saturating", "stiffness_per_load_per_rad": C_PER_LOAD,
                     "friction": MU}
    path = tmp_path / "saturating.toml"
    path.write_text(to_toml(table), encoding="utf-8")
    return rm.load_vehicle(path)


def _linear_twin(veh, tmp_path):
    """The same car on linear tyres of the saturating tyre's stiffness at each static load."""
    from rollmatch.physics.suspension import static_wheel_loads

    table = _preset_table()
    table["tire"] = {"model": "linear"}
    for ax, fz in zip(("front", "rear"), static_wheel_loads(veh), strict=True):
        table[ax]["tire_cornering_stiffness_n_per_rad"] = float(C_PER_LOAD * fz)
    path = tmp_path / "linear-twin.toml"
    path.write_text(to_toml(table), encoding="utf-8")
    return rm.load_vehicle(path)


# -- the tyre contract, over every registered model --------------------------------------------
def _examples(tmp_path=None):
    tir = resources.files("rollmatch.presets") / "pacejka2006_205_60R15.tir"
    return {"linear": rm.LinearTire(60000.0, 2000.0), "magic-formula": rm.read_tir(tir),
            "saturating": SaturatingTire(C_PER_LOAD, MU)}


def test_every_tire_model_has_an_example(isolated_registries):
    rm.register_tire_model(SATURATING)
    assert set(tire_model_names()) <= set(_examples()), "add an example of the new model here"


@pytest.mark.parametrize("name", ["linear", "magic-formula", "saturating"])
def test_tire_contract(name, isolated_registries):
    if name not in tire_model_names():
        rm.register_tire_model(SATURATING)
    tire = _examples()[name]
    assert isinstance(tire, rm.Tire)
    assert tire_base.model_of(tire) is tire_model(name)
    fz = np.array([2000.0, 4000.0, 6000.0])[:, None]
    a = np.linspace(-0.3, 0.3, 61)[None, :]
    fy = tire.lateral_force(fz, a, 0.0, offsets=False)
    assert fy.shape == (3, 61) and np.all(np.isfinite(fy))
    assert np.allclose(fy, -tire.lateral_force(fz, -a, 0.0, offsets=False), atol=1e-9)  # odd
    # the slope at zero slip is the cornering stiffness (central difference)
    h = 1e-6
    slope = (tire.lateral_force(fz, h, offsets=False) - tire.lateral_force(fz, -h, offsets=False))
    assert np.allclose(slope / (2 * h), tire.cornering_stiffness(fz), rtol=1e-5)
    assert np.all(tire.cornering_stiffness(fz) > 0)
    # the friction coefficient bounds the force
    assert np.all(np.abs(fy) <= tire.friction_coefficient(fz) * fz * (1 + 1e-9))
    # the tangent form is the same force
    assert np.allclose(tire.lateral_force_from_tangent(fz, np.tan(a)), tire.lateral_force(fz, a),
                       rtol=1e-12, atol=1e-9)
    assert np.all(np.isfinite(tire.camber_stiffness(fz)))
    assert isinstance(tire.mz_given, bool) and isinstance(tire.source, str)


def test_a_tire_model_without_the_protocol_is_refused():
    with pytest.raises(rm.InputError, match="lacks the Tire protocol"):
        rm.TireModel(name="broken", cls=object, read=_read_saturating, dump=_dump_saturating)


def test_an_unknown_tire_model_names_the_field_and_the_known_ones(tmp_path):
    table = _preset_table()
    table["tire"] = {"model": "brush"}
    path = tmp_path / "brush.toml"
    path.write_text(to_toml(table), encoding="utf-8")
    with pytest.raises(rm.InputError) as exc:
        rm.load_vehicle(path)
    assert exc.value.field.endswith("tire.model") and "'magic-formula'" in str(exc.value)


# -- the proof: a new tyre model through the public registry only --------------------------------
def test_new_tire_model_linear_fidelity_is_its_stiffness_at_the_static_loads(saturating_car,
                                                                            tmp_path):
    twin = _linear_twin(saturating_car, tmp_path)
    a = rm.handling_metrics(saturating_car, model="linear")
    b = rm.handling_metrics(twin, model="linear")
    for k in rm.METRIC_KEYS:
        assert getattr(a, k) == pytest.approx(getattr(b, k), rel=1e-12), k


def test_new_tire_model_quasi_linear_tends_to_linear_and_saturates(saturating_car):
    lin = rm.handling_metrics(saturating_car, model="linear")
    small = rm.handling_metrics(saturating_car, amplitude_deg=0.05)
    large = rm.handling_metrics(saturating_car, amplitude_deg=60.0)
    assert small.yaw_rate_gain == pytest.approx(lin.yaw_rate_gain, rel=1e-4)
    assert small.roll_gain == pytest.approx(lin.roll_gain, rel=1e-4)
    # tanh saturates: the describing function's stiffness falls with the amplitude
    op = large.extra["front_cornering_stiffness_n_per_rad"]
    assert op < 0.97 * small.extra["front_cornering_stiffness_n_per_rad"]


def test_new_tire_model_nonlinear_at_small_amplitude_is_linear(saturating_car):
    lin = rm.frequency_response(saturating_car, [0.5], model="linear")
    s = rm.stepped_sine(saturating_car, [0.5], amplitude_deg=1.0)
    assert abs(s.yaw_rate[0]) == pytest.approx(abs(lin.yaw_rate[0]), rel=0.01)
    assert abs(s.roll[0]) == pytest.approx(abs(lin.roll[0]), rel=0.01)


def test_new_tire_model_round_trips_through_a_vehicle_file(saturating_car, tmp_path):
    path = tmp_path / "again.toml"
    path.write_text(rm.dump_vehicle(saturating_car), encoding="utf-8")
    again = rm.load_vehicle(path)
    assert again.tire == saturating_car.tire
    assert rm.handling_metrics(again).yaw_rate_gain == rm.handling_metrics(
        saturating_car).yaw_rate_gain


def test_new_tire_model_runs_the_study_and_the_report(saturating_car, tmp_path):
    study = rm.run_study(saturating_car, pop=8, gen=2, seed=3)
    files = rm.write_study(study, tmp_path / "out")
    assert "report.html" in {Path(f).name for f in files}
    tables = pd.read_csv(tmp_path / "out" / "tables.csv")
    nl = tables[(tables.table == 3) & (tables.source == "rollmatch nonlinear")]
    assert len(nl) == 4 and np.all(np.isfinite(nl["yaw_rate_gain"]))


# -- the proof: a new metric through the public registry only ----------------------------------
GAIN_1HZ = rm.MetricSpec(key="yaw_rate_gain_1hz", unit="1/s", label="yaw-rate gain at 1 Hz [1/s]",
                         sense=1.0, description="abs(r/δ_sw) at 1 Hz",
                         compute=lambda resp: np.abs(resp.at(1.0)["yaw_rate"]))
X = np.array([[43.0, 32.0, 29400.0, 12800.0], [51.6, 38.4, 35280.0, 15360.0]])


@pytest.fixture
def gain_1hz(isolated_registries):
    rm.register_metric(GAIN_1HZ)
    return GAIN_1HZ.key


def test_new_metric_at_every_fidelity(gain_1hz):
    veh = rm.load_vehicle("paper-sedan")
    ref = np.abs(rm.stepped_sine(veh, [1.0], X).yaw_rate[:, 0])  # the nonlinear reference
    for model in ("linear", "quasi-linear"):
        m = rm.handling_metrics(veh, X, model=model)
        exact = np.abs(rm.frequency_response(veh, [1.0], X, model=model).yaw_rate[:, 0])
        assert np.allclose(m.extra[gain_1hz], exact, rtol=1e-12), model
        assert gain_1hz in m.to_frame() and m.to_dict(0)[gain_1hz] == m.extra[gain_1hz][0]
    ql = rm.handling_metrics(veh, X).extra[gain_1hz]
    assert np.allclose(ql, ref, rtol=0.02)  # the describing function against the stepped sine
    sweep = rm.handling_metrics(veh, X, model="nonlinear").extra[gain_1hz]
    assert np.allclose(sweep, ref, rtol=0.03)  # the swept sine's estimate against it
    stepped = rm.handling_metrics(veh, X, model="nonlinear", method="stepped").extra[gain_1hz]
    assert np.allclose(stepped, ref, rtol=1e-3)


def test_new_metric_in_the_study_and_the_report(gain_1hz, tmp_path):
    veh = rm.load_vehicle("paper-sedan")
    study = rm.run_study(veh, pop=8, gen=2, seed=3)
    rm.write_study(study, tmp_path / "out")
    pareto = pd.read_csv(tmp_path / "out" / "pareto.csv")
    assert gain_1hz in pareto and np.all(np.isfinite(pareto[gain_1hz]))
    tables = pd.read_csv(tmp_path / "out" / "tables.csv")
    t3 = tables[tables.table == 3].dropna(subset=[gain_1hz])
    assert set(t3.source) == {f"rollmatch {m}" for m in ("quasi-linear", "nonlinear",
                                                          "nonlinear-stepped")}
    html = (tmp_path / "out" / "report.html").read_text(encoding="utf-8")
    assert GAIN_1HZ.label in html


def test_unregistered_metric_leaves_no_trace():
    m = rm.handling_metrics(rm.load_vehicle("paper-sedan"), X)
    assert "yaw_rate_gain_1hz" not in m.extra


def test_metric_registry_contract():
    keys = registry.metric_keys()
    assert rm.METRIC_KEYS == registry.metric_keys(objective=True)
    assert [registry.metric(k).paper for k in rm.METRIC_KEYS] == [f"f{i}" for i in range(1, 7)]
    for k in keys:
        spec = registry.metric(k)
        assert spec.sense in (1.0, -1.0) and spec.unit and spec.description
        assert spec.unit in spec.label or spec.unit == "-"
    with pytest.raises(rm.InputError, match="registered already"):
        rm.register_metric(registry.metric("roll_gain"))
    with pytest.raises(rm.InputError, match="needs a function"):
        rm.register_metric(rm.MetricSpec(key="new_one", unit="-", label="new [-]"))


def test_interfaces_doc_metric_table_is_the_registry():
    text = (ROOT / "docs" / "interfaces.md").read_text(encoding="utf-8")
    assert registry.metrics_markdown() in text


# -- the steering-input contract, over every input of the package -------------------------------
EXAMPLES = {
    rm.SineSweep: lambda: rm.SineSweep(amplitude_deg=5.0, duration_s=6.0, samples=256),
    rm.StepSteer: lambda: rm.StepSteer(amplitude_deg=3.0),
    rm.ConstantSteer: lambda: rm.ConstantSteer(amplitude_deg=3.0),
    rm.SineWithDwell: lambda: rm.SineWithDwell(amplitude_deg=50.0),
}


def _stepped():
    from rollmatch.manoeuvres.inputs import SteppedSine

    return SteppedSine([0.5, 1.0], 0.1, 4.0, 0.01, 1.0)


@pytest.mark.parametrize("cls", STEERING_INPUTS, ids=lambda c: c.__name__)
def test_steering_input_contract(cls):
    steer = EXAMPLES.get(cls, _stepped)()
    assert isinstance(steer, rm.SteeringInput)
    t = steer.time()
    assert t[0] == 0.0 and np.all(np.diff(t) > 0)
    d = np.asarray(steer(t))
    assert d.shape[-1] == t.size and np.all(np.isfinite(d))
    with pytest.raises(dataclasses.FrozenInstanceError):
        steer.duration_s = 1.0


@pytest.mark.parametrize(("cls", "field", "value"), [
    (rm.SineSweep, "duration_s", -1.0), (rm.StepSteer, "ramp_s", 0.0),
    (rm.StepSteer, "ramp_s", 7.0), (rm.StepSteer, "samples", 1),
    (rm.StepSteer, "amplitude_deg", float("nan")), (rm.ConstantSteer, "duration_s", 0.0),
])
def test_steering_input_validates_its_fields(cls, field, value):
    with pytest.raises(rm.InputError) as exc:
        cls(**{field: value})
    assert exc.value.field == field


def test_stepped_sine_validates_its_fields():
    from rollmatch.manoeuvres.inputs import SteppedSine

    with pytest.raises(rm.InputError) as exc:
        SteppedSine([0.5, -1.0], 0.1, 4.0, 0.01, 1.0)
    assert exc.value.field == "frequencies_hz"
