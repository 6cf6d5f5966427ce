"""Prospective rehearsal (Dey et al., TMLR 2025, Algorithm 1), with its extensions and control."""

from numbers import Integral, Real

import numpy as np
import torch
from sklearn.utils._param_validation import HasMethods, Interval, StrOptions

from ..nn import DynamicsEnsemble, DynamicsModel, Rollout
from ..rehearsal import imagine_rollout, matched_noise
from ..simulation import DynamicsSensitivity, angle_sensitivity
from ._base import Strategy, _originals


class Prospective(Strategy):
    """Rehearse originals and the windows f's own predictions would lead to.

    After each task ``t`` a dynamics model ``g_t(x_k, y_k) -> x_{k+1}`` is fitted on
    the task's training transitions. The rehearsal samples of every seen task are
    rebuilt with the current ``f``: for a kept validation step ``k``,
    ``x̂_k = g_t(x_{k-1}, f(window ending at k-1))`` replaces ``x_k`` in the
    window ending at ``k``, and the pair (that window, ``y_k``) is rehearsed.
    By default (``budget="extra"``) every original replay would rehearse is kept and
    the imagined windows come on top; ``budget="shared"`` is the paper's setting, in
    which originals and imagined windows share one quota. By default
    (``imagine_if="responds"``) a task whose ``g_t`` ignores the angle rehearses
    replay's originals only; ``imagine_if="always"`` is the paper's setting. So at the
    defaults prospective rehearsal rehearses at least what replay does.

    What it is for: robustness to the model's own errors when its predictions drive
    its next inputs (closed loop; ``docs/closed_loop.md`` says when it is worth its
    cost). Open loop, on recorded data, it is level with replay, never better
    (``benchmarks/accuracy/results.md``): use replay there.

    Extensions beyond the paper (their defaults are the paper's method):

    - ``horizon`` H > 1: roll ``g`` forward H steps on ``f``'s own predictions
      (``x̂_{k+j} = g(x̂_{k+j-1}, f(window ending at x̂_{k+j-1}))``) and rehearse the
      window ending at ``x̂_{k+H-1}`` with the true ``y_{k+H-1}``. A step closer than
      H to the end of its trial rolls as far as the trial goes.
    - ``coupling``: a known coupling (e.g.
      :class:`skprospective.simulation.KinematicCoupling`) replaces the learned
      ``g``: "physics-informed" imagination. It works in raw units, on the
      estimator's input columns.

    Its control is :class:`MatchedNoise`: the same imagined windows, but what is
    rehearsed is the original window plus Gaussian noise of the same per-feature size.

    After each task, ``dynamics_sensitivity_[label]`` (a
    :class:`~skprospective.simulation.DynamicsSensitivity`) tells how strongly the
    imagination responds to the joint-angle input on the task's training
    transitions; on open-loop recordings a learned ``g`` often ignores it.

    Parameters
    ----------
    dynamics_hidden : int, default=64
        Hidden width of each dynamics model ``g_t``.
    dynamics_epochs : int, default=30
        Training epochs of each ``g_t`` (Adam, early stopping on its training loss).
    dynamics_lr : float, default=1e-3
        Adam learning rate of each ``g_t``.
    imagined_fraction : float, default=0.5
        Share of a task's rehearsal quota taken by imagined windows; the paper
        pairs each kept step's original with its imagined window (0.5).
    horizon : int, default=1
        Imagined steps per rehearsal window. The paper's method is 1; H > 1 rolls
        ``g_t`` forward H steps on the network's own predictions and rehearses the
        window ending at ``x̂_{k+H-1}`` with the true ``y_{k+H-1}``.
    coupling : object, default=None
        A known coupling with ``next_sample(x, command, x_next, deviations,
        position)`` and ``memory`` (e.g. :class:`skprospective.simulation.KinematicCoupling`)
        that replaces the learned ``g_t`` ("physics-informed" imagination); it works in
        raw units on the estimator's input columns. None (the paper) fits ``g_t``. A
        coupling that has a ``fit(X, y, sequence)`` method and is not fitted yet (e.g.
        :class:`skprospective.simulation.StructuredCoupling`) is fitted on every task's
        recorded training part, one copy per task. A coupling is not written by
        ``save_model`` (only plain values are).
    dynamics_history : int, default=1
        Past samples each ``g_t`` sees: 1 is the paper's ``g_t(x_k, y_k)``; ``h > 1``
        gives ``g_t(x_{k-h+1}, ..., x_k, y_k)`` (at most the estimator's ``window``),
        for sensors whose next reading depends on more than the present state.
    n_dynamics : int, default=1
        Dynamics models per task: with more than one, ``g_t`` is an ensemble
        (:class:`skprospective.nn.DynamicsEnsemble`, members trained from different
        initialisations on the same transitions) that imagines with the members' mean.
        Assumes that where the members disagree the imagined state has left the data.
        Like a single ``g_t`` it need not respond to the command: on the closed-loop
        benchmark it responded less than one ``g_t`` (``benchmarks/closed_loop/``).
    dynamics_rollout : int, default=1
        Steps of ``g_t``'s training loss: 1 is the paper's one-step loss; ``R > 1`` unrolls
        ``g_t`` on the recorded angles for R steps and penalises every predicted sample
        (:class:`skprospective.nn.Rollout`), so that rollouts over the ``horizon`` it
        is used at drift less. Needs ``dynamics_history=1``. It fixes drift, not a ``g_t``
        that ignores the command (the closed-loop benchmark measured a smaller response
        to the command with it); for that use a ``coupling`` with an explicit command
        pathway (:class:`~skprospective.simulation.StructuredCoupling`).
    max_disagreement : float or None, default=None
        With an ensemble, stop an imagined rollout at the step where the members' spread
        (their sd, averaged over the standardised features) exceeds this: the imagined
        state has left the data. None never stops.
    budget : {"shared", "extra"}, default="extra"
        How imagined windows count against a task's rehearsal quota. ``"extra"`` (the
        default): the originals are exactly replay's (the whole quota) and the imagined
        windows of ``imagined_fraction`` of them come on top, so prospective rehearsal
        rehearses everything replay does, plus imagined futures. ``"shared"`` (the
        paper's setting): originals and imagined windows share the quota, so prospective
        rehearsal rehearses as many samples as replay, half of them imagined, and so half
        as many distinct time steps. The measurements behind the default are in
        ``benchmarks/accuracy/results.md``.
    imagine_if : {"always", "responds", "skilled"}, default="responds"
        ``"responds"`` (the default) imagines only with a ``g_t`` (or coupling) that
        responds to the commanded angle (its ``dynamics_sensitivity_`` does not report
        ``ignores_angle``): a model that ignores the angle imagines samples that do not
        follow the predictor's errors, so that task rehearses replay's originals
        instead. ``"always"`` (the paper's setting) imagines with every task's ``g_t``.
        ``"skilled"``: as ``"responds"``, and the ``g_t`` must also predict the task's
        held-out validation transitions better than persistence (the next sample
        equals this one; ``dynamics_skill_`` above 0). A learned ``g`` that is no better
        than "nothing changes" imagines noise around the recording, not the
        consequences of the predictor's errors. Couplings use the recorded next sample,
        so they pass.

    Attributes
    ----------
    dynamics_ : dict of int to DynamicsModel
        The fitted ``g_t`` of each task index (empty with a ``coupling``).
    dynamics_sensitivity_ : dict of label to DynamicsSensitivity
        How strongly each task's imagination responds to the angle.
    responds_ : dict of int to bool
        Per task index, whether its imagination responds to the angle (what
        ``imagine_if="responds"`` decides by); with ``imagine_if="skilled"``, whether
        it also has skill (what that decides by).
    dynamics_skill_ : dict of label to float
        ``1 - error / persistence error`` of each task's one-step imagination on the
        task's validation transitions (mean squared error over the standardised
        features, the recorded angle as input): above 0 beats "the next sample equals
        this one". NaN when the validation part has no transitions.

    Examples
    --------
    >>> import numpy as np
    >>> from skprospective import TaskIncrementalRegressor
    >>> t = np.arange(400) / 100
    >>> X = np.c_[np.sin(2 * np.pi * t), np.cos(2 * np.pi * t)]
    >>> y = np.sin(2 * np.pi * t + 0.5)
    >>> est = TaskIncrementalRegressor(
    ...     strategy=Prospective(horizon=3, dynamics_epochs=2),
    ...     window=8, max_epochs=2, random_state=0).partial_fit(X, y, task="walk")
    >>> sorted(est.strategy_.dynamics_sensitivity_)
    ['walk']
    """

    uses_rehearsal = True
    rehearsal_depends_on_model = True

    _parameter_constraints = {
        "budget": [StrOptions({"shared", "extra"})],
        "imagine_if": [StrOptions({"always", "responds", "skilled"})],
        "n_dynamics": [Interval(Integral, 1, None, closed="left")],
        "dynamics_rollout": [Interval(Integral, 1, None, closed="left")],
        "max_disagreement": [Interval(Real, 0, None, closed="neither"), None],
        "dynamics_hidden": [Interval(Integral, 1, None, closed="left")],
        "dynamics_epochs": [Interval(Integral, 1, None, closed="left")],
        "dynamics_lr": [Interval(Real, 0, None, closed="neither")],
        "imagined_fraction": [Interval(Real, 0, 1, closed="both")],
        "horizon": [Interval(Integral, 1, None, closed="left")],
        "coupling": [HasMethods(["next_sample"]), None],
        "dynamics_history": [Interval(Integral, 1, None, closed="left")],
    }

    def __init__(self, dynamics_hidden=64, dynamics_epochs=30, dynamics_lr=1e-3,
                 imagined_fraction=0.5, horizon=1, coupling=None, dynamics_history=1,
                 n_dynamics=1, dynamics_rollout=1, max_disagreement=None, budget="extra",
                 imagine_if="responds"):
        self.budget = budget
        self.imagine_if = imagine_if
        self.n_dynamics = n_dynamics
        self.dynamics_rollout = dynamics_rollout
        self.max_disagreement = max_disagreement
        self.dynamics_hidden = dynamics_hidden
        self.dynamics_epochs = dynamics_epochs
        self.dynamics_lr = dynamics_lr
        self.imagined_fraction = imagined_fraction
        self.horizon = horizon
        self.coupling = coupling
        self.dynamics_history = dynamics_history

    @classmethod
    def _get_test_params(cls, parameter_set="default"):
        return {"dynamics_epochs": 2}

    def initialize(self):
        self.dynamics_ = {}
        self.dynamics_sensitivity_ = {}
        self.responds_ = {}
        self.dynamics_skill_ = {}
        self.couplings_ = {}
        self._scaling = None
        return self

    @property
    def rehearsal_horizon(self):
        """Steps of recorded future the estimator keeps per rehearsal item."""
        return int(self.horizon)

    def _split(self, quota):
        n_imagined = round(quota * self.imagined_fraction)
        return (quota if self.budget == "extra" else quota - n_imagined), n_imagined

    def rehearsal_steps(self, quota):
        if self.imagine_if != "always":
            return quota  # a task that does not imagine rehearses replay's originals
        return max(self._split(quota))

    def _imagines(self, task_index):
        """Whether the task's rehearsal includes imagined windows."""
        if not self._can_imagine(task_index):
            return False
        if self.imagine_if == "always":
            return True
        return self.responds_.get(task_index, False)

    def _skill(self, task):
        """``1 - error / persistence error`` on the task's validation transitions."""
        if task.valid_transitions is None or not len(task.valid_transitions[0]):
            return float("nan")
        x_k, y_k, x_next = (a.numpy().astype(np.float64) for a in task.valid_transitions)
        # A learned g sees its history; a coupling sees the newest sample.
        x_in = (self._dynamics_inputs(task, held_out=True).numpy().astype(np.float64)
                if self.coupling is None else x_k)
        predicted = self._one_step(task.index, y_k, x_next)(x_in, y_k)
        persistence = float(np.mean((x_k - x_next) ** 2))
        if persistence == 0:
            return float("nan")
        return 1.0 - float(np.mean((predicted - x_next) ** 2)) / persistence

    def _new_dynamics(self, n_features, n_outputs, n_members=None):
        n_members = self.n_dynamics if n_members is None else n_members
        members = [DynamicsModel(n_features, n_outputs, hidden=self.dynamics_hidden,
                                 history=self.dynamics_history) for _ in range(n_members)]
        return members[0] if n_members == 1 else DynamicsEnsemble(members)

    def _fit_dynamics(self, task, x_in, y_k, x_next, train):
        """Train ``g_t`` (each ensemble member) with the one-step or the rollout loss."""
        g = self._new_dynamics(x_in.shape[-1], y_k.shape[1])
        members = g.members if isinstance(g, DynamicsEnsemble) else [g]
        R = int(self.dynamics_rollout)
        if R > 1:
            if self.dynamics_history != 1:
                raise ValueError("dynamics_rollout > 1 needs dynamics_history=1.")
            inputs, target = rollout_sequences(task.series, R)
        else:
            inputs, target = {"x": x_in, "y": y_k}, x_next
        for member in members:
            train(Rollout(member) if R > 1 else member, inputs, target,
                  optimizer="adam", lr=self.dynamics_lr, max_epochs=self.dynamics_epochs,
                  batch_size=256,
                  describe=f"while fitting the dynamics model of task {task.label!r}")
        return g.eval()

    def _coupling(self, task_index):
        return self.couplings_.get(task_index, self.coupling)

    def _fit_coupling(self, task):
        """A copy of a fittable coupling fitted on the task's recorded training part."""
        if not callable(getattr(self.coupling, "fit", None)) or _is_fitted(self.coupling):
            return
        import copy

        import pandas as pd

        xs, ys, segment = task.series
        x_mean, x_scale, y_mean, y_scale = self._scaling
        X = xs.numpy().astype(np.float64) * x_scale + x_mean
        if task.feature_names is not None:
            X = pd.DataFrame(X, columns=list(task.feature_names))
        y = ys.numpy().astype(np.float64) * y_scale + y_mean
        self.couplings_[task.index] = copy.deepcopy(self.coupling).fit(X, y, segment)

    def _dynamics_inputs(self, task, held_out=False):
        """x_k, or the last ``dynamics_history`` samples ending at x_k, of each transition
        of the training part (or, ``held_out``, of the validation part)."""
        transitions, windows = ((task.valid_transitions, task.valid_transition_windows)
                                if held_out else (task.transitions, task.transition_windows))
        h = self.dynamics_history
        if h == 1:
            return transitions[0]
        window = task.windows.shape[1]
        if h > window:
            raise ValueError(f"dynamics_history={h} is longer than the window ({window}).")
        return windows[:, -h:]

    def end_task(self, module, task, train, generator):
        x_k, y_k, x_next = task.transitions
        x_in = self._dynamics_inputs(task)
        if getattr(task, "scaling", None) is not None:
            self._scaling = tuple(np.asarray(s, dtype=np.float64) for s in task.scaling)
        if self.coupling is None:
            self.dynamics_[task.index] = self._fit_dynamics(task, x_in, y_k, x_next, train)
        else:
            self._fit_coupling(task)
        if len(x_k) and self._can_imagine(task.index):
            if self.coupling is None:
                x_k = x_in  # the learned g sees its history
            x_k, y_k, x_next = (a.numpy().astype(np.float64) for a in (x_k, y_k, x_next))
            sensitivity = angle_sensitivity(self._one_step(task.index, y_k, x_next),
                                            x_k, y_k, x_next)
            self.dynamics_sensitivity_[task.label] = sensitivity
            skill = self._skill(task)
            self.dynamics_skill_[task.label] = skill
            responds = not sensitivity.ignores_angle
            if self.imagine_if == "skilled":
                responds = responds and skill > 0  # NaN (nothing to judge on): no
            self.responds_[task.index] = responds

    def _one_step(self, task_index, y_k, x_next):
        """``predict(x, y) -> x_next`` on scaled transitions, for the sensitivity diagnostic."""
        if self.coupling is None:
            g = self.dynamics_[task_index]

            def predict(x, y):
                with torch.no_grad():
                    return g(torch.as_tensor(x, dtype=torch.float32),
                             torch.as_tensor(y, dtype=torch.float32)).numpy()
            return predict
        x_mean, x_scale, y_mean, y_scale = self._scaling
        coupling = self._coupling(task_index)
        memory = int(getattr(coupling, "memory", 1))

        def predict_coupled(x, y):
            deviations = np.zeros((len(x), memory, y.shape[1]))
            if memory:
                deviations[:, -1] = (y - y_k) * y_scale
            out = coupling.next_sample(x * x_scale + x_mean, y * y_scale + y_mean,
                                       x_next * x_scale + x_mean, deviations, None)
            return (np.asarray(out, dtype=np.float64) - x_mean) / x_scale
        return predict_coupled

    def _step(self, task_index):
        """One imagination step on scaled tensors (see :func:`imagine_rollout`)."""
        if self.coupling is None:
            g = self.dynamics_[task_index]
            if self.max_disagreement is not None and isinstance(g, DynamicsEnsemble):
                limit = float(self.max_disagreement)
                return lambda x, command, x_next, deviations, position: (
                    g(x, command), g.disagreement(x, command) <= limit)
            return lambda x, command, x_next, deviations, position: g(x, command)
        x_mean, x_scale, y_mean, y_scale = self._scaling
        coupling = self._coupling(task_index)

        def step(x, command, x_next, deviations, position):
            raw_next = x_next.numpy() * x_scale + x_mean
            out = coupling.next_sample(
                x.numpy() * x_scale + x_mean, command.numpy() * y_scale + y_mean, raw_next,
                deviations.numpy() * y_scale, None if position is None else position.numpy(),
            )
            # Added to the stored scaled sample, so zero deviation gives it back exactly.
            change = (np.asarray(out, dtype=np.float64) - raw_next) / x_scale
            return x_next + torch.as_tensor(change, dtype=x_next.dtype)
        return step

    def _can_imagine(self, task_index):
        if self.coupling is None:
            return task_index in self.dynamics_
        return self._scaling is not None

    def imagine(self, module, task_index, items):
        """Imagined windows of ``items`` and their targets (the paper's, or ``horizon`` steps).

        Parameters
        ----------
        module : skprospective.nn.MultiTaskNet
            The current network ``f``, whose own predictions drive the imagination.
        task_index : int
            Position of the task in ``tasks_`` (selects its head and its ``g_t``).
        items : skprospective.rehearsal.RehearsalItems
            The task's kept time steps.

        Returns
        -------
        imagined : Tensor of shape (m, window, n_features)
        targets : Tensor of shape (m, n_outputs)
        originals : Tensor of shape (m, window, n_features)
            The recorded windows ending at the same steps.
        steps : ndarray of shape (m,)
            Imagined samples in each window.
        """
        windows = torch.as_tensor(items.windows)
        horizon = min(self.horizon, items.horizon)
        has_paths = items.paths is not None
        if self.coupling is not None and not has_paths:
            raise ValueError("imagination with a coupling needs the rehearsal buffer's target "
                             "paths, which this buffer lacks (restored by load_model?)")
        future = (torch.as_tensor(items.future[:, :horizon - 1])
                  if horizon > 1 else None)
        paths = torch.as_tensor(items.paths[:, :horizon + 1]) if has_paths else None
        n_steps = 1 + (np.minimum(items.n_future, horizon - 1) if horizon > 1
                       else np.zeros(len(items), dtype=np.int64))
        memory = (1 if self.coupling is None else
                  int(getattr(self._coupling(task_index), "memory", 1)))
        imagined, targets, n_steps = imagine_rollout(
            module, self._step(task_index), windows, task_index, future=future, paths=paths,
            n_steps=n_steps, positions=items.positions, memory=memory,
            history=self.dynamics_history if self.coupling is None else 1,
        )
        if targets is None:
            targets = torch.as_tensor(items.targets)
        recorded = windows if future is None else torch.cat([windows, future], 1)
        w = windows.shape[1] - 1
        index = (torch.as_tensor(n_steps)[:, None] + torch.arange(w)[None, :])
        originals = recorded[torch.arange(len(items))[:, None], index]
        return imagined, targets, originals, n_steps

    def rehearsal(self, module, task_index, items, quota, generator):
        if not self._imagines(task_index):
            return _originals(items, quota if self.imagine_if != "always"
                              else self._split(quota)[0])
        n_original, n_imagined = self._split(quota)
        windows, targets = _originals(items, n_original)
        n_imagined = min(n_imagined, len(items))
        if n_imagined == 0 or not self._can_imagine(task_index):
            return windows, targets
        imagined, imagined_targets, originals, steps = self.imagine(
            module, task_index, items.head(n_imagined))
        imagined = self._rehearsed(originals, imagined, steps, generator)
        return torch.cat([windows, imagined]), torch.cat([targets, imagined_targets])

    def _rehearsed(self, originals, imagined, steps, generator):
        """What is rehearsed in place of each imagined window (the window itself)."""
        return imagined

    def state_dict(self):
        state = {str(i): g.state_dict() for i, g in self.dynamics_.items()}
        state["sensitivity"] = {
            "labels": list(self.dynamics_sensitivity_),
            "values": [v.to_dict() for v in self.dynamics_sensitivity_.values()],
        }
        state["responds"] = {str(i): bool(r) for i, r in self.responds_.items()}
        state["skill"] = {"labels": list(self.dynamics_skill_),
                          "values": [float(v) for v in self.dynamics_skill_.values()]}
        return state

    def load_state_dict(self, state, module):
        self.dynamics_ = {}
        self.dynamics_sensitivity_ = {}
        self.responds_ = {int(i): bool(r) for i, r in state.get("responds", {}).items()}
        skill = state.get("skill", {"labels": [], "values": []})
        self.dynamics_skill_ = dict(zip(skill["labels"], skill["values"]))
        for i, weights in state.items():
            if i in ("responds", "skill"):
                continue
            if i == "sensitivity":
                self.dynamics_sensitivity_ = {
                    label: DynamicsSensitivity(**values)
                    for label, values in zip(weights["labels"], weights["values"])
                }
                continue
            members = sorted({k.split(".")[1] for k in weights if k.startswith("members.")})
            prefix = "members.0." if members else ""
            n_features = weights[prefix + "net.4.weight"].shape[0]
            n_outputs = (weights[prefix + "net.0.weight"].shape[1]
                         - self.dynamics_history * n_features)
            g = self._new_dynamics(n_features, n_outputs, n_members=max(len(members), 1))
            g.load_state_dict(weights)
            g.eval()
            self.dynamics_[int(i)] = g


class MatchedNoise(Prospective):
    """The matched-noise control of prospective rehearsal.

    The imagined windows are computed exactly as by :class:`Prospective` (learned
    ``g`` or ``coupling``, ``horizon`` steps), but only to size the noise: what is
    rehearsed is the original window ending at the same step plus Gaussian noise of
    the same per-feature size as imagined minus original, on the imagined samples only,
    with the same targets and the same sample budget (see
    :func:`skprospective.rehearsal.matched_noise`). If prospective rehearsal beats this
    control, the gain comes from *where* the imagined samples lie, not from their
    amount of perturbation.

    Parameters
    ----------
    dynamics_hidden, dynamics_epochs, dynamics_lr, imagined_fraction, horizon, coupling, \
dynamics_history, n_dynamics, dynamics_rollout, max_disagreement, budget, imagine_if
        As for :class:`Prospective` (the control is composed as prospective rehearsal is).

    Attributes
    ----------
    dynamics_, dynamics_sensitivity_
        As for :class:`Prospective`.

    Examples
    --------
    >>> import numpy as np
    >>> from skprospective import TaskIncrementalRegressor
    >>> X = np.random.default_rng(0).normal(size=(300, 2)); y = X.sum(axis=1)
    >>> est = TaskIncrementalRegressor(strategy=MatchedNoise(dynamics_epochs=1), window=4,
    ...                                max_epochs=1, random_state=0).partial_fit(X, y, task=0)
    >>> sorted(est.strategy_.dynamics_)
    [0]
    >>> MatchedNoise(horizon=2).get_params()["horizon"]
    2
    """

    def _rehearsed(self, originals, imagined, steps, generator):
        return matched_noise(originals, imagined, steps, generator)


def _is_fitted(obj):
    """scikit-learn's convention: a fitted object has attributes ending in ``_``."""
    return any(name.endswith("_") and not name.startswith("__") for name in vars(obj))


def rollout_sequences(series, steps):
    """Training pairs of the rollout loss: ``(x_k, y_k ... y_{k+R-1}) -> x_{k+1} ... x_{k+R}``.

    Only starts whose ``R`` following samples stay in the same run (trial).
    """
    xs, ys, segment = series
    n = len(xs)
    segment = np.asarray(segment)
    start = np.arange(n - steps)
    same = np.ones(len(start), dtype=bool)
    for r in range(1, steps + 1):
        same &= segment[start + r] == segment[start]
    k = torch.as_tensor(start[same])
    offsets = torch.arange(steps)
    return ({"x": xs[k], "y": ys[k[:, None] + offsets[None, :]]},
            xs[k[:, None] + offsets[None, :] + 1])
