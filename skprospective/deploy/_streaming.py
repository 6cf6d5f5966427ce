"""Streaming predictor: one sensor sample in, one prediction out, no per-step allocation."""

import contextlib
import json
import warnings

import numpy as np
import torch

from ._artifact import export_program, file_kind, onnx_session

_META_FILE = "skprospective.json"
_TORCHSCRIPT_DEPRECATION = (
    "TorchScript in StreamingPredictor ({what}) is deprecated and will be removed: "
    "write a device artifact with skprospective.deploy.export_model and load it with "
    "StreamingPredictor.from_artifact (onnxruntime, faster and no code in the file).")


class StreamingPredictor:
    """Sample-by-sample predictions of a fitted estimator or a device artifact.

    The causal window is kept in a preallocated ring buffer of
    ``2 * window`` rows in which every sample is written twice (at ``i`` and
    ``i + window``), so the current window is always one contiguous slice;
    the ``window`` possible slices (and, for onnxruntime, one IO binding per
    slice) are created once, up front. A step therefore only copies one sample
    into the buffer and runs the model on the slice in place.

    The first sample after construction or :meth:`reset` fills the whole
    window, which is exactly the left-edge padding of
    :func:`~skprospective.preprocessing.causal_window_indices`: stepping
    through a series gives the same values as ``estimator.predict`` on the
    whole series (up to float32 rounding, since the deployed model scales in
    float32). Call :meth:`reset` where ``predict`` would see a new ``sequence``.

    Three runtimes, all with the same ring buffer:

    * ``StreamingPredictor(estimator)``: the estimator's eager torch modules
      (``inference_module``, one per task, all built at construction);
    * ``StreamingPredictor.from_artifact(path)`` on an ONNX artifact
      (:func:`export_model`): onnxruntime, one thread, sequential execution,
      IO binding straight on the ring buffer (the fastest; ``runtime ==
      "onnxruntime"``);
    * the same on a ``.pt2`` artifact: the ``torch.export`` program
      (``runtime == "torch.export"``).

    Task-free streaming: with ``task="auto"`` (a model with a mode recogniser, or an
    artifact exported with one) every step runs all task heads and the recogniser on
    the window (with the switcher's ``period``, the recogniser only every period and the
    heads alone in between, except in a ``.pt2`` artifact, whose one graph computes
    both every step), and a :class:`ModeSwitcher` decides the active mode over time (a
    new mode needs a confident recogniser for a dwell time; the switch is rate-limited);
    :attr:`mode` and :attr:`confidence` then say which head is in command and how sure
    the recogniser is of it (the CAN frame carries both, see :class:`CANExporter`).
    ``set_task(label)`` overrides the recogniser by hand; ``set_task("auto")`` hands
    the choice back.

    Everything is run once at construction, so neither the first step nor a
    task switch pays for warm-up inside a real-time loop. Non-finite inputs are
    not rejected: a NaN sample makes the predictions NaN while it is in the
    window, which a :class:`SafetyLimiter` then holds.

    Parameters
    ----------
    estimator : fitted estimator
        Needs ``window``, ``n_features_in_``, ``n_outputs_``, ``predict`` and
        ``inference_module(task)`` (e.g. :class:`~skprospective.TaskIncrementalRegressor`).
    task : label or "auto", default=None
        Task (locomotion mode) whose head predicts, or ``"auto"`` for the mode
        recogniser's choice; see :meth:`set_task`.
    trace : bool, default=False
        Deprecated: run TorchScript modules (:func:`torch.jit.trace` and
        :func:`torch.jit.freeze`) instead of the eager modules. Export an
        artifact with :func:`export_model` instead.
    switcher : ModeSwitcher or dict, default=None
        The decisions over time for ``task="auto"``: a :class:`ModeSwitcher` on
        ``tasks_`` (labels in that order), or a dict of its keyword arguments
        (``sample_rate``, ``threshold``, ``dwell``, ``max_rate``, ``period``; the labels
        are ``tasks_``). None builds ``ModeSwitcher(tasks_, sampling_rate)`` with its
        defaults when the sampling rate is known (an artifact's metadata), and is an
        error for ``task="auto"`` otherwise.

    Attributes
    ----------
    window : int
    n_features_in_ : int
    n_outputs_ : int
    tasks_ : list
        The tasks this predictor can switch between.
    task : label
        The current task.
    runtime : {"eager", "torchscript", "onnxruntime", "torch.export"}
    metadata : dict or None
        The artifact's metadata (see :func:`export_model`); None for an estimator.
    has_recognizer : bool
        Whether ``task="auto"`` is possible (the model or artifact has a recogniser).
    auto : bool
        Whether the recogniser chooses the head (``task == "auto"``).
    mode : label
        The head in command: the set task, or the switcher's active mode.
    confidence : float or None
        The last recognition's probability of :attr:`mode` (the last step's, without a
        ``period``); None when the task was set by hand.
    switcher : ModeSwitcher or None
    feature_names_in_ : ndarray of str
        Only when the model was fitted on named columns.

    Examples
    --------
    >>> import numpy as np
    >>> from skprospective import TaskIncrementalRegressor
    >>> from skprospective.deploy import StreamingPredictor
    >>> X = np.random.default_rng(0).normal(size=(200, 3))
    >>> y = X[:, 0] - X[:, 1]
    >>> est = TaskIncrementalRegressor(window=4, max_epochs=1, random_state=0).fit(X, y)
    >>> stream = StreamingPredictor(est)
    >>> online = np.array([stream.step(x) for x in X[:20]])
    >>> bool(np.allclose(online, est.predict(X[:20]), atol=1e-4))
    True

    Task-free: two tasks, the recogniser picks the head, the switcher decides when.

    >>> from skprospective.deploy import ModeSwitcher
    >>> est.partial_fit(X + 3, X[:, 1], task=1)
    TaskIncrementalRegressor(max_epochs=1, random_state=0, window=4)
    >>> auto = StreamingPredictor(est, task="auto",
    ...                           switcher=ModeSwitcher(est.tasks_, sample_rate=100))
    >>> _ = [auto.step(x) for x in X[:30]]
    >>> auto.mode in est.tasks_, 0.0 <= auto.confidence <= 1.0
    (True, True)
    """

    def __init__(self, estimator, task=None, *, trace=False, switcher=None):
        if hasattr(estimator, "members_"):
            raise TypeError(f"{type(estimator).__name__} streams from its artifact: write "
                            "it with export_model and use StreamingPredictor.from_artifact "
                            "(the graph averages the members).")
        if trace:
            warnings.warn(_TORCHSCRIPT_DEPRECATION.format(what="trace=True"),
                          DeprecationWarning, stacklevel=2)
        self._estimator = estimator
        self._trace = bool(trace)
        self._modules = {}
        self.runtime = "torchscript" if trace else "eager"
        self.metadata = None
        tasks = list(getattr(estimator, "tasks_", [None]))
        y_1d = _predicts_1d(estimator, tasks[0] if _is_auto(task) else task)
        self._setup(int(estimator.window), int(estimator.n_features_in_),
                    int(estimator.n_outputs_), y_1d)
        self.has_recognizer = getattr(estimator, "recognizer_", None) is not None
        self.tasks_ = list(getattr(estimator, "tasks_", [task]))
        names = getattr(estimator, "feature_names_in_", None)
        if names is not None:
            self.feature_names_in_ = np.asarray(names, dtype=object)
        if self.has_recognizer:
            self._all = _EagerRunner(estimator).bind(self._rows, self._views,
                                                     len(self.tasks_), self.n_outputs_)
        self._init_switcher(switcher, None)
        self._init_heads(lambda: _EagerRunner(estimator, recognizer=False))
        self.set_task(task)
        # Build (and trace) every task's module now: a switch inside the loop is then free.
        for other in getattr(estimator, "tasks_", ()):
            self._module_for(other)

    # ------------------------------------------------------------------ artifacts

    @classmethod
    def from_artifact(cls, path, task=None, *, threads=1, switcher=None):
        """Streaming predictor running a device artifact written by :func:`export_model`.

        The file's kind is read from its content: an ONNX artifact runs with
        onnxruntime (``threads`` intra-op threads, one inter-op thread,
        sequential execution, IO binding on preallocated buffers); a ``.pt2``
        artifact runs its ``torch.export`` program (loading it may unpickle:
        only from sources you trust). A TorchScript file written by the
        deprecated :meth:`export` still loads, with a :class:`DeprecationWarning`.

        Parameters
        ----------
        path : str or path
        task : label or "auto", default=None
            Task whose head predicts (``None``: the artifact holds one task or a
            shared head; ``"auto"``: the recogniser's choice, for an artifact exported
            with one). A label is also found by its text (``"1"`` finds ``1``).
        threads : int, default=1
            onnxruntime intra-op threads (one is fastest for one window per step).
        switcher : ModeSwitcher or dict, default=None
            For ``task="auto"``, as in the constructor; None builds one with the
            artifact's sampling rate.

        Returns
        -------
        predictor : StreamingPredictor

        Raises
        ------
        ValueError
            If the file is not an skprospective artifact.
        ImportError
            For an ONNX artifact when onnxruntime is not installed
            (``pip install 'skprospective[deploy]'``).
        """
        kind = file_kind(path)
        if kind == "torchscript":
            warnings.warn(_TORCHSCRIPT_DEPRECATION.format(what="a TorchScript file"),
                          DeprecationWarning, stacklevel=2)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", DeprecationWarning)
                predictor = cls.from_torchscript(path)
            if task is not None:
                predictor.set_task(task)
            return predictor
        if kind == "onnx":
            session, meta = onnx_session(path, threads=threads)
            runner = _OnnxRunner(session)
        elif kind == "pt2":
            program, meta = export_program(path)
            runner = _ExportRunner(program)
        elif kind == "model":
            raise ValueError(f"{path} is a save_model file, not an artifact: load it with "
                             "skprospective.load_model and pass the estimator to "
                             "StreamingPredictor, or write an artifact with export_model.")
        else:
            raise ValueError(f"{path} is not an skprospective artifact (neither ONNX nor "
                             "torch.export); write one with skprospective.deploy.export_model.")
        self = cls.__new__(cls)
        self._estimator = None
        self._trace = False
        self._modules = {}
        self.metadata = meta
        self.runtime = runner.runtime
        self._setup(int(meta["window"]), int(meta["n_features"]), int(meta["n_outputs"]),
                    bool(meta["y_1d"]))
        self.tasks_ = list(meta["tasks"])
        if meta.get("feature_names") is not None:
            self.feature_names_in_ = np.asarray(meta["feature_names"], dtype=object)
        self._runner = runner.bind(self._rows, self._views, len(self.tasks_), self.n_outputs_)
        self.has_recognizer = bool(meta.get("recognizer"))
        self._all = self._runner if self.has_recognizer else None
        self._init_switcher(switcher, meta.get("sampling_rate_hz"))
        if kind == "onnx":
            # torch.export programs keep one graph: the probabilities come every step.
            self._init_heads(lambda: _heads_only_onnx(path, threads))
        self.set_task(task)
        return self

    # --------------------------------------------------------------------- set-up

    def _setup(self, window, n_features, n_outputs, y_1d):
        self.window = window
        self.n_features_in_ = n_features
        self.n_outputs_ = n_outputs
        self._y_1d = y_1d
        self._buffer = torch.zeros(2 * window, n_features, dtype=torch.float32)
        self._rows = self._buffer.numpy()  # shares memory: numpy writes go straight in
        self._views = [self._buffer[h + 1 : h + 1 + window].unsqueeze(0) for h in range(window)]
        self._head = -1
        self._runner = None
        self.auto = False
        self._proba = None
        self.has_recognizer = False
        self.switcher = None
        self._all = None
        self._heads = None  # every head without the recogniser, between two recognitions

    def _init_switcher(self, switcher, sampling_rate):
        from ._modes import ModeSwitcher

        if isinstance(switcher, dict):
            switcher = ModeSwitcher(self.tasks_, **switcher)
        if switcher is not None:
            if not isinstance(switcher, ModeSwitcher):
                raise TypeError(f"switcher must be a ModeSwitcher or a dict of its "
                                f"arguments, got {type(switcher).__name__}.")
            if [_task_key(t) for t in switcher.labels] != [_task_key(t) for t in self.tasks_]:
                raise ValueError(f"The switcher's labels {switcher.labels} must be this "
                                 f"model's tasks, in order: {self.tasks_}.")
        elif self.has_recognizer and sampling_rate:
            switcher = ModeSwitcher(self.tasks_, sample_rate=sampling_rate)
        self.switcher = switcher

    def _init_heads(self, make_runner):
        """With a switcher ``period``: a runner of the heads alone for the samples between
        two runs of the recogniser (None where the runtime cannot leave it out)."""
        if self.has_recognizer and self.switcher is not None \
                and self.switcher.period_samples > 1:
            runner = make_runner()
            if runner is not None:
                self._heads = runner.bind(self._rows, self._views, len(self.tasks_),
                                          self.n_outputs_)

    def set_task(self, task):
        """Switch the task head for the next steps; the window of past samples is kept.

        Parameters
        ----------
        task : label or "auto"
            One of ``tasks_`` (``None`` when there is a single task or a shared head),
            or ``"auto"``: the recogniser and ``switcher`` choose from the next step
            on (the switcher starts from the current mode, so handing over does not
            jump).

        Returns
        -------
        self : StreamingPredictor
        """
        if _is_auto(task):
            if not self.has_recognizer:
                raise ValueError("task='auto' needs a mode recogniser; this "
                                 + ("artifact was exported without one (export_model "
                                    "recognizer=True)" if self.metadata is not None else
                                    "estimator has none (one task, a shared head or "
                                    "recognizer=None)") + ".")
            if self.switcher is None:
                raise ValueError("task='auto' needs the stream's sampling rate: pass "
                                 "switcher=ModeSwitcher(predictor.tasks_, sample_rate=...).")
            if not self.auto:
                current = getattr(self, "task", None)
                self.switcher.reset()
                if current is not None and not _is_auto(current):
                    self.switcher.mode = current
            self.auto, self.task = True, "auto"
            return self
        self.auto = False
        self._proba = None
        if self._runner is not None:
            index = self._task_index(task)
            self._runner.select(index)
            task = self.tasks_[index]
        else:
            self._module = self._module_for(task)
            keys = [_task_key(t) for t in self.tasks_]
            index = keys.index(_task_key(task)) if _task_key(task) in keys else 0
        self.task = task
        self._fixed_index = index
        return self

    def _task_index(self, task):
        keys = [_task_key(t) for t in self.tasks_]
        if task is None:
            if len(self.tasks_) == 1 or self.metadata.get("shared_head"):
                return 0
            raise ValueError(f"This artifact holds {len(self.tasks_)} tasks {self.tasks_}; "
                             "pass task= (skprospective stream: --task) to choose the head.")
        if _task_key(task) in keys:
            return keys.index(_task_key(task))
        # Labels come back from the artifact's JSON: also match them by their text, so
        # "1" (e.g. from a command line) finds the integer task 1.
        by_text = [i for i, t in enumerate(self.tasks_) if str(t) == str(task)]
        if len(by_text) == 1:
            return by_text[0]
        raise ValueError(f"Unknown task {task!r}; the artifact holds {self.tasks_}.")

    def _module_for(self, task):
        key = _task_key(task)
        if key not in self._modules:
            if self._estimator is None:
                raise ValueError(f"This predictor was loaded for task {self.task!r} only, "
                                 f"not {task!r}.")
            module = self._estimator.inference_module(task)  # validates the task
            module = self._traced(module) if self._trace else module
            self._modules[key] = self._warm(module)
        return self._modules[key]

    def _warm(self, module):
        with torch.inference_mode():
            for _ in range(3):  # TorchScript optimises on its first runs: not in the loop
                module(self._views[0])
        return module

    def _traced(self, module):
        with torch.no_grad(), _quiet_jit():
            # Freezing inlines the weights as constants: ~10% off a small step.
            return torch.jit.freeze(torch.jit.trace(module, self._views[0].clone()))

    @property
    def mode(self):
        """The head in command: the set task, or the switcher's active mode."""
        if self.auto:
            return self.switcher.mode
        return self.task

    @property
    def confidence(self):
        """The last recognition's probability of :attr:`mode` (None: set by hand)."""
        if not self.auto or self._proba is None:
            return None
        return float(self._proba[self.switcher.mode_index])

    @property
    def mode_index(self):
        """Position of :attr:`mode` in ``tasks_`` (None before the first auto step)."""
        if self.auto:
            return self.switcher.mode_index
        return self._fixed_index

    def reset(self):
        """Forget the window: the next sample primes it again (start of a new trial).

        In ``task="auto"`` the switcher is reset too.

        Returns
        -------
        self : StreamingPredictor
        """
        self._head = -1
        if self.auto:
            self.switcher.reset()
            self._proba = None
        return self

    # ----------------------------------------------------------------------- step

    def step(self, x, out=None):
        """Push one sensor sample and predict from the updated window.

        Parameters
        ----------
        x : array-like of shape (n_features_in_,)
            Raw sensor sample (same units and column order as in training).
        out : ndarray of shape (n_outputs_,), default=None
            Write the prediction here instead of returning a new array (only
            for multi-output models).

        Returns
        -------
        y : float or ndarray of shape (n_outputs_,)
            A float when the estimator was fitted on 1-D ``y``.
        """
        x = np.asarray(x)
        if x.shape != (self.n_features_in_,):
            raise ValueError(f"Expected one sample of shape ({self.n_features_in_},), "
                             f"got {x.shape}.")
        w = self.window
        with np.errstate(over="ignore", invalid="ignore"):  # 1e300 -> inf in float32
            if self._head < 0:
                self._rows[:] = x
                self._head = 0
            else:
                self._head = h = (self._head + 1) % w
                self._rows[h] = x
                self._rows[h + w] = x
        if self.auto:
            due = self.switcher.due
            if due or self._heads is None:
                heads, proba = self._all.run_all(self._head)
                if due:  # a copy with a period: the runner's buffer may change in between
                    self._proba = proba if self.switcher.period_samples == 1 else proba.copy()
                _, y = self.switcher._command(proba if due else None, heads)
            else:  # between two runs of the recogniser: its last probabilities hold
                _, y = self.switcher._command(None, self._heads.run_heads(self._head))
        elif self._runner is not None:
            y = self._runner.run(self._head)  # a view of the runner's output buffer
        else:
            with torch.inference_mode():
                y = self._module(self._views[self._head])[0].numpy()
        if self._y_1d:
            return float(y[0])
        if out is None:
            return y.astype(np.float64)  # a copy: the buffer is overwritten next step
        out[...] = y
        return out

    # ------------------------------------------------------------ TorchScript (old)

    def export(self, path):
        """Deprecated: save the current task's module as TorchScript.

        Use :func:`export_model` (ONNX or ``torch.export``) instead. The file loads
        with :func:`torch.jit.load` (``forward`` takes ``(batch, window,
        n_features)`` float32 raw windows) or with :meth:`from_torchscript`. Only
        load such files from sources you trust: TorchScript files contain code.

        Parameters
        ----------
        path : str or path

        Returns
        -------
        path : str or path
        """
        warnings.warn(_TORCHSCRIPT_DEPRECATION.format(what="export()"), DeprecationWarning,
                      stacklevel=2)
        if self._runner is not None:
            raise ValueError(f"A predictor running an artifact ({self.runtime}) has no "
                             "TorchScript module to export.")
        module = self._module
        if not isinstance(module, torch.jit.ScriptModule):
            module = self._traced(module)
        meta = {"window": self.window, "n_features_in": self.n_features_in_,
                "n_outputs": self.n_outputs_, "y_1d": self._y_1d, "task": self.task}
        with _quiet_jit():
            torch.jit.save(module, str(path), _extra_files={_META_FILE: json.dumps(meta)})
        return path

    @classmethod
    def from_torchscript(cls, path):
        """Deprecated: streaming predictor from a file written by :meth:`export`.

        Reads files written before device artifacts existed (its one task only); use
        :func:`export_model` and :meth:`from_artifact` for new ones.

        Parameters
        ----------
        path : str or path

        Returns
        -------
        predictor : StreamingPredictor
        """
        warnings.warn(_TORCHSCRIPT_DEPRECATION.format(what="from_torchscript()"),
                      DeprecationWarning, stacklevel=2)
        extra = {_META_FILE: ""}
        with _quiet_jit():
            module = torch.jit.load(str(path), map_location="cpu", _extra_files=extra)
        if not extra[_META_FILE]:
            raise ValueError(f"{path} was not written by StreamingPredictor.export.")
        meta = json.loads(extra[_META_FILE])
        self = cls.__new__(cls)
        self._estimator = None
        self._trace = True
        self.runtime = "torchscript"
        self.metadata = None
        self._setup(meta["window"], meta["n_features_in"], meta["n_outputs"], meta["y_1d"])
        self.tasks_ = [meta["task"]]
        self._modules = {_task_key(meta["task"]): self._warm(module.eval())}
        self.task = meta["task"]
        self._fixed_index = 0
        self._module = module
        return self


class _OnnxRunner:
    """onnxruntime on the ring buffer: one IO binding per window slice, made up front."""

    runtime = "onnxruntime"

    def __init__(self, session):
        self.session = session

    def bind(self, rows, views, n_tasks, n_outputs):
        import onnxruntime as ort

        from ._artifact import INPUT_NAME, OUTPUT_NAME, PROBA_NAME

        self.output = np.zeros((1, n_tasks, n_outputs), dtype=np.float32)
        out_value = ort.OrtValue.ortvalue_from_numpy(self.output)
        outputs = [o.name for o in self.session.get_outputs()]
        self.proba = np.zeros((1, n_tasks), dtype=np.float32)
        proba_value = (ort.OrtValue.ortvalue_from_numpy(self.proba)
                       if PROBA_NAME in outputs else None)
        # Each binding points at one slice of the ring buffer (shared memory: no copy).
        self._inputs = [rows[h + 1 : h + 1 + len(views)][None] for h in range(len(views))]
        self._values = [ort.OrtValue.ortvalue_from_numpy(v) for v in self._inputs]
        self.bindings = []
        for value in self._values:
            binding = self.session.io_binding()
            binding.bind_ortvalue_input(INPUT_NAME, value)
            binding.bind_ortvalue_output(OUTPUT_NAME, out_value)
            if proba_value is not None:
                binding.bind_ortvalue_output(PROBA_NAME, proba_value)
            self.bindings.append(binding)
        self._out_value, self._proba_value = out_value, proba_value
        self.select(0)
        for binding in self.bindings[:3]:  # first runs allocate the session's arenas
            self.session.run_with_iobinding(binding)
        return self

    def select(self, index):
        self.row = self.output[0, index]

    def run(self, head):
        # No RunOptions argument: an empty one costs ~0.1 ms per call in onnxruntime 1.32.
        self.session.run_with_iobinding(self.bindings[head])
        return self.row

    def run_all(self, head):
        """Every head's output ``(n_tasks, n_outputs)`` and the task probabilities."""
        self.session.run_with_iobinding(self.bindings[head])
        return self.output[0], self.proba[0]

    def run_heads(self, head):
        """Every head's output ``(n_tasks, n_outputs)``."""
        self.session.run_with_iobinding(self.bindings[head])
        return self.output[0]


def _heads_only_onnx(path, threads):
    """An :class:`_OnnxRunner` of the artifact's graph without the recogniser (None when
    the ``onnx`` package, which prunes it, is not installed)."""
    from ._artifact import OUTPUT_NAME, onnx_session

    try:
        session, _ = onnx_session(path, threads=threads, outputs=[OUTPUT_NAME])
    except ImportError:
        warnings.warn("The onnx package is not installed: with a recognition period the "
                      "recogniser still runs on every step (pip install "
                      "'skprospective[deploy]').", RuntimeWarning, stacklevel=4)
        return None
    return _OnnxRunner(session)


class _ExportRunner:
    """The torch.export program's graph, called with its lifted weights (no pytree wrapper)."""

    runtime = "torch.export"

    def __init__(self, program):
        self.program = program
        self.forward = _direct_call(program)

    def bind(self, rows, views, n_tasks, n_outputs):
        self.views = views
        with torch.inference_mode():
            for _ in range(3):
                self.forward(views[0])
        self.index = 0
        return self

    def select(self, index):
        self.index = index

    def run(self, head):
        with torch.inference_mode():
            return _first(self.forward(self.views[head]))[0, self.index].numpy()

    def run_all(self, head):
        with torch.inference_mode():
            angles, proba = self.forward(self.views[head])
        return angles[0].numpy(), proba[0].numpy()

    def run_heads(self, head):
        with torch.inference_mode():
            return _first(self.forward(self.views[head]))[0].numpy()


class _EagerRunner(_ExportRunner):
    """Every head and the recogniser of a fitted estimator, eager (for ``task="auto"``)."""

    runtime = "eager"

    def __init__(self, estimator, recognizer=True):
        from ._artifact import _SCALING, _AllTasks

        self.forward = _AllTasks(estimator.module_, range(len(estimator.tasks_)),
                                 [getattr(estimator, n) for n in _SCALING],
                                 estimator.recognizer_ if recognizer else None).eval()


def _first(output):
    return output[0] if isinstance(output, (tuple, list)) else output


def _direct_call(program):
    """``program.module()`` without its per-call input checks and pytree (un)flattening.

    The graph takes the lifted parameters, buffers and constants, then the input;
    calling it directly halves the step time. Falls back to ``program.module()`` for
    programs with other inputs or outputs (none of :func:`export_model`'s).
    """
    signature = program.graph_signature
    state = {**program.state_dict, **program.constants}
    lifted, simple = [], True
    for spec in signature.input_specs:
        kind = spec.kind.name
        if kind == "USER_INPUT":
            continue
        if kind in ("PARAMETER", "BUFFER", "CONSTANT_TENSOR") and spec.target in state:
            lifted.append(state[spec.target])
        else:
            simple = False
    users = [s for s in signature.input_specs if s.kind.name == "USER_INPUT"]
    outputs = signature.output_specs
    simple = simple and len(users) == 1 and outputs and all(
        o.kind.name == "USER_OUTPUT" for o in outputs)
    if not simple:
        module = program.module()
        return module
    graph = program.graph_module
    if len(outputs) == 1:
        def forward(windows):
            return graph(*lifted, windows)[0]
    else:
        def forward(windows):
            return tuple(graph(*lifted, windows))
    return forward


@contextlib.contextmanager
def _quiet_jit():
    # TorchScript is deprecated upstream (and here): only for files already written.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", category=DeprecationWarning)
        warnings.simplefilter("ignore", category=FutureWarning)
        yield


def _is_auto(task):
    return isinstance(task, str) and task == "auto"


def _task_key(task):
    # Labels may be unhashable numpy scalars or arrays of one label; key by value.
    return repr(task.item() if isinstance(task, np.generic) else task)


def _predicts_1d(estimator, task):
    # Ask predict itself (public API) whether it returns (n,) or (n, n_outputs).
    probe = np.zeros((1, int(estimator.n_features_in_)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "X does not have valid feature names"
        return np.ndim(estimator.predict(probe, task=task)) == 1
