"""Running native models (:mod:`railflex.mjcf.native`): a compiled stepping loop and batched
rollouts on MuJoCo's own thread pool.

- :func:`step_native`: ``n`` plain ``mj_step`` calls from compiled code (no Python per step;
  the forces come from the callback inside the step), recording qpos/qvel.
- :func:`rollout_batch`: many vehicles at once through ``mujoco.rollout`` (native threads,
  the GIL released): plant variants, track seeds, controller gains -- one
  :class:`~railflex.mjcf.native.NativeModel` per run, since force elements and controllers keep
  their state per model (a batch refuses models that share one). The result equals the same
  runs one by one (tests/test_native_batch.py).

Public names: :func:`step_native`, :func:`rollout_batch`, :func:`full_state`.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numba
import numpy as np

import railflex.numba_cache  # noqa: F401  (numba's disk cache: fresh after any railflex kernel change)
from railflex.errors import InputError, ModelError
from railflex.mjcf import kernel
from railflex.mjcf.native import NativeModel, passive_callback

__all__ = ["full_state", "rollout_batch", "step_native"]

_FULL = mujoco.mjtState.mjSTATE_FULLPHYSICS


@numba.njit(cache=True, nogil=True)
def _step_loop(step_addr, mp, dp, n, record_every, qpos, qvel, r_qpos, r_qvel):
    ri = 0
    for s in range(n):
        if s % record_every == 0 and ri < r_qpos.shape[0]:
            r_qpos[ri, :] = qpos
            r_qvel[ri, :] = qvel
            ri += 1
        kernel._call_void_pp(step_addr, mp, dp)
    return ri


def step_native(nm: NativeModel, data: mujoco.MjData, n: int, *, record_every: int = 1):
    """``n`` steps of ``mj_step(nm.model, data)`` from compiled code with the native callback
    installed. Returns (qpos (N, nq), qvel (N, nv)) at the start of every ``record_every``-th
    step."""
    n, every = int(n), int(record_every)
    if n < 1 or every < 1:
        raise InputError(f"step_native: expected n >= 1 and record_every >= 1, got {n}, {record_every}")
    _check_table(nm, int(round(float(data.time) / nm.dt)) + n, "n")
    nrec = -(-n // every)
    r_qpos = np.zeros((nrec, nm.model.nq))
    r_qvel = np.zeros((nrec, nm.model.nv))
    with passive_callback():
        _step_loop(kernel.mj_step_address(), nm.model._address, data._address, n, every, data.qpos, data.qvel,
                   r_qpos, r_qvel)
    return r_qpos, r_qvel


def _check_table(nm: NativeModel, last_step: int, name: str) -> None:
    """Refuse steps past the native model's tabulated inputs (the last row would be held)."""
    if last_step > nm.n_steps:
        raise InputError(f"{name}: the native model tabulates its inputs for {nm.n_steps - 1} steps "
                         f"({(nm.n_steps - 1) * nm.dt:g} s); stepping to step {last_step} goes past them")


def full_state(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """MuJoCo's full physics state vector (``mjSTATE_FULLPHYSICS``) of ``data``."""
    out = np.zeros(mujoco.mj_stateSize(model, _FULL))
    mujoco.mj_getState(model, data, out, _FULL)
    return out


def _layout(model: mujoco.MjModel) -> tuple:
    """Every size of ``model`` (its ``n...`` integers): models equal in all of them have MjData of
    the same layout, so one MjData serves each of them in turn."""
    names = _SIZE_NAMES.get(type(model))
    if names is None:  # read off the first model of its class
        names = _SIZE_NAMES[type(model)] = tuple(a for a in dir(model) if a.startswith("n")
                                                 and isinstance(getattr(model, a), int))
    return tuple(getattr(model, name) for name in names)


_SIZE_NAMES: dict[type, tuple[str, ...]] = {}


def rollout_batch(models: Sequence[NativeModel], n_steps: int, *, nthread: int = 1, chunk_size: int | None = None,
                  initial_state: np.ndarray | None = None):
    """Roll out ``n_steps`` steps of every native model from its initial state on ``nthread``
    threads (``mujoco.rollout``; 0 or 1: the calling thread). Returns the states
    (n_batch, n_steps, n_state) after each step (``mjSTATE_FULLPHYSICS``: time, qpos, qvel, ...;
    :func:`railflex.mjcf.native_batch.full_state` order).

    Every model with force elements or a controller must come from its own
    :func:`~railflex.mjcf.native.native_model` call (they hold per-model state); a model with
    neither may be repeated (its built-in forces keep their state per ``MjData``), e.g. with
    different ``initial_state`` (n_batch, n_state) rows (default: each model's initial state)."""
    from mujoco import rollout

    models = tuple(models)
    if not models:
        raise InputError("rollout_batch: expected at least one native model")
    seen: set[int] = set()
    for nm in models:
        for obj in tuple(nm.force_elements) + ((nm.controller,) if nm.controller is not None else ()):
            if id(obj) in seen:
                raise ModelError("rollout_batch: two native models share a force element or controller "
                                 "(build one per run)")
            seen.add(id(obj))
    if int(n_steps) < 1:
        raise InputError(f"n_steps: expected >= 1, got {n_steps}")
    for nm in models:
        _check_table(nm, int(n_steps), "n_steps")
    nthread = max(1, int(nthread))
    datas = [mujoco.MjData(models[0].model) for _ in range(nthread)]
    # the initial states through one scratch MjData per layout (a new MjData, 0.3 ms for the beam
    # vehicle, was most of the batch's serial part: 10 ms of 32 runs, 6 % of their 2-thread wall time)
    scratch = {_layout(models[0].model): datas[0]}
    init = []
    for nm in models:
        key = _layout(nm.model)
        d = scratch.get(key)
        if d is None:
            d = scratch[key] = mujoco.MjData(nm.model)
        nm.reset_data(d)  # also resets the force elements' own states
        init.append(full_state(nm.model, d))
    init = np.array(init)
    if initial_state is not None:
        given = np.asarray(initial_state, float)
        if given.shape != init.shape:
            raise InputError(f"initial_state: expected {init.shape}, got {given.shape}")
        init = given
    with passive_callback():
        if nthread == 1:
            state, _ = rollout.rollout([nm.model for nm in models], datas[0], init, nstep=int(n_steps))
        else:
            with rollout.Rollout(nthread=nthread) as pool:
                state, _ = pool.rollout([nm.model for nm in models], datas, init, nstep=int(n_steps),
                                        chunk_size=chunk_size)
    return state
