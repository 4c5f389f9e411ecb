"""Command-line interface: ``rollmatch metrics | frf | sweep | run | optimize | explore |
calibrate | tire | app | test step|circular|dwell``.

A thin shell over the Python API. Every bad input ends with exit status 2 and one line on
stderr, ``error: <where>: <what is wrong> (got <value>)``, before any output file is written.
"""

from __future__ import annotations

import contextlib
import json
import sys
import time
from pathlib import Path

import click
import numpy as np

from rollmatch.core.conditions import AMPLITUDE_DEG, FREQUENCY_HZ, SPEED_KMH
from rollmatch.core.errors import InputError

VEHICLE_HELP = "Preset name (paper-sedan) or path to a vehicle TOML file."
MODEL_CHOICE = click.Choice(["linear", "quasi-linear", "nonlinear"])


#: whether --strict was given (plausibility findings are errors)
_STRICT = [False]


def _vehicle(spec):
    from rollmatch.inputs.vehicle import load_vehicle
    from rollmatch.studies.characteristics import plausibility, plausibility_line

    veh = load_vehicle(spec)
    for w in veh.warnings:  # what the user allowed, said on every command
        click.echo(f"warning: {veh.source}: {w}", err=True)
    if veh.design().ndim == 1:  # one car: is it plausible?
        for f in plausibility(veh):
            if f["accepted"]:
                continue
            if _STRICT[0]:
                raise InputError(f"{veh.source}: {f['key']}", float(round(f["value"], 4)),
                                 plausibility_line(f).split(": ", 1)[1]
                                 + " (--strict; accept it with accept_implausible = "
                                 f"[\"{f['quantity']}\"] in the file)")
            click.echo(f"warning: {veh.source}: {plausibility_line(f)}", err=True)
        from rollmatch.studies.characteristics import part_line, part_summary

        for q in part_summary(veh):
            if q["over"]:
                click.echo(f"warning: {veh.source}: {q['axle']}.{q['part']}: {part_line(q)}",
                           err=True)
    return veh


def _check_writable_path(p: Path, option: str, want_dir: bool):
    """Fail early (before any work) if ``p`` cannot become a folder / file."""
    if p.exists():
        if want_dir and not p.is_dir():
            raise InputError(option, str(p), "exists and is not a folder")
        if not want_dir and p.is_dir():
            raise InputError(option, str(p), "is an existing folder, not a file name")
    for parent in p.parents:
        if parent.exists():
            if not parent.is_dir():
                raise InputError(option, str(p), f"{parent} is a file, not a folder")
            break


def _out_dir(out) -> Path:
    p = Path(out)
    _check_writable_path(p, "--out", want_dir=True)
    return p


#: the running command's compile report (:func:`_compile_notes`), for a throughput line that
#: leaves the compilation out (--quiet hides progress bars only, never these notes)
_COMPILING = [None]


@contextlib.contextmanager
def _compile_notes():
    """Say on stderr when the command compiles kernels (numba's disk cache did not hold them:
    a first run, a tyre variant not used before) and, at the end, how long that took."""
    from rollmatch._kernels.loader import compile_notice

    def start(name):
        click.echo("note: compiling rollmatch's kernels for this machine (once, kept in "
                   "numba's cache; up to a minute)", err=True)

    with compile_notice(start) as report:
        _COMPILING[0] = report
        yield report
    _COMPILING[0] = None
    if report.kernels:
        click.echo(f"note: compiled {len(report.kernels)} kernel(s) in {report.seconds:.1f} s; "
                   "later runs load them from the cache", err=True)


def _compile_seconds() -> float:
    """Seconds the running command has spent compiling kernels so far."""
    return _COMPILING[0].seconds if _COMPILING[0] is not None else 0.0


def _common(f):
    f = click.option("--speed-kmh", type=float, default=SPEED_KMH, show_default=True,
                     help="Forward speed [km/h].")(f)
    f = click.option("--frequency-hz", type=float, default=FREQUENCY_HZ, show_default=True,
                     help="Metric frequency [Hz].")(f)
    f = click.option("--amplitude-deg", type=float, default=AMPLITUDE_DEG, show_default=True,
                     help="Steering-wheel amplitude [deg] (quasi-linear and nonlinear).")(f)
    return f


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="rollmatch")
@click.option("--strict", is_flag=True,
              help="Plausibility findings on the vehicle (a ride frequency, wheel hop, "
              "unsprung share or damping ratio outside a production car's range) are errors, "
              "not warnings.")
def cli(strict):
    """rollmatch: match spring rates and anti-roll bars to handling targets under a swept-sine
    steer (100 km/h, 24.5 deg, 0.2-3.8 Hz), with the paper's six handling metrics at 0.5 Hz."""
    _STRICT[0] = bool(strict)
    click.get_current_context().with_resource(_compile_notes())


@cli.command()
@click.argument("vehicle", default="paper-sedan")
@click.option("--model", type=MODEL_CHOICE, default="quasi-linear", show_default=True,
              help="Model fidelity.")
@_common
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object on stdout.")
def metrics(vehicle, model, speed_kmh, frequency_hz, amplitude_deg, as_json):
    """The six handling metrics of VEHICLE (eq 61 of the paper), at any fidelity."""
    from rollmatch.analysis import handling_metrics
    from rollmatch.inputs.vehicle import tire_description, tire_line
    from rollmatch.metrics.handling import METRIC_KEYS, METRIC_UNITS

    veh = _vehicle(vehicle)
    m = handling_metrics(
        veh, model=model, speed_kmh=speed_kmh, frequency_hz=frequency_hz,
        amplitude_deg=amplitude_deg,
    ).to_dict()
    m["vehicle"] = veh.name
    m["speed_kmh"] = speed_kmh
    m["tire"] = tire_description(veh)
    if veh.warnings:
        m["warnings"] = list(veh.warnings)
    if as_json:
        click.echo(json.dumps(m))
        return
    from rich.console import Console
    from rich.table import Table

    t = Table(title=f"{veh.name} — {model}, {speed_kmh:g} km/h, at {frequency_hz:g} Hz")
    for c in ("metric", "value", "unit"):
        t.add_column(c)
    for k in METRIC_KEYS:
        v = m[k]
        text = "n/a (no peak)" if v is None else f"{v:.4g}"
        if k == "yaw_resonance_hz" and v is not None and m.get("yaw_resonance_resolved") is False:
            # a weak number shows its weakness where it is printed
            text += (f" (not resolved: {m['yaw_resonance_low_hz']:.3g}–"
                     f"{m['yaw_resonance_high_hz']:.3g} Hz)")
        t.add_row(k, text, METRIC_UNITS[k])
    t.add_row("status", str(m["status"]), "")
    Console().print(t)
    click.echo(tire_line(veh))


@cli.command()
@click.argument("vehicle", default="paper-sedan")
@click.option("--model", type=MODEL_CHOICE, default="quasi-linear", show_default=True,
              help="Model fidelity.")
@_common
@click.option("--out", default="rollmatch-out/frf", show_default=True, help="Output folder.")
@click.option("--f-min", type=float, default=0.05, show_default=True, help="Lowest frequency [Hz].")
@click.option("--f-max", type=float, default=4.0, show_default=True, help="Highest frequency [Hz].")
@click.option("--points", type=int, default=400, show_default=True, help="Number of frequencies.")
def frf(vehicle, model, speed_kmh, frequency_hz, amplitude_deg, out, f_min, f_max, points):
    """FRF of r, phi, beta, a_y per steering-wheel degree: frf.csv and frf.png in --out."""
    from rollmatch.analysis import frequency_response
    from rollmatch.core.io import save_figure, write_csv
    from rollmatch.output.plots import close, frf_figure

    if not 0 < f_min < f_max <= 50:
        raise InputError("--f-min/--f-max", (f_min, f_max), "need 0 < f-min < f-max <= 50 Hz")
    if not 2 <= points <= 100000:
        raise InputError("--points", points, "must be in [2, 100000]")
    veh = _vehicle(vehicle)
    outdir = _out_dir(out)
    f = np.linspace(f_min, f_max, points)
    df = frequency_response(
        veh, f, model=model, speed_kmh=speed_kmh, frequency_hz=frequency_hz,
        amplitude_deg=amplitude_deg,
    ).to_frame()
    write_csv(outdir / "frf.csv", df)
    fig = frf_figure({f"{veh.name} ({model})": df}, frequency_hz, f"{veh.name}: FRF per SW degree")
    save_figure(fig, outdir / "frf.png")
    close(fig)
    click.echo(f"wrote {outdir / 'frf.csv'} and {outdir / 'frf.png'}")


@cli.command()
@click.argument("vehicle", default="paper-sedan")
@click.option("--amplitude-deg", type=float, default=AMPLITUDE_DEG, show_default=True,
              help="Steering-wheel amplitude [deg].")
@click.option("--speed-kmh", type=float, default=SPEED_KMH, show_default=True, help="Speed [km/h].")
@click.option("--frequency-hz", type=float, default=FREQUENCY_HZ, show_default=True,
              help="Metric frequency [Hz].")
@click.option("--f0-hz", type=float, default=0.2, show_default=True, help="Sweep start [Hz].")
@click.option("--rate-hz-per-s", type=float, default=0.2, show_default=True,
              help="Sweep rate [Hz/s].")
@click.option("--duration-s", type=float, default=20.0, show_default=True, help="Record [s].")
@click.option("--start-s", type=float, default=2.0, show_default=True, help="Sweep start [s].")
@click.option("--samples", type=int, default=2048, show_default=True, help="Output samples.")
@click.option("--step-s", type=float, default=None,
              help="Internal RK4 step [s] (default 0.025, or a quarter of the tyre lag "
                   "sigma/u with --relaxation-length-mm).")
@click.option("--relaxation-length-mm", type=float, default=0.0, show_default=True,
              help="Tyre relaxation length [mm] (0: none).")
@click.option("--out", default="rollmatch-out/sweep", show_default=True, help="Output folder.")
@click.option("--json", "as_json", is_flag=True, help="Print the metrics as JSON on stdout.")
@click.option("--method", type=click.Choice(["sweep", "stepped"]), default="sweep",
              show_default=True,
              help="The paper's swept sine, or the stepped sine (ISO 7401 continuous sinusoidal "
                   "input, the reference).")
def sweep(vehicle, amplitude_deg, speed_kmh, frequency_hz, f0_hz, rate_hz_per_s, duration_s,
          start_s, samples, step_s, relaxation_length_mm, out, as_json, method):
    """Nonlinear swept-sine run (paper Table 2 defaults): time series, FRF with coherence,
    figures and metrics, into --out (sweep_timeseries.csv, sweep_frf.csv, sweep_time.png,
    sweep_frf.png, sweep.json). With --method stepped: the stepped-sine FRF (with harmonic
    distortion) and metrics (stepped_frf.csv, stepped_frf.png, stepped.json)."""
    from rollmatch.manoeuvres.sweep import DEFAULT_STEP_S

    if method == "stepped":
        return _stepped(vehicle, amplitude_deg, speed_kmh, frequency_hz, f0_hz,
                        f0_hz + rate_hz_per_s * (duration_s - start_s),
                        DEFAULT_STEP_S if step_s is None else step_s, out, as_json)
    from rollmatch.analysis import handling_metrics
    from rollmatch.core.io import provenance, save_figure, write_csv, write_json
    from rollmatch.inputs.vehicle import tire_description
    from rollmatch.manoeuvres.inputs import SineSweep
    from rollmatch.manoeuvres.sweep import sine_sweep
    from rollmatch.output.plots import close, time_figure

    if not 0 <= relaxation_length_mm <= 2000:
        raise InputError("--relaxation-length-mm", relaxation_length_mm, "must be in [0, 2000] mm")
    if not 0 < frequency_hz:
        raise InputError("--frequency-hz", frequency_hz, "must be > 0")
    sw = SineSweep(amplitude_deg=amplitude_deg, f0_hz=f0_hz, rate_hz_per_s=rate_hz_per_s,
                   start_s=start_s, duration_s=duration_s, samples=samples)
    if not sw.f0_hz <= frequency_hz <= sw.f_end_hz:
        raise InputError("--frequency-hz", frequency_hz,
                         f"must lie in the swept band {sw.f0_hz:g}-{sw.f_end_hz:g} Hz")
    veh = _vehicle(vehicle)
    outdir = _out_dir(out)
    t0 = time.perf_counter()
    res = sine_sweep(veh, sweep=sw, speed_kmh=speed_kmh, frequency_hz=frequency_hz,
                     step_s=step_s, relaxation_length_mm=relaxation_length_mm)
    elapsed = time.perf_counter() - t0
    m = res.metrics.to_dict()
    others = {  # the linear and quasi-linear models with the same tyre lag
        k: handling_metrics(veh, model=k, speed_kmh=speed_kmh, frequency_hz=frequency_hz,
                            amplitude_deg=amplitude_deg,
                            relaxation_length_mm=relaxation_length_mm).to_dict()
        for k in ("linear", "quasi-linear")
    }
    est = res.frf.to_frame()
    est = est[est["frequency_hz"] <= max(4.0, sw.f_end_hz)]
    write_csv(outdir / "sweep_timeseries.csv", res.simulation.to_frame())
    write_csv(outdir / "sweep_frf.csv", est)
    _against_models(veh, {"nonlinear (estimated)": est[est["frequency_hz"] >= sw.f0_hz]},
                    f"swept sine {amplitude_deg:g} deg", outdir / "sweep_frf.png",
                    speed_kmh, frequency_hz, amplitude_deg)
    fig = time_figure(res.simulation.to_frame(), f"{veh.name}: swept sine {amplitude_deg:g} deg")
    save_figure(fig, outdir / "sweep_time.png")
    close(fig)
    summary = {"vehicle": veh.name, "amplitude_deg": amplitude_deg, "speed_kmh": speed_kmh,
               "metrics": m, "linear": others["linear"], "quasi-linear": others["quasi-linear"],
               "seconds": elapsed, "warnings": list(veh.warnings),
               "tire": tire_description(veh), **provenance()}
    write_json(outdir / "sweep.json", summary)
    if as_json:
        click.echo(json.dumps({**m, "vehicle": veh.name, "speed_kmh": speed_kmh}))
    else:
        click.echo(f"wrote sweep_timeseries.csv, sweep_frf.csv, sweep_time.png, sweep_frf.png, "
                   f"sweep.json to {outdir} ({elapsed:.1f} s)")


def _against_models(veh, curves, label, path, speed_kmh, frequency_hz, amplitude_deg):
    """A nonlinear FRF table drawn against the linear and quasi-linear models."""
    from rollmatch.analysis import frequency_response
    from rollmatch.core.io import save_figure
    from rollmatch.output.plots import close, frf_figure

    f = next(iter(curves.values()))["frequency_hz"].to_numpy()
    for k in ("linear", "quasi-linear"):
        curves[k] = frequency_response(veh, f, model=k, speed_kmh=speed_kmh,
                                       frequency_hz=frequency_hz,
                                       amplitude_deg=amplitude_deg).to_frame()
    fig = frf_figure(curves, frequency_hz, f"{veh.name}: {label}")
    save_figure(fig, path)
    close(fig)


def _stepped(vehicle, amplitude_deg, speed_kmh, frequency_hz, f_lo, f_hi, step_s, out, as_json):
    from rollmatch.analysis import handling_metrics, stepped_sine
    from rollmatch.core.io import provenance, write_csv, write_json
    from rollmatch.inputs.vehicle import tire_description

    veh = _vehicle(vehicle)
    outdir = _out_dir(out)
    t0 = time.perf_counter()
    m = handling_metrics(veh, model="nonlinear", method="stepped", speed_kmh=speed_kmh,
                         frequency_hz=frequency_hz, amplitude_deg=amplitude_deg,
                         step_s=step_s).to_dict()
    f = np.round(np.arange(f_lo, min(f_hi, 4.0) + 1e-9, 0.1), 10)
    S = stepped_sine(veh, f, amplitude_deg=amplitude_deg, speed_kmh=speed_kmh, step_s=step_s)
    elapsed = time.perf_counter() - t0
    df = S.to_frame()
    for k, stem in (("yaw_rate", "yaw_rate"), ("roll", "roll"), ("sideslip", "sideslip"),
                    ("lateral_acceleration", "ay")):
        df[f"{stem}_distortion"] = S.distortion[k]
    df["settled"] = S.settled
    write_csv(outdir / "stepped_frf.csv", df)
    _against_models(veh, {"nonlinear (stepped sine)": df}, f"stepped sine {amplitude_deg:g} deg",
                    outdir / "stepped_frf.png", speed_kmh, frequency_hz, amplitude_deg)
    write_json(outdir / "stepped.json", {
        "vehicle": veh.name, "amplitude_deg": amplitude_deg, "speed_kmh": speed_kmh,
        "metrics": m, "seconds": elapsed, "warnings": list(veh.warnings),
        "tire": tire_description(veh), **provenance()})
    if as_json:
        click.echo(json.dumps({**m, "vehicle": veh.name, "speed_kmh": speed_kmh}))
    else:
        click.echo(f"wrote stepped_frf.csv, stepped_frf.png, stepped.json to {outdir} "
                   f"({elapsed:.1f} s)")


@cli.command()
@click.argument("logs", nargs=-1, required=True, metavar="LOG...")
@click.option("--map", "mapping", default=None,
              help="MAP.toml: each channel's column, unit and sign, the accelerometer's "
              "position (docs/measured.md); without it the headers name the channels.")
@click.option("--test", "test", type=click.Choice(["sweep", "stepped", "step"]),
              default="sweep", show_default=True,
              help="What the logs hold: swept-sine runs, stepped-sine runs (one frequency "
              "each) or step-steer runs.")
@click.option("--sae", is_flag=True,
              help="The logs use SAE signs (y right, z down: steer, yaw rate, a_y, sideslip "
              "change sign), whatever the mapping says.")
@click.option("--vehicle", default=None,
              help="Correlate with this vehicle: its FRFs at every fidelity over the measured "
              "one, metric differences in units of the intervals (sweep).")
@click.option("--frequency-hz", type=float, default=FREQUENCY_HZ, show_default=True,
              help="Metric frequency [Hz].")
@click.option("--cutoff-hz", type=float, default=10.0, show_default=True,
              help="Zero-phase low-pass cut-off [Hz].")
@click.option("--speed-kmh", type=float, default=None,
              help="Stated test speed [km/h] (default: each run's mean).")
@click.option("--out", default="rollmatch-out/measure", show_default=True, help="Output folder.")
@click.option("--json", "as_json", is_flag=True, help="Print the values as JSON on stdout.")
def measure(logs, mapping, test, sae, vehicle, frequency_hz, cutoff_hz, speed_kmh, out, as_json):
    """Measured logs (CSV or Parquet) to FRFs and metrics with 95 % intervals (sweep,
    stepped) or ISO 7401 values per run with their spread (step), into --out (measured.json,
    measured_values.csv, and for a sweep measured_frf.csv, measured_frf.png; with --vehicle
    correlation.csv)."""
    from rollmatch.core.io import provenance, save_figure, write_csv, write_json
    from rollmatch.measured.estimate import measure as run_measure
    from rollmatch.output.plots import close, frf_figure

    if vehicle and test == "step":
        raise InputError("--vehicle", vehicle, "correlates a sweep or stepped log (for a step "
                         "log: rollmatch test step VEHICLE --amplitude-deg ... beside it)")
    outdir = _out_dir(out)
    veh = _vehicle(vehicle) if vehicle else None
    t0 = time.perf_counter()
    res = run_measure(list(logs), mapping, test=test, frequency_hz=frequency_hz,
                      cutoff_hz=cutoff_hz, speed_kmh=speed_kmh,
                      convention="SAE" if sae else None)
    files = {"measured_values.csv": res.to_frame()}
    summary = res.to_dict()
    corr = None
    if res.frf is not None:
        frame = res.frf.to_frame()
        files["measured_frf.csv"] = frame
        curves = {"measured (95 % band)": frame}
        if veh is not None:
            from rollmatch.measured.correlate import correlate, model_frfs

            curves.update(model_frfs(res, veh))
            corr = correlate(res, veh)
            files["correlation.csv"] = corr
            summary["correlation"] = corr.to_dict(orient="records")
    elif test == "step":
        import pandas as pd

        files["step_runs.csv"] = pd.DataFrame(res.runs)
    for name, df in files.items():
        write_csv(outdir / name, df)
    if res.frf is not None:
        fig = frf_figure(curves, frequency_hz, f"measured: {', '.join(Path(x).name for x in logs)}")
        save_figure(fig, outdir / "measured_frf.png")
        close(fig)
    elapsed = time.perf_counter() - t0
    write_json(outdir / "measured.json", {**summary, "seconds": elapsed, **provenance()})
    for f in res.flags:
        click.echo(f"warning: {f}", err=True)
    if as_json:
        click.echo(json.dumps(json_ready_values(res)))
        return
    rows = res.to_frame()
    for _, r in rows.iterrows():
        lo, hi = r["low"], r["high"]
        band = f"  [{lo:.4g}, {hi:.4g}]" if np.isfinite(lo) and np.isfinite(hi) else ""
        weak = ""
        if r["key"] == "yaw_resonance_hz" and not res.extra.get("yaw_resonance_resolved", True):
            weak = "  (not resolved: band shown)"
        elif any(f.startswith(f"{r['key']}:") for f in res.flags):
            weak = "  (weak: see the warning)"
        click.echo(f"{r['key']:34s} {r['value']:.4g}{band}{weak}")
    if corr is not None:
        click.echo("model − measured in units of the interval's half-width (|z| ≤ 1: inside):")
        for _, r in corr.iterrows():
            zs = "  ".join(f"{m} {r[m + '_z']:+.2f}" for m in ("linear", "quasi-linear",
                                                              "nonlinear"))
            click.echo(f"  {r['key']:32s} {zs}")
    names = ", ".join(list(files) + (["measured_frf.png"] if res.frf is not None else [])
                      + ["measured.json"])
    click.echo(f"wrote {names} to {outdir} ({elapsed:.1f} s)")


def json_ready_values(res) -> dict:
    """The values of a measurement for ``--json`` (NaN as null)."""
    from rollmatch.core.io import json_ready

    d = res.to_dict()
    return json_ready({k: v for k, v in d.items() if k not in ("logs", "runs")})


@cli.command()
@click.argument("vehicle")
@click.option("--targets", required=True, help="TARGETS.toml: targets, parameter bounds.")
@click.option("--out", "out_file", required=True, help="Calibrated vehicle TOML to write.")
@click.option("--json", "as_json", is_flag=True, help="Print the fit as JSON on stdout.")
@click.option("--measured", "measured", multiple=True, metavar="LOG",
              help="Fit to the FRF of these swept-sine logs, each line weighted by its "
              "uncertainty (repeat the option for more logs; rollmatch measure).")
@click.option("--map", "mapping", default=None, help="MAP.toml of the logs (rollmatch measure).")
@click.option("--hold-out", "hold_out", multiple=True, metavar="LOG",
              help="Logs kept out of the fit: their metrics against the calibrated model's.")
@click.option("--markdown", "markdown_file", default=None,
              help="Also write the fit as Markdown tables (parameters with priors and posterior, "
                   "targets, plausibility limits, hold-out designs) to this file.")
def calibrate(vehicle, targets, out_file, as_json, measured, mapping, hold_out, markdown_file):
    """Fit the parameters named in --targets (with bounds) to target metrics, a measured FRF
    table or measured logs (--measured); write the calibrated vehicle to --out (its .tir file
    is copied beside it)."""
    from rollmatch.core.io import write_atomic
    from rollmatch.studies.calibration import calibrate as run_calibration
    from rollmatch.studies.calibration import load_targets

    veh = _vehicle(vehicle)
    out_path = Path(out_file)
    if out_path.suffix != ".toml":
        raise InputError("--out", out_file, "must be a .toml file name")
    _check_writable_path(out_path, "--out", want_dir=False)
    if markdown_file:
        _check_writable_path(Path(markdown_file), "--markdown", want_dir=False)
    opts = load_targets(targets)
    tname = Path(targets).name
    if hold_out and not measured:
        raise InputError("--hold-out", list(hold_out), "needs --measured logs to fit to")
    meas = None
    if measured:
        from rollmatch.measured.correlate import conditions
        from rollmatch.measured.estimate import measure as run_measure

        if "frf" in opts:
            raise InputError("--measured", list(measured),
                             f"{tname} names an frf_file already: give one or the other")
        meas = run_measure(list(measured), mapping,
                           frequency_hz=opts.get("frequency_hz", FREQUENCY_HZ))
        opts["frf"] = meas.frf.to_frame()
        cond = conditions(meas)
        opts.setdefault("speed_kmh", round(cond["speed_kmh"], 2))
        opts.setdefault("amplitude_deg", round(cond["amplitude_deg"], 2))
        for f in meas.flags:
            click.echo(f"warning: {f}", err=True)
    try:
        res = run_calibration(veh, **opts)
    except InputError as exc:
        if exc.field.startswith(("targets.", "parameters.", "weights.")):
            raise InputError(f"{tname}: {exc.field}", exc.value, exc.rule) from None
        raise
    comments = {
        n: "calibrated" + (f" (at {b} bound)" if b else "") for n, b in res.at_bound.items()
    }
    tire_file = None
    if res.vehicle.tire is not None:
        from importlib import resources

        src = veh.tire.source
        tire_file = Path(src).name
        candidates = [resources.files("rollmatch.presets") / tire_file]
        if veh.source.endswith(".toml") and Path(vehicle).exists():
            candidates.insert(0, Path(vehicle).parent / src)
        for c in candidates:
            if c.is_file():
                target = out_path.parent / tire_file
                text = c.read_text(encoding="utf-8")
                if target.exists() and target.read_text(encoding="utf-8") != text:
                    raise InputError("--out", str(target),
                                     "a different tyre file of that name is already there")
                if not target.exists():
                    write_atomic(target, text)
                break
    from rollmatch.inputs.vehicle import dump_vehicle

    write_atomic(out_path, dump_vehicle(res.vehicle, tire_file=tire_file, comments=comments))
    if markdown_file:
        from rollmatch.output.report import calibration_markdown

        write_atomic(markdown_file, calibration_markdown(res))
    report = {
        "parameters": res.parameters,
        "initial": res.initial,
        "bounds": res.bounds,
        "at_bound": res.at_bound,
        "targets": res.targets,
        "achieved": res.achieved,
        "relative_errors": res.residuals,
        "correlation": res.correlation,
        "priors": res.priors,
        "posterior_sd": res.posterior_sd,
        "checks": res.checks,
        "limits": res.limits,
        "holdout": res.holdout,
        "held_out_logs": None,
        "cost": res.cost,
        "success": res.success,
        "message": res.message,
        "out": str(out_path),
    }
    held = None
    if hold_out:
        from rollmatch.measured.correlate import correlate
        from rollmatch.measured.estimate import measure as run_measure

        check = run_measure(list(hold_out), mapping, frequency_hz=meas.frequency_hz)
        held = correlate(check, res.vehicle, models=(opts.get("model", "quasi-linear"),))
        report["held_out_logs"] = held.to_dict(orient="records")
    if as_json:
        from rollmatch.core.io import json_ready

        click.echo(json.dumps(json_ready(report)))
        return
    con = click
    con.print = click.echo
    frame = res.to_frame()
    frame["posterior_sd"] = [res.posterior_sd[n] for n in frame["parameter"]]
    con.print(frame.to_string(index=False))
    if res.targets:  # an FRF-only fit has no target metrics to tabulate
        con.print(res.residual_frame().to_string(index=False))
    names = list(res.parameters)
    con.print("parameter correlation (posterior):")
    con.print(f"  {'':32s} " + " ".join(f"{i + 1:>5d}" for i in range(len(names))))
    con.print("\n".join(f"  {i + 1}. {n:29s} " + " ".join(f"{c:+.2f}" for c in row)
                        for i, (n, row) in enumerate(zip(names, res.correlation, strict=True))))
    if held is not None:
        con.print("held-out logs: measured [95 % interval] against the calibrated model "
                  "(z: in units of the interval's half-width)")
        con.print(held.to_string(index=False))
    con.print(f"{res.message}  cost={res.cost:.3g}; wrote {out_path}")


@cli.command()
@click.argument("vehicle", default="paper-sedan")
@click.option("--n", "n", type=int, default=10000, show_default=True, help="Number of designs.")
@click.option("--method", type=click.Choice(["sobol", "lhs", "grid", "random"]), default="sobol",
              show_default=True, help="Sampling method.")
@click.option("--model", type=MODEL_CHOICE, default="quasi-linear", show_default=True,
              help="Model fidelity.")
@click.option("--format", "fmt", type=click.Choice(["parquet", "csv"]), default="parquet",
              show_default=True, help="Table format.")
@click.option("--chunk", type=int, default=None, help="Designs per chunk/task.")
@click.option("--seed", type=int, default=0, show_default=True, help="Sampling seed.")
@click.option("--sensitivity-n", type=int, default=256, show_default=True,
              help="Saltelli base sample for the Sobol indices (0: skip).")
@click.option("--study", "study_file", default=None, help="Study TOML with [bounds].")
@click.option("--workers", type=int, default=None, help="Dask LocalCluster with N workers.")
@click.option("--scheduler", default=None, help="Address of an existing Dask scheduler.")
@click.option("--out", default="rollmatch-out/explore", show_default=True, help="Output folder.")
@click.option("--resume", is_flag=True, help="Keep the finished chunks of an interrupted run.")
@click.option("--quiet", is_flag=True, help="No progress bar.")
def explore(vehicle, n, method, model, fmt, chunk, seed, sensitivity_n, study_file, workers,
            scheduler, out, resume, quiet):
    """Sample the four stiffnesses (Sobol/LHS/grid), evaluate every design, stream the table to
    explore.parquet (or .csv); elasticities.csv, sobol.csv and figures in --out."""
    from rollmatch.core.io import provenance, write_csv, write_json
    from rollmatch.studies.backends import get_backend
    from rollmatch.studies.exploration import (
        elasticities,
        exploration_figures,
        roll_stiffness_figures,
        sobol_indices,
    )
    from rollmatch.studies.exploration import explore as run_explore
    from rollmatch.studies.study import load_study

    veh = _vehicle(vehicle)
    study = load_study(study_file) if study_file else {}
    bounds = study.get("bounds")
    outdir = _out_dir(out)
    if chunk is None:
        chunk = 256 if model == "nonlinear" else 65536
    if chunk < 1:
        raise InputError("--chunk", chunk, "must be >= 1")
    if sensitivity_n < 0:
        raise InputError("--sensitivity-n", sensitivity_n, "must be >= 0")
    from rollmatch.studies.exploration import levels, sample_designs, total_size

    sample_designs(veh, 1, method, bounds, seed, 0, 1)  # validates method and bounds
    if method == "grid" and total_size(n, method) != n:
        k = levels(n)
        click.echo(f"note: a full grid of {k} levels per variable has {k**4:,} designs, not the "
                   f"--n {n:,} asked for", err=True)
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    from rollmatch.core.io import output_lock

    with output_lock(outdir, "explore"), get_backend("local", workers, scheduler) as backend:
        prog = Progress(TextColumn("[bold]exploring"), BarColumn(),
                        TextColumn("{task.completed:,.0f}/{task.total:,.0f} designs"),
                        TimeRemainingColumn(), disable=quiet, transient=True,
                        auto_refresh=not quiet, refresh_per_second=4)
        compiled_before = _compile_seconds()
        with prog:
            task = prog.add_task("x", total=n)
            res = run_explore(veh, n=n, method=method, model=model,
                              out=outdir / f"explore.{fmt}", bounds=bounds, seed=seed,
                              chunk=chunk, backend=backend, resume=resume,
                              progress=lambda d, t: prog.update(task, completed=d, total=t))
        el = elasticities(veh, model=model)
        write_csv(outdir / "elasticities.csv", el.reset_index(names="metric"))
        files = [res.path.name, "elasticities.csv"]
        figs = roll_stiffness_figures(veh, outdir)
        if sensitivity_n:
            sob = sobol_indices(veh, n=sensitivity_n, model=model, bounds=bounds, seed=seed,
                                backend=backend)
            write_csv(outdir / "sobol.csv", sob)
            files.append("sobol.csv")
            import pyarrow.parquet as pq

            if fmt == "parquet":
                pf = pq.ParquetFile(res.path)
                frame = pf.read_row_group(0).to_pandas()
            else:
                import pandas as pd

                frame = pd.read_csv(res.path, nrows=20000)
            figs += exploration_figures(frame, el, sob, outdir)
    write_json(outdir / "explore.json", {
        "vehicle": veh.name, "n_designs": res.n_designs, "method": method, "model": model,
        "seed": seed, "chunk": chunk, "backend": res.backend, "seconds": res.seconds,
        "designs_per_second": res.designs_per_second, "resumed_chunks": res.resumed_chunks,
        "outputs": files + [p.name for p in figs], "warnings": list(veh.warnings), **provenance(),
    })
    compiling = _compile_seconds() - compiled_before
    working = res.seconds - compiling
    rate = (f"{res.designs_per_second:,.0f}/s" if compiling < 0.05 else
            f"{compiling:.1f} s of it compiling kernels, once; "
            + (f"{res.n_designs / working:,.0f}/s without" if working > 0.01 else
               "too short to rate without"))
    click.echo(f"{res.n_designs:,} designs in {res.seconds:.1f} s ({rate}, {res.backend}); wrote "
               f"{', '.join(files + [p.name for p in figs])}, explore.json to {outdir}")


@cli.command()
@click.argument("tir_file", metavar="FILE.tir")
@click.option("--pressure-kpa", type=float, default=None,
              help="Inflation pressure [kPa] (MF 6.x files; default the file's INFLPRES).")
@click.option("--out", default="rollmatch-out/tire", show_default=True, help="Output folder.")
def tire(tir_file, pressure_kpa, out):
    """What a tyre file does: Fy (and Mz, where the file gives it) against slip at several
    loads, cornering stiffness, friction, camber and aligning stiffness against load
    (tire_curves.csv, tire_load.csv, tire_fy.png, tire_mz.png for a file with Mz,
    tire_load.png, tire.json in --out)."""
    from rollmatch.core.io import provenance, save_figure, write_csv, write_json
    from rollmatch.output.plots import close, tire_figures
    from rollmatch.physics.tires import read_tir, tire_curves

    t = read_tir(Path(tir_file))
    if pressure_kpa is not None:
        if t.mf_version == "5.2":
            raise InputError("--pressure-kpa", pressure_kpa,
                             f"{Path(tir_file).name} is an MF 5.2 file, which has no pressure "
                             "terms (an MF 6.1/6.2 file has)")
        if not 50 <= pressure_kpa <= 1000:
            raise InputError("--pressure-kpa", pressure_kpa, "must be in [50, 1000] kPa")
        t = t.with_pressure(pressure_kpa * 1e3)
    outdir = _out_dir(out)
    curves, load = tire_curves(t)
    write_csv(outdir / "tire_curves.csv", curves)
    write_csv(outdir / "tire_load.csv", load)
    names = ["tire_curves.csv", "tire_load.csv"]
    for name, fig in tire_figures(t, curves, load).items():
        save_figure(fig, outdir / name)
        close(fig)
        names.append(name)
    fz0 = t.fnomin * t.lfzo
    write_json(outdir / "tire.json", {
        "file": t.source, "mf_version": t.mf_version,
        "inflation_pressure_kpa": t.inflation_pressure / 1e3 if t.inflation_pressure else None,
        "nominal_pressure_kpa": t.nompres / 1e3 if t.nompres else None,
        "fnomin_n": t.fnomin, "limits": dict(t.limits), "aligning_moment": t.mz_given,
        "aligning_moment_residual": "book (4.E36; mz_nm) and mfeval (MFeval 4.3.1 at zero "
                                    "longitudinal slip; mz_mfeval_nm)" if t.mz_given else None,
        "cornering_stiffness_at_fnomin_n_per_rad": float(t.cornering_stiffness(fz0)),
        "friction_at_fnomin": float(t.friction_coefficient(fz0)),
        "aligning_stiffness_at_fnomin_nm_per_rad":
            float(t.aligning_stiffness(fz0)) if t.mz_given else None,
        **provenance(),
    })
    names.append("tire.json")
    click.echo(f"wrote {', '.join(names)} to {outdir}")


@cli.command()
@click.argument("vehicle", default="paper-sedan-hardpoints")
@click.option("--travel-mm", type=float, default=80.0, show_default=True,
              help="Wheel travel each way from design height [mm].")
@click.option("--roll-deg", type=float, default=4.0, show_default=True,
              help="Body roll each way for the opposite-wheel curves [deg].")
@click.option("--points", type=int, default=41, show_default=True,
              help="Travel points and roll angles (odd).")
@click.option("--out", default="rollmatch-out/kinematics", show_default=True, help="Output folder.")
def kinematics(vehicle, travel_mm, roll_deg, points, out):
    """Suspension curves from the vehicle's hardpoints: camber, toe, roll centre, motion
    ratios and screw axis against wheel travel, the axle in roll, roll stiffness against bar
    and spring (kinematics_curves.csv, kinematics_roll.csv, roll_stiffness.csv,
    kinematics.json and the paper's Fig. 6/7, 10, 13, 16 as PNG in --out)."""
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    from rollmatch.analysis import suspension_kinematics
    from rollmatch.core.io import provenance, save_figure, write_csv, write_json
    from rollmatch.output.plots import close, kinematics_figures

    veh = _vehicle(vehicle)
    kin = suspension_kinematics(veh, travel_mm=travel_mm, points=points, roll_deg=roll_deg)
    outdir = _out_dir(out)
    names = []
    for name, df in (("kinematics_curves.csv", kin.curves), ("kinematics_roll.csv", kin.roll),
                     ("roll_stiffness.csv", kin.roll_stiffness)):
        write_csv(outdir / name, df)
        names.append(name)
    for name, fig in kinematics_figures(kin).items():
        save_figure(fig, outdir / name)
        close(fig)
        names.append(name)
    write_json(outdir / "kinematics.json", {"vehicle": veh.source, "travel_mm": travel_mm,
                                            "axles": kin.summary, **provenance()})
    names.append("kinematics.json")
    table = Table(title=f"{veh.name}: suspension at design height (derived from hardpoints)")
    table.add_column("")
    for ax in kin.summary:
        table.add_column(f"{ax} ({kin.summary[ax]['type']})", justify="right")
    for label, vals in kin.summary_rows():
        table.add_row(escape(label), *vals)
    Console().print(table)
    click.echo(f"wrote {', '.join(names)} to {outdir}")


def _study_options(f):
    opts = [
        click.option("--pop", type=int, default=100, show_default=True, help="Population size."),
        click.option("--gen", type=int, default=200, show_default=True, help="Generations."),
        click.option("--seed", type=int, default=1, show_default=True, help="Random seed."),
        click.option("--model", type=MODEL_CHOICE, default="quasi-linear", show_default=True,
                     help="Objective model."),
        click.option("--algorithm", type=click.Choice(["nsga2", "nsga3"]), default="nsga2",
                     show_default=True, help="pymoo algorithm."),
        click.option("--method", type=click.Choice(["minmax", "topsis", "knee"]),
                     default="minmax", show_default=True, help="Compromise selection."),
        click.option("--study", "study_file", default="default", show_default=True,
                     help="Study: 'default' (the paper's objectives under engineering "
                          "constraints: ride frequency 0.9-2.0 Hz per axle, rear/front ratio "
                          "1.0-1.3, roll gradient <= 6 deg/g, understeer gradient >= 1 deg/g), "
                          "'paper' (unconstrained, as the paper), or a TOML file with [bounds], "
                          "[constraints], band_hz, weights. Design bounds: 0.5x-2x the "
                          "baseline unless [bounds] says otherwise."),
        click.option("--out", default=None,
                     help="Output folder [default: rollmatch-out/run or rollmatch-out/optimize]."),
        click.option("--resume", is_flag=True, help="Continue from the last checkpoint in --out."),
        click.option("--quiet", is_flag=True, help="No progress bar."),
        click.option("--workers", type=int, default=None,
                     help="Evaluate generations on a Dask LocalCluster of N workers."),
        click.option("--scheduler", default=None, help="Address of an existing Dask scheduler."),
    ]
    for o in reversed(opts):
        f = o(f)
    return f


def _run_study(vehicle, pop, gen, seed, model, algorithm, method, study_file, out, resume,
               quiet, full, command, workers=None, scheduler=None):
    from rollmatch.inputs.vehicle import tire_line
    from rollmatch.output.report import write_study
    from rollmatch.studies.backends import get_backend
    from rollmatch.studies.study import load_study, run_study

    veh = _vehicle(vehicle)
    study = load_study(study_file) if study_file else {}
    outdir = _out_dir(out or f"rollmatch-out/{command}")  # each command its own folder
    for name, v in (("--pop", pop), ("--gen", gen)):
        if v < 1 or (name == "--pop" and v < 4):
            raise InputError(name, v, "must be >= 4" if name == "--pop" else "must be >= 1")
    if seed < 0:
        raise InputError("--seed", seed, "must be >= 0")
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    prog = Progress(TextColumn("[bold]{task.description}"), BarColumn(),
                    TextColumn("gen {task.completed}/{task.total}  HV {task.fields[hv]:.4g}"),
                    TimeRemainingColumn(), disable=quiet, transient=True,
                    auto_refresh=not quiet, refresh_per_second=4)
    from rollmatch.core.io import output_lock

    checkpoint = outdir / "checkpoint.npz"
    if resume and not checkpoint.is_file():
        click.echo(f"note: no checkpoint in {outdir}: starting from generation 1", err=True)
    elif resume:
        from rollmatch.studies.optimization import checkpoint_generations

        done = checkpoint_generations(checkpoint)
        if done is not None:  # said with or without a terminal
            click.echo(f"note: resuming from {checkpoint}: {done} of {gen} generations done, "
                       f"continuing with generation {done + 1}", err=True)
    t0 = time.perf_counter()
    from rollmatch.studies import warmup

    helper = warmup.start(vehicle, command)  # a first run: later kernels on the other core
    if helper is not None:
        click.echo("note: compiling the kernels needed later in a second process meanwhile",
                   err=True)
    try:
        with output_lock(outdir, command), get_backend("local", workers, scheduler) as backend, prog:
            task = prog.add_task("optimising", total=gen, hv=0.0)

            def progress(g, n, hv):
                if not quiet:
                    prog.update(task, completed=g, hv=hv)

            def stage(message):
                if not quiet:
                    prog.update(task, description=message)

            had_checkpoint = checkpoint.is_file()
            try:
                result = run_study(veh, pop=pop, gen=gen, seed=seed, model=model,
                                   algorithm=algorithm, method=method, full=full,
                                   checkpoint=checkpoint, resume=resume, progress=progress,
                                   stage=stage, backend=backend, **study)
            except InputError:  # nothing to resume from a study that cannot go on: as it was
                if not had_checkpoint:
                    checkpoint.unlink(missing_ok=True)
                raise
            stage("writing figures and report")
            outputs = write_study(result, outdir)
            from rollmatch.output.report import front_pressing, selected_summary

            pressed = front_pressing(selected_summary(result))
    finally:
        warmup.stop(helper)
    checkpoint.unlink(missing_ok=True)
    click.echo(f"{veh.name} ({veh.source}), {tire_line(veh)}")
    for line in pressed:  # a finding whether or not the compromise touches the bound
        click.echo(f"note: {line}: the bounds shape the front (widen them if the parts allow)",
                   err=True)
    click.echo(f"wrote {', '.join(outputs)} to {outdir} ({time.perf_counter() - t0:.1f} s)")


@cli.command()
@click.argument("vehicle", default="paper-sedan")
@_study_options
def optimize(vehicle, pop, gen, seed, model, algorithm, method, study_file, out, resume, quiet,
        workers, scheduler):
    """Optimise the four stiffnesses for the six metrics: pareto.csv, selected.json,
    report.html (Pareto figures), run.json in --out."""
    _run_study(vehicle, pop, gen, seed, model, algorithm, method, study_file, out, resume, quiet,
               full=False, command="optimize", workers=workers, scheduler=scheduler)


@cli.command()
@click.argument("vehicle", default="paper-sedan")
@_study_options
def run(vehicle, pop, gen, seed, model, algorithm, method, study_file, out, resume, quiet,
        workers, scheduler):
    """The whole study of the paper on VEHICLE: baseline, optimisation, compromise, the ±20 %
    reference designs, nonlinear swept-sine re-simulation, Table 3/4 comparison (tables.csv),
    figures and report.html, into --out."""
    _run_study(vehicle, pop, gen, seed, model, algorithm, method, study_file, out, resume, quiet,
               full=True, command="run", workers=workers, scheduler=scheduler)


# -- the standard handling tests -----------------------------------------------------------
def _read_designs(path):
    """Design rows (N, 4) from a CSV: the columns of ``pareto.csv`` (DESIGN_KEYS) or four
    unnamed numeric columns."""
    import pandas as pd

    from rollmatch.core.results import DESIGN_KEYS

    p = Path(path)
    if not p.is_file():
        raise InputError("--designs", str(p), "no such file (a CSV of design rows)")
    try:
        df = pd.read_csv(p)
    except (ValueError, pd.errors.ParserError) as exc:
        raise InputError("--designs", str(p), f"not a readable CSV ({exc})") from None
    if all(k in df.columns for k in DESIGN_KEYS):
        df = df[list(DESIGN_KEYS)]
    elif df.shape[1] != 4:
        raise InputError("--designs", str(p), f"needs the columns {', '.join(DESIGN_KEYS)} "
                         "(as in pareto.csv) or four numeric columns")
    try:
        x = df.to_numpy(dtype=float)
    except ValueError:
        raise InputError("--designs", str(p), "has non-numeric values") from None
    if x.shape[0] == 0:
        raise InputError("--designs", str(p), "has no design rows")
    return x


_TEST_FIGURES = {"step": "step.png", "circular": "handling_diagram.png", "dwell": "dwell.png"}


def _run_test(name, vehicle, designs, as_json, out, **settings):
    """One standard test: run it, print it, write values.csv/json, series.csv and its
    figure to ``out``."""
    from rollmatch.core.io import save_figure, write_csv, write_json
    from rollmatch.core.registry import metric, procedure
    from rollmatch.output import plots

    out_dir = _out_dir(out)
    veh = _vehicle(vehicle)
    X = None if designs is None else _read_designs(designs)
    res = procedure(name).run(veh, X, **settings)
    n = len(res) if X is not None else 1
    rows = [res.to_dict(i) if X is not None else _single_dict(res) for i in range(n)]
    doc = {"vehicle": veh.name, "procedure": name, "model": res.model,
           "settings": res.settings, "designs": rows if X is not None else None}
    if X is None:
        doc.update(rows[0])
    frame = res.to_frame()
    if X is not None:
        from rollmatch.core.results import DESIGN_KEYS

        for j, k in enumerate(DESIGN_KEYS):
            frame.insert(j, k, X[:, j])
    write_csv(out_dir / "values.csv", frame)
    write_json(out_dir / "values.json", doc)
    if res.series:
        import pandas as pd

        parts = []
        for i in range(min(n, 2000)):
            part = res.series_frame(i) if X is not None else res.series_frame()
            part.insert(0, "design", i)
            parts.append(part)
        write_csv(out_dir / "series.csv", pd.concat(parts, ignore_index=True))
        title = f"{veh.name} — {procedure(name).title}"
        fig = (plots.handling_diagram(res, title=title) if name == "circular"
               else plots.test_figure(res, title=title))
        save_figure(fig, out_dir / _TEST_FIGURES[name])
        plots.close(fig)
    if as_json:
        from rollmatch.core.io import json_ready

        click.echo(json.dumps(json_ready(doc)))
        return
    from rich.console import Console
    from rich.table import Table

    t = Table(title=f"{veh.name} — {procedure(name).title} ({res.model})")
    t.add_column("value")
    show = min(n, 6)
    for i in range(show):
        t.add_column(f"design {i}" if X is not None else veh.name, justify="right")
    t.add_column("unit")
    for key in res.values:
        cells = []
        for i in range(show):
            v = rows[i]["values"][key]
            note = rows[i]["notes"].get(key)
            cells.append(("n/a" if v is None else f"{v:.4g}") + (" *" if note else ""))
        t.add_row(key, *cells, metric(key).unit)
    for key in res.labels:
        t.add_row(key, *[str(rows[i]["labels"][key]) for i in range(show)], "")
    Console().print(t)
    notes = {(i, k, v) for i in range(show) for k, v in rows[i]["notes"].items()}
    for i, k, v in sorted(notes):
        click.echo(f"* {k}{f' (design {i})' if X is not None else ''}: {v}")
    if name == "dwell":
        click.echo("note: at constant speed (the regulation's test coasts from 80 km/h): an "
                   "approximation, docs/standard-tests.md")
    if n > show:
        click.echo(f"... {n - show} more design(s) in {out_dir / 'values.csv'}")
    click.echo(f"wrote {out_dir}/values.csv, values.json"
               + (f", series.csv, {_TEST_FIGURES[name]}" if res.series else ""))


def _single_dict(res):
    """``to_dict`` of a single-design result (scalars)."""
    from rollmatch.core.results import TestResult

    wrap = TestResult(procedure=res.procedure, model=res.model,
                      values={k: np.atleast_1d(v) for k, v in res.values.items()},
                      labels={k: np.atleast_1d(v) for k, v in res.labels.items()},
                      settings=res.settings,
                      notes={k: np.atleast_1d(v) for k, v in res.notes.items()})
    return wrap.to_dict(0)


def _test_common(f):
    f = click.option("--json", "as_json", is_flag=True,
                     help="Print one JSON object on stdout.")(f)
    f = click.option("--designs", default=None,
                     help="CSV of design rows (the columns of pareto.csv, or four: front/rear "
                          "spring [N/mm], front/rear bar [N·m/rad]); default: the vehicle's "
                          "own.")(f)
    f = click.argument("vehicle", default="paper-sedan")(f)
    return f


@cli.group("test")
def test_group():
    """The standard handling tests: ISO 7401 step steer, ISO 4138 steady-state circular,
    the sine with dwell of FMVSS 126 / UN R13-H (docs/standard-tests.md)."""


@test_group.command("step")
@_test_common
@click.option("--model", type=click.Choice(["linear", "nonlinear"]), default="nonlinear",
              show_default=True, help="Model fidelity.")
@click.option("--lateral-acceleration-g", type=float, default=0.4, show_default=True,
              help="Steady-state lateral acceleration the amplitude is found for [g].")
@click.option("--amplitude-deg", type=float, default=None,
              help="Steering-wheel amplitude [deg] (instead of the target lateral "
                   "acceleration).")
@click.option("--speed-kmh", type=float, default=80.0, show_default=True,
              help="Forward speed [km/h].")
@click.option("--ramp-s", type=float, default=0.15, show_default=True,
              help="Steering ramp [s].")
@click.option("--duration-s", type=float, default=4.0, show_default=True,
              help="Record after time zero [s].")
@click.option("--out", default="rollmatch-out/test-step", show_default=True,
              help="Output folder.")
def test_step(vehicle, designs, as_json, model, lateral_acceleration_g, amplitude_deg,
              speed_kmh, ramp_s, duration_s, out):
    """ISO 7401 step steer of VEHICLE: response and peak times, overshoots, TB factor."""
    _run_test("step", vehicle, designs, as_json, out, model=model,
              lateral_acceleration_g=lateral_acceleration_g, amplitude_deg=amplitude_deg,
              speed_kmh=speed_kmh, ramp_s=ramp_s, duration_s=duration_s)


@test_group.command("circular")
@_test_common
@click.option("--radius-m", type=float, default=100.0, show_default=True,
              help="Turn radius of the constant-radius method [m].")
@click.option("--speed-kmh", type=float, default=None,
              help="Constant-speed method at this speed [km/h] (instead of a constant "
                   "radius).")
@click.option("--points", type=int, default=20, show_default=True,
              help="Points of the curve up to the limit.")
@click.option("--gradient-at-mps2", type=float, default=2.0, show_default=True,
              help="Lateral acceleration of the gradients [m/s²].")
@click.option("--out", default="rollmatch-out/test-circular", show_default=True,
              help="Output folder.")
def test_circular(vehicle, designs, as_json, radius_m, speed_kmh, points, gradient_at_mps2,
                  out):
    """ISO 4138 steady-state circular test of VEHICLE: the handling diagram to the limit."""
    _run_test("circular", vehicle, designs, as_json, out, radius_m=radius_m,
              speed_kmh=speed_kmh, points=points, gradient_at_mps2=gradient_at_mps2)


@test_group.command("dwell")
@_test_common
@click.option("--speed-kmh", type=float, default=80.0, show_default=True,
              help="Forward speed [km/h] (constant).")
@click.option("--amplitude-factor", type=float, default=None,
              help="One run at this multiple of A (default: the regulation's series).")
@click.option("--out", default="rollmatch-out/test-dwell", show_default=True,
              help="Output folder.")
def test_dwell(vehicle, designs, as_json, speed_kmh, amplitude_factor, out):
    """Sine with dwell (FMVSS 126 / UN R13-H) of VEHICLE: yaw-rate ratios, lateral
    displacement, pass/fail."""
    _run_test("dwell", vehicle, designs, as_json, out, speed_kmh=speed_kmh,
              amplitude_factor=amplitude_factor)


_API_TO_OPTION = {
    "speed_kmh": "--speed-kmh",
    "lateral_acceleration_g": "--lateral-acceleration-g",
    "ramp_s": "--ramp-s",
    "duration_s": "--duration-s",
    "radius_m": "--radius-m",
    "points": "--points",
    "gradient_at_mps2": "--gradient-at-mps2",
    "amplitude_factor": "--amplitude-factor",
    "frequency_hz": "--frequency-hz",
    "amplitude_deg": "--amplitude-deg",
    "model": "--model",
}


@cli.command()
@click.argument("vehicle", required=False)
@click.option("--study-dir", default=None,
              help="Output folder of `rollmatch run` / `optimize` to explore; default: a quick "
                   "study (pop 40, gen 25) run at start.")
@click.option("--port", type=click.IntRange(1, 65535), default=8050, show_default=True,
              help="TCP port.")
@click.option("--host", default="127.0.0.1", show_default=True,
              help="Interface to bind (127.0.0.1: this machine only).")
@click.option("--no-browser", is_flag=True, help="Do not open a browser.")
def app(vehicle, study_dir, port, host, no_browser):
    """Interactive decision page: brush the Pareto front, type stiffnesses, see the metrics and
    FRFs live, verify in the nonlinear model, export the design (needs the app extra)."""
    from rollmatch.app import load_study_dir, quick_study, require_dash, serve

    require_dash()
    veh = _vehicle(vehicle) if vehicle else None
    if study_dir is not None:
        data = load_study_dir(study_dir, veh)
    else:
        veh = veh or _vehicle("paper-sedan")
        click.echo(f"no --study-dir: running a quick study of {veh.name} (pop 40, gen 25) ...")
        t0 = time.perf_counter()
        data = quick_study(veh)
        click.echo(f"quick study done in {time.perf_counter() - t0:.1f} s")
    from rollmatch.core import interrupts

    interrupts.check()  # a Ctrl-C during the quick study ends here
    interrupts.uninstall()  # the server runs until Ctrl-C: Python's own handler stops it
    serve(data, host=host, port=port, open_browser=not no_browser, echo=click.echo)


def main(argv=None):
    """Entry point: run the CLI, turning input errors into one ``error:`` line and exit 2;
    SIGINT and SIGTERM end it at the next safe point (:mod:`rollmatch.core.interrupts`) with
    one ``error: interrupted`` line and exit 130."""
    from rollmatch.core import interrupts

    interrupts.install()
    try:
        cli.main(args=argv, prog_name="rollmatch", standalone_mode=False)
        interrupts.check()  # the command's end is a safe point too
    except InputError as exc:
        if exc.field in _API_TO_OPTION:
            exc = InputError(_API_TO_OPTION[exc.field], exc.value, exc.rule)
        click.echo(f"error: {exc}", err=True)
        sys.exit(2)
    except click.exceptions.NoArgsIsHelpError as exc:
        click.echo(exc.ctx.get_help() if exc.ctx else str(exc))
        sys.exit(0)
    except click.UsageError as exc:
        where = ""
        param = getattr(exc, "param", None)
        if param is not None and getattr(param, "opts", None):
            where = f"{param.opts[0]}: "
        got = ""
        args = list(sys.argv[1:] if argv is None else argv)
        if param is not None and getattr(param, "opts", None):
            for i, a in enumerate(args):
                for o in param.opts:
                    if a == o and i + 1 < len(args):
                        got = f" (got {args[i + 1]!r})"
                    elif a.startswith(o + "="):
                        got = f" (got {a.split('=', 1)[1]!r})"
        msg = " ".join(exc.format_message().split())
        click.echo(f"error: {where}{msg}{got or ' (got ' + repr(' '.join(map(str, args))) + ')'}",
                   err=True)
        sys.exit(2)
    except OSError as exc:  # the file system refused (full, read-only, permissions)
        where = exc.filename or "output"
        click.echo(f"error: {where}: {exc.strerror or exc} (got {type(exc).__name__})", err=True)
        sys.exit(2)
    except (click.Abort, KeyboardInterrupt, interrupts.Interrupted):
        click.echo("error: interrupted (complete files stay as they were; an optimisation "
                   "continues with --resume)", err=True)
        sys.exit(130)
    except click.exceptions.Exit as exc:
        sys.exit(exc.exit_code)
    sys.exit(0)


if __name__ == "__main__":  # pragma: no cover
    main()
