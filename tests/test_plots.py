"""The figures: each function draws what its caller writes, with labelled axes and the data
it is given (read back from the figure's artists), and closes cleanly."""

from __future__ import annotations

from importlib import resources

import matplotlib
import numpy as np

import rollmatch as rm
from rollmatch.output import plots

matplotlib.use("Agg")


def _lines(fig):
    return [ln for ax in fig.axes for ln in ax.get_lines()]


def test_frf_figure_draws_every_curve_and_marks_the_frequency(veh, tmp_path):
    f = np.linspace(0.1, 3.0, 30)
    fr = rm.frequency_response(veh, f)
    df = fr.to_frame()
    fig = plots.frf_figure({"a": df, "b": df}, marker_hz=0.7, title="t")
    drawn = [ln for ln in _lines(fig) if len(ln.get_xdata()) == f.size]
    assert len(drawn) >= 2 * 4  # two curves on each gain panel at least
    gains = [np.asarray(ln.get_ydata()) for ln in drawn]
    assert any(np.allclose(g, df["yaw_rate_gain_1_per_s"]) for g in gains)
    marked = [ln for ln in _lines(fig) if np.allclose(np.unique(ln.get_xdata()), [0.7])]
    assert marked, "the metric frequency is marked"
    assert all(ax.get_xlabel() or ax.get_ylabel() for ax in fig.axes)
    fig.savefig(tmp_path / "frf.png")
    plots.close(fig)


def test_time_figure_plots_the_simulation(veh):
    sim = rm.simulate(veh, rm.StepSteer(amplitude_deg=2.0, duration_s=2.0, samples=101))
    df = sim.to_frame()
    fig = plots.time_figure(df, "step")
    ys = [np.asarray(ln.get_ydata()) for ln in _lines(fig)]
    assert any(np.allclose(y, df["yaw_rate_deg_s"]) for y in ys)
    plots.close(fig)


def test_tire_figures_are_the_curves():
    tire = rm.read_tir(resources.files("rollmatch.presets") / "pacejka2006_205_60R15.tir")
    from rollmatch.physics.tires import tire_curves

    curves, load = tire_curves(tire)
    figs = plots.tire_figures(tire, curves, load)
    assert figs and all(name.endswith(".png") for name in figs)
    fy = next(iter(figs.values()))
    ys = np.concatenate([np.asarray(ln.get_ydata(), float) for ln in _lines(fy)])
    assert np.nanmax(np.abs(ys)) > 0
    for fig in figs.values():
        plots.close(fig)


def test_kinematics_figures_are_named_pngs():
    veh = rm.load_vehicle("paper-sedan-hardpoints")
    kin = rm.suspension_kinematics(veh, points=11)
    figs = plots.kinematics_figures(kin)
    assert figs and all(name.endswith(".png") for name in figs)
    for fig in figs.values():
        assert fig.axes and _lines(fig)
        plots.close(fig)


def test_close_releases_the_figure():
    import matplotlib.pyplot as plt

    fig = plt.figure()
    n = len(plt.get_fignums())
    plots.close(fig)
    assert len(plt.get_fignums()) == n - 1
