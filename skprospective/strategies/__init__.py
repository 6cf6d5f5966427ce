"""Continual-learning strategies: estimator-like objects behind one small interface.

Pass an object, ``TaskIncrementalRegressor(strategy=EWC(ewc_lambda=10))``, or its short
name, ``strategy="ewc"`` (the object with its defaults):

========================  =====================================================
``"none"``                plain fine-tuning on each new task (:class:`FineTuning`)
``"replay"``              experience replay of original windows (:class:`Replay`)
``"prospective"``         prospective rehearsal (:class:`Prospective`)
``"matched_noise"``       its control: noise sized like imagined - original (:class:`MatchedNoise`)
``"noise"``               Gaussian-noise rehearsal (:class:`GaussianNoiseRehearsal`)
``"ewc"``                 elastic weight consolidation (:class:`EWC`)
``"si"``                  synaptic intelligence (:class:`SI`)
``"gem"``                 gradient episodic memory (:class:`GEM`)
``"pnn"``                 progressive columns (:class:`PNN`)
========================  =====================================================

A strategy's parameters are reachable by searches as ``strategy__<name>``; write a new
strategy by subclassing :class:`Strategy` and overriding the hooks it needs.
"""

from ._base import FineTuning, Strategy, TaskData, quadratic_penalty
from ._ewc import EWC, per_sample_fisher
from ._gem import GEM, project_gradient
from ._noise import GaussianNoiseRehearsal
from ._pnn import PNN
from ._prospective import MatchedNoise, Prospective
from ._replay import Replay
from ._si import SI

#: Strategy classes by their short name (``strategy="<name>"``).
STRATEGIES = {
    "none": FineTuning,
    "replay": Replay,
    "prospective": Prospective,
    "matched_noise": MatchedNoise,
    "noise": GaussianNoiseRehearsal,
    "ewc": EWC,
    "si": SI,
    "gem": GEM,
    "pnn": PNN,
}

__all__ = [
    "EWC",
    "GEM",
    "PNN",
    "SI",
    "STRATEGIES",
    "FineTuning",
    "GaussianNoiseRehearsal",
    "MatchedNoise",
    "Prospective",
    "Replay",
    "Strategy",
    "TaskData",
    "per_sample_fisher",
    "project_gradient",
    "quadratic_penalty",
]
