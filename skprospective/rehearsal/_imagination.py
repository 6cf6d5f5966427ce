"""Imagination: roll the predictor and a one-step model forward from stored steps."""

import numpy as np
import torch


@torch.no_grad()
def imagine_next_samples(module, dynamics, windows, task_index):
    """x̂_k = g(x_{k-1}, f(window ending at k-1)) for each stored step.

    Parameters
    ----------
    module : MultiTaskNet
    dynamics : DynamicsModel
    windows : Tensor of shape (m, window + 1, n_features)
        Scaled windows ending at ``k`` (the last row is ``x_k``).
    task_index : int

    Returns
    -------
    imagined_windows : Tensor of shape (m, window, n_features)
        The window ending at ``k`` whose last sample is replaced by x̂_k.
    """
    def step(x, command, x_next, deviations, position):
        return dynamics(x, command)

    return imagine_rollout(module, step, windows, task_index)[0]


@torch.no_grad()
def imagine_rollout(module, step, windows, task_index, *, future=None, paths=None,
                    n_steps=None, positions=None, memory=1, history=1):
    """Roll ``f`` and a one-step model forward from each stored step (scaled units).

    For a stored step ``k`` the rollout starts from the recorded window ending at
    ``k - 1``; step ``j`` issues the command ``ŷ = f(current window)`` and appends
    ``x̂_{k+j} = step(x_current, ŷ, x_{k+j} recorded, deviations, position)``.
    With one step this is :func:`imagine_next_samples` (the paper's
    ``x̂_k = g(x_{k-1}, f(window ending at k-1))``).

    Parameters
    ----------
    module : MultiTaskNet
    step : callable
        ``step(x, command, x_next, deviations, position) -> x̂_next`` on tensors, or
        ``-> (x̂_next, keep)`` with a boolean ``keep`` of shape ``(m,)``: an item whose
        ``keep`` is False stops before this step (its rehearsed window is the one it had,
        ``n_steps`` counts the steps it took, 0 meaning the recorded window ending at
        ``k - 1`` with its target ``y_{k-1}``). The arguments are:
        the current sample ``(m, n_features)``, the command ``(m, n_outputs)``,
        the recorded next sample, the last ``memory`` deviations of the commands
        from the recorded targets ``(m, memory, n_outputs)`` (newest last, zero
        before the rollout) and the next sample's position in its trial (or None).
    windows : Tensor of shape (m, window + 1, n_features)
        Recorded windows ending at ``k``.
    task_index : int
    future : Tensor of shape (m, horizon - 1, n_features), default=None
        Recorded samples after ``k``; None allows one step only.
    paths : Tensor of shape (m, horizon + 1, n_outputs), default=None
        Recorded targets ``y_{k-1} ... y_{k+horizon-1}``; needed for more than one
        step and for the deviations (zeros without it).
    n_steps : int or array-like of shape (m,), default=None
        Steps to roll each item (1 ... horizon); None: as many as ``future`` allows.
    positions : array-like of shape (m,), default=None
        Position of ``k`` in its trial.
    memory : int, default=1
        Number of past deviations ``step`` receives.
    history : int, default=1
        With ``history > 1``, ``step`` receives the last ``history`` samples of the
        current window ``(m, history, n_features)`` instead of the newest sample.

    Returns
    -------
    imagined : Tensor of shape (m, window, n_features)
        Each item's window after its last step (ending at ``x̂_{k + n_steps - 1}``).
    targets : Tensor of shape (m, n_outputs) or None
        The recorded target of that last step (``y_{k + n_steps - 1}``), None without
        ``paths``.
    n_steps : ndarray of shape (m,)
    """
    m = len(windows)
    horizon = 1 if future is None else future.shape[1] + 1
    n_steps = np.full(m, horizon) if n_steps is None else np.array(np.broadcast_to(
        np.asarray(n_steps, dtype=np.int64), (m,)))
    if n_steps.size and (n_steps.min() < 1 or n_steps.max() > horizon):
        raise ValueError(f"n_steps must lie in [1, {horizon}]")
    if n_steps.size and n_steps.max() > 1 and paths is None:
        raise ValueError("more than one imagined step needs the recorded target paths")
    task = torch.full((m,), task_index, dtype=torch.long)
    current = windows[:, :-1]
    out = windows[:, 1:].clone()
    active = np.ones(m, dtype=bool)
    n_out = None
    deviations = None
    for j in range(int(n_steps.max()) if m else 0):
        command = module(current, task)
        if deviations is None:
            n_out = command.shape[1]
            deviations = torch.zeros((m, memory, n_out), dtype=command.dtype)
        recorded = paths[:, j] if paths is not None else command
        deviations = torch.cat([deviations[:, 1:], (command - recorded)[:, None]], dim=1)
        x_next = windows[:, -1] if j == 0 else future[:, j - 1]
        position = None if positions is None else torch.as_tensor(np.asarray(positions) + j)
        x_now = current[:, -1] if history == 1 else current[:, -history:]
        x_hat = step(x_now, command, x_next, deviations, position)
        if isinstance(x_hat, tuple):
            # The step may refuse some items (e.g. an ensemble that disagrees there):
            # they stop here, with the window before this step and its target.
            x_hat, keep = x_hat
            stopped = np.asarray(active & ~keep.numpy().astype(bool))
            out[stopped] = current[stopped]
            n_steps[stopped] = j
            active = active & keep.numpy().astype(bool)
        current = torch.cat([current[:, 1:], x_hat[:, None, :]], dim=1)
        done = torch.as_tensor(active & (n_steps == j + 1))
        out[done] = current[done]
    targets = None
    if paths is not None:
        targets = paths[torch.arange(m), torch.as_tensor(n_steps)]
    return out, targets, n_steps


def matched_noise(originals, imagined, steps, generator):
    """Originals plus Gaussian noise of the same per-feature size as ``imagined - originals``.

    The control for imagined rehearsal: the noise touches only the samples that were
    imagined (the last ``steps[i]`` rows of window ``i``), and at each imagination
    depth its per-feature standard deviation is the root-mean-square of the
    imagined-minus-original difference at that depth over all windows.

    Parameters
    ----------
    originals, imagined : Tensor of shape (m, window, n_features)
        Recorded windows and imagined windows ending at the same step.
    steps : array-like of shape (m,)
        Imagined steps in each window.
    generator : numpy.random.Generator

    Returns
    -------
    noisy : Tensor of shape (m, window, n_features)

    Examples
    --------
    >>> import numpy as np, torch
    >>> originals = torch.zeros(1000, 4, 2)
    >>> imagined = originals.clone(); imagined[:, -1, 0] = 3.0
    >>> noisy = matched_noise(originals, imagined, np.ones(1000, int), np.random.default_rng(0))
    >>> bool(abs(noisy[:, -1, 0].std() - 3.0) < 0.2), float(noisy[:, -1, 1].abs().max())
    (True, 0.0)
    >>> bool((noisy[:, :-1] == 0).all())
    True
    """
    m, window, _ = originals.shape
    steps = np.asarray(steps, dtype=np.int64)
    diff = (imagined - originals).numpy().astype(np.float64)
    # depth[i, r]: which imagination step produced row r of window i (-1: recorded).
    depth = np.arange(window)[None, :] - (window - steps[:, None])
    noise = np.zeros_like(diff)
    for d in range(int(steps.max()) if m else 0):
        rows = depth == d
        if not rows.any():
            continue
        size = np.sqrt(np.mean(diff[rows] ** 2, axis=0))
        noise[rows] = generator.standard_normal(diff[rows].shape) * size
    return originals + torch.as_tensor(noise, dtype=originals.dtype)
