"""Models layer: the lateral/yaw/roll car at three fidelities.

:mod:`~rollmatch.models.linear` (state space and exact transfer functions),
:mod:`~rollmatch.models.quasilinear` (the describing function at the manoeuvre's amplitude),
:mod:`~rollmatch.models.nonlinear` (the four-wheel time-domain model with Magic Formula tyres).
All three take their axle parameters from :func:`rollmatch.physics.suspension.axle_parameters`.
"""
