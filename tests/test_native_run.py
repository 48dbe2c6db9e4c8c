"""Native engine (railflex.mjcf.native_run, plain ``mj_step`` with railflex's forces inside it)
against today's reference loop (Simulation.run): every recorded array and every metric of the
scenario pipelines equal to 1e-9 relative -- beam-vehicle, carbody-alone, metro-straight (also a
passenger case: a compiled force element) and metro-curve (the wheel-rail contact), controlled
and uncontrolled, short runs. Measured: arrays within 3e-11 (metro-curve series 3.4e-10) of
their largest value, metrics within 2e-11 (metro-curve 1.1e-10)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from railflex.errors import ConfigError, InputError
from railflex.scenarios.config import apply_overrides
from railflex.scenarios.pipeline import BuildCache
from railflex.scenarios.runner import resolve_config

RTOL = 1e-9
SHORT = {"duration": "0.6", "settle": "0.1"}


def array_differences(got: dict, want: dict) -> list[str]:
    """Names of the run arrays (run_chunked output) of ``got`` that differ from ``want`` by more
    than RTOL of the largest value of ``want``'s array."""
    bad = []
    assert set(got) == set(want)
    for key, ref in want.items():
        if key in ("wall_time", "compile_time"):
            continue
        if key in ("element_names", "floor_names"):
            assert got[key] == ref, key
            continue
        pairs = ([(f"extra.{k}", got[key][k], v) for k, v in ref.items()] if key == "extra"
                 else [(key, got[key], ref)])
        for name, a, b in pairs:
            a, b = np.asarray(a), np.asarray(b)
            assert a.shape == b.shape, name
            if b.size and np.abs(a - b).max() > RTOL * np.abs(b).max():
                bad.append(f"{name}: {np.abs(a - b).max() / np.abs(b).max():.2e}")
    return bad


def metric_differences(got, want, where: str = "") -> list[str]:
    if isinstance(want, dict):
        assert set(got) == set(want), where
        return [d for k in want for d in metric_differences(got[k], want[k], f"{where}.{k}")]
    if isinstance(want, (list, tuple)):
        assert len(got) == len(want), where
        return [d for g, w in zip(got, want) for d in metric_differences(g, w, where)]
    if isinstance(want, float):
        return [] if math.isclose(got, want, rel_tol=RTOL, abs_tol=1e-300) else [f"{where}: {got!r} vs {want!r}"]
    return [] if got == want else [f"{where}: {got!r} vs {want!r}"]


@pytest.fixture(scope="module")
def metro():
    from railflex.scenarios import metro_common
    from railflex.scenarios.metro_common import MetroControlConfig

    return metro_common.build_design(MetroControlConfig()), BuildCache(8)


@pytest.mark.parametrize("variant", ["uncontrolled", "observer"])
def test_carbody_alone_native_equals_reference(metro, variant):
    from railflex.scenarios import carbody_alone as ca

    design, cache = metro
    cfg = apply_overrides(resolve_config("carbody-alone"), SHORT)
    ref = ca.run_case(cfg, design, "torsion", variant, cache=cache)
    nat = ca.run_case(cfg, design, "torsion", variant, cache=cache, engine="native")
    assert np.abs(ref.arrays["floor_acc"]).max() > 1e-3
    if variant == "observer":
        assert np.abs(ref.arrays["voltage"]).max() > 10.0
    assert not array_differences(nat.arrays, ref.arrays)
    assert not metric_differences(nat.metrics, ref.metrics)
    assert mujoco.get_mjcb_passive() is None


@pytest.mark.parametrize("case,variant", [("nominal", "uncontrolled"), ("nominal", "observer"),
                                          ("load50", "full_state")])
def test_metro_straight_native_equals_reference(metro, case, variant):
    from railflex.scenarios import metro_straight as ms

    design, cache = metro
    cfg = apply_overrides(resolve_config("metro-straight"), SHORT)
    ref = ms.run_case(cfg, design, case, variant, cache=cache)
    nat = ms.run_case(cfg, design, case, variant, cache=cache, engine="native")
    assert not array_differences(nat.arrays, ref.arrays)
    assert not metric_differences(nat.metrics, ref.metrics)


def test_metro_straight_native_equals_reference_over_a_long_chunked_run(metro):
    """3 s in chunks: the reference loop samples the track input of step k at k dt, as the native
    tables do. Sampled at the accumulated MuJoCo time instead (1e-13 s off after ~2500 steps),
    a sample fell on the other side of a track-grid node, where the linear interpolant's
    velocity jumps, and the runs parted from t = 2.48 s (comfort 4e-5 apart at 4 s)."""
    from railflex.scenarios import metro_straight as ms

    design, cache = metro
    cfg = apply_overrides(resolve_config("metro-straight"), {"duration": "3.0", "settle": "1.0"})
    ref = ms.run_case(cfg, design, "nominal", "observer", cache=cache)
    nat = ms.run_case(cfg, design, "nominal", "observer", cache=cache, engine="native")
    assert not array_differences(nat.arrays, ref.arrays)
    assert not metric_differences(nat.metrics, ref.metrics)


@pytest.mark.parametrize("variant", ["uncontrolled", "observer"])
def test_beam_vehicle_native_equals_reference(variant):
    from railflex.scenarios import beam_vehicle as bv

    cfg = apply_overrides(resolve_config("beam-vehicle"), SHORT)
    design = bv.build_design(cfg, "nominal")
    inputs = bv.excitation(cfg, "nominal")
    ref = bv.run_case(cfg, design, "nominal", variant, excitation=inputs)
    nat = bv.run_case(cfg, design, "nominal", variant, excitation=inputs, engine="native")
    assert not array_differences(nat[3], ref[3])
    assert not metric_differences(nat[1], ref[1])


def test_metro_curve_native_equals_reference():
    # the free vehicle on the wheel-rail contact, uncontrolled and with observer
    from railflex.scenarios import metro_curve as mc

    cfg = apply_overrides(resolve_config("metro-curve"), {"duration": "0.5", "settle": "0.1", "cases": '["regular"]'})
    ref = mc.run(cfg)
    nat = mc.run(cfg, engine="native")
    assert not metric_differences(nat.metrics, ref.metrics)
    for r, n in zip(ref.runs, nat.runs):
        assert (r.case, r.variant) == (n.case, n.variant)
        assert set(r.series.channels) == set(n.series.channels)
        np.testing.assert_array_equal(n.series.axis, r.series.axis)
        for name, want in r.series.channels.items():
            got = np.asarray(n.series[name])
            want = np.asarray(want)
            assert np.abs(got - want).max() <= RTOL * max(np.abs(want).max(), 1e-300), name


def test_native_run_result_and_input_checks():
    # NativeRun.run gives Simulation.run's Result (record_every 3), and refuses other inputs
    from railflex.mjcf.native_run import native_run
    from railflex.mjcf.simulate import Simulation
    from railflex.scenarios import beam_vehicle as bv

    cfg = apply_overrides(resolve_config("beam-vehicle"), SHORT)
    design = bv.build_design(cfg, "nominal")
    trk = bv.excitation(cfg, "nominal")["track_input"]
    vehicle, _ = bv.case_vehicle(cfg, design, "observer")
    sim = Simulation(vehicle)
    ref = sim.run(0.4, track_input=trk, controller=bv.make_controller(cfg, design, "observer", vehicle),
                  record_every=3)
    ctl = bv.make_controller(cfg, design, "observer", vehicle)
    nr = native_run(sim, 0.4, track_input=trk, controller=ctl)
    res = nr.run(0.4, track_input=trk, controller=ctl, record_every=3)
    assert res.steps == ref.steps and res.time.shape == ref.time.shape
    np.testing.assert_array_equal(res.time, ref.time)
    for name in ("qpos", "qvel", "floor_pos", "floor_vel", "floor_acc", "element_forces", "voltage",
                 "actuator_force", "actuator_stroke", "sensors", "modal_q", "modal_qd"):
        a, b = getattr(res, name), getattr(ref, name)
        assert np.abs(a - b).max() <= 1e-10 * np.abs(b).max(), name
    assert (res.element_names, res.floor_names, res.actuator_names) == (ref.element_names, ref.floor_names,
                                                                        ref.actuator_names)
    with pytest.raises(InputError, match="controller"):
        nr.run(0.4, track_input=trk, controller=bv.make_controller(cfg, design, "observer", vehicle))
    with pytest.raises(InputError, match="track_input"):
        nr.run(0.4, controller=ctl)
    with pytest.raises(InputError, match="actuator_forces"):
        nr.run(0.4, track_input=trk, controller=ctl, actuator_forces=lambda t: np.zeros(4))
    with pytest.raises(InputError, match="tabulates its inputs for 0.4 s"):  # the last row would be held
        nr.run(0.5, track_input=trk, controller=ctl)
    nr.run(0.3, track_input=trk, controller=ctl)
    with pytest.raises(InputError, match="goes past them"):  # continued past the table
        nr.run(0.2, track_input=trk, controller=ctl, reset=False)
    with pytest.raises(ConfigError, match="engine"):
        bv.run_case(cfg, design, "nominal", "uncontrolled", excitation={"track_input": trk}, engine="fast")


def test_fault_start_falls_on_the_same_step_however_the_run_is_chunked():
    """Step faults starting at times on the step grid: the reference loop in chunks of 0.05 s
    and of 0.5 s and the native engine switch them on at the same steps. The loop's controller
    time is k dt; it was the accumulated MuJoCo time of the chunk's start plus steps, which
    after 1 s lags k dt by ~5e-15 s, so that a fault at 1.05 s started one step later in 0.05 s
    chunks."""
    from railflex.control.runtime import Fault, runtime_controller
    from railflex.control.zeroed import ZeroedController
    from railflex.mjcf.chunked import run_chunked
    from railflex.mjcf.native_run import native_run
    from railflex.scenarios import beam_vehicle as bv

    cfg = resolve_config("beam-vehicle")
    design = bv.build_design(cfg, "nominal")
    prep = bv.prepare_case(cfg, design, "nominal", "observer", excitation=bv.excitation(cfg, "nominal"))
    sim = prep.simulation
    v = sim.vehicle
    q0 = v.qpos0[v.mode_qadr]
    inputs = {k: val for k, val in prep.inputs.items() if k != "controller"}
    starts = (1.02, 1.04, 1.05, 1.1, 1.15)

    def controller():
        faults = [Fault("step", signs=tuple(1.0 if j == i else 0.0 for j in range(len(v.actuators))),
                        force=200.0 * (i + 1), t_start=t) for i, t in enumerate(starts)]
        c = cfg.control  # the scenario's ZRmB controller (beam_vehicle.make_controller) with the faults
        inner = runtime_controller(design.body, design.feedback, design.observer, mode="ZRmB", dt=1.0 / c.rate_hz,
                                   lowpass_hz=c.lowpass_hz, highpass_hz=c.highpass_hz,
                                   sensor_source=c.sensor_source, faults=faults)
        return ZeroedController(inner, T=design.sensor_combination, y0=v.sen_C @ q0, q0=q0)

    runs = [run_chunked(sim, 1.2, chunk_s=c, controller=controller(), record_every=1, **inputs) for c in (0.05, 0.5)]
    nr = native_run(sim, 1.2, controller=controller(), **inputs)
    runs.append(run_chunked(nr, 1.2, chunk_s=0.5, controller=nr.native.controller, record_every=1, **inputs))
    volts = [np.asarray(r["voltage"]) for r in runs]
    for other in volts[1:]:
        assert np.abs(other - volts[0]).max() <= 1e-9 * np.abs(volts[0]).max()
