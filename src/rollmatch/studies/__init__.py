"""Studies layer: optimisation, compromise selection, design of experiments, calibration,
execution backends and the paper's study as one function."""
