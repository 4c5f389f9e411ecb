"""Physics layer: pure batched functions of suspension, kinematics and tyres.

:mod:`~rollmatch.physics.suspension` (the roll-stiffness chain, load transfer, roll and
compliance steer, the axle parameters assembled once), :mod:`~rollmatch.physics.kinematics`
(hardpoint suspensions), :mod:`~rollmatch.physics.tires` (Magic Formula, linear tyre, the
describing function). Arrays in SI, broadcasting over a leading batch axis of designs.
"""
