"""Gaussian-noise augmentation of the rehearsal samples (the paper's Table 1 D control)."""

from numbers import Real

import numpy as np
import torch
from sklearn.utils._param_validation import Interval, StrOptions

from ._base import Strategy, _originals


class GaussianNoiseRehearsal(Strategy):
    """Rehearse originals and noisy copies of them, as many as prospective rehearsal.

    A task's rehearsal is composed as :class:`~skprospective.strategies.Prospective`
    composes it, so the number of rehearsed samples is exactly prospective rehearsal's:
    with ``budget="extra"`` (the default, as prospective's) replay's whole quota of
    original windows plus ``round(quota * noisy_fraction)`` noisy copies of the same
    kept time steps (at most as many as the task has kept steps); with
    ``budget="shared"`` (the paper's same-size control) ``quota - round(quota *
    noisy_fraction)`` originals and the noisy copies, as many samples as replay. A noisy copy is the original
    window with white Gaussian noise added, by default to its newest sample only (the
    sample prospective rehearsal replaces with an imagined one), or to every sample
    (``where="window"``). The noise std of each feature is ``scale`` times that
    feature's std over the task's stored windows (scaled units); the noise is drawn
    from the estimator's generator, so it is fixed by ``random_state``.

    Subclasses change the noise level by overriding :meth:`noise_std` (e.g. a matched
    control whose std is that of prospective rehearsal's imagined-minus-original
    samples).

    Parameters
    ----------
    scale : float, default=0.1
        Noise std as a multiple of each feature's std (the noise level ``L`` of
        :class:`~skprospective.preprocessing.GaussianNoise`).
    noisy_fraction : float, default=0.5
        Share of the quota taken by noisy copies (prospective's ``imagined_fraction``).
    where : {"newest", "window"}, default="newest"
        Which samples of a copied window get noise.
    budget : {"shared", "extra"}, default="extra"
        As :class:`~skprospective.strategies.Prospective`'s: noisy copies come on top of
        replay's originals (the default), or share the quota with the originals (the
        paper's same-size control).

    Examples
    --------
    >>> import numpy as np
    >>> from skprospective import TaskIncrementalRegressor
    >>> rng = np.random.default_rng(0)
    >>> X = rng.normal(size=(200, 2)); y = X[:, 0]
    >>> est = TaskIncrementalRegressor(strategy=GaussianNoiseRehearsal(budget="shared"),
    ...                                rehearsal_size=20, window=4, max_epochs=1,
    ...                                random_state=0)
    >>> est = est.partial_fit(X, y, task="a")
    >>> windows, targets = est.rehearsal_samples_["a"]
    >>> len(windows), bool((windows[:10, :-1] == windows[10:, :-1]).all())
    (20, True)
    """

    uses_rehearsal = True

    _parameter_constraints = {
        "scale": [Interval(Real, 0, None, closed="left")],
        "noisy_fraction": [Interval(Real, 0, 1, closed="both")],
        "where": [StrOptions({"newest", "window"})],
        "budget": [StrOptions({"shared", "extra"})],
    }

    def __init__(self, scale=0.1, noisy_fraction=0.5, where="newest", budget="extra"):
        self.budget = budget
        self.scale = scale
        self.noisy_fraction = noisy_fraction
        self.where = where

    def _split(self, quota):
        n_noisy = round(quota * self.noisy_fraction)
        return (quota if self.budget == "extra" else quota - n_noisy), n_noisy

    def rehearsal_steps(self, quota):
        return max(self._split(quota))

    def noise_std(self, module, task_index, items):
        """Per-feature noise std, shape ``(n_features,)``, in scaled units.

        ``scale`` times the std of each feature over all stored windows of the task.
        Override it to size the noise differently (e.g. like prospective's imagined
        samples).

        Parameters
        ----------
        module : skprospective.nn.MultiTaskNet
            The estimator's network (unused here).
        task_index : int
            Position of the task in ``tasks_``.
        items : skprospective.rehearsal.RehearsalItems
            The task's kept time steps.

        Returns
        -------
        std : ndarray of shape (n_features,)
            Noise standard deviation of each feature, in scaled units.
        """
        windows = items.windows[:, 1:]
        return self.scale * windows.reshape(-1, windows.shape[-1]).std(axis=0)

    def rehearsal(self, module, task_index, items, quota, generator):
        n_original, n_noisy = self._split(quota)
        windows, targets = _originals(items, n_original)
        n_noisy = min(n_noisy, len(items))
        if n_noisy == 0:
            return windows, targets
        noisy = np.array(items.windows[:n_noisy, 1:], dtype=np.float32)
        std = np.asarray(self.noise_std(module, task_index, items), dtype=np.float64)
        if self.where == "newest":
            noisy[:, -1] += (generator.standard_normal(noisy[:, -1].shape) * std).astype(
                np.float32)
        else:
            noisy += (generator.standard_normal(noisy.shape) * std).astype(np.float32)
        return (
            torch.cat([windows, torch.as_tensor(noisy)]),
            torch.cat([targets, torch.as_tensor(items.targets[:n_noisy])]),
        )
