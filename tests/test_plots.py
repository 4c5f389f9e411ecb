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


def _boxes_overlap(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def test_pareto_figure_legend_hides_no_point():
    """Fig. 26's baseline marker sat under the legend: the legend is outside the axes now."""
    import pandas as pd

    from rollmatch.output.report import PAIRS, pareto_figure

    rng = np.random.default_rng(0)
    keys = list(rm.METRIC_KEYS)
    front = pd.DataFrame(rng.uniform(0, 1, (50, 6)), columns=keys)
    corner = dict.fromkeys(keys, 1.0)  # the baseline in the upper right, where legends go
    for x, y, n in PAIRS:
        fig = pareto_figure(front, corner, dict.fromkeys(keys, 0.5), x, y, n)
        fig.canvas.draw()
        ax = fig.axes[0]
        legend = fig.legends[0].get_window_extent()
        assert not _boxes_overlap(legend, ax.get_window_extent()), n
        plots.close(fig)


def test_heatmap_numbers_contrast_with_their_cells():
    import matplotlib.colors as mcolors
    import matplotlib.pyplot as plt

    from rollmatch.studies.exploration import annotated_heatmap

    vals = np.linspace(-1, 1, 24).reshape(6, 4)
    for cmap, lo in (("RdBu_r", -1.0), ("viridis", 0.0)):
        fig, ax = plt.subplots()
        im = annotated_heatmap(ax, vals, cmap, lo, 1.0)
        for t, v in zip(ax.texts, vals.ravel(), strict=True):
            cell = np.array(im.cmap(im.norm(v))[:3])
            ink = np.array(mcolors.to_rgb(t.get_color()))
            lum = np.array([0.299, 0.587, 0.114])
            assert abs(cell @ lum - ink @ lum) > 0.35, (cmap, v)  # readable on its cell
        plt.close(fig)


def test_sensitivity_figure_tick_labels_do_not_run_together(tmp_path):
    import matplotlib.pyplot as plt
    import pandas as pd

    from rollmatch.studies import exploration

    keys, designs = list(rm.METRIC_KEYS), list(rm.DESIGN_KEYS)
    elastic = pd.DataFrame(np.ones((6, 4)), index=keys, columns=designs)
    sobol = pd.DataFrame([{"metric": k, "variable": d, "ST": 0.5} for k in keys for d in designs])
    frame = pd.DataFrame(np.ones((10, 10)), columns=designs + keys)
    seen = []
    real_close = plt.close

    def keep(fig=None):  # look at each figure before it is closed
        if fig is not None and not isinstance(fig, str):
            fig.canvas.draw()
            seen.append([[t.get_window_extent() for t in ax.get_xticklabels() if t.get_text()]
                         for ax in fig.axes])
        real_close(fig)

    plt.close = keep
    try:
        exploration.exploration_figures(frame, elastic, sobol, tmp_path)
    finally:
        plt.close = real_close
    heat = seen[-1][:2]  # sensitivity.png: the two heatmaps
    for labels in heat:
        assert len(labels) == 4
        for a, b in zip(labels, labels[1:], strict=False):
            assert a.x1 < b.x0, "tick labels overlap"


def test_hypervolume_title_says_it_is_not_bounded_by_one(tmp_path, monkeypatch):
    """The title said "normalised to [0, 1]" beside an axis at 1.12."""
    from rollmatch.output import report

    titles = []
    real = report.save_figure
    monkeypatch.setattr(report, "save_figure",
                        lambda fig, p: (titles.append(fig.axes[0].get_title()), real(fig, p)))
    report._hv_figure([0.8, 1.05, 1.12], tmp_path)
    assert "[0, 1]" in titles[0] and "exceeds 1" in titles[0]
    assert "reference point 1.1" in titles[0]


def test_side_by_side_numbers_have_the_same_decimals():
    from rollmatch.output.report import same_precision

    assert same_precision(1.2, 1.17) == ["1.200", "1.170"]
    assert same_precision(0.0638, 0.06261) == ["0.06380", "0.06261"]
    assert same_precision(float("nan"), 2.5) == ["—", "2.500"]
    assert same_precision("pass", "fail") == ["pass", "fail"]
