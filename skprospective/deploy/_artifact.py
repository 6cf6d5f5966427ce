"""Device artifacts: a fitted estimator's inference graph in one small file (ONNX or torch.export).

An artifact holds only what inference needs: the backbone, the chosen task heads, the
input and output scaling, the mode recogniser when there is one, and metadata (features,
window, tasks, outputs, version, a content hash). Its one graph maps raw sensor windows
``(batch, window, n_features)`` to raw joint angles of every task it holds, ``(batch,
n_tasks, n_outputs)``, and, with a recogniser, to the probability of each of those tasks,
``(batch, n_tasks)``; nothing of the training state (rehearsal buffer, strategy,
history) is in it.
"""

import contextlib
import copy
import hashlib
import json
import logging
import os
import tempfile
import warnings
import zipfile
from pathlib import Path

import numpy as np
import torch
from torch import nn

from ..nn import FeedForwardHead, FoldedSummaryClassifier, SummaryClassifier

#: The ``format=`` choices of :func:`export_model`.
FORMATS = ("onnx", "pt2")
#: ``metadata["format"]`` of every artifact, and the layout version it follows.
ARTIFACT_FORMAT = "skprospective-artifact"
ARTIFACT_VERSION = 1
#: Name of the metadata inside a ``.pt2`` archive (``torch.export.save`` extra file).
META_FILE = "skprospective.json"
#: Prefix of the metadata keys of an ONNX model (``ModelProto.metadata_props``).
META_PREFIX = "skprospective."
INPUT_NAME, OUTPUT_NAME, PROBA_NAME = "windows", "angles", "task_proba"
_SCALING = ("x_mean_", "x_scale_", "y_mean_", "y_scale_")


class _AllTasks(nn.Module):
    """Raw windows ``(batch, window, n_features)`` -> raw angles ``(batch, n_tasks, n_outputs)``.

    With a ``recognizer`` (the estimator's ``recognizer_``) it also returns the task
    probabilities ``(batch, n_tasks)``: the recogniser's softmax restricted to the chosen
    tasks (its logits of those tasks, renormalised), from the same backbone pass when it
    reads the backbone's features. One backbone pass serves every chosen task. The heads' two layers are stacked so
    that all heads cost one matrix product each (not two small ones per head). With
    progressive columns (PNN) the first ``max(task) + 1`` columns run once, a static
    number, and task ``k``'s head reads column ``k``. Every task's output equals
    ``estimator.inference_module(task)`` on the same windows up to float32 rounding.
    """

    def __init__(self, network, task_indices, scaling, recognizer=None):
        super().__init__()
        network = copy.deepcopy(network).eval().requires_grad_(False)
        self.recognizer = None
        if isinstance(recognizer, SummaryClassifier):
            # The same logits in fewer graph operations, the chosen tasks' columns only.
            self.recognizer = FoldedSummaryClassifier(recognizer, task_indices).eval()
            self.recognizer_columns = None
        elif recognizer is not None:
            self.recognizer = copy.deepcopy(recognizer).eval().requires_grad_(False)
            self.register_buffer("recognizer_columns",
                                 torch.as_tensor([int(i) for i in task_indices]))
        self.backbone = network.backbone
        self.task_aware = bool(network.task_aware_backbone)
        heads = [0 if network.shared_head else int(i) for i in task_indices]
        self.columns = [int(i) for i in task_indices]
        if self.task_aware:
            # One row per task: its own column's features through its own head.
            used, self.rows = heads, None
            self.n_columns = max(self.columns) + 1
        else:
            # One row per distinct head; tasks that share a head read the same row.
            used = list(dict.fromkeys(heads))
            self.rows = [used.index(h) for h in heads]
            if self.rows == list(range(len(used))):
                self.rows = None
        modules = [network.heads[h] for h in used]
        self.fused = all(isinstance(m, FeedForwardHead) for m in modules)
        if self.fused:
            first = [m.net[0] for m in modules]
            second = [m.net[2] for m in modules]
            self.hidden = first[0].out_features
            if self.task_aware:  # (n_rows, hidden, features)
                w1 = torch.stack([layer.weight for layer in first])
            else:  # (features, n_rows * hidden): one product for every head
                w1 = torch.cat([layer.weight for layer in first]).T
            self.register_buffer("w1", w1.detach().contiguous().float())
            self.register_buffer("b1", torch.stack([layer.bias for layer in first]).detach())
            self.register_buffer("w2", torch.stack([layer.weight.T for layer in second])
                                 .detach().contiguous())  # (n_rows, hidden, outputs)
            self.register_buffer("b2", torch.stack([layer.bias for layer in second]).detach())
        else:
            self.heads = nn.ModuleList(modules)
        for name, value in zip(("x_mean", "x_scale", "y_mean", "y_scale"), scaling):
            self.register_buffer(name, torch.as_tensor(np.asarray(value), dtype=torch.float32))

    def forward(self, windows):
        x = (windows - self.x_mean) / self.x_scale
        if self.task_aware:
            columns = self.backbone.column_features(x, self.n_columns)
            features = torch.stack([columns[c] for c in self.columns], dim=1)  # (B, T, F)
            if self.fused:
                h = torch.einsum("btf,thf->bth", features, self.w1)
            else:
                y = torch.stack([head(features[:, i]) for i, head in enumerate(self.heads)], 1)
        else:
            z = self.backbone(x)
            if self.fused:
                h = (z @ self.w1).reshape(z.shape[0], -1, self.hidden)  # (B, rows, H)
            else:
                y = torch.stack([head(z) for head in self.heads], dim=1)
        if self.fused:
            h = torch.relu(h + self.b1)
            y = torch.matmul(h.transpose(0, 1), self.w2).transpose(0, 1) + self.b2
        if self.rows is not None:
            y = y[:, self.rows]
        angles = y * self.y_scale + self.y_mean
        if self.recognizer is None:
            return angles
        if self.recognizer.reads_windows:
            logits = self.recognizer(x)
        else:  # "features": a task-free backbone (the estimator never pairs it with PNN)
            logits = self.recognizer(z)
        if self.recognizer_columns is not None:
            logits = logits[:, self.recognizer_columns]
        return angles, torch.softmax(logits, dim=1)


class _MemberMean(nn.Module):
    """The mean of several :class:`_AllTasks` graphs' angles (a seed ensemble's members),
    with the first one's task probabilities when it has a recogniser."""

    def __init__(self, graphs):
        super().__init__()
        self.graphs = nn.ModuleList(graphs)
        self.with_proba = graphs[0].recognizer is not None

    def forward(self, windows):
        outputs = [graph(windows) for graph in self.graphs]
        if not self.with_proba:
            return torch.stack(outputs).mean(dim=0)
        angles = torch.stack([outputs[0][0], *outputs[1:]]).mean(dim=0)
        return angles, outputs[0][1]


def export_model(estimator, path, *, tasks=None, format="onnx", recognizer="auto",
                 sampling_rate=None, output_names=None, units=None):
    """Write a fitted estimator's device artifact: the inference graph and its metadata.

    The artifact holds only what inference needs: the backbone, the chosen task heads,
    the input and output scaling baked around them, and metadata. Its graph takes raw
    sensor windows, float32 ``windows`` of shape ``(batch, window, n_features)`` (oldest
    row first), and returns raw joint angles, float32 ``angles`` of shape ``(batch,
    n_tasks, n_outputs)``: ``angles[:, k]`` is ``estimator.inference_module(tasks[k])``
    on the same windows (up to float32 rounding). With the mode recogniser it has a
    second output, float32 ``task_proba`` of shape ``(batch, n_tasks)``: the
    recogniser's probabilities of the artifact's tasks (``predict_task_proba``
    renormalised over them), which task-free streaming (``task="auto"``) routes by. No
    training data is in it: keep the :func:`~skprospective.save_model` file to learn on.

    Load it with :meth:`StreamingPredictor.from_artifact` (or ``skprospective stream
    --model``); on a device an ONNX artifact needs only ``onnxruntime`` (the metadata is
    in ``session.get_modelmeta().custom_metadata_map``, keys prefixed
    ``skprospective.``, JSON values).

    Parameters
    ----------
    estimator : TaskIncrementalRegressor, ProspectiveRehearsalRegressor or \
            SeedEnsembleRegressor
        Fitted (any backbone, also progressive columns). A seed ensemble's graph holds
        every member and returns their mean angles, with the first member's recogniser
        (``benchmarks/ensemble_cost/`` measures what each member adds to a step).
    path : str or path-like
        Where to write the file (written to a temporary file first, then renamed).
    tasks : label or list of labels, default=None
        The task heads to include, in this order (default: every task in ``tasks_``).
    format : {"onnx", "pt2"}, default="onnx"
        ``"onnx"``: ``torch.onnx.export(..., dynamo=True)`` (needs ``onnx`` and
        ``onnxscript``: ``pip install 'skprospective[deploy]'``), run with
        onnxruntime; loading it runs no code from the file. ``"pt2"``:
        :func:`torch.export.export` and :func:`torch.export.save`, run with torch;
        ``torch.export.load`` may unpickle, so load ``.pt2`` files only from sources
        you trust.
    recognizer : "auto" or bool, default="auto"
        Include the mode recogniser (the ``task_proba`` output). ``"auto"``: when the
        estimator has one and at least two tasks are exported; True: the same, but an
        error when that is not possible; False: never (a smaller, fixed-task artifact).
    sampling_rate : float, default=None
        Sensor sampling rate in Hz the model was trained at, recorded in the metadata
        (the estimator does not know it; ``None`` records "unknown").
    output_names : list of str, default=None
        Name of each output (e.g. ``["knee_angle_r"]``); ``None`` records "unknown".
    units : str or list of str, default=None
        Unit of each output (one string for all, e.g. ``"deg"``); ``None`` records
        "unknown" (the units of the training targets).

    Returns
    -------
    metadata : dict
        What the artifact records: ``format``, ``format_version``,
        ``skprospective_version``, ``estimator``, ``backbone``, ``window``,
        ``n_features``, ``feature_names`` (``None`` for a model fitted on arrays),
        ``sampling_rate_hz``, ``tasks``, ``shared_head``, ``n_outputs``,
        ``output_names``, ``units``, ``y_1d``, ``input``, ``output``, ``recognizer``
        (its kind, ``"features"``, ``"summary"`` or ``"windows"``, or None),
        ``recognizer_settings`` (a summary recogniser's resolved ``recognizer_window``
        and ``recognizer_span``, None for the whole window, and its
        ``recognizer_clip``, None for no limit; None for other kinds),
        ``task_proba`` (the second output's description, or None), ``members`` (the
        number of models averaged: 1, or a seed ensemble's ``n_members``) and
        ``content_sha256`` (SHA-256 of the graph's tensors and the other metadata:
        equal for the ONNX and the ``.pt2`` artifact of the same model and tasks).

    Examples
    --------
    >>> import numpy as np, os, tempfile
    >>> from skprospective import TaskIncrementalRegressor
    >>> from skprospective.deploy import StreamingPredictor, export_model
    >>> X = np.random.default_rng(0).normal(size=(200, 3))
    >>> est = TaskIncrementalRegressor(window=4, max_epochs=1, random_state=0).fit(X, X[:, 0])
    >>> path = os.path.join(tempfile.mkdtemp(), "model.pt2")
    >>> meta = export_model(est, path, format="pt2", units="deg")
    >>> meta["window"], meta["tasks"], meta["output"]["shape"]
    (4, [0], ['batch', 1, 1])
    >>> stream = StreamingPredictor.from_artifact(path)
    >>> online = np.array([stream.step(x) for x in X[:20]])
    >>> bool(np.allclose(online, est.predict(X[:20]), atol=1e-4))
    True
    """
    if format not in FORMATS:
        raise ValueError(f"format must be one of {FORMATS}, got {format!r}.")
    # A SeedEnsembleRegressor: its members' graphs, averaged; the first one's recogniser.
    members = getattr(estimator, "members_", None)
    models = [estimator] if members is None else list(members)
    for model in models:
        for name in ("module_", "tasks_", *_SCALING):
            if not hasattr(model, name):
                raise TypeError(f"export_model needs a fitted skprospective estimator; "
                                f"{type(model).__name__} has no {name}.")
    first = models[0]
    labels = _chosen_tasks(first, tasks)
    indices = [list(first.tasks_).index(label) for label in labels]
    chosen = _chosen_recognizer(first, recognizer, len(labels))
    graphs = [_AllTasks(model.module_, indices, [getattr(model, name) for name in _SCALING],
                        chosen if model is first else None).eval() for model in models]
    module = graphs[0] if members is None else _MemberMean(graphs).eval()
    meta = _metadata(first, labels, sampling_rate, output_names, units, chosen)
    meta["members"] = len(models)
    if members is not None:
        meta["estimator"] = f"{type(estimator).__name__}({meta['estimator']})"
    meta["content_sha256"] = _content_hash(module, meta)
    window, n_features = int(first.window), int(first.n_features_in_)
    example = torch.zeros(2, window, n_features)  # fresh (not a view): saved as-is by pt2
    path = Path(path)
    writer = _write_onnx if format == "onnx" else _write_pt2
    # torch.export.save warns unless the name ends in .pt2; the rename gives the user's.
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".tmp.{format}",
                               dir=path.parent)
    os.close(fd)
    try:
        writer(module, example, tmp, meta)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return meta


def _chosen_recognizer(estimator, recognizer, n_tasks):
    if recognizer not in ("auto", True, False):
        raise ValueError(f'recognizer must be "auto", True or False, got {recognizer!r}.')
    module = getattr(estimator, "recognizer_", None)
    if recognizer is False or (recognizer == "auto" and (module is None or n_tasks < 2)):
        return None
    if module is None:
        raise ValueError("recognizer=True, but this estimator has no mode recogniser "
                         "(one task, a shared head or recognizer=None).")
    if n_tasks < 2:
        raise ValueError("recognizer=True needs at least two exported tasks to choose "
                         "between.")
    return module


def _chosen_tasks(estimator, tasks):
    known = list(estimator.tasks_)
    if tasks is None:
        labels = known
    elif isinstance(tasks, (str, bytes)) or np.ndim(tasks) == 0:
        labels = [tasks]
    else:
        labels = list(tasks)
    if not labels:
        raise ValueError("tasks is empty: choose at least one task to export.")
    unknown = [label for label in labels if label not in known]
    if unknown:
        raise ValueError(f"Unknown task(s) {unknown}; the estimator knows {known}.")
    labels = [known[known.index(label)] for label in dict.fromkeys(_plain(t) for t in labels)]
    for label in labels:
        if not isinstance(_plain(label), (str, int, float, bool, type(None))):
            raise ValueError(f"Task label {label!r} cannot be exported: an artifact records "
                             "task labels as JSON strings or numbers.")
    return labels


def _plain(value):
    return value.item() if isinstance(value, np.generic) else value


def _metadata(estimator, labels, sampling_rate, output_names, units, recognizer=None):
    from .. import __version__

    n_outputs = int(estimator.n_outputs_)
    names = getattr(estimator, "feature_names_in_", None)
    if output_names is not None:
        output_names = [str(n) for n in output_names]
        if len(output_names) != n_outputs:
            raise ValueError(f"output_names has {len(output_names)} name(s); the estimator "
                             f"has {n_outputs} output(s).")
    if units is not None:
        units = [str(units)] * n_outputs if isinstance(units, str) else [str(u) for u in units]
        if len(units) != n_outputs:
            raise ValueError(f"units has {len(units)} entries; the estimator has "
                             f"{n_outputs} output(s).")
    if sampling_rate is not None:
        sampling_rate = float(sampling_rate)
        if not np.isfinite(sampling_rate) or sampling_rate <= 0:
            raise ValueError(f"sampling_rate must be a positive number of Hz, got "
                             f"{sampling_rate}.")
    window, n_features = int(estimator.window), int(estimator.n_features_in_)
    strategy = getattr(estimator, "strategy_", None)
    return {
        "format": ARTIFACT_FORMAT,
        "format_version": ARTIFACT_VERSION,
        "skprospective_version": __version__,
        "estimator": type(estimator).__name__,
        "strategy": None if strategy is None else type(strategy).__name__,
        "backbone": str(getattr(estimator, "backbone", "")),
        "window": window,
        "n_features": n_features,
        "feature_names": None if names is None else [str(n) for n in names],
        "sampling_rate_hz": sampling_rate,
        "tasks": [_plain(t) for t in labels],
        "shared_head": bool(estimator.module_.shared_head),
        "n_outputs": n_outputs,
        "output_names": output_names,
        "units": units,
        "y_1d": bool(getattr(estimator, "_y_1d", False)),
        "input": {"name": INPUT_NAME, "dtype": "float32",
                  "shape": ["batch", window, n_features],
                  "meaning": "raw sensor samples (training units, feature_names order), "
                             "oldest row first"},
        "output": {"name": OUTPUT_NAME, "dtype": "float32",
                   "shape": ["batch", len(labels), n_outputs],
                   "meaning": "raw joint angles (training target units); axis 1 follows "
                              "tasks"},
        "recognizer": None if recognizer is None else str(recognizer.kind),
        # What a summary recogniser reads (its estimator's resolved recognizer_window
        # and recognizer_span, None: the whole window) and its statistics' limit.
        "recognizer_settings": None if not isinstance(recognizer, SummaryClassifier) else {
            "recognizer_window": recognizer.length, "recognizer_span": recognizer.span,
            "recognizer_clip": recognizer.clip},
        "task_proba": None if recognizer is None else {
            "name": PROBA_NAME, "dtype": "float32", "shape": ["batch", len(labels)],
            "meaning": "mode recogniser's probability of each task (axis 1 follows tasks; "
                       "rows sum to 1)"},
    }


def _content_hash(module, meta):
    digest = hashlib.sha256()
    digest.update(json.dumps({k: v for k, v in meta.items() if k != "content_sha256"},
                             sort_keys=True).encode())
    for name, tensor in sorted(module.state_dict().items()):
        array = tensor.detach().cpu().contiguous().numpy()
        digest.update(f"{name}:{array.dtype}:{list(array.shape)}".encode())
        digest.update(array.tobytes())
    return digest.hexdigest()


@contextlib.contextmanager
def _quiet_export():
    # Known-harmless noise of torch 2.13 / onnxscript 0.7 exporting these modules; real
    # problems still raise.
    registration = logging.getLogger("torch.onnx._internal.exporter._registration")
    level = registration.level
    registration.setLevel(logging.ERROR)  # "torchvision is not installed ..."
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", r".*isinstance\(treespec, LeafSpec\)", FutureWarning)
        warnings.filterwarnings("ignore", r"The tensor attributes .*_flat_weights", UserWarning)
        warnings.filterwarnings("ignore", r"_check_is_size will be removed", FutureWarning)
        warnings.filterwarnings("ignore", r".*enable_nested_tensor is True", UserWarning)
        try:
            yield
        finally:
            registration.setLevel(level)


def _dynamic_batch():
    return {INPUT_NAME: {0: torch.export.Dim("batch")}}


def _write_onnx(module, example, path, meta):
    try:
        import onnx
        import onnxscript  # noqa: F401  (the dynamo exporter's translator)
    except ImportError as error:
        raise ImportError(f"format='onnx' needs onnx and onnxscript ({error.name} is missing):"
                          " pip install 'skprospective[deploy]'") from None
    with torch.no_grad(), _quiet_export():
        program = torch.onnx.export(
            module, (example,), None, dynamo=True, verbose=False, external_data=False,
            input_names=[INPUT_NAME],
            output_names=[OUTPUT_NAME] + ([PROBA_NAME] if meta.get("recognizer") else []),
            dynamic_shapes=_dynamic_batch(),
        )
    model = program.model_proto
    # The exporter records stack traces (absolute paths) per node and every intermediate
    # shape: nothing inference needs, and they triple the size.
    for node in model.graph.node:
        del node.metadata_props[:]
        node.doc_string = ""
    del model.graph.value_info[:]
    del model.metadata_props[:]
    for key, value in meta.items():
        entry = model.metadata_props.add()
        entry.key, entry.value = META_PREFIX + key, json.dumps(value)
    model.doc_string = ("skprospective device artifact: raw sensor windows -> raw joint "
                        "angles of every task it holds"
                        + (" and their probabilities" if meta.get("recognizer") else ""))
    onnx.checker.check_model(model)
    onnx.save(model, path)


def _write_pt2(module, example, path, meta):
    with torch.no_grad(), _quiet_export():
        program = torch.export.export(module, (example,), dynamic_shapes=_dynamic_batch())
    torch.export.save(program, path, extra_files={META_FILE: json.dumps(meta)})


# ----------------------------------------------------------------------------- reading

def file_kind(path):
    """What a file is, from its content (never its name).

    Returns
    -------
    kind : {"onnx", "pt2", "model", "torchscript", "unknown"}
        ``"model"``: a ``torch.save`` archive (what :func:`~skprospective.save_model`
        writes; :func:`~skprospective.load_model` checks the rest); ``"onnx"``: a
        protocol-buffer file that starts like an ONNX model.

    Parameters
    ----------
    path : str or path-like

    Raises
    ------
    OSError
        If the file cannot be read.

    Examples
    --------
    >>> import os, tempfile, torch
    >>> folder = tempfile.mkdtemp()
    >>> torch.save({"weights": torch.zeros(2)}, os.path.join(folder, "state.bin"))
    >>> file_kind(os.path.join(folder, "state.bin"))
    'model'
    >>> with open(os.path.join(folder, "notes.txt"), "w") as f:
    ...     _ = f.write("not a model")
    >>> file_kind(os.path.join(folder, "notes.txt"))
    'unknown'
    """
    path = Path(path)
    with open(path, "rb") as f:
        head = f.read(4)
    if head == b"PK\x03\x04":
        try:
            with zipfile.ZipFile(path) as archive:
                names = archive.namelist()
                formats = [n for n in names if n.endswith("/archive_format")]
                if formats and archive.read(formats[0]).strip() == b"pt2":
                    return "pt2"
        except zipfile.BadZipFile:
            return "unknown"
        if any(n.endswith("/constants.pkl") or "/code/" in n for n in names):
            return "torchscript"
        if any(n.endswith("/data.pkl") for n in names):
            return "model"
        return "unknown"
    if head[:1] == b"\x08":  # ModelProto field 1 (ir_version), varint
        return "onnx"
    return "unknown"


def _check_metadata(meta, path):
    if not isinstance(meta, dict) or meta.get("format") != ARTIFACT_FORMAT:
        raise ValueError(f"{path} is not an skprospective artifact (no skprospective "
                         "metadata); write one with skprospective.deploy.export_model.")
    if int(meta.get("format_version", 0)) > ARTIFACT_VERSION:
        raise ValueError(f"{path} was written by a newer skprospective (artifact format "
                         f"{meta['format_version']}); upgrade skprospective to read it.")
    return meta


def _pruned(proto, outputs):
    """``proto`` with only the graph outputs ``outputs`` and the operations and weights
    they need (onnxruntime keeps the others and runs them)."""
    graph = proto.graph
    names = [o.name for o in graph.output]
    if isinstance(outputs, str) or not set(outputs) <= set(names):
        raise ValueError(f"outputs must be a list of the graph's outputs {names}, got "
                         f"{outputs!r}.")
    from onnx import AttributeProto

    subgraph = (AttributeProto.GRAPH, AttributeProto.GRAPHS)
    if any(attr.type in subgraph for node in graph.node for attr in node.attribute):
        # Values a subgraph reads from outside are not node inputs: not followed here.
        raise ValueError("Cannot prune a graph with subgraphs (If, Loop, Scan).")
    kept = [o for o in graph.output if o.name in outputs]
    needed = {o.name for o in kept}
    nodes = []
    for node in reversed(graph.node):
        if needed.intersection(node.output):
            nodes.append(node)
            needed.update(node.input)
    nodes.reverse()
    initializers = [t for t in graph.initializer if t.name in needed]
    del graph.output[:], graph.node[:], graph.initializer[:]
    graph.output.extend(kept)
    graph.node.extend(nodes)
    graph.initializer.extend(initializers)
    return proto


def onnx_session(path, threads=1, outputs=None):
    """An onnxruntime session for a single sample stream, and the artifact's metadata.

    One intra-op and one inter-op thread, sequential execution, every graph
    optimisation: the lowest latency for batch-1 steps. ``outputs`` keeps only those
    graph outputs and the operations they need (rewriting the graph needs the ``onnx``
    package: ImportError without it).
    """
    try:
        import onnxruntime as ort
    except ImportError:
        raise ImportError("Running an ONNX artifact needs onnxruntime: pip install "
                          "'skprospective[deploy]'") from None
    model = str(path)
    if outputs is not None:
        import onnx

        model = _pruned(onnx.load(model), outputs).SerializeToString()
    options = ort.SessionOptions()
    options.intra_op_num_threads = int(threads)
    options.inter_op_num_threads = 1
    options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    options.log_severity_level = 3  # errors only
    try:
        session = ort.InferenceSession(model, options, providers=["CPUExecutionProvider"])
    except Exception as error:  # onnxruntime raises its own classes (InvalidProtobuf, Fail)
        raise ValueError(f"{path} is not a readable ONNX model: "
                         f"{str(error).splitlines()[0] if str(error) else type(error).__name__}"
                         ) from None
    raw = session.get_modelmeta().custom_metadata_map
    meta = {}
    for key, value in raw.items():
        if key.startswith(META_PREFIX):
            try:
                meta[key[len(META_PREFIX):]] = json.loads(value)
            except ValueError:
                meta[key[len(META_PREFIX):]] = value
    return session, _check_metadata(meta, path)


def export_program(path):
    """The ``torch.export`` program of a ``.pt2`` artifact and its metadata."""
    extra = {META_FILE: ""}
    try:
        with _quiet_export():
            program = torch.export.load(str(path), extra_files=extra)
    except Exception as error:
        raise ValueError(f"{path} is not a readable torch.export archive: "
                         f"{str(error).splitlines()[0] if str(error) else type(error).__name__}"
                         ) from None
    try:
        meta = json.loads(extra[META_FILE]) if extra[META_FILE] else None
    except ValueError:
        meta = None
    return program, _check_metadata(meta, path)
