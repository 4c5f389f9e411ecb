"""The outputs of a study: renders a :class:`~rollmatch.core.results.StudyResult` (computed by
:func:`rollmatch.studies.study.run_study`) to ``pareto.csv``, ``selected.json``, ``tables.csv``,
``baseline.json``, ``frf.csv``, the figures and one self-contained HTML report. No computation
here: every number comes from the result object.

Every file is written atomically (:mod:`rollmatch.core.io`).
"""

from __future__ import annotations

import base64
import html
from datetime import UTC
from pathlib import Path

import numpy as np

from rollmatch.core.interrupts import check as check_interrupt
from rollmatch.core.io import provenance, save_figure, write_atomic, write_csv, write_json
from rollmatch.core.results import (
    DESIGN_KEYS,
    DESIGN_LABELS,
    METRIC_KEYS,
    METRIC_LABELS,
    design_keys,
)
from rollmatch.inputs.vehicle import tire_description, tire_line
from rollmatch.studies.characteristics import (
    part_line,
    part_summary,
    plausibility,
    plausibility_line,
)
from rollmatch.studies.study import CHANGE_SUFFIX, percent_change

__all__ = ["write_study", "PAIRS", "pareto_figure", "same_precision", "selected_summary", "case_frame",
           "front_pressing", "calibration_markdown"]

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


def pareto_figure(front_df, base_m, comp_m, x, y, fig_no):
    """One of the paper's Pareto-set figures (Figs. 20-26): the front, the baseline and the
    compromise in two metrics; the legend below the axes, where it hides no point."""
    from matplotlib.ticker import MaxNLocator

    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.2, 4.3), layout="constrained")
    ax.scatter(front_df[x], front_df[y], s=12, c="tab:blue", alpha=0.6, label="Pareto set")
    ax.scatter([base_m[x]], [base_m[y]], s=70, marker="s", c="k", label="baseline")
    ax.scatter([comp_m[x]], [comp_m[y]], s=110, marker="*", c="tab:red", label="compromise")
    ax.set_xlabel(SHORT[x])
    ax.set_ylabel(SHORT[y])
    for axis in (ax.xaxis, ax.yaxis):  # few, un-offset ticks: no colliding labels
        axis.set_major_locator(MaxNLocator(5))
    ax.ticklabel_format(useOffset=False, style="plain")
    fy, fx = SHORT[y].split(" ")[0], SHORT[x].split(" ")[0]
    ax.set_title(f"Pareto set: {fy} vs {fx} (paper Fig. {fig_no})", fontsize=9)
    ax.grid(True, alpha=0.3)
    fig.legend(fontsize=7, loc="outside lower center", ncol=3, frameon=False)
    return fig


def _pareto_figures(front_df, base_m, comp_m, outdir):
    plt = _plt()
    paths = []
    for x, y, fig_no in PAIRS:
        fig = pareto_figure(front_df, base_m, comp_m, x, y, fig_no)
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
    r, ay, phi, beta = H.yaw_rate, H.lateral_acceleration, H.roll, H.sideslip
    def panels_of(r, ay, phi, beta, f):
        w = 2 * np.pi * f
        ph_r = np.unwrap(np.angle(r), axis=-1)
        ph_ay = np.unwrap(np.angle(ay), axis=-1)
        ph_r_ay = np.unwrap(np.angle(r / ay), axis=-1)
        return [
            ("Fig. 27: yaw-rate gain", "gain [(deg/s)/deg]", np.abs(r)),
            ("Fig. 28: phase of r relative to a_y", "phase [deg]", np.rad2deg(ph_r_ay)),
            ("Fig. 29: delay of a_y after r", "delay [s]", ph_r_ay / w),
            ("Fig. 30: roll gain per a_y", "gain [deg/(m/s²)]", np.rad2deg(np.abs(phi / ay))),
            ("Fig. 31: a_y delay behind δ_sw", "delay [s]", -ph_ay / w),
            ("Fig. 32: yaw-rate phase", "phase [deg]", np.rad2deg(ph_r)),
            ("Fig. 33: sideslip gain", "gain [deg/deg]", np.abs(beta)),
        ]

    panels = panels_of(r, ay, phi, beta, f)
    st = result.stepped_frf
    st_panels = None if st is None else panels_of(st.yaw_rate, st.lateral_acceleration, st.roll,
                                                  st.sideslip, st.frequency_hz)
    fig, axes = plt.subplots(2, 4, figsize=(17, 7.5))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for j, (ax, (title, ylabel, data)) in enumerate(zip(axes.flat, panels, strict=False)):
        for i, name in enumerate(result.design_names):
            ax.plot(f, data[i], label=name, lw=1.3 if i else 2.0, color=colors[i % len(colors)])
            if st_panels is not None:
                ax.plot(st.frequency_hz, st_panels[j][2][i], "o", mfc="none", ms=5,
                        color=colors[i % len(colors)],
                        label="nonlinear stepped sine" if i == 0 else None)
        ax.axvline(0.5, color="0.5", ls="--", lw=0.8)
        ax.set_title(title, fontsize=9)
        ax.set_ylabel(ylabel)
        ax.set_xlabel("frequency [Hz]")
        ax.grid(True, alpha=0.3)
    axes.flat[0].legend(fontsize=8)
    axes.flat[-1].axis("off")
    fig.suptitle(f"{result.vehicle.name}: FRFs of the four designs ({H.model} model, lines; "
                 "nonlinear stepped sine at 24.5°, circles), 0.5 Hz marked")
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
    ax.set_ylabel("hypervolume [-]")
    ax.set_title("Hypervolume of the front, each objective scaled so that the first feasible\n"
                 "front spans [0, 1], reference point 1.1 on every axis: it grows as the front\n"
                 "improves and exceeds 1 when the front passes the first front's ideal point",
                 fontsize=8)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    p = outdir / "hypervolume.png"
    save_figure(fig, p)
    plt.close(fig)
    return p


CAPTIONS = {
    "standard_step.png": "ISO 7401 step steer of the baseline and the compromise (nonlinear "
                         "model): time zero at 50 % of the steer, the response and peak times "
                         "of the baseline marked.",
    "standard_handling_diagram.png": "ISO 4138 handling diagram of the baseline and the "
                                     "compromise: steady turns of the nonlinear model up to "
                                     "the maximum lateral acceleration (dotted).",
    "standard_dwell.png": "Sine with dwell (FMVSS 126 / UN R13-H), the largest run of each "
                          "design: BOS, COS and the regulation's evaluation times marked.",
    "frf_designs.png": "Frequency responses of the baseline, the compromise and the paper's ±20 % "
                       "designs (paper Fig. 27–33): lines from the objective model, circles from "
                       "the nonlinear model's stepped sine at the paper's 24.5° steer.",
    "hypervolume.png": "Convergence: the front's hypervolume per generation (objectives scaled "
                       "by the first feasible front's ideal and nadir points, reference point "
                       "1.1 on every axis; not bounded by 1).",
}


def _img(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    cls = ' class="wide"' if path.name == "frf_designs.png" else ""
    cap = CAPTIONS.get(path.name)
    if cap is None and path.name.startswith("pareto_fig"):
        no = path.name[len("pareto_fig"):].split("_")[0]
        x, y = next((a, b) for a, b, n in PAIRS if str(n) == no)
        cap = (f"Paper Fig. {no}: the Pareto set in {SHORT[y]} against {SHORT[x]}, with the "
               "baseline (square) and the compromise (star).")
    return f'<figure{cls}><img alt="{html.escape(path.name)}" src="data:image/png;base64,{data}"/>' \
           f"<figcaption>{html.escape(cap or path.name)} <code>{html.escape(path.name)}</code>" \
           "</figcaption></figure>"


#: column headers of the report's tables: the shared labels, bars shown in kN·m/rad
HTML_NAMES = {
    **{k: v.replace("N·m/rad", "kN·m/rad") for k, v in DESIGN_LABELS.items()},
    **METRIC_LABELS,
    "yaw_peak_ratio": "yaw peak ratio [-]",
    "source": "source",
    "design": "design",
}


def _added_labels(df) -> dict:
    """Labels of the registered metrics among ``df``'s columns that HTML_NAMES lacks."""
    from rollmatch.core.registry import metric, metric_keys

    return {k: metric(k).label for k in metric_keys() if k in df and k not in HTML_NAMES}


def _with_f4_band(t3):
    """Table 3 with an estimated f4 that is not resolved shown with its band (``0.6244
    (not resolved: 0.48–0.76 Hz)``), the resolvability columns dropped (the text says it)."""
    cols = ("yaw_resonance_resolved", "yaw_resonance_low_hz", "yaw_resonance_high_hz")
    if "yaw_resonance_resolved" not in t3:
        return t3
    d = t3.copy()
    f4 = d["yaw_resonance_hz"].astype(object)
    for i in d.index:
        v, ok = d.at[i, "yaw_resonance_hz"], d.at[i, "yaw_resonance_resolved"]
        if np.isfinite(v):
            f4[i] = f"{v:.4g}"
        if np.isfinite(v) and (ok is False or ok == 0.0):  # NaN: no estimate (exact models)
            f4[i] += (f" (not resolved: {d.at[i, 'yaw_resonance_low_hz']:.3g}–"
                      f"{d.at[i, 'yaw_resonance_high_hz']:.3g} Hz)")
    d["yaw_resonance_hz"] = f4
    return d.drop(columns=[c for c in cols if c in d])


def _table_html(df, floatfmt="{:.4g}", percent=False) -> str:
    """A table with a unit in every numeric header; bars shown in kN·m/rad."""
    d = df.copy()
    if not percent:
        for k in ("front_bar_nm_per_rad", "rear_bar_nm_per_rad"):
            if k in d:
                d[k] = d[k] / 1e3
        names = {**HTML_NAMES, **_added_labels(d)}
    else:
        names = {k: (v.split(" [")[0] + " [%]" if "[" in v else v)
                 for k, v in {**HTML_NAMES, **_added_labels(d)}.items()}
    body = d.rename(columns=names).to_html(
        index=False, float_format=lambda v: floatfmt.format(v), border=0, classes="tbl",
        na_rep="—",
    )
    return f'<div class="scroll">{body}</div>'


CSS = """body{font-family:system-ui,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;
color:#222}h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em}
.tbl{border-collapse:collapse;font-size:.85em;margin:.5em 0}.tbl td,.tbl th{padding:.2em .5em;
border-bottom:1px solid #eee;text-align:right}.scroll{overflow-x:auto}
figure{display:inline-block;margin:.5em;width:47%;vertical-align:top}figure.wide{width:98%}
figcaption{font-size:.8em;color:#444}img{max-width:100%}code{background:#f4f4f4;padding:0 .2em}
.warn,.flag{color:#a40000}.flag{font-weight:bold}.meta{color:#555;font-size:.9em}
.tbl th{background:#f6f6f6}"""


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
    keys = design_keys(result.optimization.settings)
    base_x = _baseline_design(result.vehicle, result.optimization.settings)
    return {
        "method": sel["method"],
        "weights": sel["weights"],
        "reference": sel.get("reference"),
        "model": result.optimization.settings["model"],
        "design": {k: float(comp[k]) for k in keys},
        "metrics": comp_m,
        "baseline_design": dict(zip(keys, base_x.tolist(), strict=True)),
        "baseline_metrics": {k: base_m[k] for k in METRIC_KEYS},
        "percent_change": {
            **{k: float(percent_change(comp[k], base_x[i])) for i, k in enumerate(keys)},
            **{
                k: float(percent_change(comp_m[k], base_m[k])) if base_m[k] else None
                for k in METRIC_KEYS
            },
        },
        "pareto_index": int(sel["index"]),
        "at_bounds": sel.get("at_bounds", {}),
        "front_at_bounds": sel.get("front_at_bounds", {}),
        "front_size": sel.get("front_size", len(front)),
        "active_constraints": sel.get("active_constraints", {}),
        "alternatives": {
            m: {k: float(front.iloc[i][k]) for k in keys}
            for m, i in sel["alternatives"].items()
        },
        "sensitivity": {
            kind: {name: {**{k: float(front.iloc[i][k]) for k in keys},
                          **{k: float(front.iloc[i][k]) for k in METRIC_KEYS}}
                   for name, i in picks.items()}
            for kind, picks in sel.get("sensitivity", {}).items()
        },
        "paper_designs": sel.get("paper_designs", {}),
        **_case_summary(result, comp),
    }


def _case_summary(result, comp) -> dict:
    """``cases``: per load case, its conditions and the baseline's and the compromise's
    metrics (a study with [[cases]]; the plain metrics above are their aggregate)."""
    s = result.optimization.settings
    if not s.get("cases"):
        return {}
    base = result.baseline_metrics
    out = {}
    for c in s["cases"]:
        name = c["name"]
        out[name] = {
            "conditions": {"speed_kmh": c["speed_kmh"] or s["speed_kmh"],
                           "amplitude_deg": c["amplitude_deg"] or s["amplitude_deg"],
                           "payload_kg": float(sum(m["mass"] for m in c["payload"])),
                           "tire_pressure_kpa": c["tire_pressure_kpa"], "weight": c["weight"]},
            "baseline": {k: float(np.asarray(base.extra[f"{k}@{name}"]).reshape(-1)[0])
                         for k in METRIC_KEYS},
            "compromise": {k: float(comp[f"{k}@{name}"]) for k in METRIC_KEYS},
        }
        limited = _case_constraints(result, c, [comp[k] for k in design_keys(s)])
        if limited:
            out[name]["constraints"] = limited
        verified = result.case_metrics.get(name, {})
        if verified:  # rollmatch run: the designs re-simulated in the case (nonlinear sweep)
            m = verified["nonlinear"].as_array()
            out[name]["verified"] = {"model": "nonlinear", **{
                which: {k: float(m[i, j]) for j, k in enumerate(METRIC_KEYS)}
                for i, which in enumerate(("baseline", "compromise"))}}
    return {"aggregate": s["aggregate"], "cases": out}


def _case_constraints(result, case: dict, design) -> dict:
    """``{quantity: {"baseline", "compromise", "limit"}}``: the quantities the study's fixed
    constraints limit, of the baseline and the compromise in the load case ``case`` (its
    settings' dict): every constraint holds in every case, so each case's own values."""
    from rollmatch.inputs.cases import Case, Mass, apply_case
    from rollmatch.studies.characteristics import vehicle_characteristics
    from rollmatch.studies.optimization import CONSTRAINED_QUANTITY

    s = result.optimization.settings
    given = s.get("constraint_values", {})
    keys = [k for k in CONSTRAINED_QUANTITY if given.get(k) is not None]
    if not keys:
        return {}
    one = Case(**{**case, "payload": tuple(Mass(**m) for m in case["payload"])})
    out = {}
    for which, x in (("baseline", None), ("compromise", design)):
        v, rows = (result.vehicle, None) if x is None else _design_vehicle(result.vehicle, s,
                                                                             x)
        speed = one.speed_kmh or s["speed_kmh"]
        ch = vehicle_characteristics(apply_case(v, one), None if rows is None else rows[None],
                                     speed_kmh=speed, quasi_linear=False).to_dict(0)
        for k in keys:
            q = CONSTRAINED_QUANTITY[k]
            out.setdefault(q, {"limit": given[k]})[which] = float(ch[q])
    return out


def case_frame(result):
    """``cases.csv``: the compared designs' metrics in every load case, one row per (case,
    model, design), long format (``rollmatch run`` with [[cases]])."""
    import pandas as pd

    rows = []
    for case, by_model in result.case_metrics.items():
        for model, m in by_model.items():
            A = m.as_array()
            for i, name in enumerate(result.design_names):
                rows.append({"case": case, "model": model, "design": name,
                             **dict(zip(METRIC_KEYS, A[i], strict=True))})
    return pd.DataFrame(rows)


def _aggregate_words(how) -> str:
    """A study's ``aggregate`` in words: "worst", or "roll gain: mean; f1 yaw-rate gain: in
    laden; the others: worst"."""
    if isinstance(how, str):
        return how
    rules = [f"{METRIC_LABELS.get(k, k).split(' [')[0]}: "
             f"{r if r in ('worst', 'mean', 'weighted') else 'in ' + r}"
             for k, r in how.items() if k != "default"]
    return "; ".join(rules + [f"the others: {how.get('default', 'worst')}"])


def _cases_html(selected) -> str:
    """The load cases and the compromise's metrics in each (empty without cases)."""
    cases = selected.get("cases")
    if not cases:
        return ""
    head = ("<tr><th>case</th><th>speed [km/h]</th><th>amplitude [deg]</th>"
            "<th>payload [kg]</th><th>tyre pressure [kPa]</th><th>design</th>"
            + "".join(f"<th>{html.escape(METRIC_LABELS[k])}</th>" for k in METRIC_KEYS)
            + "</tr>")
    rows = [head]
    limited = list(next(iter(cases.values())).get("constraints", {}))
    if limited:
        from rollmatch.studies.characteristics import CHARACTERISTICS

        head = head.removesuffix("</tr>") + "".join(
            f"<th>{html.escape(CHARACTERISTICS[q][0])} [{html.escape(CHARACTERISTICS[q][1])}]"
            "</th>" for q in limited) + "</tr>"
        rows = [head]
    verified = False
    for name, c in cases.items():
        cond = c["conditions"]
        p = cond["tire_pressure_kpa"]
        lines = [(which, c[which]) for which in ("baseline", "compromise")]
        if "verified" in c:
            verified = True
            lines += [(f"{which} (nonlinear)", c["verified"][which])
                      for which in ("baseline", "compromise")]
        for which, vals in lines:
            lim = c.get("constraints", {})
            rows.append(
                f"<tr><td style='text-align:left'>{html.escape(name)}</td>"
                f"<td>{cond['speed_kmh']:g}</td><td>{cond['amplitude_deg']:g}</td>"
                f"<td>{cond['payload_kg']:g}</td><td>{'file' if p is None else f'{p:g}'}</td>"
                f"<td>{which}</td>"
                + "".join(f"<td>{vals[k]:.4g}</td>" for k in METRIC_KEYS)
                + "".join(f"<td>{lim[q][which]:.3g}</td>" if which in lim.get(q, {}) else
                          "<td></td>" for q in limited) + "</tr>")
    more = (" The constrained quantities are each case's own (each limit holds in every "
            "case)." if limited else "")
    more += (" The <i>(nonlinear)</i> rows re-simulate the baseline and the compromise in each "
            "case with the nonlinear model's swept sine (<code>cases.csv</code>); the tables "
            "and figures below are the first case's." if verified else "")
    return (f"<h2>Load cases</h2><p>Each design evaluated in every case; the objectives are "
            f"their <b>{html.escape(_aggregate_words(selected['aggregate']))}</b> over the "
            "cases, every "
            f"constraint holds in each.{more}</p><div class='scroll'><table class='tbl'>"
            + "".join(rows) + "</table></div>")


def _baseline_outputs(result, outdir):
    """frf.csv / frf.png of the baseline (linear and quasi-linear) and baseline.json."""
    from rollmatch.output.plots import close, frf_figure

    curves = {m: h.to_frame() for m, h in result.baseline_frf.items()}
    write_csv(outdir / "frf.csv", curves["quasi-linear"])
    fig = frf_figure(curves, result.optimization.settings["frequency_hz"],
                     f"{result.vehicle.name}: baseline FRF per SW degree")
    save_figure(fig, outdir / "frf.png")
    close(fig)
    write_json(outdir / "baseline.json", result.baseline)


#: what each constraint is, in words and units
CONSTRAINT_TEXT = {
    "ride_frequency_front_hz": ("front ride frequency", "Hz"),
    "ride_frequency_rear_hz": ("rear ride frequency", "Hz"),
    "ride_frequency_ratio": ("rear/front ride-frequency ratio", "-"),
    "front_roll_share": ("front share of the roll stiffness", "-"),
    "roll_gradient_max_deg_per_g": ("roll gradient at most", "deg/g"),
    "understeer_gradient_min_deg_per_g": ("understeer gradient (small amplitude) at least",
                                          "deg/g"),
}


def _constraint_words(name, values) -> str:
    """``ride_frequency_front_hz_low`` → "front ride frequency ≥ 0.9 Hz" (or the band); a
    registered metric's ``<key>_min`` → "<its label> ≥ <min>"."""
    for suffix, op, j in (("_min", "≥", 0), ("_max", "≤", 1)):
        key = name[: -len(suffix)]
        if name.endswith(suffix) and isinstance(values.get(key), list | tuple):
            from rollmatch.core.registry import metric

            spec = metric(key)
            unit = "" if spec.unit in ("-", "") else f" {spec.unit}"
            return f"{spec.label.split(' [')[0]} {op} {values[key][j]:g}{unit}"
    if name.endswith("_stress") and name.split(".")[0] in ("front", "rear"):
        ax, part = name[: -len("_stress")].split(".")
        return f"{ax} {part.replace('_', ' ')} shear stress ≤ its allowed stress"
    side = "low" if name.endswith("_low") else "high" if name.endswith("_high") else ""
    base = name[: -len(side) - 1] if side else name
    text, unit = CONSTRAINT_TEXT.get(base, (base.replace("_", " "), ""))
    v = values.get(base)
    unit = "" if unit in ("-", "") else f" {unit}"
    if isinstance(v, list | tuple):
        if side == "low":
            return f"{text} ≥ {v[0]:g}{unit}"
        if side == "high":
            return f"{text} ≤ {v[1]:g}{unit}"
        return f"{text} {v[0]:g}–{v[1]:g}{unit}"
    return f"{text} {v:g}{unit}" if v is not None else text


def same_precision(*values, digits=4) -> list[str]:
    """Numbers side by side with the same decimals: ``digits`` significant digits of the
    largest (1.2 and 1.17 -> "1.200", "1.170"); strings as they are, NaN as "—"."""
    nums = [abs(float(v)) for v in values if not isinstance(v, str) and np.isfinite(v)]
    big = max(nums, default=0.0)
    dec = max(0, digits - 1 - int(np.floor(np.log10(big)))) if big > 0 else digits - 1
    out = []
    for v in values:
        if isinstance(v, str):
            out.append(v)
        elif not np.isfinite(v):
            out.append("—")
        else:
            out.append(f"{float(v):.{dec}f}")
    return out


#: the paper's two bars, shown in kN·m/rad
BAR_KEYS = ("front_bar_nm_per_rad", "rear_bar_nm_per_rad")


#: a share of the front within 1 % of a bound from which the report names it [-]
PRESSED_SHARE = 0.1


def front_pressing(selected) -> list[str]:
    """"57 of 100 front designs at the front bar's upper bound", for each bound that at least
    :data:`PRESSED_SHARE` of the front presses against.

    Parameters
    ----------
    selected : dict
        ``selected.json``'s contents (:func:`selected_summary`).
    """
    n = selected.get("front_size") or 0
    out = []
    for k, counts in selected.get("front_at_bounds", {}).items():
        for side in ("lower", "upper"):
            c = counts.get(side, 0)
            if n and c >= PRESSED_SHARE * n:
                out.append(f"{c} of {n} front designs at the {_variable_name(k)}'s {side} "
                           "bound")
    return out


def _baseline_design(vehicle, settings) -> np.ndarray:
    """The vehicle file's values of the design variables (the paper's four, or the study's
    ``variables``: a catalogue's is the index of the file's part, NaN if not listed)."""
    if "variables_spec" not in settings:
        return vehicle.design()
    from rollmatch.inputs.design_space import DesignSpace

    return DesignSpace.from_spec(settings["variables_spec"]).baseline


def _design_vehicle(vehicle, settings, design):
    """(vehicle, designs) for :func:`vehicle_characteristics` of one design."""
    if "variables_spec" not in settings:
        return vehicle, np.asarray(design, float)
    from rollmatch.inputs.design_space import DesignSpace

    space = DesignSpace.from_spec(settings["variables_spec"])
    return space.apply(vehicle, np.asarray(design, float)), None


def _variable_name(key) -> str:
    """A design variable for a sentence: "front spring", or a path's key."""
    if key in DESIGN_KEYS:
        return key.split("_n")[0].replace("_", " ")
    return key


def _design_value(key, v) -> str:
    if v is None or not np.isfinite(v):
        return "—"
    if key in DESIGN_KEYS and key.endswith("_nm_per_rad"):
        return f"{v / 1e3:.1f} kN·m/rad"
    if key in DESIGN_KEYS:
        return f"{v:.1f} N/mm"
    from rollmatch.inputs.design_space import unit_of

    text = f"{v:.0f}" if abs(v) >= 1e4 else f"{v:.4g}"
    return f"{text} {unit_of(key)}"


#: the vehicle facts the report shows (keys of ``vehicle_characteristics``)
FACTS = ("ride_frequency_front_hz", "ride_frequency_rear_hz", "ride_frequency_ratio",
         "front_roll_share", "roll_gradient_deg_per_g", "understeer_gradient_deg_per_g",
         "understeer_gradient_linear_deg_per_g")


def _vehicle_facts(vehicle, design=None, settings=None) -> dict:
    """Vehicle-level numbers of the baseline, or of ``design`` on it, each label saying which
    model it comes from (:func:`rollmatch.studies.characteristics.vehicle_characteristics`,
    at the study's speed, frequency and amplitude)."""
    from rollmatch.studies.characteristics import CHARACTERISTICS, vehicle_characteristics

    s = settings or {}
    opts = {k: s[k] for k in ("speed_kmh", "frequency_hz", "amplitude_deg") if k in s}
    x = None if design is None else np.asarray(design, float)[None]
    c = vehicle_characteristics(vehicle, x, **opts).to_dict(0)
    out = {}
    for key in FACTS:
        text, unit, model = CHARACTERISTICS[key]
        if key == "front_roll_share":
            out[f"roll stiffness front / rear [kN·m/rad] — {model}"] = (
                c["roll_stiffness_front_nm_per_rad"] / 1e3,
                c["roll_stiffness_rear_nm_per_rad"] / 1e3)
        out[f"{text} [{unit}] — {model}"] = c[key]
    if vehicle.hardpoints:  # the kinematics the hardpoints give (front / rear)
        from rollmatch.core.registry import metric
        from rollmatch.metrics.kinematic import kinematic_metrics

        v = vehicle if design is None else vehicle.with_designs(design)
        kin = kinematic_metrics(v).values
        for key in ("roll_center_height_mm", "roll_center_migration_mm_per_mm",
                    "camber_gain_deg_per_m", "toe_gain_deg_per_m"):
            label = metric(f"front_{key}").label.removeprefix("front ")
            out[f"{label.replace(' [', ' front / rear [')} — kinematics at design height"] = (
                float(kin[f"front_{key}"]), float(kin[f"rear_{key}"]))
    return out


def _fact(x, key="") -> str:
    if isinstance(x, tuple):  # front / rear: stiffnesses to 0.1, kinematics to 3 digits
        return " / ".join(f"{y:.3g}" if "kinematics" in key else f"{y:.1f}" for y in x)
    return f"{x:.3g}"


def _facts_rows(before, after=None) -> str:
    rows = []
    f = _fact
    for k, v in before.items():
        cells = f"<td style='text-align:left'>{html.escape(k)}</td><td>{f(v, k)}</td>"
        if after is not None:
            cells += f"<td>{f(after[k], k)}</td>"
        rows.append(f"<tr>{cells}</tr>")
    head = "<tr><th>quantity</th><th>baseline</th>" + ("<th>compromise</th>" if after else "")
    return f"<table class='tbl'>{head}</tr>{''.join(rows)}</table>"


def _metrics_table(selected) -> str:
    rows = ["<tr><th>metric</th><th>baseline</th><th>compromise</th><th>change [%]</th></tr>"]
    for k in METRIC_KEYS:
        b, c = selected["baseline_metrics"][k], selected["metrics"][k]
        ch = selected["percent_change"][k]
        rows.append(f"<tr><td style='text-align:left'>{html.escape(METRIC_LABELS[k])}</td>"
                    f"<td>{_sig(b)}</td><td>{_sig(c)}</td>"
                    f"<td>{'—' if ch is None else f'{ch:+.1f}'}</td></tr>")
    return f"<table class='tbl'>{''.join(rows)}</table>"


def _design_table(selected) -> str:
    rows = ["<tr><th>variable</th><th>baseline</th><th>compromise</th><th>change [%]</th>"
            "<th>on a bound of the search?</th></tr>"]
    for k in selected["design"]:
        flag = selected["at_bounds"].get(k)
        rows.append(f"<tr><td style='text-align:left'>{html.escape(_variable_name(k))}"
                    f"</td><td>{_design_value(k, selected['baseline_design'][k])}</td>"
                    f"<td>{_design_value(k, selected['design'][k])}</td>"
                    f"<td>{selected['percent_change'][k]:+.1f}</td>"
                    + (f"<td class='flag'>at its {flag} bound</td>" if flag else "<td>no</td>")
                    + "</tr>")
    return f"<table class='tbl'>{''.join(rows)}</table>"


def _sensitivity_table(selected) -> str:
    sens = selected.get("sensitivity", {})
    if not sens:
        return ""
    keys = list(selected["design"])
    head = ("<tr><th>pick</th>" + "".join(f"<th>{html.escape(HTML_NAMES.get(k, k))}</th>"
                                          for k in keys + list(METRIC_KEYS))
            + "</tr>")
    rows = [head]
    for kind, label in (("methods", "method {}"), ("weights", "{} weight ×2")):
        for name, d in sens.get(kind, {}).items():
            if kind == "weights":
                from rollmatch.core.registry import metric

                name = metric(name).label.split(" [")[0]
            cells = "".join(f"<td>{(d[k] / 1e3 if k in BAR_KEYS else d[k]):.4g}</td>"
                            for k in keys + list(METRIC_KEYS))
            rows.append(f"<tr><td style='text-align:left'>{html.escape(label.format(name))}</td>"
                        f"{cells}</tr>")
    return f"<div class='scroll'><table class='tbl'>{''.join(rows)}</table></div>"


def _paper_designs_html(selected) -> str:
    pdz = selected.get("paper_designs", {})
    if not pdz:
        return ""
    rows = ["<tr><th>paper design</th><th>feasible here</th><th>front designs dominating it</th>"
            + "".join(f"<th>{html.escape(HTML_NAMES[k])}</th>" for k in METRIC_KEYS) + "</tr>"]
    for name, d in pdz.items():
        rows.append(f"<tr><td style='text-align:left'>{html.escape(name)}</td>"
                    f"<td>{'yes' if d['feasible'] else 'no'}</td><td>{d['dominated_by']}</td>"
                    + "".join(f"<td>{_sig(d['metrics'][k])}</td>" for k in METRIC_KEYS)
                    + "</tr>")
    return f"<div class='scroll'><table class='tbl'>{''.join(rows)}</table></div>"


def _html_report(result, selected, sections, figs, title):
    from datetime import datetime

    vehicle, res = result.vehicle, result.optimization
    s = res.settings
    c = res.settings.get("constraint_values", {})
    cons = [n for n in s["constraints"] if n != "stable"]
    given = sorted({n.rsplit("_low", 1)[0].rsplit("_high", 1)[0] for n in cons})
    cons_txt = ("none but stability (the paper's formulation)" if not given else
                "; ".join(_constraint_words(n, c) for n in given) + "; and stability")
    base = _vehicle_facts(vehicle, settings=s)
    keys = design_keys(s)
    comp_vehicle, comp_x = _design_vehicle(vehicle, s, [selected["design"][k] for k in keys])
    comp = _vehicle_facts(comp_vehicle, comp_x, settings=s)
    prov = provenance()
    weak = ""
    pressed = front_pressing(selected)
    if selected["at_bounds"] or selected["active_constraints"] or pressed:
        weak = ("<p class='warn'><b>Weak points.</b> "
                + (html.escape("; ".join(pressed)) + ": the front presses against the "
                   "bounds, which then shape the answer more than the car does. "
                   if pressed else "")
                + (f"{len(selected['at_bounds'])} of {len(keys)} variables within 1 % of a "
                   "bound ("
                   + ", ".join(f"{_variable_name(k)} at its {b} bound"
                               for k, b in selected["at_bounds"].items())
                   + "): the optimum may lie outside the bounds. "
                   if selected["at_bounds"] else "")
                + ("Active constraints (within 1 % of the limit): " + ", ".join(
                    html.escape(_constraint_words(n, c)) for n in selected["active_constraints"])
                   + "." if selected["active_constraints"] else "")
                + "</p>")
    parts = [
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>",
        f"<style>{CSS}</style></head><body><h1>{html.escape(title)}</h1>",
        f"<p class='meta'>rollmatch {prov['versions'].get('rollmatch')}, "
        f"{datetime.now(UTC):%Y-%m-%d %H:%M} UTC. Study <b>{html.escape(result.study)}</b>; "
        f"vehicle <code>{html.escape(vehicle.name)}</code> ({html.escape(vehicle.source)}). "
        "Sources of the modelling decisions: <code>docs/paper-notes.md</code>, "
        "<code>docs/calibration.md</code>, <code>docs/optimization.md</code>.</p>",
        *(f"<p class='warn'><b>Warning:</b> {html.escape(w)}</p>" for w in vehicle.warnings),
        *(f"<p class='warn'><b>{'Accepted in the file' if f['accepted'] else 'Warning'}:"
          f"</b> {html.escape(plausibility_line(f))}</p>" for f in plausibility(vehicle)),
        "<h2>The baseline vehicle</h2>",
        f"<p>Mass {vehicle.mass:.0f} kg (sprung {vehicle.sprung_mass:.0f} kg), wheelbase "
        f"{vehicle.wheelbase * 1e3:.0f} mm, CG {vehicle.cg_to_front_axle * 1e3:.0f} mm behind "
        f"the front axle and {vehicle.cg_height * 1e3:.0f} mm high, tracks "
        f"{vehicle.front.track * 1e3:.0f} / {vehicle.rear.track * 1e3:.0f} mm, yaw inertia "
        f"{vehicle.yaw_inertia:.0f} kg·m², steering ratio {vehicle.steering_ratio:.1f}. "
        f"{html.escape('T' + tire_line(vehicle)[1:])}.</p>",
        *(f"<p class='{'warn' if q['over'] else 'meta'}'>Part: {html.escape(part_line(q))}"
          ".</p>" for q in part_summary(vehicle)),
        _facts_rows(base),
        "<h2>What was optimised</h2>",
        "<p>Design variables and their bounds: "
        + ", ".join(f"{html.escape(_variable_name(k))} {_design_value(k, lo)} – "
                    f"{_design_value(k, hi)}"
                    for k, lo, hi in zip(keys, s["lower_bounds"], s["upper_bounds"],
                                         strict=True))
        + ". Objectives (paper eq. 61): minimise f1 yaw-rate gain, f2 roll gain, f3 sideslip "
        "gain, f5 a_y delay, f6 a_y-after-r delay; maximise f4 yaw-rate resonance; "
        f"at {s['frequency_hz']} Hz" + (f", averaged over {s['band_hz']} Hz" if s["band_hz"] else "")
        + f", {s['speed_kmh']:g} km/h, steering-wheel amplitude {s['amplitude_deg']:g}°, "
        f"objective model <b>{s['model']}</b>. Constraints: {html.escape(cons_txt)}.</p>",
        f"<p>pymoo {s['algorithm'].upper()}, population {s['pop']}, {s['gen']} generations, "
        f"seed {s['seed']}: {res.n_evaluations} evaluations in {res.seconds:.1f} s; "
        f"{len(res.designs)} feasible non-dominated designs (<code>pareto.csv</code>). Designs "
        "without a yaw-rate peak count as f4 = 0 Hz; unstable designs are infeasible.</p>",
        "<h2>The compromise</h2>",
        f"<p>Chosen by <b>{selected['method']}</b> on the front normalised by its ideal and "
        "nadir points (minmax: the design whose worst normalised objective is best; topsis: "
        "closeness to the ideal relative to the anti-ideal; knee: farthest from the plane "
        "through the extreme points).</p>",
        _design_table(selected), weak,
        *(f"<p class='{'warn' if q['over'] else 'meta'}'>Compromise part: "
          f"{html.escape(part_line(q))}.</p>"
          for q in (part_summary(comp_vehicle) if comp_x is None else ())),
        _cases_html(selected),
        "<h3>Its six metrics (objective model)</h3>", _metrics_table(selected),
        "<h3>What it does to the vehicle</h3>", _facts_rows(base, comp),
        "<h3>How the pick moves with the method and the weights</h3>",
        "<p>Each row is the front design that a method picks (equal weights), or that the "
        f"{selected['method']} rule picks with one objective's weight doubled.</p>",
        _sensitivity_table(selected),
        "<h3>The paper's designs against this front</h3>",
        "<p>The paper's Solution 1 and its ±20 % designs, evaluated in rollmatch's objective "
        "model: whether they satisfy this study's constraints and how many designs of the front "
        "dominate them (better or equal in all six objectives, better in one). The 3-DOF model "
        "is calibrated to the paper's baseline only; its sensitivities to the four stiffnesses "
        "are not those of the paper's ADAMS car (multilink kinematics and compliance, another "
        "tyre): on the ±20 % designs it moves f1 and f6 the other way "
        "(<code>docs/calibration.md</code>), so a design the paper found good need not be good "
        "here, and the reverse.</p>",
        _paper_designs_html(selected),
        sections,
        "<h2>Figures</h2>",
        *(_img(p) for p in figs),
        "</body></html>",
    ]
    return "\n".join(parts)


def standard_tests_markdown(results: dict, names=("baseline",)) -> str:
    """The values of standard tests as a Markdown table (``docs/standard-tests.md``).

    Parameters
    ----------
    results : dict
        ``{procedure: TestResult}``, e.g. of :func:`rollmatch.studies.study.standard_tests`.
    names : sequence of str
        Names of the designs of the results, one column each [-].
    """
    from rollmatch.core.registry import metric, procedure

    lines = ["| test | key | " + " | ".join(names) + " | unit |",
             "|---|---|" + "---|" * len(names) + "---|"]
    for name, res in results.items():
        title = f"{procedure(name).title} ({res.model})"
        for key, v in res.values.items():
            v = np.atleast_1d(np.asarray(v, dtype=float))
            cells = " | ".join("—" if not np.isfinite(x) else f"{x:.4g}" for x in v)
            lines.append(f"| {title} | `{key}` | {cells} | {metric(key).unit} |")
        for key, v in res.labels.items():
            cells = " | ".join(str(x) for x in np.atleast_1d(v))
            lines.append(f"| {title} | `{key}` | {cells} | |")
    return "\n".join(lines) + "\n"


#: the standard tests' figures in the report, by procedure
TEST_FIGURES = {"step": "standard_step.png", "circular": "standard_handling_diagram.png",
                "dwell": "standard_dwell.png"}


def _standard_tests_outputs(result, outdir):
    """``standard_tests.csv``, the figures of the three tests (baseline and compromise) and
    the report's section."""
    import pandas as pd

    from rollmatch.core.registry import metric, procedure
    from rollmatch.output import plots

    names = ("baseline", "compromise")
    rows, figs, html_rows = [], [], []
    verdict = ""
    for name, res in result.standard_tests.items():
        spec = procedure(name)
        for key, v in res.values.items():
            v = np.atleast_1d(np.asarray(v, dtype=float))
            notes = res.notes.get(key)
            note = ["" if notes is None else str(np.atleast_1d(notes)[i]) for i in range(2)]
            for i, d in enumerate(names):
                rows.append({"procedure": name, "design": d, "metric": key, "value": v[i],
                             "unit": metric(key).unit, "note": note[i]})
            change = 100 * (v[1] / v[0] - 1) if v[0] != 0 and np.isfinite(v).all() else np.nan
            html_rows.append((f"{spec.title} ({res.model})", metric(key).label, *v[:2], change,
                              "; ".join(dict.fromkeys(n for n in note if n))))
        for key, v in res.labels.items():
            v = np.atleast_1d(v)
            for i, d in enumerate(names):
                rows.append({"procedure": name, "design": d, "metric": key, "value": v[i],
                             "unit": "", "note": ""})
            html_rows.append((f"{spec.title} ({res.model})", key.replace("_", " "), str(v[0]),
                              str(v[1]), np.nan,
                              ""))
        if name == "dwell" and "passed" in res.labels:
            p = np.atleast_1d(res.labels["passed"])
            verdict = ("<p><b>Sine with dwell:</b> the baseline "
                       f"{'passes' if p[0] else 'fails'} and the compromise "
                       f"{'passes' if p[1] else 'fails'} the regulation's limits (yaw-rate "
                       "ratios 35 % / 20 %, lateral displacement 1.83 m), without an ESC, at "
                       "constant speed (the test coasts: an approximation, docs/standard-tests"
                       ".md).</p>")
        if res.series:
            fig = (plots.handling_diagram(res, labels=list(names), title=spec.title)
                   if name == "circular" else plots.test_figure(res, labels=list(names),
                                                                 title=spec.title))
            save_figure(fig, outdir / TEST_FIGURES[name])
            plots.close(fig)
            figs.append(outdir / TEST_FIGURES[name])
    write_csv(outdir / "standard_tests.csv", pd.DataFrame(rows))

    body = "".join(
        f"<tr><td>{html.escape(t)}</td><td>{html.escape(label)}</td>"
        + "".join(f"<td>{html.escape(x)}</td>" for x in same_precision(a, b))
        + f"<td>{'—' if not np.isfinite(c) else f'{c:+.1f}'}</td>"
        + (f"<td class=\"flag\">{html.escape(n)}</td>" if n else "<td>—</td>") + "</tr>"
        for t, label, a, b, c, n in html_rows)
    table = ('<div class="scroll"><table class="tbl"><tr><th>source</th><th>quantity</th>'
             "<th>baseline</th><th>compromise</th><th>change [%]</th>"
             "<th>weak because</th></tr>"
             f"{body}</table></div>")
    section = ("<h2>Standard tests</h2>" + verdict + table
               + "<p>ISO 7401 step steer, ISO 4138 steady-state circular (constant radius), "
               "the sine with dwell of FMVSS 126 / UN R13-H, for the baseline and the "
               "compromise (<code>standard_tests.csv</code>; definitions in "
               "docs/standard-tests.md). The compromise was chosen on the objectives above; "
               "these values are a check, not an objective, unless the study file names "
               "them.</p>")
    return section, figs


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
    check_interrupt()  # safe points between the files: each written whole or not at all
    front = res.to_frame()
    figs = _pareto_figures(front, selected["baseline_metrics"], selected["metrics"], outdir)
    figs.append(_hv_figure(res.hypervolume, outdir))
    sections = ""
    if result.command == "run":
        _baseline_outputs(result, outdir)
        tables = result.tables
        write_csv(outdir / "tables.csv", tables)
        if result.case_metrics:
            write_csv(outdir / "cases.csv", case_frame(result))
        figs.insert(0, _frf_overlay_figure(result, outdir))
        t3 = tables[tables["table"] == 3].drop(columns="table").dropna(axis=1, how="all")
        t4 = tables[tables["table"] == 4].drop(columns="table").dropna(axis=1, how="all")
        t4 = t4.rename(columns=lambda c: c.removesuffix(CHANGE_SUFFIX))
        t3 = _with_f4_band(t3)
        paper = (t3["source"] == "paper").any()
        sections = (
            ("<h2>Comparison with the paper (Table 3: values)</h2>" if paper else
             "<h2>The compared designs (Table 3: values)</h2>") + _table_html(t3)
            + "<h2>Changes against the baseline (Table 4: percent)</h2>"
            + _table_html(t4.drop(columns=["yaw_peak_ratio"], errors="ignore"), "{:+.1f}",
                          percent=True)
            + "<p>Verified designs: the <i>nonlinear</i> rows re-simulate each design with the "
            "Magic Formula vehicle under the paper's swept-sine steer and read the metrics off the "
            "estimated FRFs, as the paper re-simulated in ADAMS; the <i>nonlinear-stepped</i> rows "
            "measure them by a steady sine at each frequency (ISO 7401), the reference. The yaw "
            "peak ratio (gain at f4 over the steady-state gain) says how flat the yaw-rate peak is: "
            "near 1, f4 is ill-conditioned and its changes are the weakest numbers of the table. "
            "The paper's Solution 1 springs are taken from its Table 4 (paper-notes item 3).</p>"
        )
        if result.standard_tests:
            extra, tfigs = _standard_tests_outputs(result, outdir)
            sections += extra
            figs += tfigs
    title = f"rollmatch — spring and anti-roll bar matching for {vehicle.name}"
    html = _html_report(result, selected, sections, figs, title)
    check_interrupt()
    write_atomic(outdir / "report.html", html)
    info = {
        "command": result.command,
        "study": result.study,
        "vehicle": {"name": vehicle.name, "source": vehicle.source,
                    "tire": tire_description(vehicle),
                    **({"parts": part_summary(vehicle)} if vehicle.parts else {})},
        "settings": res.settings,
        "method": result.selection["method"],
        "weights": result.selection["weights"],
        "seed": res.settings["seed"],
        "n_evaluations": res.n_evaluations,
        "hypervolume": res.hypervolume,
        "warnings": list(vehicle.warnings),
        "plausibility": plausibility(vehicle),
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
    from rollmatch.studies.calibration import CHECK_UNITS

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
