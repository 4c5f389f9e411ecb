"""The decision page on Dash (Plotly): widgets wired to :mod:`rollmatch.app.core`.

Dash because the parallel-coordinates plot with brushing on every axis, the linked scatter and
the FRF subplots are Plotly figures that Dash serves and updates natively (brush events arrive
as ``restyleData``), its callbacks are plain Python functions that can be unit-tested, and its
state lives in each browser tab (``dcc.Store``), so two tabs never share a design.

Nothing is computed here: the callbacks call :mod:`rollmatch.app.core` and format the result.
"""

from __future__ import annotations

import functools
import threading
import uuid

import numpy as np

from rollmatch.app import core
from rollmatch.core.errors import InputError
from rollmatch.core.io import json_ready
from rollmatch.core.results import DESIGN_KEYS, DESIGN_LABELS, METRIC_KEYS, METRIC_LABELS
from rollmatch.output.report import PAIRS

__all__ = ["create_app", "frf_figure", "parcoords_figure", "scatter_figure", "fmt", "verified"]

OUTPUT_LABELS = {
    "yaw_rate": ("yaw rate r", "[(deg/s)/deg]"),
    "roll": ("roll φ", "[deg/deg]"),
    "sideslip": ("sideslip β", "[deg/deg]"),
    "lateral_acceleration": ("lateral acc. a_y", "[(m/s²)/deg]"),
}
#: where the marked designs' labels go, in turn (neighbours' labels do not overlap)
LABEL_POSITIONS = ("top center", "bottom center", "middle right", "middle left", "top right",
                   "bottom left")
COLORS = {"design": "#d62728", "baseline": "#1f77b4", "compromise": "#2ca02c",
          "paper": "#9467bd", "front": "#7f7f7f"}


def fmt(x, digits=4) -> str:
    """A number for the page: ``digits`` significant digits, thousands as plain integers,
    ``—`` for a missing value.

    Parameters
    ----------
    x : float or None
        The value.
    digits : int
        Significant digits [-].
    """
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "—"
    x = float(x)
    if abs(x) >= 10 ** digits:
        return f"{x:,.0f}".replace(",", " ")
    return f"{x:.{digits}g}"


def verified(metrics: dict, key: str) -> str:
    """A verified metric for the page, an unresolved f4 with its band (``0.6244 (not
    resolved: 0.484–0.755 Hz)``).

    Parameters
    ----------
    metrics : dict
        ``{key: value}`` of one verification, with the swept sine's ``yaw_resonance_*``.
    key : str
        The metric key.
    """
    text = fmt(metrics.get(key))
    if key == "yaw_resonance_hz" and metrics.get("yaw_resonance_resolved") is False \
            and text != "—":
        text += (f" (not resolved: {fmt(metrics.get('yaw_resonance_low_hz'), 3)}–"
                 f"{fmt(metrics.get('yaw_resonance_high_hz'), 3)} Hz)")
    return text


# -- figures ----------------------------------------------------------------------------------
def parcoords_figure(data: core.AppData):
    """Parallel coordinates over the four stiffnesses and the six metrics (front in grey,
    baseline blue, compromise green, the paper's designs purple)."""
    import pandas as pd
    import plotly.graph_objects as go

    cols = list(DESIGN_KEYS) + list(METRIC_KEYS)
    frame = pd.concat([data.pareto[cols].assign(group=0.0),
                       data.marked_metrics[cols].assign(
                           group=[1.0 if n == "baseline" else 2.0 if n == "compromise" else 3.0
                                  for n in data.marked_metrics["name"]])],
                      ignore_index=True)
    labels = {**DESIGN_LABELS, **METRIC_LABELS}
    dims = [{"label": labels[c], "values": frame[c].to_numpy(float)} for c in cols]
    scale = [[0.0, COLORS["front"]], [0.25, COLORS["front"]], [0.25, COLORS["baseline"]],
             [0.5, COLORS["baseline"]], [0.5, COLORS["compromise"]], [0.75, COLORS["compromise"]],
             [0.75, COLORS["paper"]], [1.0, COLORS["paper"]]]
    fig = go.Figure(go.Parcoords(
        line={"color": frame["group"], "colorscale": scale, "cmin": -0.5, "cmax": 3.5},
        dimensions=dims, labelangle=-20, labelside="top",
    ))
    fig.update_layout(margin={"l": 60, "r": 60, "t": 110, "b": 30}, height=430,
                      title={"text": "Pareto front: drag along an axis to brush (grey front, "
                             "blue baseline, green compromise, purple the paper's designs)",
                             "font": {"size": 13}, "y": 0.98})
    return fig


def scatter_figure(data: core.AppData, shown, x, y, design=None) -> dict:
    """Two metrics of the front (brushed designs dark), the marked designs and the picked one.

    Parameters
    ----------
    data : AppData
        The study.
    shown : pandas.DataFrame
        The brushed designs.
    x, y : str
        Metric keys of the axes.
    design : dict, optional
        ``{metric: value}`` of the picked design.

    Returns
    -------
    dict
        A Plotly figure (``data``, ``layout``).
    """
    tr = [
        {"type": "scatter", "x": data.pareto[x].to_numpy(), "y": data.pareto[y].to_numpy(),
         "mode": "markers", "name": "front", "marker": {"color": "#cccccc", "size": 6},
         "hoverinfo": "skip"},
        {"type": "scatter", "x": shown[x].to_numpy(), "y": shown[y].to_numpy(), "mode": "markers",
         "name": "brushed", "marker": {"color": COLORS["front"], "size": 7},
         "customdata": shown.index.to_numpy(), "hovertemplate": "front design %{customdata}"},
    ]
    mm = data.marked_metrics
    for k, (_, row) in enumerate(mm.iterrows()):
        c = COLORS.get(row["name"], COLORS["paper"])
        tr.append({"type": "scatter", "x": [row[x]], "y": [row[y]], "mode": "markers+text",
                   "name": row["name"], "text": [row["name"]],
                   "textposition": LABEL_POSITIONS[k % len(LABEL_POSITIONS)],
                   "marker": {"color": c, "size": 11, "symbol": "diamond"}})
    if design is not None and design.get(x) is not None and design.get(y) is not None:
        tr.append({"type": "scatter", "x": [design[x]], "y": [design[y]], "mode": "markers",
                   "name": "picked design",
                   "marker": {"color": COLORS["design"], "size": 14, "symbol": "x"}})
    layout = {"xaxis": {"title": {"text": METRIC_LABELS[x]}},
              "yaxis": {"title": {"text": METRIC_LABELS[y]}}, "height": 420,
              "margin": {"l": 60, "r": 10, "t": 30, "b": 50}, "showlegend": False}
    return {"data": tr, "layout": layout}


@functools.lru_cache(maxsize=1)
def _frf_layout() -> dict:
    """Axes of the 2×4 FRF grid (built once: Plotly's figure validation is slow)."""
    from plotly.subplots import make_subplots

    keys = list(OUTPUT_LABELS)
    fig = make_subplots(rows=2, cols=4, shared_xaxes=True, vertical_spacing=0.08,
                        horizontal_spacing=0.06,
                        subplot_titles=[OUTPUT_LABELS[k][0] for k in keys] + [""] * 4)
    for j, k in enumerate(keys):
        fig.update_yaxes(title_text="gain " + OUTPUT_LABELS[k][1], row=1, col=j + 1)
        fig.update_yaxes(title_text="delay [s]", row=2, col=j + 1)
        fig.update_xaxes(title_text="frequency [Hz]", row=2, col=j + 1)
    fig.update_layout(height=520, margin={"l": 60, "r": 10, "t": 40, "b": 50},
                      legend={"orientation": "h", "y": -0.15})
    return fig.to_plotly_json()["layout"]


def frf_figure(curves: dict, names, verify=None) -> dict:
    """Gain and delay of r, φ, β, a_y (the paper's Fig. 27–33), one line per named design.

    Parameters
    ----------
    curves : dict
        :func:`rollmatch.app.core.frf_curves` of the designs in ``names`` order.
    names : sequence of str
        Legend entries (``"design"``, ``"baseline"``, ``"compromise"``).
    verify : dict, optional
        :func:`rollmatch.app.core.verify_design` output for the design: the swept-sine estimate
        (dotted) and the stepped-sine points (markers) overlaid.

    Returns
    -------
    dict
        A Plotly figure (``data``, ``layout``).
    """
    traces = []
    f = curves["frequency_hz"]
    for j, k in enumerate(OUTPUT_LABELS):
        for row, what in ((1, "gain"), (2, "delay_s")):
            ax = (row - 1) * 4 + j + 1
            axes = {"xaxis": f"x{ax}", "yaxis": f"y{ax}"}
            first = j == 0 and row == 1
            for i, name in enumerate(names):
                traces.append({"type": "scatter", "x": f, "y": curves[k][what][i], "mode": "lines",
                               "name": name, "legendgroup": name, "showlegend": first,
                               "line": {"color": COLORS.get(name, COLORS["paper"]),
                                        "width": 2.5 if name == "design" else 1.5}, **axes})
            if verify is None:
                continue
            for key, label, mode in (("sweep_frf", "nonlinear swept sine", "lines"),
                                     ("stepped_frf", "nonlinear stepped sine", "markers")):
                v = verify[key]
                traces.append({"type": "scatter", "x": v["frequency_hz"],
                               "y": np.asarray(v[k][what], dtype=float)[0], "mode": mode,
                               "name": label, "legendgroup": label, "showlegend": first,
                               "line": {"color": "black", "dash": "dot", "width": 1},
                               "marker": {"color": "black", "size": 7, "symbol": "circle-open"},
                               **axes})
    return {"data": traces, "layout": _frf_layout()}


# -- layout -----------------------------------------------------------------------------------
def _metrics_rows(ev):
    from dash import html

    head = html.Tr([html.Th(h) for h in ("metric", "design", "baseline", "change [%]")])
    rows = [head]
    for k in METRIC_KEYS:
        ch = ev["change_pct"][k]
        rows.append(html.Tr([
            html.Td(METRIC_LABELS[k]),
            html.Td(fmt(ev["metrics"][k]), id=f"metric-{k}"),
            html.Td(fmt(ev["baseline"][k])),
            html.Td("—" if ch is None else f"{ch:+.1f}"),
        ]))
    for k, label in (("yaw_peak_ratio", "yaw peak ratio |r/δ|(f4)/|r/δ|(0) [-]"),
                     ("yaw_mode_hz", "yaw mode [Hz]"), ("yaw_mode_damping", "yaw mode damping [-]")):
        rows.append(html.Tr([html.Td(label), html.Td(fmt(ev["metrics"].get(k)), id=f"metric-{k}"),
                             html.Td(fmt(ev["baseline"].get(k))), html.Td("")]))
    rows.append(html.Tr([html.Td("status"), html.Td(ev["metrics"]["status"], id="metric-status"),
                         html.Td(ev["baseline"]["status"]), html.Td("")]))
    return rows


def _typical(lo, hi) -> str:
    """A typical range as text: ``0.9–2``, ``≥ 1``, ``≤ 6``."""
    if lo is not None and hi is not None:
        return f"{lo:g}–{hi:g}"
    return f"≥ {lo:g}" if lo is not None else f"≤ {hi:g}"


def _checks_rows(ev):
    from dash import html

    rows = [html.Tr([html.Th(h) for h in ("check", "value", "typical", "")])]
    for c in ev["checks"]:
        rows.append(html.Tr([
            html.Td(c["label"] + f" [{c['unit']}]", title=c["source"]),
            html.Td(fmt(c["value"], 3), id=f"check-{c['key']}"),
            html.Td(_typical(c["low"], c["high"])),
            html.Td("ok" if c["ok"] else "outside", style={"color": "green" if c["ok"] else "#b00"}),
        ]))
    k = ev["roll_stiffness"]
    rows.append(html.Tr([html.Td("roll stiffness front / rear [kN·m/rad]"),
                         html.Td(f"{k['front_nm_per_rad'] / 1e3:.1f} / {k['rear_nm_per_rad'] / 1e3:.1f}"),
                         html.Td(""), html.Td("")]))
    return rows


def _layout(data: core.AppData):
    import dash_ag_grid as dag
    from dash import dcc, html

    cols = list(DESIGN_KEYS) + list(METRIC_KEYS)
    labels = {**DESIGN_LABELS, **METRIC_LABELS}
    table_cols = [{"field": "name", "pinned": "left", "width": 150}] + [
        {"field": c, "headerName": labels[c], "type": "numericColumn", "filter": True,
         "valueFormatter": {"function": "d3.format('.4~r')(params.value)"}} for c in cols
    ]
    pair_options = [{"label": f"Fig. {n}: {METRIC_LABELS[y]} vs {METRIC_LABELS[x]}",
                     "value": f"{x}|{y}"} for x, y, n in PAIRS]
    pair_options += [{"label": f"{METRIC_LABELS[y]} vs {METRIC_LABELS[x]}", "value": f"{x}|{y}"}
                     for i, x in enumerate(METRIC_KEYS) for y in METRIC_KEYS[i + 1:]
                     if (x, y) not in {(p[0], p[1]) for p in PAIRS}]
    base = data.baseline
    inputs = []
    for j, k in enumerate(DESIGN_KEYS):
        inputs.append(html.Div([
            html.Label(DESIGN_LABELS[k], htmlFor=f"input-{k}", style={"display": "block"}),
            dcc.Input(id=f"input-{k}", type="text", value=f"{base[j]:g}", debounce=True,
                      style={"width": "9em"}),
            html.Div(f"{data.lower[j]:g} to {data.upper[j]:g}", style={"fontSize": "11px",
                                                                         "color": "#666"}),
            html.Div(id=f"error-{k}", className="field-error",
                     style={"color": "#b00", "fontSize": "12px", "minHeight": "1.2em"}),
        ], style={"display": "inline-block", "marginRight": "1.5em", "verticalAlign": "top"}))
    box = {"border": "1px solid #ddd", "borderRadius": "6px", "padding": "10px", "margin": "8px 0"}
    info = (f"{data.vehicle.name} · study: {data.source} · live model: {data.model}, "
            f"{data.speed_kmh:g} km/h, {data.amplitude_deg:g}° steering-wheel amplitude, "
            f"metrics at {data.frequency_hz:g} Hz · compromise by {data.method}")
    at = ", ".join(f"{DESIGN_LABELS.get(k, k)} on its {b} bound" for k, b in data.at_bounds.items())
    return html.Div([
        dcc.Store(id="brush", data={}),
        dcc.Store(id="design", data=list(map(float, base))),
        dcc.Store(id="design-metrics", data=None),
        dcc.Store(id="verify-job", data=None),
        dcc.Store(id="verify-result", data=None),
        dcc.Interval(id="verify-poll", interval=300, disabled=True),
        dcc.Download(id="download"),
        html.H2("rollmatch: spring and anti-roll bar decision page"),
        html.Div(info, id="study-info"),
        html.Div([html.Div(n) for n in data.notes]
                 + ([html.Div(f"The compromise has variables at a bound: {at}.")] if at else []),
                 style={"color": "#a60"}),
        html.Div([
            html.H3("Pareto explorer"),
            dcc.Graph(id="parcoords", figure=parcoords_figure(data),
                      config={"displaylogo": False}),
            html.Div(id="brush-summary"),
            html.Div([
                html.Div([
                    dag.AgGrid(id="design-table", columnDefs=table_cols, rowData=[],
                               defaultColDef={"sortable": True, "resizable": True,
                                              "width": 120},
                               dashGridOptions={"rowSelection": {"mode": "singleRow",
                                                                 "enableClickSelection": True},
                                                "pagination": True, "paginationPageSize": 20},
                               style={"height": "430px"}),
                ], style={"flex": "3", "minWidth": "0"}),
                html.Div([
                    dcc.Dropdown(id="pair", options=pair_options,
                                 value=pair_options[0]["value"], clearable=False),
                    dcc.Graph(id="scatter", config={"displaylogo": False}),
                ], style={"flex": "2", "minWidth": "0"}),
            ], style={"display": "flex", "gap": "12px"}),
        ], style=box),
        html.Div([
            html.H3("Design"),
            html.Div(inputs),
            html.Button("baseline", id="use-baseline", n_clicks=0),
            html.Button("compromise", id="use-compromise", n_clicks=0,
                        disabled=data.compromise is None),
            html.Span(id="design-message", style={"marginLeft": "1em", "color": "#b00"}),
            html.Div([
                html.Table(id="metrics-table", style={"marginRight": "2em"}),
                html.Table(id="checks-table"),
            ], style={"display": "flex", "alignItems": "flex-start", "marginTop": "8px"}),
            dcc.Graph(id="frf-plot", config={"displaylogo": False}),
            html.Div([
                html.Button("Verify (nonlinear)", id="verify-button", n_clicks=0),
                html.Span(id="verify-progress", style={"marginLeft": "1em"}),
                html.Table(id="verify-table"),
            ]),
            html.Div([
                html.Button("Export vehicle TOML", id="export-toml", n_clicks=0),
                html.Button("Export metrics JSON", id="export-json", n_clicks=0,
                            style={"marginLeft": "0.5em"}),
            ], style={"marginTop": "8px"}),
        ], style=box),
    ], style={"fontFamily": "sans-serif", "margin": "0 16px"})


# -- the app ----------------------------------------------------------------------------------
def _answer_bad_requests(server):
    """A request the page's callbacks cannot take (malformed JSON, a callback that does not
    exist, values of the wrong kind) is answered ``400`` with a one-line JSON reason and
    logged as one line on the ``rollmatch`` logger (with the module that raised it), never a
    traceback; the server goes on serving."""
    import logging
    import traceback

    from flask import request
    from werkzeug.exceptions import HTTPException

    log = logging.getLogger("rollmatch")

    def answer(exc):
        if isinstance(exc, HTTPException):
            return exc
        frames = traceback.extract_tb(exc.__traceback__)
        where = f"{frames[-1].filename}:{frames[-1].lineno}" if frames else "?"
        reason = f"{type(exc).__name__}: {exc}"
        log.warning("app: %s %s answered 400 (%s, raised at %s)", request.method,
                    request.path, reason, where)
        return {"error": reason}, 400

    server.register_error_handler(Exception, answer)


def create_app(data: core.AppData):
    """The Dash app for ``data`` (callbacks registered, not yet serving).

    Parameters
    ----------
    data : AppData
        The study to explore.
    """
    import pandas as pd
    from dash import Dash, Input, Output, State, ctx, no_update

    app = Dash(__name__, title="rollmatch", update_title=None)
    app.layout = _layout(data)
    _answer_bad_requests(app.server)
    dims = list(DESIGN_KEYS) + list(METRIC_KEYS)
    table_frame = data.pareto.copy()
    table_frame.insert(0, "name", [f"front {i}" for i in range(len(table_frame))])
    table_frame = pd.concat([table_frame, data.marked_metrics[["name"] + dims]],
                            ignore_index=True)
    jobs: dict = {}
    lock = threading.Lock()
    fixed = {"baseline": None, "compromise": None}
    for name in fixed:
        if name in data.marked:
            fixed[name] = core.frf_curves(data, data.marked[name][None])

    @app.callback(Output("brush", "data"), Input("parcoords", "restyleData"),
                  State("brush", "data"), prevent_initial_call=True)
    def on_brush(restyle, ranges):
        return core.update_ranges(ranges, restyle, dims)

    @app.callback(Output("design-table", "rowData"), Output("brush-summary", "children"),
                  Input("brush", "data"))
    def on_ranges(ranges):
        shown = core.filter_designs(table_frame, ranges)
        n_front = int(sum(str(n).startswith("front") for n in shown["name"]))
        n_marked = len(shown) - n_front
        msg = (f"{n_front} of {len(data.pareto)} front designs inside the brushed ranges"
               + (f", and {n_marked} marked design{'s' if n_marked != 1 else ''} (baseline, "
                  "compromise, the paper's)" if n_marked else "")
               + (f" ({', '.join((DESIGN_LABELS | METRIC_LABELS)[c] for c in ranges)})"
                  if ranges else ""))
        return shown.to_dict("records"), msg

    @app.callback(Output("scatter", "figure"), Input("brush", "data"), Input("pair", "value"),
                  Input("design-metrics", "data"))
    def on_scatter(ranges, pair, metrics):
        x, y = pair.split("|")
        shown = core.filter_designs(data.pareto, ranges)
        return scatter_figure(data, shown, x, y, metrics)

    input_outputs = [Output(f"input-{k}", "value") for k in DESIGN_KEYS]

    @app.callback(*input_outputs, Input("design-table", "selectedRows"),
                  Input("scatter", "clickData"), Input("use-baseline", "n_clicks"),
                  Input("use-compromise", "n_clicks"), prevent_initial_call=True)
    def on_pick(rows, click, _b, _c):
        trig = ctx.triggered_id
        if trig == "use-baseline":
            x = data.baseline
        elif trig == "use-compromise" and data.compromise is not None:
            x = data.compromise
        elif trig == "design-table" and rows:
            x = [rows[0][k] for k in DESIGN_KEYS]
        elif trig == "scatter" and click and click.get("points"):
            p = click["points"][0]
            if p.get("customdata") is None:
                return [no_update] * 4
            x = data.pareto.loc[int(p["customdata"]), list(DESIGN_KEYS)].to_numpy(float)
        else:
            return [no_update] * 4
        return [f"{float(v):.6g}" for v in x]

    @app.callback(Output("design", "data"), Output("design-metrics", "data"),
                  Output("metrics-table", "children"),
                  Output("checks-table", "children"), Output("design-message", "children"),
                  Output("frf-plot", "figure"),
                  *[Output(f"error-{k}", "children") for k in DESIGN_KEYS],
                  *[Input(f"input-{k}", "value") for k in DESIGN_KEYS])
    def on_design(*values):
        x, errors = core.parse_design(values, data.lower, data.upper)
        msgs = [errors.get(k, "") for k in DESIGN_KEYS]
        if x is None:
            return (no_update, no_update, no_update, no_update,
                    "fix the marked field(s); the metrics show the last valid design", no_update,
                    *msgs)
        try:
            ev = core.evaluate_design(data, x)
        except InputError as exc:  # e.g. a design the vehicle checks reject
            return (no_update, no_update, no_update, no_update, str(exc), no_update, *msgs)
        note = "" if ev["stable"] else "this design is unstable (a pole in the right half-plane)"
        design = list(map(float, x))
        return (design, ev["metrics"], _metrics_rows(ev), _checks_rows(ev), note,
                design_frf(design), *msgs)

    def design_frf(design, verify=None):
        names, curves = ["design"], [core.frf_curves(data, np.asarray(design)[None])]
        for name in ("baseline", "compromise"):
            if fixed[name] is not None:
                names.append(name)
                curves.append(fixed[name])
        merged = {"frequency_hz": core.FRF_HZ}
        for k in OUTPUT_LABELS:
            merged[k] = {w: np.concatenate([c[k][w] for c in curves]) for w in ("gain", "delay_s")}
        v = verify if verify and verify.get("design") == list(design) else None
        return frf_figure(merged, names, v)

    @app.callback(Output("frf-plot", "figure", allow_duplicate=True),
                  Input("verify-result", "data"), State("design", "data"),
                  prevent_initial_call=True)
    def on_frf(verify, design):
        return design_frf(design, verify)

    @app.callback(Output("verify-job", "data"), Output("verify-poll", "disabled"),
                  Input("verify-button", "n_clicks"), State("design", "data"),
                  prevent_initial_call=True)
    def on_verify(_n, design):
        job = uuid.uuid4().hex
        state = {"fraction": 0.0, "message": "starting", "result": None, "error": None}
        with lock:
            for old in [k for k, v in jobs.items() if v.get("delivered")][:-20]:
                jobs.pop(old)  # keep the last few delivered jobs for late polls
            jobs[job] = state

        def work():
            def progress(f, msg):
                state["fraction"], state["message"] = f, msg

            try:
                res = core.verify_design(data, design, progress)
                res["design"] = design
                state["result"] = json_ready(res)
            except Exception as exc:  # any failure is reported on the page, the server goes on
                state["error"] = f"{type(exc).__name__}: {exc}"

        threading.Thread(target=work, daemon=True).start()
        return job, False

    @app.callback(Output("verify-progress", "children"), Output("verify-result", "data"),
                  Output("verify-poll", "disabled", allow_duplicate=True),
                  Output("verify-table", "children"),
                  Input("verify-poll", "n_intervals"), State("verify-job", "data"),
                  prevent_initial_call=True)
    def on_poll(_n, job):
        from dash import html

        with lock:
            state = jobs.get(job)
        if state is None:
            return "no verification running", no_update, True, no_update
        if state.get("delivered"):  # a poll that was in flight when the result went out
            return no_update, no_update, True, no_update
        if state["error"]:
            state["delivered"] = True
            return f"verification failed: {state['error']}", no_update, True, no_update
        if state["result"] is None:
            return f"{state['message']} … {100 * state['fraction']:.0f} %", no_update, False, no_update
        state["delivered"] = True
        res = state["result"]
        rows = [html.Tr([html.Th(h) for h in ("metric", "swept sine", "stepped sine")])]
        for k in METRIC_KEYS:
            rows.append(html.Tr([html.Td(METRIC_LABELS[k]),
                                 html.Td(verified(res["sweep"], k), id=f"verify-sweep-{k}"),
                                 html.Td(verified(res["stepped"], k),
                                         id=f"verify-stepped-{k}")]))
        rows.append(html.Tr([html.Td("yaw peak ratio [-]"),
                             html.Td(fmt(res["sweep"].get("yaw_peak_ratio"))),
                             html.Td(fmt(res["stepped"].get("yaw_peak_ratio")))]))
        return "verified in the nonlinear model (overlaid on the FRF)", res, True, rows

    @app.callback(Output("download", "data"), Input("export-toml", "n_clicks"),
                  Input("export-json", "n_clicks"), State("design", "data"),
                  prevent_initial_call=True)
    def on_export(_t, _j, design):
        stem = "rollmatch-design"
        if ctx.triggered_id == "export-toml":
            return {"content": core.design_toml(data, design), "filename": f"{stem}.toml"}
        return {"content": core.design_json(data, design), "filename": f"{stem}.json"}

    app.rollmatch_callbacks = {
        "on_brush": on_brush, "on_ranges": on_ranges, "on_scatter": on_scatter,
        "on_pick": on_pick, "on_design": on_design, "on_frf": on_frf, "on_export": on_export,
        "on_verify": on_verify, "on_poll": on_poll,
    }
    return app

