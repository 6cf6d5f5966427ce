"""Simulated interaction: couplings from commands to sensor samples, and closed-loop rollouts.

On open-loop recordings nothing reacts to a prediction. Here the device's own sensors
(:func:`skprospective.datasets.residual_limb` with ``device_sensors=True``) follow the
commanded angle through a coupling, so a model's errors change what it sees next and can
compound (Dey et al., TMLR 2025, the theorem on compounding errors).
:func:`angle_sensitivity` tells whether a dynamics model or coupling responds to the
commanded angle at all.
"""

from ._couplings import KinematicCoupling, LearnedCoupling, dynamics_transitions
from ._learned import StructuredCoupling
from ._plant import MismatchedPlant
from ._rollout import ClosedLoopResult, closed_loop
from ._sensitivity import DynamicsSensitivity, angle_sensitivity

__all__ = [
    "ClosedLoopResult",
    "DynamicsSensitivity",
    "KinematicCoupling",
    "LearnedCoupling",
    "MismatchedPlant",
    "StructuredCoupling",
    "angle_sensitivity",
    "closed_loop",
    "dynamics_transitions",
]
