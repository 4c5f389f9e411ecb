"""Metrics layer: the paper's six handling metrics and their companions from a response, and
the metrics added through the registry (:func:`rollmatch.register_metric`).

:mod:`~rollmatch.metrics.handling` (the six of a transfer function, exact), :mod:`~.added`
(the registered ones of any fidelity's response); the records themselves live in
:mod:`rollmatch.core.registry` (the leaf layer, so that every layer can list them).
"""

from rollmatch.core.registry import MetricSpec, Response, metric, metric_keys, register_metric

__all__ = ["MetricSpec", "Response", "metric", "metric_keys", "register_metric"]
