"""Multi-objective optimisation of the four stiffnesses (paper §9.2–9.3, eq. 61) with pymoo.

Design variables (file units): front spring [N/mm], rear spring [N/mm], front bar [N·m/rad],
rear bar [N·m/rad]; default bounds 0.5×–2× the vehicle's own values. Objectives: the six
metrics, f4 maximised (its objective is −f4). One vectorised evaluation per generation.

No NaN ever reaches the optimiser:

* a design without an interior yaw-rate peak gets f4 = 0 Hz (objective 0, worse than any real
  resonance) — "no resonance in (0, 4] Hz" ranks as the worst resonance;
* an unstable design (a pole in the right half-plane) gets the objective vector
  ``UNSTABLE_PENALTY`` and violates the constraint ``stable`` (G = 1 > 0), so pymoo ranks it
  behind every feasible design.

Optional constraints (G ≤ 0 feasible): ride frequency band per axle, rear/front ride-frequency
ratio band, maximum roll gradient [deg/g], minimum understeer gradient [deg/g of road-wheel
angle], band of the front share of roll stiffness.

Band objectives (the paper's future work (5)): with ``band_hz = (f_lo, f_hi)`` the gains and
delays are averaged over 9 frequencies evenly spaced on the band instead of taken at 0.5 Hz.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pymoo.core.problem import Problem

from rollmatch.core.conditions import AMPLITUDE_DEG, FREQUENCY_HZ, SPEED_KMH
from rollmatch.core.errors import InputError
from rollmatch.core.interrupts import check as check_interrupt
from rollmatch.core.results import METRIC_KEYS, METRIC_SENSE, Metrics, OptimizationResult
from rollmatch.inputs.design_space import paper_space

__all__ = [
    "CONSTRAINED_QUANTITY",
    "Constraints",
    "OptimizationResult",
    "evaluate_objectives",
    "procedure_values",
    "optimize",
    "ALGORITHMS",
    "UNSTABLE_PENALTY",
    "StiffnessProblem",
    "save_checkpoint",
    "load_checkpoint",
    "checkpoint_generations",
    "violations",
    "CHECKPOINT_FORMAT",
]

ALGORITHMS = ("nsga2", "nsga3")
UNSTABLE_PENALTY = 1e3


#: physical ranges of the constraint limits: ride frequency [Hz], frequency ratio and roll share
#: [-], roll and understeer gradients [deg/g]
_BAND_RANGES = {
    "ride_frequency_front_hz": (0.0, 10.0),
    "ride_frequency_rear_hz": (0.0, 10.0),
    "ride_frequency_ratio": (0.0, 10.0),
    "front_roll_share": (0.0, 1.0),
}
_LIMIT_RANGES = {
    "roll_gradient_max_deg_per_g": (0.0, 30.0),
    "understeer_gradient_min_deg_per_g": (-10.0, 30.0),
}


@dataclass(frozen=True)
class Constraints:
    """Optional design constraints (None: not applied).

    Parameters
    ----------
    ride_frequency_front_hz, ride_frequency_rear_hz : tuple of float, optional
        Allowed (low, high) ride frequency of a front / rear corner [Hz].
    ride_frequency_ratio : tuple of float, optional
        Allowed (low, high) rear/front ride-frequency ratio [-].
    roll_gradient_max_deg_per_g : float, optional
        Maximum steady-state roll gradient [deg/g].
    understeer_gradient_min_deg_per_g : float, optional
        Minimum understeer gradient of the road-wheel angle in the small-amplitude limit (the
        linear model, a property of the chassis) [deg/g] (> 0: understeer).
    front_roll_share : tuple of float, optional
        Allowed (low, high) front share of the total roll stiffness [-].
    metrics : tuple, optional
        Limits on any registered metric, ``((key, low, high), ...)`` with ``low`` or ``high``
        None where open, in the metric's unit (e.g. ``("max_lateral_acceleration_g", 0.85,
        None)``): a standard test's value is computed by its procedure for every design.
    part_stress : tuple of str, optional
        Parts given by their geometry whose largest shear stress must stay within their
        ``allowed_stress_mpa`` (``("front.antiroll_bar", ...)``; :func:`optimize` adds every
        varied part that states one).
    """

    ride_frequency_front_hz: tuple | None = None
    ride_frequency_rear_hz: tuple | None = None
    ride_frequency_ratio: tuple | None = None
    roll_gradient_max_deg_per_g: float | None = None
    understeer_gradient_min_deg_per_g: float | None = None
    front_roll_share: tuple | None = None
    metrics: tuple = ()
    part_stress: tuple = ()

    def __post_init__(self):
        for name, (lo_, hi_) in _BAND_RANGES.items():
            v = getattr(self, name)
            if v is None:
                continue
            ok = (
                isinstance(v, list | tuple)
                and len(v) == 2
                and all(isinstance(x, int | float) and not isinstance(x, bool)
                        and np.isfinite(x) for x in v)
                and lo_ <= v[0] < v[1] <= hi_
            )
            if not ok:
                raise InputError(f"constraints.{name}", v,
                                 f"must be [low, high] with {lo_:g} <= low < high <= {hi_:g}")
        for name, (lo_, hi_) in _LIMIT_RANGES.items():
            v = getattr(self, name)
            if v is None:
                continue
            if not (isinstance(v, int | float) and not isinstance(v, bool) and np.isfinite(v)
                    and lo_ <= v <= hi_):
                raise InputError(f"constraints.{name}", v, f"must be a number in [{lo_:g}, {hi_:g}]")
        from rollmatch.core.registry import metric

        clean = []
        for entry in self.metrics:
            if not (isinstance(entry, list | tuple) and len(entry) == 3):
                raise InputError("constraints.metrics", entry, "must be (key, low, high)")
            key, low, high = entry
            metric(key, f"constraints.{key}")
            for v in (low, high):
                if v is not None and not (isinstance(v, int | float) and not isinstance(v, bool)
                                          and np.isfinite(v)):
                    raise InputError(f"constraints.{key}", [low, high],
                                     "limits must be finite numbers (or open)")
            if low is None and high is None:
                raise InputError(f"constraints.{key}", [low, high], "needs a min or a max")
            if low is not None and high is not None and not low < high:
                raise InputError(f"constraints.{key}", [low, high], "must have min < max")
            clean.append((key, None if low is None else float(low),
                          None if high is None else float(high)))
        object.__setattr__(self, "metrics", tuple(clean))

    @property
    def names(self) -> list[str]:
        """Names of the active constraint functions (``stable`` always first)."""
        out = ["stable"]
        for name in ("ride_frequency_front_hz", "ride_frequency_rear_hz", "ride_frequency_ratio",
                     "front_roll_share"):
            if getattr(self, name) is not None:
                out += [f"{name}_low", f"{name}_high"]
        for name in ("roll_gradient_max_deg_per_g", "understeer_gradient_min_deg_per_g"):
            if getattr(self, name) is not None:
                out.append(name)
        for key, low, high in self.metrics:
            out += ([f"{key}_min"] if low is not None else []) + (
                [f"{key}_max"] if high is not None else [])
        out += [f"{p}_stress" for p in self.part_stress]
        return out

    @property
    def metric_keys(self) -> tuple:
        """The registered metrics that the constraints limit."""
        return tuple(k for k, _, _ in self.metrics)


def with_part_stress(vehicle, constraints: Constraints, space) -> Constraints:
    """``constraints`` with a stress limit for every part ``space`` varies that states its
    ``allowed_stress_mpa`` (a part on offer keeps within it).

    Parameters
    ----------
    vehicle : Vehicle
        The study's vehicle (its ``parts``).
    constraints : Constraints
        The study's constraints.
    space : DesignSpace
        The design variables.
    """
    from rollmatch.inputs.vehicle import PART_KEYS

    varied = {tuple(k.split(".")[:2]) for k in space.keys
              if len(k.split(".")) >= 2 and k.split(".")[1] in PART_KEYS}
    limited = tuple(sorted(f"{ax}.{part}" for ax, part in varied
                           if f"{ax}.{part}" not in constraints.part_stress
                           and ((vehicle.parts or {}).get(ax) or {}).get(part, {}).get(
                               "allowed_stress_mpa") is not None))
    if not limited:
        return constraints
    return dataclasses.replace(constraints, part_stress=constraints.part_stress + limited)


def violations(vehicle, constraints: Constraints, *, speed_kmh=SPEED_KMH, **opts) -> list:
    """The constraints the vehicle's own design violates: (name, its value, the limit) each,
    in the constraints' order (what an infeasible study names).

    Parameters
    ----------
    vehicle : Vehicle
        One design (its file's).
    constraints : Constraints
        The study's constraints.
    speed_kmh : float
        Forward speed [km/h].
    **opts
        The study's other manoeuvre options (``frequency_hz``, ``amplitude_deg``, ``model``,
        ``objectives``, ``procedures``, ``band_hz``).
    """
    from rollmatch.studies.characteristics import vehicle_characteristics

    X = np.asarray(vehicle.design(), dtype=float).reshape(1, 4)
    _, G, m = evaluate_objectives(vehicle, X, constraints=constraints, speed_kmh=speed_kmh,
                                  **opts)
    v = vehicle_characteristics(vehicle, speed_kmh=speed_kmh, quasi_linear=False).to_dict()
    c = constraints
    limits = {"stable": ("status", str(np.atleast_1d(m.status)[0]), "not unstable")}
    for name in ("ride_frequency_front_hz", "ride_frequency_rear_hz", "ride_frequency_ratio",
                 "front_roll_share"):
        if getattr(c, name) is not None:
            lo, hi = getattr(c, name)
            limits[f"{name}_low"] = (name, v[name], f">= {lo:g}")
            limits[f"{name}_high"] = (name, v[name], f"<= {hi:g}")
    if c.roll_gradient_max_deg_per_g is not None:
        limits["roll_gradient_max_deg_per_g"] = ("roll_gradient_deg_per_g",
                                                 v["roll_gradient_deg_per_g"],
                                                 f"<= {c.roll_gradient_max_deg_per_g:g}")
    if c.understeer_gradient_min_deg_per_g is not None:
        limits["understeer_gradient_min_deg_per_g"] = (
            "understeer_gradient_linear_deg_per_g", v["understeer_gradient_linear_deg_per_g"],
            f">= {c.understeer_gradient_min_deg_per_g:g}")
    for key, lo, hi in c.metrics:
        val = m.extra.get(key, getattr(m, key, np.nan))
        val = float(np.atleast_1d(val)[0])
        if lo is not None:
            limits[f"{key}_min"] = (key, val, f">= {lo:g}")
        if hi is not None:
            limits[f"{key}_max"] = (key, val, f"<= {hi:g}")
    out = []
    for name, g in zip(c.names, G[0], strict=True):
        if g > 0:
            q, val, lim = limits.get(name, (name, np.nan, "?"))
            out.append((name, q, val, lim))
    return out


#: the vehicle characteristic (:func:`rollmatch.studies.characteristics.
#: vehicle_characteristics`' key) that each of the fixed constraints limits
CONSTRAINED_QUANTITY = {
    "ride_frequency_front_hz": "ride_frequency_front_hz",
    "ride_frequency_rear_hz": "ride_frequency_rear_hz",
    "ride_frequency_ratio": "ride_frequency_ratio",
    "front_roll_share": "front_roll_share",
    "roll_gradient_max_deg_per_g": "roll_gradient_deg_per_g",
    "understeer_gradient_min_deg_per_g": "understeer_gradient_linear_deg_per_g",
}


def _constraint_values(vehicle, constraints: Constraints, stable, speed_kmh, values=None):
    """G (N, n_constr), feasible where all <= 0; the constrained quantities are those of
    :func:`rollmatch.studies.characteristics.vehicle_characteristics` (the understeer gradient
    its small-amplitude one, a property of the chassis)."""
    n = np.shape(stable)[0]
    cols = [np.where(stable, -1.0, 1.0)]
    c = constraints
    if len(c.names) == 1:
        return np.stack(cols, axis=1)
    tail = _metric_limits(c, values, n) + _stress_limits(vehicle, c, n)
    if not any(getattr(c, f.name) is not None for f in dataclasses.fields(c)
               if f.name not in ("metrics", "part_stress")):
        return np.stack(cols + tail, axis=1)
    from rollmatch.studies.characteristics import vehicle_characteristics

    v = vehicle_characteristics(vehicle, speed_kmh=speed_kmh, quasi_linear=False).values

    def band(x, lohi):
        x = np.broadcast_to(x, (n,))
        return [(lohi[0] - x) / max(lohi[0], 1e-9), (x - lohi[1]) / lohi[1]]

    q = {name: np.broadcast_to(v[key], (n,)) for name, key in CONSTRAINED_QUANTITY.items()}
    for name in ("ride_frequency_front_hz", "ride_frequency_rear_hz", "ride_frequency_ratio",
                 "front_roll_share"):
        if getattr(c, name) is not None:
            cols += band(q[name], getattr(c, name))
    if c.roll_gradient_max_deg_per_g is not None:
        lim = c.roll_gradient_max_deg_per_g
        cols.append(np.minimum((q["roll_gradient_max_deg_per_g"] - lim) / abs(lim), 1e6))
    if c.understeer_gradient_min_deg_per_g is not None:
        lim = c.understeer_gradient_min_deg_per_g
        cols.append((lim - q["understeer_gradient_min_deg_per_g"]) / max(abs(lim), 0.1))
    cols += tail
    return np.stack([np.broadcast_to(x, (n,)) for x in cols], axis=1)


def _stress_limits(vehicle, c, n):
    """G columns of the parts' stresses against their allowed stress (τ/τ_allowed − 1)."""
    from rollmatch.studies.characteristics import part_stress

    cols = []
    for name in c.part_stress:
        ax, part = name.split(".")
        spec = ((vehicle.parts or {}).get(ax) or {}).get(part)
        if spec is None:  # the part's rate is set by hand in these designs: nothing to limit
            cols.append(np.full(n, -1.0))
            continue
        tau = np.broadcast_to(part_stress(vehicle, ax, part), (n,))
        cols.append(tau / (spec["allowed_stress_mpa"] * 1e6) - 1.0)
    return cols


def _metric_limits(c, values, n):
    """G columns of the limits on registered metrics (NaN: the test could not run: violated)."""
    cols = []
    for key, low, high in c.metrics:
        x = np.broadcast_to(np.asarray(values[key], dtype=float), (n,))
        for lim, sign in ((low, -1.0), (high, 1.0)):
            if lim is None:
                continue
            g = sign * (x - lim) / max(abs(lim), 1e-9)
            cols.append(np.where(np.isfinite(g), np.minimum(g, 1e6), 1.0))
    return cols


def procedure_values(vehicle, designs, keys, procedures=None):
    """The values of registered metrics of the standard tests for N designs, each procedure
    run once (the sine's metrics are :func:`rollmatch.handling_metrics`' and not here).

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle.
    designs : ndarray (N, 4) or None
        Design rows (file units); None: the designs of a batch of vehicles (``vehicle``).
    keys : sequence of str
        Metric keys (registered, of procedures other than the sine).
    procedures : dict, optional
        ``{procedure: {setting: value}}``, the study file's ``[procedures.NAME]`` tables.

    Returns
    -------
    dict
        ``{key: ndarray (N,)}``; NaN where a design cannot run the test.
    """
    from rollmatch.core.registry import metric, procedure

    by = {}
    for k in keys:
        by.setdefault(metric(k).procedure, []).append(k)
    out = {}
    for name, ks in by.items():
        res = procedure(name).run(vehicle, designs, strict=False,
                                  **dict((procedures or {}).get(name, {})))
        for k in ks:
            out[k] = np.asarray(res.values[k], dtype=float)
    return out


def _band_metrics(vehicle, designs, model, speed_kmh, band_hz, amplitude_deg, frequency_hz):
    """Metrics averaged over a band (gains, delays), f4 unchanged."""
    from rollmatch.analysis import handling_metrics

    freqs = np.linspace(band_hz[0], band_hz[1], 9)
    ms = [handling_metrics(vehicle, designs, model=model, speed_kmh=speed_kmh, frequency_hz=f,
                           amplitude_deg=amplitude_deg) for f in freqs]
    arr = np.stack([m.as_array() for m in ms])
    out = {k: np.mean(arr[:, :, i], axis=0) for i, k in enumerate(METRIC_KEYS)}
    ref = handling_metrics(vehicle, designs, model=model, speed_kmh=speed_kmh,
                           frequency_hz=frequency_hz, amplitude_deg=amplitude_deg)
    out["yaw_resonance_hz"] = ref.yaw_resonance_hz
    return Metrics(**out, status=ref.status, model=model, frequency_hz=frequency_hz)


def evaluate_objectives(
    vehicle,
    designs,
    *,
    model="quasi-linear",
    speed_kmh=SPEED_KMH,
    frequency_hz=FREQUENCY_HZ,
    amplitude_deg=AMPLITUDE_DEG,
    band_hz=None,
    constraints: Constraints | None = None,
    objectives=(),
    procedures=None,
    space=None,
    cases=None,
    aggregate="worst",
    case=None,
):
    """Objective matrix F (N, 6 + k), constraint matrix G (N, c) and the metrics of N designs.

    ``space`` (a :class:`~rollmatch.inputs.design_space.DesignSpace`) names the designs'
    columns; default the paper's four stiffnesses. ``cases`` (:class:`~rollmatch.inputs.cases.
    Case`) evaluates every design in each load case: F is their ``aggregate`` (worst, mean,
    weighted), G the worst (every constraint holds in every case), the metrics combined the
    same way, each case's under ``<metric>@<case name>`` in their ``extra``. ``case`` (one
    Case) is added to each design's vehicle after the design's values (a payload adds to a
    varied mass or inertia, it is not overwritten by it); the speed and amplitude stay the
    arguments'.

    F has f4 negated (all minimised) with the module's rules for designs without a peak and
    unstable designs: never NaN. ``objectives`` names k more registered metrics (of the
    standard tests, run with the settings of ``procedures``): their columns are metric ×
    sense, ``UNSTABLE_PENALTY`` where the test cannot run; their values, and those of the
    metrics the constraints limit, are in the metrics' ``extra``.
    """
    from rollmatch.analysis import handling_metrics

    if cases:
        return _evaluate_cases(vehicle, designs, cases, aggregate, model=model,
                               speed_kmh=speed_kmh, frequency_hz=frequency_hz,
                               amplitude_deg=amplitude_deg, band_hz=band_hz,
                               constraints=constraints, objectives=objectives,
                               procedures=procedures, space=space)
    from rollmatch.inputs.cases import apply_case

    general = space is not None and not space.is_paper
    X = np.asarray(designs, dtype=float).reshape(-1, len(space) if general else 4)
    # a general space: the batch of vehicles its designs make, through the file's validation
    invalid = np.zeros(X.shape[0], bool)
    if general:
        varied, invalid = _apply_screened(space, vehicle, X)
        rows = None
        varied = varied if case is None else apply_case(varied, case)
    else:
        vehicle = vehicle if case is None else apply_case(vehicle, case)
        varied, rows = vehicle, X
    if band_hz is None:
        m = handling_metrics(varied, rows, model=model, speed_kmh=speed_kmh,
                             frequency_hz=frequency_hz, amplitude_deg=amplitude_deg)
    else:
        m = _band_metrics(varied, rows, model, speed_kmh, band_hz, amplitude_deg, frequency_hz)
    A = m.as_array().copy()
    stable = np.asarray(m.status) != "unstable"
    A[:, 3] = -np.nan_to_num(A[:, 3], nan=0.0)  # no peak -> f4 = 0 Hz (worst)
    A[~stable] = UNSTABLE_PENALTY
    A = np.where(np.isfinite(A), A, UNSTABLE_PENALTY)
    constraints = constraints or Constraints()
    keys = tuple(dict.fromkeys((*objectives, *constraints.metric_keys)))
    from rollmatch.core.registry import metric as _metric

    sine = [k for k in keys if _metric(k).procedure == "sine"]
    tests = [k for k in keys if k not in sine]
    values = procedure_values(varied, rows, tests, procedures) if tests else {}
    for k in sine:  # the sine's metrics: from the handling metrics just computed
        v = getattr(m, k) if k in METRIC_KEYS else m.extra.get(k)
        if v is None:
            raise InputError(f"constraints.{k}", k, "is not computed at this fidelity")
        values[k] = np.asarray(v, dtype=float)
    if objectives:
        from rollmatch.core.registry import metric

        extra = np.stack([metric(k).sense * values[k] for k in objectives], axis=1)
        extra = np.where(np.isfinite(extra), extra, UNSTABLE_PENALTY)
        extra[~stable] = UNSTABLE_PENALTY
        A = np.concatenate([A, extra], axis=1)
    if tests:
        m = dataclasses.replace(m, extra={**m.extra, **{k: values[k] for k in tests}})
    G = _constraint_values(varied if general else vehicle.with_designs(X), constraints,
                           stable, speed_kmh, values)
    if invalid.any():  # a design that is no car (its linkage or part out of range): infeasible
        A[invalid] = UNSTABLE_PENALTY
        G[invalid, 0] = 1.0
        m = dataclasses.replace(m, status=np.where(invalid, "invalid", np.asarray(m.status)))
    return A, G, m


def _apply_screened(space, vehicle, X):
    """``space.apply(vehicle, X)`` and the designs that are no vehicle (a moved hardpoint whose
    linkage does not close or derives a value out of its range, a part whose rate leaves the
    key's range: all inside the variables' bounds): those rows take the baseline's values
    (so that the batch is a batch of cars) and are returned as ``invalid`` (N,)."""
    try:
        return space.apply(vehicle, X), np.zeros(X.shape[0], bool)
    except InputError:
        pass
    invalid = np.zeros(X.shape[0], bool)
    for i in range(X.shape[0]):  # (only when the batch has such a design)
        try:
            space.apply(vehicle, X[i])
        except InputError:
            invalid[i] = True
    base = np.where(np.isfinite(space.baseline), space.baseline, space.lower)
    return space.apply(vehicle, np.where(invalid[:, None], base, X)), invalid


def _evaluate_cases(vehicle, designs, cases, how, *, speed_kmh, amplitude_deg, **kw):
    """:func:`evaluate_objectives` in every case, combined (its docstring)."""
    from rollmatch.inputs.cases import aggregate

    Fs, Gs, Ms = [], [], []
    for case in cases:
        F, G, m = evaluate_objectives(
            vehicle, designs, case=case,
            speed_kmh=speed_kmh if case.speed_kmh is None else case.speed_kmh,
            amplitude_deg=amplitude_deg if case.amplitude_deg is None else case.amplitude_deg,
            **kw)
        Fs.append(F)
        Gs.append(G)
        Ms.append(m)
    weights = [c.weight for c in cases]
    names = [c.name for c in cases]
    F = aggregate(Fs, how, weights, list(METRIC_KEYS) + list(kw.get("objectives") or ()),
                  names)
    G = np.max(np.stack(Gs), axis=0)
    sense = np.array([METRIC_SENSE[k] for k in METRIC_KEYS], float)  # metric -> objective
    A = aggregate([np.asarray(m.as_array(), float) * sense for m in Ms], how, weights,
                  METRIC_KEYS, names) / sense
    status = np.asarray(Ms[0].status).copy()
    for m in Ms[1:]:
        status = np.where(np.asarray(m.status) == "unstable", "unstable", status)
    extra = dict(Ms[0].extra)
    for case, m in zip(cases, Ms, strict=True):
        for i, k in enumerate(METRIC_KEYS):
            extra[f"{k}@{case.name}"] = np.asarray(m.as_array(), float)[:, i]
    m = dataclasses.replace(Ms[0], **{k: A[:, i] for i, k in enumerate(METRIC_KEYS)},
                            status=status, extra=extra)
    return F, G, m


class StiffnessProblem(Problem):
    """The four stiffnesses → six objectives, vectorised (a module-level class: picklable
    for checkpoints)."""

    def __init__(self, vehicle, lo, hi, opts, constraints, backend=None):
        n_obj = 6 + len(opts.get("objectives", ()))
        super().__init__(n_var=len(lo), n_obj=n_obj, n_ieq_constr=len(constraints.names),
                         xl=lo, xu=hi)
        self.vehicle, self.opts, self.constraints = vehicle, opts, constraints
        self.backend = backend

    def __getstate__(self):  # the backend (a live cluster client) does not travel to workers
        state = self.__dict__.copy()
        state["backend"] = None
        return state

    def _evaluate(self, X, out, *args, **kwargs):
        if self.backend is None or getattr(self.backend, "name", "local") == "local":
            F, G, _ = evaluate_objectives(self.vehicle, X, constraints=self.constraints,
                                          **self.opts)
        else:
            n_parts = max(1, min(len(X), 2 * getattr(self.backend, "n_workers", 2)))
            parts = np.array_split(np.arange(len(X)), n_parts)
            res = self.backend.map(
                _objectives_chunk,
                [(self.vehicle, X[i], self.constraints, self.opts) for i in parts],
            )
            F = np.concatenate([r[0] for r in res])
            G = np.concatenate([r[1] for r in res])
        out["F"] = F
        out["G"] = G


def _objectives_chunk(args):
    """Worker function (picklable): objectives of one chunk of the population."""
    vehicle, X, constraints, opts = args
    F, G, _ = evaluate_objectives(vehicle, X, constraints=constraints, **opts)
    return F, G


def _make_problem(vehicle, lo, hi, opts, constraints, backend=None):
    return StiffnessProblem(vehicle, lo, hi, opts, constraints, backend)


def _algorithm(name, pop, seed, n_obj=6):
    if name == "nsga2":
        from pymoo.algorithms.moo.nsga2 import NSGA2

        return NSGA2(pop_size=pop, seed=seed)
    if name == "nsga3":
        from pymoo.algorithms.moo.nsga3 import NSGA3
        from pymoo.util.ref_dirs import get_reference_directions

        ref = get_reference_directions("energy", n_obj, pop, seed=seed)
        alg = NSGA3(ref_dirs=ref, pop_size=pop, seed=seed)
        return alg
    raise InputError("algorithm", name, f"must be one of {', '.join(ALGORITHMS)}")


# -- data-only checkpoints --------------------------------------------------------------------
#: format of checkpoint files; a file of another format or package version is refused
CHECKPOINT_FORMAT = 2
#: per-individual attributes that the next generation reads (tournament, survival)
_POP_ARRAYS = ("X", "F", "G", "H", "CV")


def _pop_to_arrays(pop, prefix: str) -> tuple[dict, dict]:
    """Arrays (X, F, G, H, CV and the survival's per-individual data) of a pymoo Population.

    pymoo sets the survival's data (rank, crowding, niche, ...) only on some individuals (the
    feasible ones), so every data key is saved with a mask of the individuals that have it.
    """
    if pop is None:
        return {}, {"none": True}
    arrays = {f"{prefix}{k}": np.asarray(pop.get(k), dtype=float) for k in _POP_ARRAYS}
    keys = sorted(set().union(*(ind.data.keys() for ind in pop))) if len(pop) else []
    for k in keys:
        has = np.array([k in ind.data for ind in pop])
        arrays[f"{prefix}has.{k}"] = has
        arrays[f"{prefix}data.{k}"] = np.asarray([float(ind.data[k]) if h else np.nan
                                                  for ind, h in zip(pop, has, strict=True)])
    evaluated = sorted(set().union(*(ind.evaluated or set() for ind in pop))) if len(pop) else []
    ints = [k for k in keys if all(isinstance(ind.data[k], int | np.integer)
                                   for ind in pop if k in ind.data)]
    return arrays, {"data_keys": keys, "int_keys": ints, "evaluated": evaluated}


def _pop_from_arrays(arrays, prefix: str, meta: dict):
    from pymoo.core.population import Population

    if meta.get("none"):
        return None
    pop = Population.new(X=arrays[f"{prefix}X"])
    for k in _POP_ARRAYS[1:]:
        pop.set(k, arrays[f"{prefix}{k}"])
    for k in meta["data_keys"]:
        values, has = arrays[f"{prefix}data.{k}"], arrays[f"{prefix}has.{k}"]
        as_int = k in meta.get("int_keys", ())
        for ind, v, h in zip(pop, values, has, strict=True):
            if h:
                ind.data[k] = int(v) if as_int else np.float64(v)
    for ind in pop:
        ind.evaluated = set(meta["evaluated"])
    return pop


def _inputs_fingerprint(vehicle, settings) -> str:
    """sha256 of everything the optimisation depends on: the vehicle's parameters and tyre,
    the settings (algorithm, sizes, seed, model, bounds, constraints, manoeuvre)."""
    import dataclasses
    import hashlib
    import json

    car = repr(dataclasses.replace(vehicle, name="", source=""))
    text = json.dumps({"vehicle": car, "settings": settings}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def _versions() -> dict:
    from importlib.metadata import version

    return {p: version(p) for p in ("rollmatch", "pymoo", "numpy")}


def save_checkpoint(path, alg, hv, hv_ref, fingerprint) -> None:
    """Write the optimiser's state as data (``.npz``, no pickle), atomically.

    Parameters
    ----------
    path : str or Path
        The checkpoint file.
    alg : pymoo Algorithm
        NSGA-II or NSGA-III after a generation.
    hv : list of float
        Hypervolume per generation so far [-].
    hv_ref : tuple of ndarray or None
        Normalisation of the hypervolume (ideal, nadir of the first feasible front).
    fingerprint : str
        :func:`_inputs_fingerprint` of the run.
    """
    import io
    import json

    from rollmatch.core.io import write_atomic

    arrays, pop_meta = _pop_to_arrays(alg.pop, "pop.")
    meta = {
        "format": CHECKPOINT_FORMAT, "versions": _versions(), "fingerprint": fingerprint,
        "n_iter": int(alg.n_iter), "n_eval": int(alg.evaluator.n_eval),
        "rng": alg.random_state.bit_generator.state, "hypervolume": list(map(float, hv)),
        "pop": pop_meta, "hv_ref": hv_ref is not None,
        "termination": {"perc": float(alg.termination.perc),
                        "force": bool(alg.termination.force_termination)},
    }
    if hv_ref is not None:
        arrays["hv_ref.lo"], arrays["hv_ref.hi"] = (np.asarray(x, float) for x in hv_ref)
    survival = getattr(alg.survival, "norm", None)
    if survival is not None:  # NSGA-III: the normalisation's memory and the survivors' optimum
        meta["norm_none"] = []
        for k in ("ideal_point", "worst_point", "nadir_point", "extreme_points"):
            value = getattr(survival, k)
            if value is None:  # before the first survival with a feasible front
                meta["norm_none"].append(k)
            else:
                arrays[f"norm.{k}"] = np.asarray(value, dtype=float)
        opt_arrays, meta["opt"] = _pop_to_arrays(alg.survival.opt, "opt.")
        arrays.update(opt_arrays)
    buf = io.BytesIO()
    np.savez(buf, meta=np.array(json.dumps(meta)), **arrays)
    write_atomic(path, buf.getvalue(), durable=False)


def checkpoint_generations(path) -> int | None:
    """Generations done in a checkpoint file (None: not a readable rollmatch checkpoint; the
    resume itself then says why).

    Parameters
    ----------
    path : str or Path
        The checkpoint file.
    """
    import json
    import zipfile

    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
        return int(len(meta["hypervolume"]))
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, json.JSONDecodeError,
            TypeError):
        return None


def load_checkpoint(path, alg, fingerprint):
    """Rebuild ``alg`` (set up, not yet run) from a checkpoint; returns (hv, hv_ref).

    Raises :class:`InputError` for a file that is not a rollmatch checkpoint, one of another
    format or package version, or one written for other inputs.

    Parameters
    ----------
    path : str or Path
        The checkpoint file.
    alg : pymoo Algorithm
        A freshly set-up algorithm of the same kind, population size and seed.
    fingerprint : str
        :func:`_inputs_fingerprint` of this run.
    """
    import json
    import zipfile

    where = "--resume"
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        meta = json.loads(str(arrays.pop("meta")))
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
        raise InputError(where, str(path), f"is not a rollmatch checkpoint ({exc}); delete it or "
                         "start without --resume") from None
    if meta.get("format") != CHECKPOINT_FORMAT or meta.get("versions") != _versions():
        raise InputError(where, str(path),
                         f"was written by {meta.get('versions')} (format {meta.get('format')}), "
                         f"this is {_versions()} (format {CHECKPOINT_FORMAT}); start without "
                         "--resume")
    if meta.get("fingerprint") != fingerprint:
        raise InputError(where, str(path), "was written for other inputs (vehicle, settings or "
                         "study file); start without --resume or use the same inputs")
    alg.pop = _pop_from_arrays(arrays, "pop.", meta["pop"])
    alg.n_iter = meta["n_iter"]
    alg.evaluator.n_eval = meta["n_eval"]
    alg.random_state.bit_generator.state = meta["rng"]
    alg.is_initialized = True
    alg.start_time = time.time()
    if "opt" in meta:
        norm = alg.survival.norm
        for k in ("ideal_point", "worst_point", "nadir_point", "extreme_points"):
            setattr(norm, k, None if k in meta["norm_none"] else arrays[f"norm.{k}"])
        alg.survival.opt = _pop_from_arrays(arrays, "opt.", meta["opt"])
    alg._set_optimum()
    # the termination's own state, as saved (update() would count the next generation too)
    alg.termination.perc = meta["termination"]["perc"]
    alg.termination.force_termination = meta["termination"]["force"]
    hv_ref = (arrays["hv_ref.lo"], arrays["hv_ref.hi"]) if meta["hv_ref"] else None
    return list(meta["hypervolume"]), hv_ref


def _feasible_front(algorithm):
    pop = algorithm.pop
    F, G, X = pop.get("F"), pop.get("G"), pop.get("X")
    feas = np.all(G <= 0, axis=1) if G is not None and G.size else np.ones(len(F), bool)
    F, X = F[feas], X[feas]
    if len(F) == 0:
        return X, F
    import moocore

    nd = moocore.is_nondominated(F)
    F, X = F[nd], X[nd]
    _, idx = np.unique(np.round(X, 10), axis=0, return_index=True)
    idx = np.sort(idx)
    return X[idx], F[idx]


def _hv(F, lo, hi):
    import moocore

    if len(F) == 0:
        return 0.0
    Fn = (F - lo) / np.where(hi > lo, hi - lo, 1.0)
    Fn = Fn[np.all(Fn < 1.1, axis=1)]
    return float(moocore.hypervolume(Fn, ref=np.full(F.shape[1], 1.1))) if len(Fn) else 0.0


def optimize(
    vehicle,
    *,
    pop=100,
    gen=200,
    seed=1,
    model="quasi-linear",
    algorithm="nsga2",
    bounds=None,
    constraints: Constraints | None = None,
    band_hz=None,
    speed_kmh=SPEED_KMH,
    frequency_hz=FREQUENCY_HZ,
    amplitude_deg=AMPLITUDE_DEG,
    checkpoint=None,
    resume=False,
    progress=None,
    backend=None,
    checkpoint_interval_s=0.5,
    objectives=(),
    procedures=None,
    variables=None,
    cases=None,
    aggregate="worst",
) -> OptimizationResult:
    """Optimise the four stiffnesses (or any vehicle keys) for the six metrics (paper eq. 61),
    and any more.

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle; its own four values are the baseline.
    pop, gen : int
        Population size and number of generations [-].
    seed : int
        Random seed [-] (same seed → same result).
    model : {"quasi-linear", "linear", "nonlinear"}
        Objective model.
    algorithm : {"nsga2", "nsga3"}
        pymoo algorithm (NSGA-III uses 6-objective Riesz-energy reference directions).
    bounds : dict, optional
        ``{design key: [low, high]}`` in file units; default 0.5×–2× the baseline.
    constraints : Constraints, optional
    band_hz : tuple of float, optional
        Band objectives (module docstring) [Hz].
    speed_kmh, frequency_hz, amplitude_deg : float
        Manoeuvre [km/h], metric frequency [Hz], steering-wheel amplitude [deg].
    checkpoint : path, optional
        Checkpoint file (``.npz``: data only, read with ``allow_pickle=False``; see
        :func:`save_checkpoint`), written atomically after a generation: after every generation that ends at least
        ``checkpoint_interval_s`` after the previous checkpoint, and after the last one (the
        state is complete, so a resume from any checkpoint ends on the identical front).
    resume : bool
        Continue from ``checkpoint`` if it exists (same final result as an uninterrupted run).
    progress : callable, optional
        ``progress(generation, n_gen, hypervolume)`` after every generation.
    backend : Backend, optional
        Where each generation is evaluated (default: this process); results do not depend on it.
    checkpoint_interval_s : float
        Minimum wall time between checkpoints [s] (0: every generation).
    objectives : sequence of str
        More objectives beside the six: registered metrics of the standard tests (e.g.
        ``"step_yaw_rate_response_time_s"``), each minimised × its sense.
    procedures : dict, optional
        Settings of the standard tests those objectives and the constraints use,
        ``{procedure: {setting: value}}`` (e.g. ``{"step": {"model": "linear"}}``).
    variables : DesignSpace, optional
        The vehicle-file keys to vary and their bounds
        (:func:`rollmatch.inputs.design_space.design_space`, a study file's ``[variables]``);
        default the paper's four stiffnesses within ``bounds``.
    cases : sequence of Case, optional
        Load cases (:func:`rollmatch.inputs.cases.read_cases`, a study file's ``[[cases]]``):
        each design evaluated in every case, the objectives combined by ``aggregate``
        (``"worst"``, ``"mean"``, ``"weighted"``), the constraints holding in every case.
    aggregate : str or dict
        How the objectives combine over the cases: one rule, or per objective ``{key: rule,
        "default": rule}``, a rule also a case's name (that case's value alone;
        :func:`rollmatch.inputs.cases.check_aggregate`).
    """
    for name, v, lo_, hi_ in (("pop", pop, 4, 100000), ("gen", gen, 1, 100000),
                              ("seed", seed, 0, 2**32 - 1)):
        if not isinstance(v, int) or isinstance(v, bool) or not lo_ <= v <= hi_:
            raise InputError(f"--{name}", v, f"must be an integer in [{lo_}, {hi_}]")
    if model not in ("quasi-linear", "linear", "nonlinear"):
        raise InputError("--model", model, "must be linear, quasi-linear or nonlinear")
    if band_hz is not None:
        ok = len(band_hz) == 2 and 0 < band_hz[0] < band_hz[1] <= 4.0
        if not ok:
            raise InputError("band_hz", band_hz, "must be (low, high) with 0 < low < high <= 4")
        band_hz = (float(band_hz[0]), float(band_hz[1]))
    constraints = constraints or Constraints()
    if variables is not None and bounds is not None:
        raise InputError("bounds", bounds, "give the bounds in [variables] (a study with "
                         "[variables] takes no [bounds])")
    space = variables if variables is not None else paper_space(vehicle, bounds)
    lo, hi = space.lower, space.upper
    constraints = with_part_stress(vehicle, constraints, space)
    objectives = tuple(objectives or ())
    from rollmatch.core.registry import metric

    for k in objectives:
        metric(k, f"objectives: {k}")
        if k in METRIC_KEYS:
            raise InputError(f"objectives: {k}", k, "is one of the paper's six, an objective "
                             "already")
    procedures = {k: dict(v) for k, v in (procedures or {}).items()}
    opts = dict(model=model, speed_kmh=speed_kmh, frequency_hz=frequency_hz,
                amplitude_deg=amplitude_deg, band_hz=band_hz)
    if objectives or procedures:
        opts.update(objectives=objectives, procedures=procedures)
    extra = {}
    if not space.is_paper:  # the default study's settings (and their fingerprint) unchanged
        opts["space"] = space
        extra["variables"] = list(space.keys)
        extra["variables_spec"] = space.to_spec()
    if cases:
        from rollmatch.inputs.cases import check_aggregate

        aggregate = check_aggregate(aggregate, cases, list(METRIC_KEYS) + list(objectives or ()))
        opts.update(cases=tuple(cases), aggregate=aggregate)
        extra["cases"] = [dataclasses.asdict(c) for c in cases]
        extra["aggregate"] = aggregate
        extra["case_columns"] = [f"{k}@{c.name}" for c in cases for k in METRIC_KEYS]
    settings = {"algorithm": algorithm, "pop": pop, "gen": gen, "seed": seed, **extra,
                "lower_bounds": lo.tolist(), "upper_bounds": hi.tolist(),
                "constraints": constraints.names,
                "constraint_values": {f.name: (list(v) if isinstance(v, tuple) else v)
                                      for f in dataclasses.fields(constraints)
                                      if (v := getattr(constraints, f.name)) is not None
                                      and f.name != "metrics"
                                      and not (f.name == "part_stress" and not v)}
                | {k: [lo_, hi_] for k, lo_, hi_ in constraints.metrics},
                **{k: v for k, v in opts.items() if k not in ("space", "cases", "aggregate")}}
    t0 = time.perf_counter()
    problem = _make_problem(vehicle, lo, hi, opts, constraints, backend)
    alg = _algorithm(algorithm, pop, seed, problem.n_obj)
    alg.setup(problem, termination=("n_gen", gen), verbose=False)
    hv, hv_ref = [], None
    fingerprint = _inputs_fingerprint(vehicle, settings)
    if resume and checkpoint is not None and Path(checkpoint).is_file():
        hv, hv_ref = load_checkpoint(checkpoint, alg, fingerprint)
    last_ck = -np.inf
    while alg.has_next():
        alg.next()
        _, F = _feasible_front(alg)
        if hv_ref is None and len(F):
            hv_ref = (F.min(axis=0), F.max(axis=0))
        hv.append(_hv(F, *hv_ref) if hv_ref is not None else 0.0)
        now = time.perf_counter()
        if checkpoint is not None and (
            now - last_ck >= checkpoint_interval_s or not alg.has_next()
        ):
            last_ck = now
            save_checkpoint(checkpoint, alg, hv, hv_ref, fingerprint)
        if progress is not None:
            progress(alg.n_gen - 1 if alg.n_gen else len(hv), gen, hv[-1])
        check_interrupt()  # a safe point: the generation is done (and checkpointed)
    X, F = _feasible_front(alg)
    if not space.is_paper:  # the values the designs stand for (a part's choices, a catalogue)
        X = space.snap(X)
        _, keep = np.unique(np.round(X, 10), axis=0, return_index=True)
        keep = np.sort(keep)
        X, F = X[keep], F[keep]
    _, _, m = evaluate_objectives(vehicle, X, constraints=constraints, **opts)
    return OptimizationResult(
        designs=X,
        objectives=F,
        metrics=m,
        hypervolume=hv,
        settings=settings,
        seconds=time.perf_counter() - t0,
        n_evaluations=int(alg.evaluator.n_eval),
    )
