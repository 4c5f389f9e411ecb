"""Measured data: test-track logs in, FRFs and metrics with confidence intervals out.

:mod:`~rollmatch.measured.logs` (reading a CSV or Parquet log through a channel mapping, units
and sign conventions to SI and ISO 8855), :mod:`~.prepare` (time base, segments, offsets,
filtering, the accelerometer's roll and lever-arm corrections, speed flags, each step
recorded), :mod:`~.estimate` (the FRF of swept-sine runs by the local polynomial method with
its random error, the six metrics with 95 % intervals, ISO 7401 values of step-steer runs),
:mod:`~.synthetic` (a log of the nonlinear model with sensor noise, offsets, jitter and a
dropout, for tests and the worked example).
"""

from rollmatch.measured.estimate import MeasuredFRF, Measurement, measure
from rollmatch.measured.logs import CHANNELS, MeasuredLog, read_log
from rollmatch.measured.prepare import PreparedLog, prepare_log

__all__ = ["CHANNELS", "MeasuredLog", "read_log", "PreparedLog", "prepare_log", "MeasuredFRF",
           "Measurement", "measure"]
