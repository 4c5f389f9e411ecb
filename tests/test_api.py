"""The public API as a contract: stable objects, documented parameters with units, no silently
ignored keyword arguments, file units in public signatures (after python-control's docstring
test)."""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import re
import subprocess
import sys

import numpy as np
import pytest

import rollmatch as rm

PUBLIC = [n for n in rm.__all__ if not n.startswith("__")]
CALLABLES = [n for n in PUBLIC if callable(getattr(rm, n)) and not inspect.isclass(getattr(rm, n))]
CLASSES = [n for n in PUBLIC if inspect.isclass(getattr(rm, n))]
#: types whose parameters are numbers with a unit: the description must carry [unit] ([-] if none)
NUMERIC = re.compile(r"\b(float|int|array_like|ndarray)\b")


def parse_parameters(doc: str, section: str = "Parameters") -> dict[str, tuple[str, str]]:
    """``{name: (type, description)}`` of a numpydoc section (``a, b : type`` lines allowed)."""
    doc = inspect.cleandoc(doc or "")
    lines = doc.splitlines()
    out = {}
    try:
        start = next(i for i, ln in enumerate(lines[:-1])
                     if ln.strip() == section and set(lines[i + 1].strip()) == {"-"})
    except StopIteration:
        return out
    i, names, typ, desc = start + 2, None, "", []
    while i < len(lines):
        ln = lines[i]
        nxt = lines[i + 1] if i + 1 < len(lines) else ""
        if ln.strip() and set(nxt.strip()) == {"-"} and not ln.startswith(" "):
            break  # next section
        if ln and not ln.startswith(" "):
            if names:
                for n in names:
                    out[n] = (typ, " ".join(d for d in desc if d))
            head, _, typ = ln.partition(":")
            names = [n.strip().lstrip("*") for n in head.split(",") if n.strip()]
            typ, desc = typ.strip(), []
        elif names:
            desc.append(ln.strip())
        i += 1
    if names:
        for n in names:
            out[n] = (typ, " ".join(d for d in desc if d))
    return out


def test_parser_on_a_known_docstring():
    doc = """Do it.

    Parameters
    ----------
    a, b : float
        Lengths [m].
    c : str
        Name.

    Returns
    -------
    x : float
    """
    p = parse_parameters(doc)
    assert p == {"a": ("float", "Lengths [m]."), "b": ("float", "Lengths [m]."),
                 "c": ("str", "Name.")}


def _missing(func) -> list[str]:
    doc = parse_parameters(func.__doc__)
    params = [p for p in inspect.signature(func).parameters.values()
              if p.name != "self" and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]
    return [p.name for p in params if p.name not in doc]


def _without_unit(func) -> list[str]:
    doc = parse_parameters(func.__doc__)
    return [n for n, (typ, desc) in doc.items()
            if NUMERIC.search(typ) and not re.search(r"\[[^\]]+\]", desc)]


def test_docstring_check_fails_on_an_undocumented_parameter():
    def f(vehicle, speed_kmh=100.0, amplitude=1.0):
        """Parameters
        ----------
        vehicle : Vehicle
            The car.
        speed_kmh : float
            Speed.
        """

    assert _missing(f) == ["amplitude"]
    assert _without_unit(f) == ["speed_kmh"]


def test_every_name_in_all_exists_and_is_stable():
    for name in rm.__all__:
        first = getattr(rm, name)
        # import every submodule: a submodule must never shadow a public name
        for mod in ("analysis", "studies.calibration", "studies.exploration",
                    "studies.optimization", "studies.study", "output.report", "manoeuvres.sweep",
                    "studies.decision", "core.results", "inputs.vehicle", "physics.suspension",
                    "physics.tires"):
            importlib.import_module(f"rollmatch.{mod}")
        assert getattr(rm, name) is first, name
        assert not inspect.ismodule(first), f"rollmatch.{name} is a module"


def test_lazy_names_are_stable_in_a_fresh_interpreter():
    # the first access goes through the lazy loader; the second must give the same object
    code = (
        "import rollmatch as rm\n"
        "names = ['optimize', 'explore', 'calibrate', 'run_study', 'sine_sweep', 'Constraints']\n"
        "a = [getattr(rm, n) for n in names]\n"
        "import rollmatch.studies.optimization, rollmatch.studies.exploration, rollmatch.studies.calibration\n"
        "b = [getattr(rm, n) for n in names]\n"
        "assert all(x is y and callable(x) for x, y in zip(a, b)), names\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


@pytest.mark.parametrize("name", CALLABLES)
def test_public_function_documents_every_parameter(name):
    func = getattr(rm, name)
    assert func.__doc__, f"{name} has no docstring"
    assert not _missing(func), f"{name}: undocumented parameters {_missing(func)}"
    assert not _without_unit(func), f"{name}: numeric parameters without [unit]: " \
                                    f"{_without_unit(func)}"


@pytest.mark.parametrize("name", CLASSES)
def test_public_class_documents_every_field(name):
    cls = getattr(rm, name)
    if issubclass(cls, Exception):
        documented = parse_parameters(cls.__doc__)
        params = [p for p in inspect.signature(cls.__init__).parameters if p != "self"]
        assert not [p for p in params if p not in documented], name
        return
    if not dataclasses.is_dataclass(cls):
        pytest.skip(f"{name} is not a dataclass")
    documented = parse_parameters(cls.__doc__) | parse_parameters(cls.__doc__, "Attributes")
    fields = [f.name for f in dataclasses.fields(cls) if not f.name.startswith("_")]
    assert not [f for f in fields if f not in documented], name


@pytest.mark.parametrize("name", CALLABLES)
def test_unknown_keyword_is_an_error_naming_it(name):
    func = getattr(rm, name)
    params = inspect.signature(func).parameters.values()
    assert not any(p.kind == p.VAR_KEYWORD for p in params), f"{name} takes **kwargs"
    with pytest.raises(TypeError, match="no_such_option_xyz"):
        func(no_such_option_xyz=1)


def test_handling_metrics_rejects_a_misspelt_option():
    v = rm.load_vehicle("paper-sedan")
    with pytest.raises(TypeError, match="stepp_s"):
        rm.handling_metrics(v, stepp_s=1)
    with pytest.raises(rm.InputError, match="step_s"):  # a nonlinear option on another model
        rm.handling_metrics(v, model="linear", step_s=0.01)


SI_NAMES = re.compile(r"^(speed|amplitude|relaxation_length|frequency)$|_(m|ms|rad|mps)$")
#: names in SI units that are the engineering units too (ISO 4138 gives its radius in metres)
SI_ALLOWED = {"radius_m"}


@pytest.mark.parametrize("name", CALLABLES)
def test_public_signatures_use_file_units(name):
    params = inspect.signature(getattr(rm, name)).parameters
    bad = [p for p in params if SI_NAMES.search(p) and p not in SI_ALLOWED]
    assert not bad, f"{name}: SI-unit parameter names {bad} (public calls use speed_kmh, " \
                    "amplitude_deg, ..._mm)"


def test_simulate_is_public_in_file_units():
    v = rm.load_vehicle("paper-sedan")
    X = np.array([v.design(), 1.2 * v.design()])
    step = rm.StepSteer(amplitude_deg=2.0, duration_s=3.0, samples=121)
    a = rm.simulate(v, step, designs=X, speed_kmh=80.0)
    from rollmatch.models.nonlinear import time_response

    b = time_response(v.with_designs(X), step, 80.0 / 3.6)
    assert a.yaw_rate.shape == (2, 121)
    np.testing.assert_array_equal(a.yaw_rate, b.yaw_rate)
    with pytest.raises(rm.InputError, match="steer"):
        rm.simulate(v, "not a steer")


def test_moved_model_names_warn_and_still_work():
    with pytest.warns(FutureWarning, match="rollmatch.models.linear.linear_model"):
        f = rm.linear_model
    from rollmatch.models.linear import linear_model

    assert f is linear_model


@pytest.mark.parametrize("name", ["optimize", "explore", "calibrate"])
def test_study_calls_twice_in_one_interpreter(name, tmp_path):
    v = rm.load_vehicle("paper-sedan")
    for k in range(2):
        func = getattr(rm, name)
        assert callable(func)
        if name == "optimize":
            res = func(v, pop=10, gen=2, model="linear")
            assert len(res.designs) >= 1
        elif name == "explore":
            res = func(v, n=64, model="linear", out=tmp_path / f"e{k}.csv", chunk=32)
            assert res.n_designs == 64
        else:
            res = func(v, targets={"yaw_rate_gain": 0.47},
                       parameters={"vehicle.steering_ratio": (14.0, 20.0)}, model="linear")
            assert abs(res.achieved["yaw_rate_gain"] - 0.47) < 1e-3


def test_chunked_metrics_stream_into_the_result():
    """concat_stream equals concat of the same parts, also when a later chunk has a wider
    status string than the first ("ok" then "unstable"), and refuses a wrong total; a batch
    larger than the chunk gives what its designs give alone."""
    import numpy as np

    from rollmatch import analysis
    from rollmatch.core.results import Metrics, concat, concat_stream

    def part(n, status, offset):
        vals = np.arange(n, dtype=float) + offset
        return Metrics(*(vals + k for k in range(6)), status=np.array([status] * n),
                       model="linear", frequency_hz=0.5, extra={"x": 2 * vals})

    parts = [part(3, "ok", 0), part(2, "unstable", 3), part(4, "no-peak", 5)]
    a, b = concat(parts), concat_stream(iter(parts), 9)
    for k in ("yaw_rate_gain", "yaw_ay_delay_s", "status"):
        assert np.array_equal(getattr(a, k), getattr(b, k)), k
    assert list(b.status) == ["ok"] * 3 + ["unstable"] * 2 + ["no-peak"] * 4
    assert np.array_equal(a.extra["x"], b.extra["x"]) and b.model == "linear"
    with pytest.raises(ValueError, match="9"):
        concat_stream(iter(parts[:2]), 9)
    veh = rm.load_vehicle("paper-sedan")
    X = veh.design() * 2.0 ** np.random.default_rng(2).uniform(-1, 1, (2 * analysis.CHUNK + 5, 4))
    whole = rm.handling_metrics(veh, X, model="linear")
    one = rm.handling_metrics(veh, X[analysis.CHUNK : analysis.CHUNK + 7], model="linear")
    # (the chunk runs the compiled kernels, the seven designs numpy: rounding apart)
    assert np.allclose(whole.yaw_rate_gain[analysis.CHUNK : analysis.CHUNK + 7],
                       one.yaw_rate_gain, rtol=1e-12, atol=0)
