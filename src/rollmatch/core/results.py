"""Result types of rollmatch: data and ``.to_frame()``, no physics (the leaf of the package).

Every result that holds designs carries them along a leading batch axis; :func:`concat` joins
results of the same type computed on chunks of designs.

Also here: the names of the four design variables and of the paper's six metrics (from the
metric registry, :mod:`rollmatch.core.registry`), which every layer uses.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rollmatch.core.conditions import FREQUENCY_HZ
from rollmatch.core.registry import metric, metric_keys

__all__ = [
    "DESIGN_KEYS",
    "DESIGN_UNITS",
    "METRIC_KEYS",
    "METRIC_UNITS",
    "METRIC_SENSE",
    "METRIC_LABELS",
    "DESIGN_LABELS",
    "design_keys",
    "OUTPUTS",
    "Metrics",
    "FrequencyResponse",
    "FRFEstimate",
    "SimulationResult",
    "SuspensionKinematics",
    "SweepResult",
    "OptimizationResult",
    "CalibrationResult",
    "ExploreResult",
    "StudyResult",
    "TestResult",
    "concat",
    "concat_stream",
    "added_metric_keys",
    "test_metric_keys",
]

#: the design variables, file units (``pareto.csv`` columns, ``designs`` rows)
DESIGN_KEYS = (
    "front_spring_n_per_mm",
    "rear_spring_n_per_mm",
    "front_bar_nm_per_rad",
    "rear_bar_nm_per_rad",
)
DESIGN_UNITS = dict(zip(DESIGN_KEYS, ("N/mm", "N/mm", "N·m/rad", "N·m/rad"), strict=True))

#: the paper's six metrics (eq. 61) in their order, from the metric registry
METRIC_KEYS = metric_keys(objective=True)
METRIC_UNITS = {k: metric(k).unit for k in METRIC_KEYS}
#: short labels with units (figures, tables, the app)
METRIC_LABELS = {k: metric(k).label for k in METRIC_KEYS}
#: labels of the four design variables with their file units
DESIGN_LABELS = {
    "front_spring_n_per_mm": "front spring [N/mm]",
    "rear_spring_n_per_mm": "rear spring [N/mm]",
    "front_bar_nm_per_rad": "front bar [N·m/rad]",
    "rear_bar_nm_per_rad": "rear bar [N·m/rad]",
}
#: +1 minimise, −1 maximise (paper eq. 61)
METRIC_SENSE = {k: metric(k).sense for k in METRIC_KEYS}

#: the responses of every frequency response, per rad of steering-wheel angle
OUTPUTS = ("yaw_rate", "roll", "sideslip", "lateral_acceleration")


def test_metric_keys(m: Metrics) -> list[str]:
    """The keys of ``m.extra`` that are metrics of the standard tests (an optimisation's extra
    objectives and limited metrics), in registration order."""
    return [k for k in metric_keys() if k in m.extra and metric(k).procedure != "sine"]


def added_metric_keys(m: Metrics) -> list[str]:
    """The keys of the added (registered) metrics that ``m`` carries, in registration order."""
    from rollmatch.core.registry import metric_keys as keys

    return [k for k in keys(added=True) if k in m.extra]


def _pick(a, design):
    a = np.asarray(a)
    return a if a.ndim <= 1 else a[design]


@dataclass(frozen=True)
class Metrics:
    """The six handling metrics of a batch of designs (arrays of shape (N,) or scalars).

    Attributes
    ----------
    yaw_rate_gain, roll_gain, sideslip_gain, yaw_resonance_hz, ay_delay_s, yaw_ay_delay_s
        See :mod:`rollmatch.metrics.handling` (units in :data:`METRIC_UNITS`).
    status : ndarray of str
        ``"ok"``, ``"no-peak"`` (no interior yaw-rate peak: f4 NaN; at the default
        fidelity also where the describing function jumps near the peak — its fixed point
        does not converge there, so the gain has no smooth maximum) or ``"unstable"`` (a pole
        in the right half-plane: all metrics NaN).
    model : str
        Fidelity that produced them.
    frequency_hz : float
        Metric frequency [Hz].
    extra : dict
        Further per-design quantities (e.g. effective cornering stiffness of the quasi-linear
        model), arrays of the same shape.
    """

    yaw_rate_gain: np.ndarray
    roll_gain: np.ndarray
    sideslip_gain: np.ndarray
    yaw_resonance_hz: np.ndarray
    ay_delay_s: np.ndarray
    yaw_ay_delay_s: np.ndarray
    status: np.ndarray
    model: str = "linear"
    frequency_hz: float = FREQUENCY_HZ
    extra: dict = field(default_factory=dict)

    _SHARED = ("model", "frequency_hz")

    def as_array(self) -> np.ndarray:
        """(N, 6) array of the metrics in :data:`METRIC_KEYS` order."""
        return np.stack([np.asarray(getattr(self, k), dtype=float) for k in METRIC_KEYS], -1)

    def to_frame(self):
        """pandas DataFrame, one row per design, the six keys then ``status`` and extras."""
        import pandas as pd

        cols = {k: np.atleast_1d(getattr(self, k)) for k in METRIC_KEYS}
        cols["status"] = np.atleast_1d(self.status)
        for k, v in self.extra.items():
            cols[k] = np.atleast_1d(v)
        return pd.DataFrame(cols)

    def to_dict(self, index: int | None = None) -> dict:
        """JSON-ready dict of one design (``index``) or of a scalar result; NaN → None.

        Parameters
        ----------
        index : int, optional
            Design to take (default the first, or the only one) [-].
        """

        def pick(v):
            a = np.asarray(v)
            if a.ndim:
                a = a[0 if index is None else index]
            x = a.item()
            return None if isinstance(x, float) and not np.isfinite(x) else x

        out = {k: pick(getattr(self, k)) for k in METRIC_KEYS}
        out["status"] = pick(self.status)
        out["model"] = self.model
        out["frequency_hz"] = self.frequency_hz
        for k, v in self.extra.items():
            out[k] = pick(v)
        return out

    def __getitem__(self, i):
        """Select designs (index, slice or mask) — returns a Metrics of the selection."""
        pick = {k: np.asarray(getattr(self, k))[i] for k in METRIC_KEYS}
        extra = {k: np.asarray(v)[i] for k, v in self.extra.items()}
        return Metrics(
            **pick,
            status=np.asarray(self.status)[i],
            model=self.model,
            frequency_hz=self.frequency_hz,
            extra=extra,
        )


_FRAME_COLUMNS = {
    "yaw_rate": ("yaw_rate_gain_1_per_s", 1.0),
    "roll": ("roll_gain_deg_per_deg", 1.0),
    "sideslip": ("sideslip_gain_deg_per_deg", 1.0),
    "lateral_acceleration": ("ay_gain_m_s2_per_deg", np.pi / 180),
}


def _frf_frame(frequency_hz, responses: dict):
    import pandas as pd

    cols = {"frequency_hz": frequency_hz}
    for key, (col, scale) in _FRAME_COLUMNS.items():
        h = responses[key]
        cols[col] = np.abs(h) * scale
        stem = col.split("_gain")[0]
        cols[f"{stem}_phase_deg"] = np.rad2deg(np.unwrap(np.angle(h)))
    return pd.DataFrame(cols)


@dataclass(frozen=True)
class FrequencyResponse:
    """Complex frequency responses per rad of steering-wheel angle.

    Attributes
    ----------
    frequency_hz : ndarray, shape (F,)
        Frequencies [Hz].
    yaw_rate, roll, sideslip, lateral_acceleration : ndarray, shape (..., F)
        r/δ_sw [1/s], φ/δ_sw [-], β/δ_sw [-], a_y/δ_sw [m/s² per rad].
    model : str
        Fidelity (``"nonlinear-stepped"`` for :func:`rollmatch.stepped_sine`).
    distortion : dict or None
        Stepped sine only: total harmonic distortion (2nd and 3rd harmonic against the first)
        per output, arrays (..., F) [-].
    settled : ndarray of bool or None
        Stepped sine only: whether the response was periodic to the tolerance when measured.
    """

    frequency_hz: np.ndarray
    yaw_rate: np.ndarray
    roll: np.ndarray
    sideslip: np.ndarray
    lateral_acceleration: np.ndarray
    model: str = "linear"
    distortion: dict | None = None
    settled: np.ndarray | None = None

    OUTPUTS = OUTPUTS
    _SHARED = ("frequency_hz", "model")

    def to_frame(self, design: int = 0):
        """Gain and unwrapped phase per steering-wheel degree for one design, as a DataFrame.

        Columns: ``frequency_hz``, then for r, φ, β, a_y the gain (``yaw_rate_gain_1_per_s``,
        ``roll_gain_deg_per_deg``, ``sideslip_gain_deg_per_deg``,
        ``ay_gain_m_s2_per_deg``) and phase in degrees (``*_phase_deg``).

        Parameters
        ----------
        design : int
            Design of a batch to tabulate [-].
        """
        return _frf_frame(self.frequency_hz, {k: _pick(getattr(self, k), design) for k in OUTPUTS})


@dataclass(frozen=True)
class FRFEstimate:
    """Estimated FRFs per rad of steering-wheel angle, arrays (..., F).

    Attributes
    ----------
    frequency_hz : ndarray (F,)
        Frequencies [Hz].
    yaw_rate, roll, sideslip, lateral_acceleration : ndarray, complex
        As in :class:`FrequencyResponse`.
    coherence : dict
        γ² per output, arrays (..., F), in [0, 1] (NaN where not computed).
    method : str
        Estimator (:func:`rollmatch.manoeuvres.spectral.estimate_frf`).
    """

    frequency_hz: np.ndarray
    yaw_rate: np.ndarray
    roll: np.ndarray
    sideslip: np.ndarray
    lateral_acceleration: np.ndarray
    coherence: dict
    method: str = "etfe"

    _SHARED = ("frequency_hz", "method")

    def interpolate(self, frequency_hz: float) -> dict:
        """{output: complex gain (designs...)} at ``frequency_hz`` [Hz], linear between the
        estimate's two neighbouring bins (a :class:`~rollmatch.core.registry.Response`'s
        ``at``)."""
        f = np.asarray(self.frequency_hz, dtype=float)
        if not f[0] <= frequency_hz <= f[-1]:
            from rollmatch.core.errors import InputError

            raise InputError("frequency_hz", frequency_hz,
                             f"must lie within the estimate's {f[0]:g}–{f[-1]:g} Hz")
        j = int(np.clip(np.searchsorted(f, frequency_hz) - 1, 0, f.size - 2))
        w = (frequency_hz - f[j]) / (f[j + 1] - f[j])
        return {k: (1.0 - w) * getattr(self, k)[..., j] + w * getattr(self, k)[..., j + 1]
                for k in OUTPUTS}

    def to_frame(self, design: int = 0):
        """Gain, unwrapped phase [deg] and coherence per output for one design.

        Parameters
        ----------
        design : int
            Design of a batch to tabulate [-].
        """
        df = _frf_frame(self.frequency_hz, {k: _pick(getattr(self, k), design) for k in OUTPUTS})
        stems = {"yaw_rate": "yaw_rate", "roll": "roll", "sideslip": "sideslip",
                 "lateral_acceleration": "ay"}
        for k, stem in stems.items():
            df[f"{stem}_coherence"] = _pick(self.coherence[k], design)
        return df


@dataclass(frozen=True)
class SimulationResult:
    """Time series of a batch of simulations (arrays (N, T) or (T,) for a single design).

    Attributes
    ----------
    time : ndarray (T,)
        [s]
    steer : ndarray (T,)
        Steering-wheel angle δ_sw [rad].
    lateral_velocity, yaw_rate, roll, roll_rate, lateral_acceleration, sideslip : ndarray
        v [m/s], r [rad/s], φ [rad], p [rad/s], a_y = v' + u r [m/s²], β = v/u [rad].
    """

    time: np.ndarray
    steer: np.ndarray
    lateral_velocity: np.ndarray
    yaw_rate: np.ndarray
    roll: np.ndarray
    roll_rate: np.ndarray
    lateral_acceleration: np.ndarray
    sideslip: np.ndarray

    _SHARED = ("time", "steer")
    SIGNALS = ("lateral_velocity", "yaw_rate", "roll", "roll_rate", "lateral_acceleration",
               "sideslip")

    def head(self, n: int) -> SimulationResult:
        """The first ``n`` samples.

        Parameters
        ----------
        n : int
            Number of samples to keep [-].
        """
        return SimulationResult(time=self.time[:n], steer=self.steer[:n],
                                **{k: getattr(self, k)[..., :n] for k in self.SIGNALS})

    def to_frame(self, design: int = 0):
        """pandas DataFrame of one design's time series in engineering units.

        Parameters
        ----------
        design : int
            Design of a batch to tabulate [-].
        """
        import pandas as pd

        return pd.DataFrame(
            {
                "time_s": self.time,
                "steer_deg": np.rad2deg(self.steer),
                "yaw_rate_deg_s": np.rad2deg(_pick(self.yaw_rate, design)),
                "roll_deg": np.rad2deg(_pick(self.roll, design)),
                "sideslip_deg": np.rad2deg(_pick(self.sideslip, design)),
                "ay_m_s2": _pick(self.lateral_acceleration, design),
                "lateral_velocity_m_s": _pick(self.lateral_velocity, design),
            }
        )


@dataclass(frozen=True)
class TestResult:
    """The values of a standard handling test (a registered procedure) for a batch of designs.

    Attributes
    ----------
    procedure : str
        The procedure's name (``step``, ``circular``, ``dwell``).
    model : str
        The fidelity (``linear`` or ``nonlinear``).
    values : dict
        {metric key: ndarray (N,)}: the procedure's metrics (keys, units and senses in the
        metric registry, :func:`rollmatch.core.registry.metric`).
    labels : dict
        {name: ndarray (N,) of str or bool}: per-design verdicts that are not numbers (e.g.
        ``limit_axle``, ``passed``).
    series : dict
        {name: ndarray (N, T)}: the time histories or the curve the values come from,
        sampled at ``axis``; units in the names.
    axis : ndarray (T,) or (N, T)
        Time [s] of the time histories, or the lateral acceleration [g] of the curve.
    settings : dict
        The procedure's settings as run (file units).
    notes : dict
        {metric key: ndarray (N,) of str}: why a value is weak or missing ("" where it is
        not), printed beside it.
    """

    __test__ = False  # not a pytest class

    procedure: str
    model: str
    values: dict
    labels: dict = field(default_factory=dict)
    series: dict = field(default_factory=dict)
    axis: np.ndarray = None
    settings: dict = field(default_factory=dict)
    notes: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return int(np.size(next(iter(self.values.values())))) if self.values else 0

    def to_frame(self):
        """pandas DataFrame, one row per design: the values, then the labels, then a ``note``
        column joining the notes."""
        import pandas as pd

        cols = {k: np.atleast_1d(np.asarray(v, dtype=float)) for k, v in self.values.items()}
        cols.update({k: np.atleast_1d(v) for k, v in self.labels.items()})
        n = len(self)
        notes = [
            "; ".join(f"{k}: {v[i]}" for k, v in self.notes.items() if np.atleast_1d(v)[i])
            for i in range(n)
        ]
        cols["note"] = notes
        return pd.DataFrame(cols)

    def series_frame(self, design: int = 0):
        """pandas DataFrame of one design's time histories (or curve).

        Parameters
        ----------
        design : int
            Design of the batch [-].
        """
        import pandas as pd

        ax = np.asarray(self.axis)
        first = "time_s" if self.procedure != "circular" else "lateral_acceleration_g"
        cols = {first: ax if ax.ndim == 1 else ax[design]}
        for k, v in self.series.items():
            v = np.asarray(v)
            cols[k] = v if v.ndim == 1 else v[design]
        return pd.DataFrame(cols)

    def to_dict(self, index: int = 0) -> dict:
        """JSON-ready dict of one design: values (NaN → None), labels, notes, settings."""
        def num(x):
            x = float(np.atleast_1d(x)[index])
            return x if np.isfinite(x) else None

        def lab(x):
            x = np.atleast_1d(x)[index]
            return x.item() if hasattr(x, "item") else x

        return {
            "procedure": self.procedure,
            "model": self.model,
            "settings": dict(self.settings),
            "values": {k: num(v) for k, v in self.values.items()},
            "labels": {k: lab(v) for k, v in self.labels.items()},
            "notes": {k: str(np.atleast_1d(v)[index]) for k, v in self.notes.items()
                      if np.atleast_1d(v)[index]},
        }


@dataclass(frozen=True)
class SweepResult:
    """Outcome of :func:`rollmatch.sine_sweep`.

    Attributes
    ----------
    simulation : SimulationResult or None
        Time series over the record (the ring-down tail cut off); None with ``metrics_only``.
    frf : FRFEstimate or None
        Estimated FRFs with coherence (from the record plus tail); None with ``metrics_only``.
    metrics : Metrics
        The six metrics from the estimated FRFs.
    sweep : SineSweep
        The input used.
    """

    simulation: SimulationResult | None
    frf: FRFEstimate | None
    metrics: Metrics
    sweep: object

    _SHARED = ("sweep",)

    def to_frame(self):
        """The metrics, one row per design."""
        return self.metrics.to_frame()


def design_keys(settings: dict) -> tuple:
    """The names of a study's design columns: its ``variables`` (vehicle-file paths, a study
    file's ``[variables]``) or the paper's four design keys.

    Parameters
    ----------
    settings : dict
        An optimisation's settings (:attr:`OptimizationResult.settings`).
    """
    return tuple(settings.get("variables") or DESIGN_KEYS)


@dataclass(frozen=True)
class OptimizationResult:
    """Outcome of :func:`rollmatch.optimize`.

    Attributes
    ----------
    designs : ndarray (P, n)
        Pareto-optimal feasible designs (file units), non-dominated among themselves; their
        columns the paper's four stiffnesses or the study's ``variables``.
    objectives : ndarray (P, 6)
        Their objective vectors (f4 negated).
    metrics : Metrics
        Their six metrics (band-averaged where the objectives are).
    hypervolume : list of float
        Normalised hypervolume of the feasible non-dominated set after each generation.
    settings : dict
        Algorithm, population, generations, seed, model, bounds, constraints, band.
    seconds : float
        Wall time of the optimisation [s].
    n_evaluations : int
        Objective evaluations [-].
    """

    designs: np.ndarray
    objectives: np.ndarray
    metrics: Metrics
    hypervolume: list
    settings: dict
    seconds: float
    n_evaluations: int

    def to_frame(self):
        """The Pareto set as ``pareto.csv``: the designs, the six metrics (combined over the
        load cases, if any), then any added metric (:func:`rollmatch.register_metric`) and
        each case's metrics (``<metric>@<case>``)."""
        import pandas as pd

        df = pd.DataFrame(self.designs, columns=list(design_keys(self.settings)))
        for i, k in enumerate(METRIC_KEYS):
            df[k] = np.asarray(self.metrics.as_array())[:, i]
        named = [k for k in (*self.settings.get("objectives", ()),
                             *self.settings.get("constraint_values", {}),
                             *self.settings.get("case_columns", ()))
                 if k in self.metrics.extra]
        for k in dict.fromkeys(added_metric_keys(self.metrics) + test_metric_keys(self.metrics)
                               + named):
            df[k] = np.asarray(self.metrics.extra[k], dtype=float)
        return df


@dataclass(frozen=True)
class CalibrationResult:
    """Outcome of :func:`rollmatch.calibrate`.

    Attributes
    ----------
    vehicle : Vehicle
        The calibrated vehicle.
    parameters : dict
        Fitted values, file units, ``{name: value}``.
    initial : dict
        Starting values.
    bounds : dict
        ``{name: (lower, upper)}``.
    targets : dict
        Target metrics.
    achieved : dict
        Metrics of the calibrated vehicle.
    residuals : dict
        Relative error per target metric (achieved − target)/|target| [-].
    correlation : ndarray
        Parameter correlation matrix (NaN where the Jacobian is rank deficient).
    at_bound : dict
        ``{name: "lower" | "upper" | ""}`` — parameters that ended on a bound.
    cost : float
        ½·Σ residual².
    success : bool
        Whether the solver reports convergence.
    message : str
        The solver's message.
    priors : dict
        ``{name: (typical, spread)}`` used in the fit.
    posterior_sd : dict
        Laplace posterior standard deviation of each fitted parameter (file units).
    checks : dict
        :func:`rollmatch.studies.calibration.vehicle_checks` of the calibrated vehicle.
    limits : dict
        ``{quantity: {"value", "low", "high", "ok"}}`` of the limited derived quantities.
    holdout : list
        Held-out designs: ``{"name", "design", "metrics": {key: {"target", "model",
        "relative_error", "sign_agrees"}}}``.
    """

    vehicle: object
    parameters: dict
    initial: dict
    bounds: dict
    targets: dict
    achieved: dict
    residuals: dict
    correlation: np.ndarray
    at_bound: dict
    cost: float
    success: bool
    message: str
    priors: dict = field(default_factory=dict)
    posterior_sd: dict = field(default_factory=dict)
    checks: dict = field(default_factory=dict)
    limits: dict = field(default_factory=dict)
    holdout: list = field(default_factory=list)

    def to_frame(self):
        """Parameters table: name, initial, fitted, lower, upper, at_bound."""
        import pandas as pd

        return pd.DataFrame(
            {
                "parameter": list(self.parameters),
                "initial": [self.initial[k] for k in self.parameters],
                "fitted": list(self.parameters.values()),
                "lower": [self.bounds[k][0] for k in self.parameters],
                "upper": [self.bounds[k][1] for k in self.parameters],
                "at_bound": [self.at_bound[k] for k in self.parameters],
            }
        )

    def residual_frame(self):
        """Target table: metric, target, achieved, relative error."""
        import pandas as pd

        return pd.DataFrame(
            {
                "metric": list(self.targets),
                "target": list(self.targets.values()),
                "achieved": [self.achieved[k] for k in self.targets],
                "relative_error": [self.residuals[k] for k in self.targets],
            }
        )


@dataclass(frozen=True)
class ExploreResult:
    """Outcome of :func:`rollmatch.explore`: where the table is and what it took.

    Attributes
    ----------
    path : Path
        The Parquet or CSV table, one row per design.
    n_designs : int
        Rows [-].
    seconds : float
        Wall time [s].
    designs_per_second : float
        Throughput [1/s].
    chunks : int
        Chunks evaluated [-].
    resumed_chunks : int
        Chunks taken from an interrupted run [-].
    backend : str
        Where the chunks ran.
    """

    path: Path
    n_designs: int
    seconds: float
    designs_per_second: float
    chunks: int
    resumed_chunks: int
    backend: str

    def to_frame(self):
        """Load the whole table (pandas; for large files prefer reading columns)."""
        import pandas as pd

        if self.path.suffix == ".parquet":
            return pd.read_parquet(self.path)
        return pd.read_csv(self.path)


@dataclass(frozen=True)
class SuspensionKinematics:
    """Outcome of :func:`rollmatch.suspension_kinematics`: the curves of the axles that have
    hardpoints, in file units (mm, deg).

    Attributes
    ----------
    curves : pandas.DataFrame
        One row per axle and wheel travel (``axle``, ``travel_mm``, camber, toe, track change,
        wheel-centre path, spring/damper lengths and motion ratios, instant and roll centres,
        screw axis).
    roll : pandas.DataFrame
        One row per axle and body roll angle (opposite-wheel travel): ``roll_deg``, mean steer,
        roll steer, inclination, roll camber and the roll centre of the two wheels' force lines.
    roll_stiffness : pandas.DataFrame
        Axle roll stiffness against the bar and the spring, each scaled 0.5–2× of the vehicle's
        (the paper's Fig. 6–7): ``axle``, ``varied`` (bar/spring), ``value`` (N·m/rad or N/mm),
        ``suspension_nm_per_rad`` (spring + bar) and ``axle_nm_per_rad`` (tyres in series).
    summary : dict
        Per axle: type, the lumped values the vehicle uses (derived at design height), camber
        gain and bump steer at design, and for a double wishbone the paper's eq. 5 motion ratio
        beside the 3-D one.
    """

    curves: object
    roll: object
    roll_stiffness: object
    summary: dict

    def to_frame(self):
        """The travel curves (:attr:`curves`)."""
        return self.curves

    #: (label, summary key, format) of :meth:`summary_markdown`'s rows
    SUMMARY_ROWS = (
        ("spring motion ratio [-]", "spring_motion_ratio", "{:.4f}"),
        ("damper motion ratio [-]", "damper_motion_ratio", "{:.4f}"),
        ("eq. 5 motion ratio (paper) [-]", "eq5_motion_ratio", "{:.4f}"),
        ("roll-centre height [mm]", "roll_center_height_mm", "{:.1f}"),
        ("roll steer [rad/rad] (+ understeer)", "roll_steer", "{:+.4f}"),
        ("roll camber [rad/rad]", "roll_camber", "{:.3f}"),
        ("camber gain [deg/mm]", "camber_gain_deg_per_mm", "{:+.4f}"),
        ("bump steer [deg/mm] (+ toe-in)", "bump_steer_deg_per_mm", "{:+.5f}"),
    )

    def summary_rows(self):
        """The summary as (label, value text per axle) rows."""
        return [(label, [fmt.format(self.summary[ax][key]) if key in self.summary[ax] else "-"
                         for ax in self.summary]) for label, key, fmt in self.SUMMARY_ROWS]

    def summary_markdown(self) -> str:
        """The summary as a Markdown table (what ``docs/kinematics.md`` shows)."""
        head = [f"{ax} ({v['type']})" for ax, v in self.summary.items()]
        lines = ["| at design height | " + " | ".join(head) + " |",
                 "|---|" + "---|" * len(head)]
        lines += [f"| {label} | " + " | ".join(vals) + " |" for label, vals in self.summary_rows()]
        return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class StudyResult:
    """Outcome of :func:`rollmatch.run_study`: everything the report renders and the CLI prints.

    Attributes
    ----------
    vehicle : Vehicle
        The baseline vehicle.
    command : str
        ``"run"`` (the whole study) or ``"optimize"`` (optimisation and compromise only).
    optimization : OptimizationResult
        The Pareto set and the run's settings.
    selection : dict
        The compromise: ``method``, ``weights``, ``index`` (row of the Pareto set) and the
        index each method picks (``alternatives``).
    baseline_metrics : Metrics
        The baseline evaluated exactly as the objectives are (same model, frequency, band).
    design_names : tuple of str
        Names of the compared designs (baseline, compromise, and with the paper's four
        variables the ±20 % designs); empty for ``"optimize"``.
    designs : ndarray (D, n)
        Their design variables (file units; the paper's four stiffnesses by default).
    metrics : dict
        ``{model: Metrics}`` of the compared designs (objective model and nonlinear sweep).
    tables : pandas.DataFrame or None
        Table 3 (values) and Table 4 (% vs baseline), long format, with the paper's rows.
    design_frf : FrequencyResponse or None
        FRFs of the compared designs (objective model, or quasi-linear for a nonlinear study).
    baseline_frf : dict
        ``{model: FrequencyResponse}`` of the baseline, linear and quasi-linear.
    baseline : dict
        Baseline summary: roll-stiffness chain [N·m/rad], front share, roll gradient [deg/g],
        metrics per fidelity.
    timings : dict
        Wall time per stage [s].
    study : str
        The study the options came from (``"default"``, ``"paper"``, a file, or ``"custom"``).
    stepped_frf : FrequencyResponse or None
        Stepped-sine FRF points of the compared designs (nonlinear model).
    standard_tests : dict
        ``{procedure: TestResult}`` of the baseline and the compromise (step steer,
        steady-state circular, sine with dwell); empty for ``"optimize"``.
    case_metrics : dict
        ``{case name: {model: Metrics}}`` of the compared designs in every load case (the
        objective model and the nonlinear sweep; ``run`` with [[cases]], else empty). The
        tables, FRFs and standard tests above are the first case's.
    """

    vehicle: object
    command: str
    optimization: OptimizationResult
    selection: dict
    baseline_metrics: Metrics
    design_names: tuple = ()
    designs: np.ndarray | None = None
    metrics: dict = field(default_factory=dict)
    tables: object = None
    design_frf: FrequencyResponse | None = None
    baseline_frf: dict = field(default_factory=dict)
    baseline: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)
    study: str = "custom"
    stepped_frf: FrequencyResponse | None = None
    standard_tests: dict = field(default_factory=dict)
    case_metrics: dict = field(default_factory=dict)

    @property
    def compromise(self) -> np.ndarray:
        """The compromise design (file units)."""
        return self.optimization.designs[self.selection["index"]]

    @property
    def compromise_metrics(self) -> Metrics:
        """The compromise's metrics (objective model, as on the Pareto set)."""
        return self.optimization.metrics[self.selection["index"]]

    def to_frame(self):
        """Table 3/4 in long format (``run``), or the Pareto set (``optimize``)."""
        return self.tables if self.tables is not None else self.optimization.to_frame()


def concat(parts):
    """Join results of one type computed on consecutive chunks of designs.

    Per-design arrays are concatenated along the batch axis (the first); fields that all
    chunks share (frequencies, time, model name, input) are taken from the first part.

    Parameters
    ----------
    parts : sequence of Metrics, FrequencyResponse, FRFEstimate, SimulationResult or
        SweepResult
        Results of consecutive chunks, all of one type.

    Returns
    -------
    The joined result, of the type of the parts.
    """
    parts = list(parts)
    if not parts:
        raise ValueError("concat needs at least one result")
    first = parts[0]
    kind = type(first)
    if any(type(p) is not kind for p in parts):
        raise TypeError(f"concat: all parts must be {kind.__name__}")
    shared = getattr(kind, "_SHARED", ())
    values = {}
    for f in dataclasses.fields(kind):
        vals = [getattr(p, f.name) for p in parts]
        if f.name in shared or vals[0] is None:
            values[f.name] = vals[0]
        elif isinstance(vals[0], dict):
            values[f.name] = {k: np.concatenate([v[k] for v in vals]) for k in vals[0]}
        elif dataclasses.is_dataclass(vals[0]):
            values[f.name] = concat(vals)
        else:
            values[f.name] = np.concatenate(vals)
    return kind(**values)


def concat_stream(parts, n):
    """:func:`concat` of Metrics computed chunk by chunk from an iterator, into arrays of the
    final length ``n`` allocated on the first chunk: each chunk is copied in and released
    before the next is computed, so the peak memory is the result plus one chunk (not twice
    the result, as joining a list of parts needs).

    Parameters
    ----------
    parts : iterable of Metrics
        Results of consecutive chunks of a one-dimensional batch of ``n`` designs.
    n : int
        Total number of designs.

    Returns
    -------
    Metrics
    """
    kind = Metrics
    shared = kind._SHARED
    store, first, i0 = {}, None, 0

    def put(key, v, table):
        a = table.get(key)
        if a is None:
            a = table[key] = np.empty((n,) + np.shape(v)[1:], dtype=np.asarray(v).dtype)
        elif not np.can_cast(np.asarray(v).dtype, a.dtype, casting="safe"):
            a = table[key] = a.astype(np.result_type(a, v))  # e.g. a wider status string
        a[i0 : i0 + len(v)] = v

    for p in parts:
        if type(p) is not kind:
            raise TypeError(f"concat_stream: all parts must be {kind.__name__}")
        first = p if first is None else first
        m = None
        for f in dataclasses.fields(kind):
            v = getattr(p, f.name)
            if f.name in shared or v is None:
                continue
            if isinstance(v, dict):
                sub = store.setdefault(f.name, {})
                for k, vk in v.items():
                    put(k, vk, sub)
                    m = len(vk)
            else:
                put(f.name, v, store)
                m = len(v)
        i0 += m
    if first is None:
        raise ValueError("concat_stream needs at least one result")
    if i0 != n:
        raise ValueError(f"concat_stream: the parts hold {i0} designs, not {n}")
    values = {f.name: getattr(first, f.name) if f.name in shared or getattr(first, f.name) is None
              else store[f.name] for f in dataclasses.fields(kind)}
    return kind(**values)
