"""Native runs (railflex.mjcf.native_batch): the compiled stepping loop and ``mujoco.rollout``
batches of closed-loop vehicles equal the same runs one by one; the speed-up is a benchmark."""

import time

import mujoco
import numpy as np
import pytest

from railflex.errors import InputError, ModelError
from railflex.mjcf.native import native_model
from railflex.mjcf.native_batch import full_state, rollout_batch, step_native
from railflex.mjcf.simulate import Simulation


@pytest.fixture(scope="module")
def beam():
    from railflex.mjcf.track_excitation import track_input
    from railflex.scenarios.beam_vehicle import (
        build_design,
        case_vehicle,
        make_controller,
    )
    from railflex.scenarios.runner import resolve_config

    cfg = resolve_config("beam-vehicle")
    setup = build_design(cfg, "nominal")
    v, _ = case_vehicle(cfg, setup, "observer")
    tracks = [track_input(spectrum=f"erri-b176-{cfg.track.level}", speed=cfg.track.speed, duration=2.0,
                          seed=seed, channels=("vertical",))[0] for seed in (1, 2, 3)]
    return Simulation(v), tracks, (lambda: make_controller(cfg, setup, "observer", v))


def test_step_native_equals_reference_loop(beam):
    sim, tracks, make = beam
    ref = sim.run(1.0, controller=make(), track_input=tracks[0])
    nm = native_model(sim.vehicle, duration=1.0, track_input=tracks[0], controller=make())
    qp, qv = step_native(nm, nm.new_data(), ref.steps)
    np.testing.assert_allclose(qp, ref.qpos, rtol=0, atol=1e-12 * np.abs(ref.qpos).max())
    np.testing.assert_allclose(qv, ref.qvel, rtol=0, atol=1e-9 * np.abs(ref.qvel).max())
    assert mujoco.get_mjcb_passive() is None


@pytest.mark.parametrize("nthread", [1, 2])
def test_rollout_batch_equals_runs_one_by_one(beam, nthread):
    # three track seeds x closed loop: each batch entry equals its own reference run
    sim, tracks, make = beam
    T = 0.8
    refs = [sim.run(T, controller=make(), track_input=trk) for trk in tracks]
    models = [native_model(sim.vehicle, duration=T, track_input=trk, controller=make()) for trk in tracks]
    n = refs[0].steps
    state = rollout_batch(models, n, nthread=nthread)
    nq = sim.model.nq
    assert state.shape == (3, n, full_state(models[0].model, models[0].new_data()).size)
    for k, ref in enumerate(refs):
        # state after step s = reference state at the start of step s + 1
        np.testing.assert_allclose(state[k, :-1, 1:1 + nq], ref.qpos[1:], rtol=0,
                                   atol=1e-12 * np.abs(ref.qpos).max())
    assert np.abs(state[0, :, 1:1 + nq] - state[1, :, 1:1 + nq]).max() > 1e-5  # the seeds differ
    assert mujoco.get_mjcb_passive() is None


def test_rollout_batch_refuses_shared_controllers(beam):
    sim, tracks, make = beam
    ctl = make()
    a = native_model(sim.vehicle, duration=0.1, track_input=tracks[0], controller=ctl)
    b = native_model(sim.vehicle, duration=0.1, track_input=tracks[0], controller=ctl)
    with pytest.raises(ModelError, match="share"):
        rollout_batch([a, b], 10)


def test_stepping_past_the_tabulated_inputs_is_refused(beam):
    sim, tracks, _ = beam
    nm = native_model(sim.vehicle, duration=0.1, track_input=tracks[0])  # 101 rows: steps 0..100
    with pytest.raises(InputError, match="goes past them"):
        rollout_batch([nm], 102)
    d = nm.new_data()
    step_native(nm, d, 60)
    with pytest.raises(InputError, match="n: the native model tabulates"):
        step_native(nm, d, 42)  # to step 102
    step_native(nm, d, 41)  # to step 101: the last row


@pytest.mark.benchmark
def test_rollout_two_threads_speedup(beam):
    # wall-clock speed-up of a batch of 8 closed-loop beam vehicles on 2 threads
    sim, tracks, make = beam
    n, walls = 1000, {}
    for nthread in (1, 2, 1, 2):
        models = [native_model(sim.vehicle, duration=1.0, track_input=tracks[k % 3], controller=make())
                  for k in range(8)]
        t0 = time.perf_counter()
        rollout_batch(models, n, nthread=nthread)
        walls.setdefault(nthread, []).append(time.perf_counter() - t0)
    speedup = min(walls[1]) / min(walls[2])
    assert speedup > 1.5, f"2 threads: {speedup:.2f}x (depends on a free second core)"


def test_one_model_many_threads_keeps_state_per_data(beam):
    # no controller, no elements: one model, four different starts on 2 threads; each equals
    # its own compiled run (series-element states and scratch live in each MjData's userdata)
    sim, tracks, _ = beam
    nm = native_model(sim.vehicle, duration=0.5, track_input=tracks[0])
    d = nm.new_data()
    base = full_state(nm.model, d)
    nq = nm.model.nq
    starts = np.tile(base, (4, 1))
    for k in range(4):
        starts[k, 1 + nq + 2] = 0.01 * k  # car-body vertical velocity, m/s
    state = rollout_batch([nm] * 4, 400, nthread=2, initial_state=starts)
    for k in range(4):
        d = nm.new_data()
        d.qvel[2] = 0.01 * k
        qp, _ = step_native(nm, d, 401)
        np.testing.assert_allclose(state[k, :, 1:1 + nq], qp[1:], rtol=0, atol=1e-12 * np.abs(qp).max())
    assert np.abs(state[3, -1, 1:1 + nq] - state[0, -1, 1:1 + nq]).max() > 1e-6
