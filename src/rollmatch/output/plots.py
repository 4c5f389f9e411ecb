"""Figures (matplotlib, Agg backend: no display needed)."""

from __future__ import annotations

__all__ = ["frf_figure", "kinematics_figures", "time_figure", "tire_figures", "test_figure",
           "handling_diagram"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def frf_figure(curves: dict, marker_hz: float = 0.5, title: str = ""):
    """Gain and phase of r, φ, β, a_y per steering-wheel degree, one curve per entry.

    Parameters
    ----------
    curves : dict
        ``{label: DataFrame}`` as given by :meth:`rollmatch.FrequencyResponse.to_frame`;
        a measured FRF's ``_low``/``_high`` columns are drawn as its 95 % band.
    marker_hz : float
        Frequency to mark (the metric frequency) [Hz].
    title : str
        Figure title.
    """
    plt = _plt()
    panels = [
        ("yaw_rate_gain_1_per_s", "yaw_rate_phase_deg", "yaw rate r", "(deg/s)/deg", "yaw_rate"),
        ("roll_gain_deg_per_deg", "roll_phase_deg", "roll angle φ", "deg/deg", "roll"),
        ("sideslip_gain_deg_per_deg", "sideslip_phase_deg", "sideslip β", "deg/deg", "sideslip"),
        ("ay_gain_m_s2_per_deg", "ay_phase_deg", "lateral acceleration a_y", "(m/s²)/deg", "ay"),
    ]
    # an estimated FRF carries its coherence: shown in a third row (how far to trust the curve)
    coh = any(f"{panels[0][4]}_coherence" in df and df[f"{panels[0][4]}_coherence"].notna().any()
              for df in curves.values())
    rows = 3 if coh else 2
    fig, axes = plt.subplots(rows, 4, figsize=(15, 6.5 if rows == 2 else 9), sharex=True)
    for j, (g, p, name, unit, stem) in enumerate(panels):
        for label, df in curves.items():
            line, = axes[0, j].plot(df["frequency_hz"], df[g], label=label)
            axes[1, j].plot(df["frequency_hz"], df[p], label=label, color=line.get_color())
            for i, col in ((0, g), (1, p)):  # a measured FRF's 95 % band
                if f"{col}_low" in df:
                    axes[i, j].fill_between(df["frequency_hz"], df[f"{col}_low"],
                                            df[f"{col}_high"], color=line.get_color(),
                                            alpha=0.25, lw=0)
            if coh and f"{stem}_coherence" in df:
                axes[2, j].plot(df["frequency_hz"], df[f"{stem}_coherence"], label=label)
        axes[0, j].set_title(name)
        axes[0, j].set_ylabel(f"gain [{unit}]")
        axes[1, j].set_ylabel("phase [deg]")
        if coh:
            axes[2, j].set_ylabel("coherence γ² [-]")
            axes[2, j].set_ylim(0, 1.05)
        axes[rows - 1, j].set_xlabel("frequency [Hz]")
        for ax in axes[:, j]:
            ax.axvline(marker_hz, color="0.6", ls="--", lw=0.8)
            ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def close(fig):
    """Release a figure."""
    _plt().close(fig)


def time_figure(df, title: str = ""):
    """Time traces of a simulation (DataFrame of :meth:`SimulationResult.to_frame`)."""
    plt = _plt()
    cols = [
        ("steer_deg", "steering wheel [deg]"),
        ("yaw_rate_deg_s", "yaw rate [deg/s]"),
        ("ay_m_s2", "a_y [m/s²]"),
        ("roll_deg", "roll [deg]"),
        ("sideslip_deg", "sideslip [deg]"),
    ]
    fig, axes = plt.subplots(len(cols), 1, figsize=(10, 9), sharex=True)
    for ax, (c, label) in zip(axes, cols, strict=True):
        ax.plot(df["time_s"], df[c], lw=0.8)
        ax.set_ylabel(label, fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def tire_figures(tire, curves, load) -> dict:
    """Figures of a tyre file: Fy (and Mz) against slip at several loads, and the stiffnesses
    and friction against load.

    Parameters
    ----------
    tire : MagicFormulaTire
        The tyre (for titles).
    curves, load : pandas.DataFrame
        From :func:`rollmatch.physics.tires.tire_curves`.

    Returns
    -------
    dict
        ``{file name: figure}``.
    """
    plt = _plt()
    p = f", {tire.inflation_pressure / 1e3:g} kPa" if tire.inflation_pressure else ""
    head = f"{tire.source} (MF {tire.mf_version}{p})"
    figs = {}
    keys = [("fy_n", "lateral force Fy [N]", "tire_fy.png")]
    if tire.mz_given:
        keys.append(("mz_nm", "aligning moment Mz [N·m]", "tire_mz.png"))
    for col, label, name in keys:
        fig, ax = plt.subplots(figsize=(6.0, 4.2))
        for fz, g in curves.groupby("fz_n"):
            ax.plot(g["alpha_deg"], g[col], label=f"Fz = {fz / 1e3:.2f} kN")
        ax.set_xlabel("slip angle α [deg]")
        ax.set_ylabel(label)
        ax.set_title(f"{head}: {label.split(' [')[0]} in pure side slip", fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        figs[name] = fig
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    axes[0].plot(load["fz_n"] / 1e3, load["cornering_stiffness_n_per_rad"] / 1e3)
    axes[0].set_ylabel("cornering stiffness [kN/rad]")
    axes[1].plot(load["fz_n"] / 1e3, load["friction_coefficient"])
    axes[1].set_ylabel("peak friction μ_y [-]")
    axes[2].plot(load["fz_n"] / 1e3, load["camber_stiffness_n_per_rad"] / 1e3, label="camber")
    axes[2].set_ylabel("camber stiffness [kN/rad]")
    if tire.mz_given:
        ax2 = axes[2].twinx()
        ax2.plot(load["fz_n"] / 1e3, load["pneumatic_trail_mm"], "C1", label="trail")
        ax2.set_ylabel("pneumatic trail at zero slip [mm]", color="C1")
    for ax in axes:
        ax.set_xlabel("wheel load Fz [kN]")
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"{head}: against load")
    fig.tight_layout()
    figs["tire_load.png"] = fig
    return figs


def kinematics_figures(kin) -> dict:
    """The paper's suspension figures from :func:`rollmatch.suspension_kinematics`: roll centre
    (Fig. 10), toe (Fig. 13) and camber (Fig. 16) against wheel travel, and the axle roll
    stiffness against the bar and the spring (Fig. 6–7).

    Parameters
    ----------
    kin : SuspensionKinematics
        The curves.

    Returns
    -------
    dict
        ``{file name: figure}``.
    """
    plt = _plt()
    figs = {}
    panels = [
        ("roll_center_height_mm", "roll-centre height [mm]", "kinematics_roll_center.png",
         "roll centre against wheel travel (paper Fig. 10)"),
        ("toe_deg", "toe [deg] (+ toe-in)", "kinematics_toe.png",
         "toe against wheel travel (paper Fig. 13)"),
        ("camber_deg", "camber [deg] (+ top out)", "kinematics_camber.png",
         "camber against wheel travel (paper Fig. 16)"),
    ]
    for col, label, name, title in panels:
        fig, ax = plt.subplots(figsize=(6.0, 4.2))
        for axle, g in kin.curves.groupby("axle", sort=False):
            kind = kin.summary[axle]["type"]
            ax.plot(g["travel_mm"], g[col], label=f"{axle} ({kind})")
        ax.axvline(0.0, color="0.6", ls="--", lw=0.8)
        ax.set_xlabel("wheel travel [mm] (+ bump)")
        ax.set_ylabel(label)
        ax.set_title(title, fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        figs[name] = fig
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, (varied, unit, what) in zip(axes, [("bar", "N·m/rad", "anti-roll bar (Fig. 6)"),
                                               ("spring", "N/mm", "spring (Fig. 7)")], strict=True):
        for axle, g in kin.roll_stiffness[kin.roll_stiffness["varied"] == varied].groupby(
                "axle", sort=False):
            (line,) = ax.plot(g["value"], g["suspension_nm_per_rad"] / 1e3, label=f"{axle}")
            ax.plot(g["value"], g["axle_nm_per_rad"] / 1e3, ls="--", color=line.get_color(),
                    label=f"{axle}, tyres in series")
        ax.set_xlabel(f"{varied} stiffness [{unit}]")
        ax.set_ylabel("axle roll stiffness [kN·m/rad]")
        ax.set_title(f"roll stiffness against the {what}", fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    figs["roll_stiffness.png"] = fig
    return figs


def _design_labels(results, labels):
    return labels if labels is not None else [f"design {i}" for i in range(len(results))]


def test_figure(result, designs=None, labels=None, title: str = ""):
    """Time histories of a step steer or a sine with dwell, the standard's reference times
    marked (time zero and the response times of a step; BOS, COS, COS + 1 s, COS + 1.75 s and
    BOS + 1.07 s of a dwell).

    Parameters
    ----------
    result : TestResult
        Of :func:`rollmatch.step_steer` or :func:`rollmatch.sine_with_dwell`, with its series.
    designs : list of int, optional
        Designs of the batch to draw (default: all, up to 6).
    labels : list of str, optional
        Their legend labels.
    title : str
        Figure title.
    """
    import numpy as np

    plt = _plt()
    series = {k: np.atleast_2d(v) for k, v in result.series.items()}
    n = next(iter(series.values())).shape[0]
    designs = list(range(min(n, 6))) if designs is None else list(designs)
    labels = _design_labels(designs, labels)
    panels = [("steer_deg", "steering-wheel angle [deg]"), ("yaw_rate_deg_s", "yaw rate [deg/s]"),
              ("lateral_acceleration_mps2", "lateral acceleration [m/s²]"),
              ("roll_deg", "roll angle [deg]")]
    fig, axes = plt.subplots(2, 2, figsize=(12, 7), sharex=True)
    ax_t = np.asarray(result.axis)
    for ax, (key, name) in zip(axes.flat, panels, strict=True):
        for i, lab in zip(designs, labels, strict=True):
            t = ax_t if ax_t.ndim == 1 else ax_t[i]
            ax.plot(t, series[key][i], label=lab)
        ax.set_ylabel(name)
        ax.grid(True, alpha=0.3)
    marks = []
    if result.procedure == "step":
        marks = [(0.0, "time zero (50 % steer)")]
        v = result.values
        for key, name in (("step_yaw_rate_response_time_s", "yaw-rate response time"),
                          ("step_yaw_rate_peak_time_s", "yaw-rate peak time")):
            x = np.atleast_1d(v[key])[designs[0]]
            if np.isfinite(x):
                marks.append((float(x), f"{name} ({labels[0]})"))
    elif result.procedure == "dwell":
        bos, cos_ = result.settings.get("bos_s"), result.settings.get("cos_s")
        if bos is not None and cos_ is not None:
            marks = [(bos, "BOS"), (cos_, "COS"), (cos_ + 1.0, "COS + 1.00 s"),
                     (cos_ + 1.75, "COS + 1.75 s"), (bos + 1.07, "BOS + 1.07 s")]
    styles = ["--", ":", "-.", (0, (5, 1)), (0, (1, 1))]
    for k, (x, name) in enumerate(marks):
        for ax in axes.flat:
            ax.axvline(x, color="0.4", ls=styles[k % len(styles)], lw=0.9,
                       label=name if ax is axes.flat[1] else None)
    for ax in axes[1]:
        ax.set_xlabel("time [s]")
    axes[0, 0].legend(fontsize=8, loc="lower right")
    axes[0, 1].legend(fontsize=8, loc="lower right")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def handling_diagram(result, designs=None, labels=None, title: str = ""):
    """The ISO 4138 handling diagram of a steady-state circular test: steering-wheel angle,
    the road-wheel steer beyond the Ackermann angle, sideslip and roll against lateral
    acceleration, the maximum marked.

    Parameters
    ----------
    result : TestResult
        Of :func:`rollmatch.steady_state_circular`.
    designs : list of int, optional
        Designs of the batch to draw (default: all, up to 6).
    labels : list of str, optional
        Their legend labels.
    title : str
        Figure title.
    """
    import numpy as np

    plt = _plt()
    series = {k: np.atleast_2d(v) for k, v in result.series.items()}
    ax_g = np.atleast_2d(result.axis)
    n = ax_g.shape[0]
    designs = list(range(min(n, 6))) if designs is None else list(designs)
    labels = _design_labels(designs, labels)
    panels = [("steer_sw_deg", "steering-wheel angle [deg]"),
              ("understeer_deg", "road-wheel steer − l/R [deg]"),
              ("sideslip_deg", "sideslip at the CG [deg]"), ("roll_deg", "roll angle [deg]")]
    fig, axes = plt.subplots(2, 2, figsize=(12, 7), sharex=True)
    amax = np.atleast_1d(result.values["max_lateral_acceleration_g"])
    for ax, (key, name) in zip(axes.flat, panels, strict=True):
        for i, lab in zip(designs, labels, strict=True):
            line, = ax.plot(ax_g[i], series[key][i], marker=".", ms=3, label=lab)
            ax.axvline(amax[i], color=line.get_color(), ls=":", lw=0.9)
        ax.set_ylabel(name)
        ax.grid(True, alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("lateral acceleration [g]")
    axes[0, 0].legend(fontsize=8, title="dotted: max. steady a_y")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig
