"""The Magic Formula tyre's scaling factors as design variables: every design's tyre scaled
by its own value (arrays over the batch), equal to the vehicle file with that factor typed
into its [tire.scaling] table, at all three fidelities and in the stepped sine and the
standard tests."""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from _toml import typed_in

import rollmatch as rm
from rollmatch.inputs.design_space import design_space

PRESETS = Path(str(resources.files("rollmatch.presets")))
DOC = tomllib.loads((PRESETS / "paper-sedan.toml").read_text())
TABLE = {"tire.scaling.LKY": {"relative": [0.85, 1.15]}, "tire.scaling.LMUY": [0.9, 1.1],
         "rear.spring_rate_n_per_mm": {"relative": [0.8, 1.25]}}


@pytest.fixture(scope="module")
def veh():
    return rm.load_vehicle("paper-sedan")


def _typed(values: dict):
    """The preset with ``values`` typed into its TOML document, read as a file is."""
    return typed_in(DOC, values, PRESETS)


@pytest.fixture(scope="module")
def designs(veh):
    space = design_space(veh, TABLE)
    X = space.lower + (space.upper - space.lower) * np.random.default_rng(8).uniform(
        size=(4, len(space)))
    return space, X


@pytest.mark.parametrize("model", ["linear", "quasi-linear", "nonlinear"])
def test_a_tyre_scaling_design_equals_the_file_with_it_typed_in(veh, designs, model):
    space, X = designs
    got = rm.handling_metrics(space.apply(veh, X), model=model).as_array()
    for i, row in enumerate(X):
        typed = _typed(dict(zip(space.keys, row, strict=True)))
        assert typed.tire.lky == pytest.approx(row[0], rel=1e-15)
        want = rm.handling_metrics(typed, np.tile(typed.design(), (4, 1)),
                                   model=model).as_array()[0]
        # (f4 to its settling's 1e-9, test_properties; the rest to 1e-12)
        np.testing.assert_allclose(np.delete(got[i], 3), np.delete(want, 3), rtol=1e-12,
                                   atol=1e-15)
        np.testing.assert_allclose(got[i, 3], want[3], rtol=1e-9, equal_nan=True)


def test_a_tyre_scaling_batch_in_the_stepped_sine_and_the_step_steer(veh, designs):
    space, X = designs
    batch = space.apply(veh, X[:2])
    assert batch.take([1]).tire.lky[0] == X[1, 0]
    f = [0.6]
    st = rm.stepped_sine(batch, f)
    step = rm.step_steer(batch)
    for i in range(2):
        typed = _typed(dict(zip(space.keys, X[i], strict=True)))
        np.testing.assert_allclose(st.yaw_rate[i], rm.stepped_sine(typed, f).yaw_rate,
                                   rtol=1e-12)
        one = rm.step_steer(typed).values
        for k, v in one.items():
            np.testing.assert_allclose(np.asarray(step.values[k])[i], v, rtol=1e-9,
                                       atol=1e-12, err_msg=k)


def test_an_optimisation_over_the_tyre_scaling_runs(veh):
    res = rm.optimize(veh, pop=12, gen=2, variables=design_space(veh, TABLE))
    assert res.designs.shape[1] == len(TABLE)
    assert np.all((res.designs[:, 1] >= 0.9) & (res.designs[:, 1] <= 1.1))
