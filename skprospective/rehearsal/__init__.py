"""Rehearsal: the task-balanced reservoir of kept time steps, and imagination with g.

:class:`TaskBalancedReservoir` keeps the time steps that strategies rehearse from;
:func:`imagine_rollout` rolls the predictor and a one-step dynamics model (or a known
coupling) forward from them, which is how prospective rehearsal builds its samples
(Dey et al., TMLR 2025, Algorithm 1); :func:`matched_noise` is its control.
"""

from ._buffer import EXTRA_FIELDS, RehearsalItems, TaskBalancedReservoir, rehearsal_paths
from ._imagination import imagine_next_samples, imagine_rollout, matched_noise

__all__ = [
    "EXTRA_FIELDS",
    "RehearsalItems",
    "TaskBalancedReservoir",
    "imagine_next_samples",
    "imagine_rollout",
    "matched_noise",
    "rehearsal_paths",
]
