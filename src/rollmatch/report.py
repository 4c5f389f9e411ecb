"""The outputs of a study: renders a :class:`~rollmatch.results.StudyResult` (computed by
:func:`rollmatch.study.run_study`) to ``pareto.csv``, ``selected.json``, ``tables.csv``,
``baseline.json``, ``frf.csv``, the figures and one self-contained HTML report. No computation
here: every number comes from the result object.

Every file is written atomically (:mod:`rollmatch.io`).
"""

from __future__ import annotations

import base64
import html
from pathlib import Path

import numpy as np

from .io import provenance, save_figure, write_atomic, write_csv, write_json
from .results import DESIGN_KEYS, METRIC_KEYS, METRIC_LABELS
from .study import percent_change

__all__ = ["write_study", "PAIRS", "selected_summary", "calibration_markdown"]

#: Pareto pairs of the paper's Fig. 20–26 (x, y)
PAIRS = [
    ("yaw_resonance_hz", "yaw_rate_gain", 20),
    ("yaw_resonance_hz", "ay_delay_s", 21),
    ("yaw_ay_delay_s", "yaw_resonance_hz", 22),
    ("yaw_ay_delay_s", "ay_delay_s", 23),
    ("ay_delay_s", "yaw_rate_gain", 24),
    ("sideslip_gain", "yaw_rate_gain", 25),
    ("sideslip_gain", "yaw_ay_delay_s", 26),
]
SHORT = METRIC_LABELS


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _pareto_figures(front_df, base_m, comp_m, outdir):
    plt = _plt()
    paths = []
    for x, y, fig_no in PAIRS:
        fig, ax = plt.subplots(figsize=(5.2, 4.0))
        ax.scatter(front_df[x], front_df[y], s=12, c="tab:blue", alpha=0.6, label="Pareto set")
        ax.scatter([base_m[x]], [base_m[y]], s=70, marker="s", c="k", label="baseline")
        ax.scatter([comp_m[x]], [comp_m[y]], s=110, marker="*", c="tab:red", label="compromise")
        ax.set_xlabel(SHORT[x])
        ax.set_ylabel(SHORT[y])
        fy, fx = SHORT[y].split(" ")[0], SHORT[x].split(" ")[0]
        ax.set_title(f"Pareto set: {fy} vs {fx} (paper Fig. {fig_no})", fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        p = outdir / f"pareto_fig{fig_no}_{x}_vs_{y}.png"
        save_figure(fig, p)
        plt.close(fig)
        paths.append(p)
    return paths


def _frf_overlay_figure(result, outdir):
    """Paper Fig. 27–33 analogues for the compared designs (analytic FRF of the objective
    model, from the result)."""
    plt = _plt()
    H = result.design_frf
    f = H.frequency_hz
    w = 2 * np.pi * f
    r, ay, phi, beta = H.yaw_rate, H.lateral_acceleration, H.roll, H.sideslip
    ph_r = np.unwrap(np.angle(r), axis=-1)
    ph_ay = np.unwrap(np.angle(ay), axis=-1)
    ph_r_ay = np.unwrap(np.angle(r / ay), axis=-1)
    panels = [
        ("Fig. 27: yaw-rate gain [(deg/s)/deg]", np.abs(r)),
        ("Fig. 28: phase of r relative to a_y [deg]", np.rad2deg(ph_r_ay)),
        ("Fig. 29: delay of a_y after r [s]", ph_r_ay / w),
        ("Fig. 30: roll gain per a_y [deg/(m/s²)]", np.rad2deg(np.abs(phi / ay))),
        ("Fig. 31: a_y delay behind δ_sw [s]", -ph_ay / w),
        ("Fig. 32: yaw-rate phase [deg]", np.rad2deg(ph_r)),
        ("Fig. 33: sideslip gain [deg/deg]", np.abs(beta)),
    ]
    fig, axes = plt.subplots(2, 4, figsize=(17, 7.5))
    for ax, (title, data) in zip(axes.flat, panels, strict=False):
        for i, name in enumerate(result.design_names):
            ax.plot(f, data[i], label=name, lw=1.3 if i else 2.0)
        ax.axvline(0.5, color="0.5", ls="--", lw=0.8)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("frequency [Hz]")
        ax.grid(True, alpha=0.3)
    axes.flat[0].legend(fontsize=8)
    axes.flat[-1].axis("off")
    fig.suptitle(f"{result.vehicle.name}: FRFs of the four designs ({H.model} model), 0.5 Hz "
                 "marked")  # fmt: skip
    fig.tight_layout()
    p = outdir / "frf_designs.png"
    save_figure(fig, p)
    plt.close(fig)
    return p


def _hv_figure(hv, outdir):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.5, 3.5))
    ax.plot(np.arange(1, len(hv) + 1), hv)
    ax.set_xlabel("generation")
    ax.set_ylabel("normalised hypervolume")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    p = outdir / "hypervolume.png"
    save_figure(fig, p)
    plt.close(fig)
    return p


def _img(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    cls = ' class="wide"' if path.name == "frf_designs.png" else ""
    return f'<figure{cls}><img alt="{html.escape(path.name)}" src="data:image/png;base64,{data}"/>' \
           f"<figcaption>{html.escape(path.name)}</figcaption></figure>"  # fmt: skip


HTML_NAMES = {
    "front_spring_n_per_mm": "front spring [N/mm]",
    "rear_spring_n_per_mm": "rear spring [N/mm]",
    "front_bar_nm_per_rad": "front bar [N·m/rad]",
    "rear_bar_nm_per_rad": "rear bar [N·m/rad]",
    "yaw_rate_gain": "f1 yaw gain [1/s]",
    "roll_gain": "f2 roll gain",
    "sideslip_gain": "f3 sideslip gain",
    "yaw_resonance_hz": "f4 yaw res. [Hz]",
    "ay_delay_s": "f5 a_y delay [s]",
    "yaw_ay_delay_s": "f6 a_y after r [s]",
}


def _table_html(df, floatfmt="{:.4g}") -> str:
    body = df.rename(columns=HTML_NAMES).to_html(
        index=False, float_format=lambda v: floatfmt.format(v), border=0, classes="tbl",
        na_rep="—",
    )  # fmt: skip
    return f'<div class="scroll">{body}</div>'


CSS = """body{font-family:system-ui,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;
color:#222}h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em}
.tbl{border-collapse:collapse;font-size:.85em;margin:.5em 0}.tbl td,.tbl th{padding:.2em .5em;
border-bottom:1px solid #eee;text-align:right}.scroll{overflow-x:auto}
figure{display:inline-block;margin:.5em;width:47%;vertical-align:top}figure.wide{width:98%}
figcaption{font-size:.75em;color:#666}img{max-width:100%}code{background:#f4f4f4;padding:0 .2em}"""


def selected_summary(result) -> dict:
    """The contents of ``selected.json``: the compromise, its method, its metrics beside the
    baseline's (evaluated as the objectives are), percent changes, the other methods' picks.

    Parameters
    ----------
    result : StudyResult
        From :func:`rollmatch.run_study`.
    """
    front = result.optimization.to_frame()
    sel = result.selection
    comp = front.iloc[sel["index"]]
    comp_m = {k: float(comp[k]) for k in METRIC_KEYS}
    base_m = result.baseline_metrics.to_dict()
    base_x = result.vehicle.design()
    return {
        "method": sel["method"],
        "weights": sel["weights"],
        "model": result.optimization.settings["model"],
        "design": {k: float(comp[k]) for k in DESIGN_KEYS},
        "metrics": comp_m,
        "baseline_design": dict(zip(DESIGN_KEYS, base_x.tolist(), strict=True)),
        "baseline_metrics": {k: base_m[k] for k in METRIC_KEYS},
        "percent_change": {
            **{k: float(percent_change(comp[k], base_x[i])) for i, k in enumerate(DESIGN_KEYS)},
            **{
                k: float(percent_change(comp_m[k], base_m[k])) if base_m[k] else None
                for k in METRIC_KEYS
            },
        },
        "pareto_index": int(sel["index"]),
        "at_bounds": sel.get("at_bounds", {}),
        "active_constraints": sel.get("active_constraints", {}),
        "alternatives": {
            m: {k: float(front.iloc[i][k]) for k in DESIGN_KEYS}
            for m, i in sel["alternatives"].items()
        },
    }


def _baseline_outputs(result, outdir):
    """frf.csv / frf.png of the baseline (linear and quasi-linear) and baseline.json."""
    from .plots import close, frf_figure

    curves = {m: h.to_frame() for m, h in result.baseline_frf.items()}
    write_csv(outdir / "frf.csv", curves["quasi-linear"])
    fig = frf_figure(curves, result.optimization.settings["frequency_hz"],
                     f"{result.vehicle.name}: baseline FRF per SW degree")  # fmt: skip
    save_figure(fig, outdir / "frf.png")
    close(fig)
    write_json(outdir / "baseline.json", result.baseline)


def _html_report(vehicle, res, selected, sections, figs, title):
    s = res.settings
    parts = [
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>",
        f"<style>{CSS}</style></head><body><h1>{html.escape(title)}</h1>",
        *(f"<p class='warn'><b>Warning:</b> {html.escape(w)}</p>" for w in vehicle.warnings),
        "<h2>What was optimised</h2>",
        f"<p>Vehicle <code>{html.escape(vehicle.name)}</code> ({html.escape(vehicle.source)}). "
        "Design variables: front and rear coil-spring rate [N/mm] and front and rear anti-roll "
        "bar roll stiffness [N·m/rad], bounds "
        + ", ".join(f"{k} ∈ [{lo:.4g}, {hi:.4g}]" for k, lo, hi in
                    zip(DESIGN_KEYS, s["lower_bounds"], s["upper_bounds"], strict=True))
        + ". Objectives (paper eq. 61): minimise f1 yaw-rate gain, f2 roll gain, f3 sideslip "
        "gain, f5 a_y delay, f6 a_y-after-r delay; maximise f4 yaw-rate resonance; "
        f"at {s['frequency_hz']} Hz" + (f", averaged over {s['band_hz']} Hz" if s["band_hz"] else "")
        + f", {s['speed_kmh']} km/h, steering-wheel amplitude {s['amplitude_deg']}°, "
        f"objective model <b>{s['model']}</b>. Constraints: {', '.join(s['constraints'])}.</p>",
        "<h2>How</h2>",
        f"<p>pymoo {s['algorithm'].upper()}, population {s['pop']}, {s['gen']} generations, "
        f"seed {s['seed']}: {res.n_evaluations} evaluations in {res.seconds:.1f} s. Designs "
        "without a yaw-rate peak count as f4 = 0 Hz; unstable designs are infeasible. The Pareto "
        f"set holds {len(res.designs)} feasible non-dominated designs (<code>pareto.csv</code>); "
        f"final normalised hypervolume {res.hypervolume[-1]:.4g}.</p>",
        "<h2>How the compromise was chosen</h2>",
        f"<p>Method <b>{selected['method']}</b> on the front normalised by its ideal and nadir "
        "points: <i>minmax</i> = Tchebycheff (the design whose worst normalised objective is "
        "best), <i>topsis</i> = closeness to the ideal relative to the anti-ideal, <i>knee</i> = "
        "farthest from the plane through the extreme points. The other methods pick: "
        + "; ".join(f"{m}: " + ", ".join(f"{v:.4g}" for v in d.values())
                    for m, d in selected["alternatives"].items()) + ".</p>",
        "<h2>Result</h2>",
        "<p>Compromise design: " + ", ".join(
            f"{k} = {v:.4g} ({selected['percent_change'][k]:+.1f} %)"
            + (f" <b class='warn'>at its {selected['at_bounds'][k]} bound</b>"
               if k in selected["at_bounds"] else "")
            for k, v in selected["design"].items()) + ".</p>",
        ("<p class='warn'><b>Weak points:</b> "
         + (f"{len(selected['at_bounds'])} of 4 variables within 1 % of a bound "
            f"({', '.join(selected['at_bounds'])}): the optimum may lie outside the bounds. "
            if selected["at_bounds"] else "")
         + (f"Active constraints: {', '.join(selected['active_constraints'])}."
            if selected["active_constraints"] else "")
         + "</p>") if selected["at_bounds"] or selected["active_constraints"] else "",
        sections,
        "<h2>Figures</h2>",
        *(_img(p) for p in figs),
        "</body></html>",
    ]  # fmt: skip
    return "\n".join(parts)


def write_study(result, out) -> list[str]:
    """Write every output of a study into folder ``out`` (atomically, file by file).

    ``optimize``: ``pareto.csv``, ``selected.json``, the Pareto figures (paper Fig. 20–26),
    ``hypervolume.png``, ``report.html``, ``run.json``. ``run`` adds ``tables.csv`` (Table 3/4
    for the objective model and the nonlinear swept-sine re-simulation, with the paper's rows),
    ``frf_designs.png`` (Fig. 27–33), ``frf.csv``, ``frf.png`` and ``baseline.json``.

    Parameters
    ----------
    result : StudyResult
        From :func:`rollmatch.run_study`.
    out : str or Path
        Output folder (created if missing).

    Returns
    -------
    list of str
        Names of the files in ``out`` after writing (``run.json`` lists them too).
    """
    import time

    t0 = time.perf_counter()
    outdir = Path(out)
    outdir.mkdir(parents=True, exist_ok=True)
    res, vehicle = result.optimization, result.vehicle
    write_csv(outdir / "pareto.csv", res.to_frame())
    selected = selected_summary(result)
    write_json(outdir / "selected.json", selected)
    front = res.to_frame()
    figs = _pareto_figures(front, selected["baseline_metrics"], selected["metrics"], outdir)
    figs.append(_hv_figure(res.hypervolume, outdir))
    sections = ""
    if result.command == "run":
        _baseline_outputs(result, outdir)
        tables = result.tables
        write_csv(outdir / "tables.csv", tables)
        figs.insert(0, _frf_overlay_figure(result, outdir))
        t3 = tables[tables["table"] == 3].drop(columns="table")
        t4 = tables[tables["table"] == 4].drop(columns="table")
        sections = (
            "<h2>Comparison with the paper (Table 3: values)</h2>" + _table_html(t3)
            + "<h2>Changes against the baseline (Table 4: percent)</h2>"
            + _table_html(t4, "{:+.1f}")
            + "<p>The nonlinear rows re-simulate each design with the Magic Formula vehicle under "
            "the paper's swept-sine steer and read the metrics off the estimated FRFs, as the "
            "paper re-simulated in ADAMS. The paper's Solution 1 springs are taken from its "
            "Table 4 (NOTES item 3).</p>"
        )  # fmt: skip
    title = f"rollmatch — spring and anti-roll bar matching for {vehicle.name}"
    write_atomic(
        outdir / "report.html", _html_report(vehicle, res, selected, sections, figs, title)
    )
    info = {
        "command": result.command,
        "vehicle": {"name": vehicle.name, "source": vehicle.source},
        "settings": res.settings,
        "method": result.selection["method"],
        "weights": result.selection["weights"],
        "seed": res.settings["seed"],
        "n_evaluations": res.n_evaluations,
        "hypervolume": res.hypervolume,
        "warnings": list(vehicle.warnings),
        **provenance(),
        "timings_s": {**result.timings, "write_s": time.perf_counter() - t0},
    }
    names = {p.name for p in outdir.iterdir() if not p.name.startswith(".")} | {"run.json"}
    names.discard("checkpoint.npz")
    info["outputs"] = sorted(names)
    write_json(outdir / "run.json", info)
    return info["outputs"]


def _sig(x, digits=4) -> str:
    if x is None or not np.isfinite(x):
        return "—"
    if x == 0:
        return "0"
    return f"{float(f'{x:.{digits}g}'):g}".replace("-", "−")


def calibration_markdown(res) -> str:
    """The calibration as Markdown tables (what ``rollmatch calibrate --markdown`` writes and
    ``docs/calibration.md`` shows): parameters with priors and posterior, targets, plausibility
    limits, hold-out designs, strong correlations.

    Parameters
    ----------
    res : CalibrationResult
        A finished fit.
    """
    from .calibration import CHECK_UNITS

    out = ["| parameter | initial | prior (typical ± spread) | fitted | posterior sd | bounds |",
           "|---|---|---|---|---|---|"]
    for n, x in res.parameters.items():
        pr = res.priors.get(n)
        b = res.at_bound.get(n)
        lo, hi = res.bounds[n]
        out.append(f"| `{n}` | {_sig(res.initial[n])} | "
                   + (f"{_sig(pr[0])} ± {_sig(pr[1], 2)}" if pr else "—")
                   + f" | **{_sig(x)}**" + (f" ({b} bound)" if b else "")
                   + f" | {_sig(res.posterior_sd.get(n), 2)} | {_sig(lo)} – {_sig(hi)} |")
    out += ["", "| metric | paper Table 3 | rollmatch | error |", "|---|---|---|---|"]
    for k, t in res.targets.items():
        got = res.achieved[k]
        err = res.residuals[k]
        out.append(f"| {METRIC_LABELS[k]} | {_sig(t)} | {_sig(got, 3)} | "
                   f"{'—' if not np.isfinite(err) else f'{100 * err:+.1f} %'.replace('-', '−')} |")
    out += ["", "| plausibility check | value | limit | |", "|---|---|---|---|"]
    for k, lim in res.limits.items():
        unit = CHECK_UNITS[k]
        out.append(f"| {k} [{unit}] | {_sig(lim['value'], 3)} | {_sig(lim['low'])} – "
                   f"{_sig(lim['high'])} | {'ok' if lim['ok'] else '**outside**'} |")
    if res.holdout:
        out += ["", "| hold-out design | metric | paper | rollmatch | error | change vs baseline: "
                "same sign as the paper's |", "|---|---|---|---|---|---|"]
        for h in res.holdout:
            for k, r in h["metrics"].items():
                agree = {True: "yes", False: "**no**", None: "—"}[r["sign_agrees"]]
                err = r["relative_error"]
                out.append(f"| {h['name']} | {METRIC_LABELS[k]} | {_sig(r['target'])} | "
                           f"{_sig(r['model'], 3)} | "
                           f"{'—' if err is None else f'{100 * err:+.1f} %'.replace('-', '−')} |"
                           f" {agree} |")
    names = list(res.parameters)
    strong = []
    corr = np.asarray(res.correlation, float)
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            if np.isfinite(corr[i, j]) and abs(corr[i, j]) >= 0.8:
                strong.append(f"`{names[i]}` / `{names[j]}` {corr[i, j]:+.2f}".replace("-", "−"))
    out += ["", "Posterior correlations with |ρ| ≥ 0.8: " + ("; ".join(strong) if strong else
                                                           "none") + "."]
    return "\n".join(out) + "\n"
