"""rollmatch — match suspension spring rates and anti-roll bars to handling targets.

>>> import rollmatch as rm
>>> veh = rm.load_vehicle("paper-sedan")
>>> m = rm.handling_metrics(veh)
>>> round(float(m.yaw_rate_gain), 3) > 0
True

The public API uses file units: designs as (front spring [N/mm], rear spring [N/mm], front bar
[N·m/rad], rear bar [N·m/rad]) rows, ``speed_kmh``, ``amplitude_deg``. The model layer below
(:mod:`rollmatch.models.linear`, :mod:`rollmatch.models.quasilinear`, :mod:`rollmatch.models.nonlinear`) works in SI.
"""

from rollmatch.analysis import (
    frequency_response,
    handling_metrics,
    simulate,
    stepped_sine,
    suspension_kinematics,
)
from rollmatch.core.errors import InputError
from rollmatch.core.registry import (
    MetricSpec,
    ProcedureSpec,
    metric,
    metric_keys,
    procedure_names,
    register_metric,
    register_procedure,
)
from rollmatch.core.results import (
    DESIGN_KEYS,
    METRIC_KEYS,
    METRIC_UNITS,
    CalibrationResult,
    ExploreResult,
    FrequencyResponse,
    FRFEstimate,
    Metrics,
    OptimizationResult,
    SimulationResult,
    StudyResult,
    SuspensionKinematics,
    SweepResult,
    TestResult,
)
from rollmatch.inputs.design_space import DesignSpace, design_space
from rollmatch.inputs.vehicle import (
    Axle,
    Vehicle,
    design_bounds,
    dump_vehicle,
    load_vehicle,
    preset_names,
)
from rollmatch.manoeuvres.circular import steady_state_circular
from rollmatch.manoeuvres.dwell import sine_with_dwell
from rollmatch.manoeuvres.inputs import (
    ConstantSteer,
    SineSweep,
    SineWithDwell,
    SteeringInput,
    StepSteer,
)
from rollmatch.manoeuvres.step_steer import step_steer
from rollmatch.metrics.kinematic import kinematic_metrics
from rollmatch.physics.suspension import roll_stiffness
from rollmatch.physics.tires import (
    LinearTire,
    MagicFormulaTire,
    Tire,
    TireModel,
    read_tir,
    register_tire_model,
)

__version__ = "0.1.0"

# heavier parts (pymoo, SALib, pyarrow, scipy.optimize, scipy.signal) load on first use;
# no submodule has the name of a public function, so every access gives the same object
_LAZY = {
    "calibrate": ("studies.calibration", "calibrate"),
    "select_compromise": ("studies.decision", "select"),
    "elasticities": ("studies.exploration", "elasticities"),
    "explore": ("studies.exploration", "explore"),
    "sobol_indices": ("studies.exploration", "sobol_indices"),
    "Constraints": ("studies.optimization", "Constraints"),
    "optimize": ("studies.optimization", "optimize"),
    "run_study": ("studies.study", "run_study"),
    "load_study": ("studies.study", "load_study"),
    "write_study": ("output.report", "write_study"),
    "sine_sweep": ("manoeuvres.sweep", "sine_sweep"),
    "read_log": ("measured.logs", "read_log"),
    "prepare_log": ("measured.prepare", "prepare_log"),
    "measure": ("measured.estimate", "measure"),
    "correlate": ("measured.correlate", "correlate"),
    "Measurement": ("measured.estimate", "Measurement"),
    "MeasuredFRF": ("measured.estimate", "MeasuredFRF"),
}
# model-layer names that were exported here before (SI signatures); still reachable, with a
# FutureWarning, from their modules
_MOVED = {
    "LinearModel": "models.linear",
    "linear_model": "models.linear",
    "transfer_functions": "models.linear",
    "understeer_gradient": "models.linear",
}


def __getattr__(name):
    import importlib

    if name in _LAZY:
        module, attr = _LAZY[name]
        value = getattr(importlib.import_module(f".{module}", __name__), attr)
        globals()[name] = value
        return value
    if name in _MOVED:
        import warnings

        warnings.warn(
            f"rollmatch.{name} moved to rollmatch.{_MOVED[name]}.{name} (SI units); the public "
            "API uses handling_metrics / frequency_response / simulate in file units",
            FutureWarning,
            stacklevel=2,
        )
        return getattr(importlib.import_module(f".{_MOVED[name]}", __name__), name)
    raise AttributeError(f"module 'rollmatch' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "Axle",
    "CalibrationResult",
    "ConstantSteer",
    "Constraints",
    "DESIGN_KEYS",
    "ExploreResult",
    "FRFEstimate",
    "FrequencyResponse",
    "InputError",
    "LinearTire",
    "METRIC_KEYS",
    "METRIC_UNITS",
    "MagicFormulaTire",
    "Metrics",
    "OptimizationResult",
    "SimulationResult",
    "SineSweep",
    "StepSteer",
    "StudyResult",
    "SuspensionKinematics",
    "SweepResult",
    "Vehicle",
    "calibrate",
    "design_bounds",
    "dump_vehicle",
    "elasticities",
    "explore",
    "frequency_response",
    "handling_metrics",
    "load_study",
    "load_vehicle",
    "optimize",
    "preset_names",
    "read_tir",
    "roll_stiffness",
    "run_study",
    "select_compromise",
    "simulate",
    "sine_sweep",
    "sobol_indices",
    "stepped_sine",
    "suspension_kinematics",
    "write_study",
    "MetricSpec",
    "SteeringInput",
    "Tire",
    "TireModel",
    "register_metric",
    "register_tire_model",
    "ProcedureSpec",
    "register_procedure",
    "procedure_names",
    "metric",
    "metric_keys",
    "TestResult",
    "SineWithDwell",
    "step_steer",
    "steady_state_circular",
    "sine_with_dwell",
    "kinematic_metrics",
    "read_log",
    "prepare_log",
    "measure",
    "correlate",
    "Measurement",
    "MeasuredFRF",
    "DesignSpace",
    "design_space",
    "__version__",
]
