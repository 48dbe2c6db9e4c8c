"""Benchmarks: real-time factors, FE pipeline time, sweep speed-up, optional Exudyn comparison.

:func:`run_bench` returns the dict printed by ``railflex bench --json``::

    {"beam_vehicle_rtf": float, "metro_vehicle_rtf": float, "fe_pipeline_s": float,
     "sweep_speedup_2_workers": float, "exudyn_speed_ratio": float | None,
     "exudyn_accuracy": {...}, "details": {...}}

- ``beam_vehicle_rtf``: simulated seconds per CPU second (one core, ``time.process_time``)
  of the ``beam-vehicle`` set-up (library beam car body, 15 modes + FRMs, kinematic track
  input ERRI B176, 6 stacks / 12 sensors, ZRmB controller with Luenberger observer at
  1 kHz, MuJoCo at the shipped 1 ms), after a warm-up run (numba compiled or loaded).
- ``metro_vehicle_rtf``: the full metro vehicle (17 modes + 12 FRMs, two bogies, four free
  wheelsets on the S1002/UIC60 wheel-rail contact of railflex.track, ``metro-curve``'s seed
  curve with ERRI B176 high irregularities faded in, 12 stacks, ZRmB with LQ observer, at
  metro-curve's step, 1 ms since its flexible track, 0.5 ms before)
  (:func:`metro_contact_rtf`; :mod:`railflex.track.contact`, "Flexible track");
  ``details["metro_vehicle_rigid"]``: the former set-up, rigid rails at 0.5 ms, side by side
  (the shipped one is within Y/Q 0.33 %, Wk 0.34 % of the 0.125 ms metrics over four track
  seeds, tests/test_track_substep.py; 0.76 % and 1.03 % before the trapezoidal creep step and
  the dampers' mid-step velocity). Measured on rigid
  rails (the sub-stepped contact at 1 ms): 19.1-19.2x (52 us per 1 ms step) against 13.0-17.5x
  (29-38 us per 0.5 ms step); the flexible track's rails cost a 0.5 ms step 6 us more (native,
  side by side: 19.3x against 25.6x), at 1 ms about what the sub-steps cost (25.6x, 25.2x).
  ``details["metro_vehicle_kinematic"]`` (``..._native``: the same on the native engine):
  ``metro-straight``'s
  nominal vehicle on the kinematic track input through
  :class:`railflex.tuning.evaluate.Evaluator` (metrics included).
- ``details["metro_breakdown"]``: CPU ms per simulated second, passive / with a do-nothing
  1 kHz Python controller (the Python round trip per controller period) / with the ZRmB
  controller (compiled into the run loop, :mod:`railflex.control.compiled_runtime`), and plain
  ``mj_step`` (and its ``mj_tendon`` part) times the steps: the ceiling of the real-time factor
  at the shipped time step.

Measured (CPU time, best of 3, on a shared 2-core VM whose plain ``mj_step`` varied between
8 and 15 us for the same model over the day, so figures are ranges over bench runs):
``beam_vehicle_rtf`` 34-55x (18-29 us per 1 ms step: ``mj_step`` 7-12 us, the compiled force
kernel 6.7 us, recording, controller and piezo forces the rest; target 50x);
``metro_vehicle_rtf`` 11-19x (27-46 us per 0.5 ms step; target 20x); ``metro_vehicle_kinematic``
18-23x at 1 ms (evaluation incl. metrics); ``sweep_speedup_2_workers`` 1.55 (6 points) and
1.75-1.85 (12 points; target 1.8); ``exudyn_speed_ratio`` 4.3-5.0 at railflex's 1 ms since the
step-matched modal mass and damping (:mod:`railflex.mjcf.build`: railflex's error there fell
from 0.24 % to 0.017 %, which Exudyn's trapezoidal rule reaches at about 0.19 ms; before:
1.53-1.72); ``fe_pipeline_s`` 0.05-0.09 s, metro car body 5.7-7.9 s.
What blocks the two real-time targets: MuJoCo's own ``mj_step`` is 35-50 % of a step (CRB and
factorisation of the 39/71-DOF trees with the modal DOFs, passive forces) and the time step
cannot grow: on rigid rails the contact vehicle needs <= 0.5 ms with the explicit contact (at
1 ms it mistunes the wheelsets' contact mode, :mod:`railflex.track.contact`; the sub-stepped
contact runs 1 ms), on the flexible track 0.5 ms keeps the metrics within 0.5 % and 1 ms
within about 1 % (``details["metro_vehicle"]``), so ``mj_step`` alone takes 18-30 ms per
simulated second there. The controllers run inside the compiled loop (before: called from
Python once per period, beam 4.7-7.3x, metro 2.9-3.4x); the rest of the step is our kernel.
- ``native_step_rtf``: the controlled beam vehicle with every railflex force inside MuJoCo's
  own ``mj_step`` (:mod:`railflex.mjcf.native`, passive callback), stepped from compiled code,
  measured side by side with the reference loop (``details["native_step"]``: both real-time
  factors, per-step cost of MuJoCo alone, railflex forces, controller (the compiled controller
  called alone in a compiled loop, per call and per step; ``..._by_difference``: controlled
  minus passive run, within the noise) and recording -- the
  native engine with the reference loop's recording, :class:`~railflex.mjcf.native_run.NativeRun`,
  minus the bare native step; ``native_step_over_mujoco``: the native step's cost in plain
  ``mj_step``s of the same model, a figure of the code that the machine's speed (which on a
  shared machine changes twofold within the hour) cancels from; the same for the
  controlled metro vehicle on the wheel-rail contact). Measured (3 quick runs, shared 2-core
  machine): beam 96-103x native vs 69-76x reference; metro on the contact 27-31x vs 21-24x.
  Another day on the same machine, whose plain ``mj_step`` of the beam vehicle then took
  6.3-9.2 us: beam 54-79x native (12.7 us per step: MuJoCo 6.3, forces 5.4, controller 1.0;
  recording 2.6) vs 39-61x reference; metro on the contact 15-22x (MuJoCo alone 11-13 us of a
  0.5 ms step, a ceiling of 38-45x before any railflex force). The controller alone, timed in
  a compiled loop: 0.8-0.9 us per call (ZRmB + Luenberger, 12 sensors, 21 modes, 6 stacks).
  After the implicit damping folded into the armature (one factorisation of M per step,
  :func:`railflex.mjcf.parts.fold_implicit_damping`), the contact kernel's scratch in its
  context and the hot loops' arrays without reference counts (:func:`railflex.compiled.bare`;
  perf had NRT_incref/decref at 17 % of a metro step), three runs the same day: beam
  83-107x native (9.4-12 us per step: MuJoCo 4.1-5.6, forces 4.1-5.3) vs 73-83x reference;
  metro on the contact at 0.5 ms 24-32x native (15.6-19.6 us: MuJoCo 7.3-8.3, forces
  7.8-11.1) vs 20-25x reference; at 1 ms sub-stepped (then ``metro_contact_1ms``) 22-24x (forces
  32-34 us: 18 contact evaluations per step); ``metro_vehicle_kinematic`` 45-60x (both engines).
  The trapezoidal creep step (:mod:`railflex.track.contact`) and the dampers' mid-step velocity
  (:func:`railflex.mjcf.kernel.mid_velocity`) cost, native, best of 4-5 runs side by side with
  the code before them: beam 8.35 -> 9.05 us per step (110x), metro on the contact at 1 ms
  19.8 -> 21.8 us (46x). The evaluator's lean inner loop (only the arrays and floor series the
  metrics read: ``run_chunked(filtered=...)``, ``finish_case(metrics_only=True)``; the FIR
  decimation of every channel and the whole series had been a sixth of an evaluation):
  ``metro_vehicle_kinematic`` 55-57x -> 66.6x reference, 63.4x native (one bench run; a
  cProfile of the 6 s evaluation: run loop 78 of 90 ms). The flexible track's rail balance
  with the last step's Jacobian (:mod:`railflex.track.contact`: 5.4 -> 3.7 evaluations of a
  wheel's patches per step), the track frame without trigonometric calls (one ``_frame``
  161 -> 106 ns, in one process, alternating) and the dampers' mid-step point velocities in
  the kinematics' modal sums (beam ``compute_forces`` 5.6 -> 4.8 us); the first alone: metro
  on the contact, native, 41.5-45.6x -> 49.5-49.8x (interleaved, ``mj_step`` 4.8-5.6 us). A
  bench run in a slow hour (``mj_step`` 7-10 us) gave beam 57x and the contact 27x.
- ``rollout_speedup_2_threads``: wall time of 8 (quick) / 32 closed-loop beam vehicles through
  ``mujoco.rollout`` on 1 thread over 2 threads (``details["rollout"]``, with the per-vehicle
  cost per step in the batch vs one run, the load average, and ``speedup_over_plain_mujoco``:
  the speed-up over plain MuJoCo's own on the same batch, interleaved -- what the host's second
  core gives MuJoCo itself, which a shared machine decides). Measured 0.91-0.99 at load
  averages 4-11 on the 2 shared cores (no free second core; plain MuJoCo rollouts of a
  30-body model did not scale there either); per vehicle-step 10.2-10.8 us in the batch vs
  9.9-10.3 us for a single run. At load average ~1: 1.50-1.73 (8 vehicles), 1.68-1.79 (32;
  per vehicle-step 16.0 us in the batch vs 16.6 us alone), while a pure arithmetic numba loop
  on two threads scaled 1.95x there. With ``plain_mujoco_speedup_2_threads`` beside it: 1.44
  vs 1.99 plain in one run, 1.31 vs 1.62 in another (load average 1.2-1.6), and in a separate
  script, interleaved best of 4, 1.66-1.84 railflex vs 1.78-1.94 plain; per vehicle-step
  10.3-13.0 us in the batch vs 14.7-16.1 us alone.
- ``details["plugin"]``: the controlled beam vehicle exported with its engine plugin
  (:mod:`railflex.mjcf.plugin_export`) and stepped by ``mujoco.rollout`` against the in-process
  callback (CPU per step), and a batch of 4 runs of one plugin model on 1 and 2 threads (its
  state is per ``MjData``). Measured (loaded shared machine, load 4): plugin 19.4 us vs callback
  13.0 us per step in one run, 14.8-22.9 vs 16.0-19.3 in another -- the same within the
  machine's noise; callgrind per step: MuJoCo 76k instructions, railflex forces 75k (the car
  body's modal sums at its 18 attachment points x 21 modes are half of it), floor sensor 14k.
- ``fe_pipeline_s``: wall time of ``build_body("beam-carbody")`` (FE beam model, Guyan/modal
  reduction, FRMs, SID terms; no cache).
- ``details["fe_pipeline_metro_s"]`` (not with ``quick``): the same for ``metro-carbody``
  (gmsh mesh, shell/beam FE model, Guyan with ~700 masters, 17 modes + 12 FRMs, SID terms).
- ``sweep_speedup_2_workers``: wall time of a 12-point ``carbody-alone`` sweep (its shipped
  configuration: 5 s, both cases, all three variants) on 1 worker divided by the same on
  2 workers (local spawned pool; wall clock, so it is bounded by
  what the machine's other load leaves free). ``details["sweep"]`` also gives the CPU
  seconds of the runs per worker and ``cpu_bound_speedup_estimate`` = serial CPU / busiest
  worker's CPU (the speed-up with one free core per worker), and the load average.
- ``exudyn_*``: ``None`` with a message in ``details["exudyn"]`` when the optional package
  ``exudyn`` is not installed (extra ``bench``), see :mod:`railflex.tuning.exudyn_compare`.

Public names: :func:`run_bench`, :func:`beam_vehicle_rtf`, :func:`metro_vehicle_rtf`,
:func:`fe_pipeline_seconds`, :func:`sweep_speedup`.
"""

from __future__ import annotations

import json
import os
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np

from railflex.carbody._blas import blas_threads
from railflex.compiled import call_controller
from railflex.errors import ModelError
from railflex.flexbody.library import build_body
from railflex.mjcf.build import BuildOptions
from railflex.mjcf.native import native_simulation
from railflex.mjcf.native_batch import full_state, rollout_batch, step_native
from railflex.mjcf.native_run import native_run
from railflex.mjcf.simulate import Simulation
from railflex.mjcf.track_excitation import track_input
from railflex.scenarios import beam_vehicle, metro_common, metro_curve, metro_straight
from railflex.scenarios.runner import resolve_config
from railflex.tuning.evaluate import Evaluator
from railflex.tuning.sweep import run_sweep

__all__ = ["run_bench", "beam_vehicle_rtf", "metro_vehicle_rtf", "metro_contact_rtf", "metro_cost_breakdown",
           "fe_pipeline_seconds", "sweep_speedup", "step_profile", "native_step_bench", "rollout_bench"]


def _cpu(fn, *args, **kwargs):
    c0, w0 = time.process_time(), time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.process_time() - c0, time.perf_counter() - w0


REPEATS = 3  #: timed repetitions of each real-time-factor run; the fastest counts


def _best_cpu(fn, *args, repeats: int = REPEATS, **kwargs):
    """``_cpu`` of the fastest of ``repeats`` identical calls: on a shared virtual machine the
    same run was measured 33x and 53x real time minutes apart (other tenants, frequency); the
    minimum is the machine's figure, the spread is in ``cpu_s_all``."""
    runs = [_cpu(fn, *args, **kwargs) for _ in range(max(1, int(repeats)))]
    best = min(runs, key=lambda r: r[1])
    return best[0], best[1], best[2], [round(r[1], 4) for r in runs]


def beam_vehicle_rtf(duration: float = 5.0) -> dict:
    """Real-time factor of the controlled beam vehicle (see the module docstring)."""
    cfg = resolve_config("beam-vehicle")
    setup = beam_vehicle.build_design(cfg, "nominal")
    vehicle, _ = beam_vehicle.case_vehicle(cfg, setup, "observer")
    sim = Simulation(vehicle)
    trk, _ = track_input(spectrum=f"erri-b176-{cfg.track.level}", speed=cfg.track.speed, duration=duration + 1.0,
                         seed=cfg.seed, channels=("vertical",))

    def controller():
        return beam_vehicle.make_controller(cfg, setup, "observer", vehicle)

    record_every = max(1, int(round(1.0 / (cfg.output_rate_hz * cfg.timestep))) // 2)
    sim.run(0.2, controller=controller(), track_input=trk, record_every=record_every)  # warm-up
    ctls = iter([controller() for _ in range(REPEATS)])  # built outside the timed runs
    res, cpu, wall, cpus = _best_cpu(lambda: sim.run(duration, controller=next(ctls), track_input=trk,
                                                     record_every=record_every))
    if not np.all(np.isfinite(res.floor_acc)):
        raise FloatingPointError("beam vehicle benchmark: non-finite accelerations")
    return {"rtf": duration / cpu, "rtf_wall": duration / wall, "cpu_s": cpu, "cpu_s_all": cpus, "sim_s": duration,
            "us_per_step": cpu / res.steps * 1e6, "nv": int(vehicle.model.nv), "timestep": cfg.timestep,
            "modes": int(vehicle.n_modes), **step_profile(vehicle)}


def metro_vehicle_rtf(duration: float = 4.0, *, engine: str = "reference") -> dict:
    """Real-time factor of the controlled metro vehicle (see the module docstring) through the
    evaluator on ``engine`` ("reference" or "native")."""
    ev = Evaluator("metro-straight", variant="observer", engine=engine)
    settle = ev.base.settle
    ev({"duration": settle + 0.5, "cases": ["nominal"]})  # warm-up: builds, compiles
    p = {"duration": settle + duration, "cases": ["nominal"]}
    m, cpu, wall, cpus = _best_cpu(ev, p)
    sim_s = settle + duration
    cfg = ev.config(p)
    return {"rtf": sim_s / cpu, "rtf_wall": sim_s / wall, "cpu_s": cpu, "cpu_s_all": cpus, "sim_s": sim_s,
            "us_per_step": cpu / (sim_s / cfg.timestep) * 1e6, "timestep": cfg.timestep,
            "comfort_wrms": m.comfort, **step_profile(_metro_vehicle(ev, cfg))}


def _metro_vehicle(ev, cfg):
    return metro_common.case_vehicle(ev.design({"cases": ["nominal"]}), "nominal",
                                     options=BuildOptions(timestep=cfg.timestep))[0]


def metro_contact_rtf(duration: float = 2.0, overrides=()) -> dict:
    """Real-time factor of the metro vehicle on the wheel-rail contact (``metro-curve``'s set-up:
    free wheelsets, S1002/UIC60 contact of railflex.track, seed curve with ERRI B176 high
    irregularities, 22.22 m/s) with the ZRmB controller and LQ observer, after a warm-up;
    ``overrides``: metro-curve configuration overrides (e.g. the 1 ms step)."""
    cfg = resolve_config("metro-curve", overrides=tuple(overrides))
    design = metro_common.build_design(cfg.control)
    vehicle, sim, _ = metro_curve.rolling_simulation(cfg, design)

    def controller():
        return metro_curve.make_controller(cfg, design, "observer", "regular", vehicle)

    every = max(1, int(round(1.0 / (cfg.output_rate_hz * cfg.timestep))) // 2)
    sim.run(0.2, controller=controller(), record_every=every)  # warm-up
    ctls = iter([controller() for _ in range(REPEATS)])  # built outside the timed runs
    res, cpu, wall, cpus = _best_cpu(lambda: sim.run(duration, controller=next(ctls), record_every=every))
    if not np.all(np.isfinite(res.floor_acc)):
        raise FloatingPointError("metro contact benchmark: non-finite accelerations")
    return {"rtf": duration / cpu, "rtf_wall": duration / wall, "cpu_s": cpu, "cpu_s_all": cpus, "sim_s": duration,
            "us_per_step": cpu / res.steps * 1e6, "timestep": cfg.timestep, "nv": int(vehicle.model.nv),
            **step_profile(vehicle)}


METRO_RIGID = ("track=rigid", "timestep=0.0005", "output_rate_hz=1000")
"""metro-curve's set-up before its flexible track (rigid rails, explicit contact at 0.5 ms): the
side-by-side reference for the shipped one (flexible track at 1 ms, railflex.track.contact)."""


class _ZeroController:
    """Controller protocol with no work: measures the cost of the 1 kHz Python round trip."""

    def __init__(self, n: int, dt: float) -> None:
        self.u = np.zeros(n)
        self.dt = dt

    def reset(self) -> None:
        pass

    def __call__(self, t, y, q, qd):
        return self.u


def metro_cost_breakdown(duration: float = 2.0) -> dict:
    """CPU ms per simulated second of ``metro-straight``'s nominal vehicle: passive run, with a
    do-nothing 1 kHz Python controller (the Python round trip of the run loop) and with the
    ZRmB runtime controller (compiled into the loop), and plain ``mj_step`` x steps -- where
    the real-time factor goes."""

    base = resolve_config("metro-straight")
    cfg = replace(base, duration=base.settle + duration, cases=("nominal",))
    design = metro_straight.build_design(cfg)
    vehicle, externals, _ = metro_common.case_vehicle(design, "nominal", options=BuildOptions(timestep=cfg.timestep))
    sim = Simulation(vehicle, force_elements=externals)
    track = metro_straight.excitation(cfg, design, "nominal")["track_input"]

    def ms(controller=None) -> float:
        sim.run(0.1, track_input=track, record_every=2, controller=controller)
        _, cpu, _ = _cpu(sim.run, duration, track_input=track, record_every=2, controller=controller)
        return cpu / duration * 1e3

    rate = cfg.control.rate_hz
    passive = ms()
    zero = ms(_ZeroController(len(vehicle.actuators), 1.0 / rate))
    zrmb = ms(metro_common.metro_controller(design, cfg.control, "observer", vehicle))
    prof = step_profile(vehicle)
    steps = 1.0 / cfg.timestep
    return {"passive_ms": passive, "zero_controller_ms": zero, "zrmb_controller_ms": zrmb,
            "mj_step_ms": prof["mj_step_us"] * steps / 1e3, "mj_tendon_ms": prof["mj_tendon_us"] * steps / 1e3,
            "controller_rate_hz": rate, "timestep": cfg.timestep,
            "rtf_ceiling_mj_step_only": 1e3 / (prof["mj_step_us"] * steps / 1e3)}


def step_profile(vehicle, steps: int = 4000) -> dict:
    """CPU us per plain ``mj_step`` and per ``mj_tendon`` of a built vehicle (where the time
    of a step goes: the rest of a railflex step is the compiled force kernel, recording and
    the controller)."""
    m = vehicle.model
    d = mujoco.MjData(m)
    d.qpos[:] = vehicle.qpos0
    mujoco.mj_forward(m, d)
    c0 = time.process_time()
    for _ in range(steps):
        mujoco.mj_step(m, d)
    step = (time.process_time() - c0) / steps * 1e6
    c0 = time.process_time()
    for _ in range(steps):
        mujoco.mj_tendon(m, d)
    tendon = (time.process_time() - c0) / steps * 1e6
    return {"mj_step_us": step, "mj_tendon_us": tendon, "nv": int(m.nv), "ntendon": int(m.ntendon)}


def _beam_setup(duration: float):
    cfg = resolve_config("beam-vehicle")
    design = beam_vehicle.build_design(cfg, "nominal")
    vehicle, _ = beam_vehicle.case_vehicle(cfg, design, "observer")
    trk, _ = track_input(spectrum=f"erri-b176-{cfg.track.level}", speed=cfg.track.speed, duration=duration + 1.0,
                         seed=cfg.seed, channels=("vertical",))
    every = max(1, int(round(1.0 / (cfg.output_rate_hz * cfg.timestep))) // 2)
    return (Simulation(vehicle), {"track_input": trk},
            (lambda: beam_vehicle.make_controller(cfg, design, "observer", vehicle)), every)


def _contact_setup(overrides=()):
    cfg = resolve_config("metro-curve", overrides=tuple(overrides))
    design = metro_common.build_design(cfg.control)
    vehicle, sim, _ = metro_curve.rolling_simulation(cfg, design)
    every = max(1, int(round(1.0 / (cfg.output_rate_hz * cfg.timestep))) // 2)
    return sim, {}, (lambda: metro_curve.make_controller(cfg, design, "observer", "regular", vehicle)), every


def _controller_call_us(controller, vehicle, calls: int = 20000) -> tuple[float | None, float]:
    """(CPU microseconds per call of the compiled controller alone, its period s): a compiled
    loop calls it ``calls`` times with inputs of the vehicle's sizes (best of :data:`REPEATS`);
    None when the controller has no compiled form. The per-step cost of the native step's
    controller is this over the steps per controller period (its difference of two whole runs
    is within the machine's noise)."""
    import numba  # the timing loop is compiled on use (not cached: a bench run compiles it once)

    ctl = controller()
    ctl.reset()
    cc = ctl.compiled() if hasattr(ctl, "compiled") else None
    if cc is None:
        return None, float(ctl.dt)
    ns, nq, na = cc.sizes
    ns = ns if ns >= 0 else len(vehicle.sensors)
    nq = nq if nq >= 0 else vehicle.n_modes
    na = na if na >= 0 else len(vehicle.actuators)
    rng = np.random.default_rng(0)
    y, q, qd = rng.normal(size=ns) * 1e-6, rng.normal(size=nq) * 1e-5, rng.normal(size=nq) * 1e-4
    u = np.zeros(na)

    @numba.njit
    def loop(n, fn, y, q, qd, u, ctx, dt):
        for i in range(n):
            call_controller(fn, i * dt, y.ctypes.data, y.shape[0], q.ctypes.data, qd.ctypes.data, q.shape[0],
                            u.ctypes.data, 0, u.ctypes.data, u.shape[0], ctx.ctypes.data)

    loop(10, cc.address, y, q, qd, u, cc.context, float(ctl.dt))
    best = np.inf
    for _ in range(REPEATS):
        c0 = time.process_time()
        loop(calls, cc.address, y, q, qd, u, cc.context, float(ctl.dt))
        best = min(best, time.process_time() - c0)
    return best / calls * 1e6, float(ctl.dt)


def _native_vs_reference(sim, inputs, controller, every, duration: float) -> dict:
    """CPU time per step, reference loop (``Simulation.run``, recording) vs the native step
    (:func:`railflex.mjcf.native_batch.step_native`, qpos/qvel recorded at the same rate),
    interleaved, best of :data:`REPEATS`; and the parts of a native step: MuJoCo alone (the
    native model without the callback), + railflex forces (no controller), + controller."""

    n = int(round(duration / float(sim.model.opt.timestep)))
    sim.run(0.05, controller=controller(), record_every=every, **inputs)  # warm-up (compiles or loads)
    warm = native_simulation(sim, 0.05, controller=controller(), **inputs)
    step_native(warm, warm.new_data(), 10)
    ref_cpu, nat_cpu, passive_cpu, prep = [], [], [], []
    for _ in range(REPEATS):
        ctl = controller()
        _, c, _ = _cpu(sim.run, duration, controller=ctl, record_every=every, **inputs)
        ref_cpu.append(c)
        nm, c, _ = _cpu(native_simulation, sim, duration, controller=controller(), **inputs)
        prep.append(c)
        d = nm.new_data()
        _, c, _ = _cpu(step_native, nm, d, n, record_every=every)
        nat_cpu.append(c)
        nm = native_simulation(sim, duration, **inputs)
        d = nm.new_data()
        _, c, _ = _cpu(step_native, nm, d, n, record_every=every)
        passive_cpu.append(c)
    nm = native_simulation(sim, duration, **inputs)
    d = nm.new_data()
    c0 = time.process_time()
    for _ in range(min(n, 2000)):
        mujoco.mj_step(nm.model, d)  # no callback: MuJoCo's own work
    mj_us = (time.process_time() - c0) / min(n, 2000) * 1e6
    rec_cpu = []
    for _ in range(REPEATS):  # the native engine with the reference loop's recording (NativeRun)
        nr = native_run(sim, duration, controller=controller(), **inputs)
        _, c, _ = _cpu(nr.run, duration, controller=nr.native.controller, record_every=every, **inputs)
        rec_cpu.append(c)
    ref, nat, pas = min(ref_cpu) / n * 1e6, min(nat_cpu) / n * 1e6, min(passive_cpu) / n * 1e6
    rec = min(rec_cpu) / n * 1e6
    dt = float(sim.model.opt.timestep)
    call_us, ctl_dt = _controller_call_us(controller, sim.vehicle)
    ctl_us = None if call_us is None else call_us / max(1, int(round(ctl_dt / dt)))
    return {"reference_rtf": dt / ref * 1e6, "native_step_rtf": dt / nat * 1e6, "reference_us_per_step": ref,
            "native_us_per_step": nat, "native_passive_us_per_step": pas, "mujoco_us_per_step": mj_us,
            "native_step_over_mujoco": nat / mj_us,
            "forces_us_per_step": pas - mj_us, "controller_us_per_step": ctl_us,
            "controller_us_per_call": call_us, "controller_us_per_step_by_difference": nat - pas,
            "native_recorded_us_per_step": rec, "recording_us_per_step": rec - nat,
            "native_model_prepare_s": min(prep), "reference_cpu_s_all": [round(c, 4) for c in ref_cpu],
            "native_cpu_s_all": [round(c, 4) for c in nat_cpu], "timestep": dt, "sim_s": duration}


def native_step_bench(duration: float = 2.0, *, contact: bool = True) -> dict:
    """The native step (:mod:`railflex.mjcf.native`) against the reference loop, side by side:
    the controlled beam vehicle and (``contact``) the controlled metro vehicle on the wheel-rail
    contact, at metro-curve's step (1 ms, its flexible track) and on its former set-up
    (``metro_contact_rigid``: rigid rails at 0.5 ms, :data:`METRO_RIGID`) (:func:`_native_vs_reference`)."""
    out = {"beam_vehicle": _native_vs_reference(*_beam_setup(duration), duration)}
    if contact:
        out["metro_contact"] = _native_vs_reference(*_contact_setup(), min(duration, 1.0))
        out["metro_contact_rigid"] = _native_vs_reference(*_contact_setup(METRO_RIGID), min(duration, 1.0))
    return out


def rollout_bench(n_batch: int = 8, duration: float = 1.0) -> dict:
    """Batched closed-loop beam vehicles through ``mujoco.rollout``
    (:func:`railflex.mjcf.native_batch.rollout_batch`): wall time on 1 and 2 threads
    (interleaved, best of 4), the speed-up, and the per-vehicle CPU cost per step in the batch
    against one :func:`~railflex.mjcf.native_batch.step_native` run (no recording but the
    states). Wall-clock figures depend on a free second core (``load_avg`` is recorded);
    ``plain_mujoco_speedup_2_threads``: the same batch of the vehicle's plain MuJoCo model (no
    railflex forces), interleaved, is what this machine gives MuJoCo itself."""

    sim, inputs, controller, _ = _beam_setup(duration)
    n = int(round(duration / float(sim.model.opt.timestep)))

    def batch():
        return [native_simulation(sim, duration, controller=controller(), **inputs) for _ in range(n_batch)]

    rollout_batch(batch()[:2], 10, nthread=2)  # warm-up
    plain = sim.vehicle.model  # the same vehicle without railflex's forces: MuJoCo's own scaling
    plain_init = np.array([full_state(plain, mujoco.MjData(plain))] * n_batch)

    def plain_rollout(nthread):
        from mujoco import rollout

        datas = [mujoco.MjData(plain) for _ in range(nthread)]
        if nthread == 1:
            return rollout.rollout([plain] * n_batch, datas[0], plain_init, nstep=n)
        with rollout.Rollout(nthread=nthread) as pool:
            return pool.rollout([plain] * n_batch, datas, plain_init, nstep=n)

    wall: dict[int, list] = {1: [], 2: []}
    plain_wall: dict[int, list] = {1: [], 2: []}
    cpu1 = []
    for _ in range(4):  # interleaved, best of 4: the wall times of these short runs scatter
        for nthread in (1, 2):
            models = batch()
            _, c, w = _cpu(rollout_batch, models, n, nthread=nthread)
            wall[nthread].append(w)
            if nthread == 1:
                cpu1.append(c)
            plain_wall[nthread].append(_cpu(plain_rollout, nthread)[2])
    single = []
    for _ in range(2):
        nm = native_simulation(sim, duration, controller=controller(), **inputs)
        d = nm.new_data()
        _, c, _ = _cpu(step_native, nm, d, n, record_every=1)
        single.append(c)
    per_vehicle = min(cpu1) / n_batch / n * 1e6
    speedup, plain_speedup = min(wall[1]) / min(wall[2]), min(plain_wall[1]) / min(plain_wall[2])
    return {"n_batch": n_batch, "steps": n, "wall_1_thread_s": min(wall[1]), "wall_2_threads_s": min(wall[2]),
            "speedup_2_threads": speedup, "plain_mujoco_speedup_2_threads": plain_speedup,
            "speedup_over_plain_mujoco": speedup / plain_speedup,
            "batch_us_per_vehicle_step": per_vehicle,
            "single_run_us_per_step": min(single) / n * 1e6, "load_avg": list(os.getloadavg())}


def plugin_bench(duration: float = 1.0, n_batch: int = 4) -> dict:
    """The exported engine plugin (:mod:`railflex.mjcf.plugin_export`) against the in-process
    callback, the controlled beam vehicle: CPU per step through ``mujoco.rollout`` (plugin
    model, one ``MjData``) and :func:`~railflex.mjcf.native_batch.step_native` (callback), best
    of 2 each, and a batch of ``n_batch`` runs of ONE plugin model on 1 and 2 threads (its state
    is per ``MjData``). ``{"available": False, "message"}`` without a C compiler."""
    from railflex.mjcf.plugin_export import export_mjcf  # the exporter needs llvmlite codegen, loaded on use

    sim, inputs, controller, _ = _beam_setup(duration)
    n = int(round(duration / float(sim.model.opt.timestep)))
    nm = native_simulation(sim, duration, controller=controller(), **inputs)
    with tempfile.TemporaryDirectory() as tmp:  # the plugin maps its data file from here
        try:
            ex, export_s, _ = _cpu(export_mjcf, nm, Path(tmp) / "beam")
        except ModelError as exc:
            return {"available": False, "message": str(exc)}
        mujoco.mj_loadPluginLibrary(str(ex.library))
        m = mujoco.MjModel.from_xml_path(str(ex.xml))
        return _plugin_timings(m, sim, inputs, controller, duration, n, n_batch, export_s)


def _plugin_timings(m, sim, inputs, controller, duration, n, n_batch, export_s) -> dict:
    from mujoco import rollout  # MuJoCo's thread pool

    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    full = mujoco.mjtState.mjSTATE_FULLPHYSICS
    s0 = np.zeros(mujoco.mj_stateSize(m, full))
    mujoco.mj_getState(m, d, s0, full)
    plug, call = [], []
    for _ in range(2):
        _, c, _ = _cpu(rollout.rollout, [m], d, s0[None], nstep=n)
        plug.append(c)
        nm = native_simulation(sim, duration, controller=controller(), **inputs)
        _, c, _ = _cpu(step_native, nm, nm.new_data(), n, record_every=1)
        call.append(c)
    wall = {}
    for nthread in (1, 2):
        datas = [mujoco.MjData(m) for _ in range(nthread)]
        with rollout.Rollout(nthread=nthread) as pool:
            _, _, wall[nthread] = _cpu(pool.rollout, [m] * n_batch, datas, np.tile(s0, (n_batch, 1)), nstep=n)
    return {"available": True, "plugin_us_per_step": min(plug) / n * 1e6, "callback_us_per_step": min(call) / n * 1e6,
            "export_cpu_s": export_s, "batch_one_model": n_batch, "batch_speedup_2_threads": wall[1] / wall[2],
            "load_avg": list(os.getloadavg())}


def fe_pipeline_seconds(name: str = "beam-carbody") -> float:
    """Wall time of building ``name`` from its FE model (no cache), s."""

    t0 = time.perf_counter()
    build_body(name)
    return time.perf_counter() - t0


def sweep_speedup(points: int = 12, duration: float = 5.0) -> dict:
    """Wall time of the same ``carbody-alone`` sweep on 1 and on 2 local workers.

    Each worker process pays a start-up before its first point (imports, above all
    ``scipy.signal`` at ~1.8 s, numba's cached kernels, the design): ~4 s measured, against
    ~4 s of work per point; the 1-worker sweep pays it once, the 2-worker sweep once per
    worker in parallel, so the ideal ratio is (S + W) / (S + W / 2) for start-up S and total
    work W (6 points: 1.67; 12 points: 1.8). ``details["sweep"]["startup_s_estimate"]`` is
    the extra run time the second worker costs."""

    grid = {"seed": [str(i + 1) for i in range(points)]}
    fixed = [f"duration={duration}"]
    out = {}
    with tempfile.TemporaryDirectory(prefix="railflex-bench-") as tmp:
        for workers in (1, 2):
            t0 = time.perf_counter()
            s = run_sweep("carbody-alone", grid, out_dir=Path(tmp) / f"w{workers}", overrides=fixed, workers=workers)
            out[workers] = time.perf_counter() - t0
            if s["counts"]["ok"] != points:
                raise RuntimeError(f"sweep benchmark: {s['counts']} (expected {points} ok runs)")
            out[f"run_s_{workers}"] = sum(r.get("elapsed_s") or 0.0 for r in s["points"])
            per_pid: dict = {}
            for r in s["points"]:
                st = json.loads((Path(r["folder"]) / "status.json").read_text())
                per_pid[st["pid"]] = per_pid.get(st["pid"], 0.0) + st.get("cpu_s", 0.0)
            out[f"cpu_{workers}"] = per_pid
    cpu1 = sum(out["cpu_1"].values())
    # what the same runs would give with a core per worker: serial CPU / busiest worker's CPU
    estimate = cpu1 / max(out["cpu_2"].values())
    return {"speedup": out[1] / out[2], "wall_1_worker_s": out[1], "wall_2_workers_s": out[2],
            "sum_run_s_1_worker": out["run_s_1"], "sum_run_s_2_workers": out["run_s_2"], "points": points,
            "duration_s": duration, "cpu_s_1_worker": cpu1, "cpu_s_per_worker_2": sorted(out["cpu_2"].values()),
            "cpu_bound_speedup_estimate": estimate, "load_average_1min": os.getloadavg()[0],
            "startup_s_estimate": out["run_s_2"] - out["run_s_1"]}


def run_bench(*, quick: bool = False, exudyn: bool = True, log=None) -> dict:
    """All benchmarks (``quick``: shorter runs, no sweep); see the module docstring."""
    say = log or (lambda msg: None)
    details: dict = {}
    with blas_threads(1):  # idle OpenBLAS threads spin after a BLAS call and count in the CPU times
        _simulation_benches(details, quick, say)
    say("FE pipeline ...")
    fe = fe_pipeline_seconds()
    if not quick:
        say("FE pipeline of the metro car body ...")
        details["fe_pipeline_metro_s"] = fe_pipeline_seconds("metro-carbody")
    speed = None
    if not quick:
        say("sweep on 1 and 2 workers ...")
        details["sweep"] = sweep_speedup()
        speed = details["sweep"]["speedup"]
    ex_ratio, ex_acc = None, {}
    if exudyn:
        from railflex.tuning.exudyn_compare import compare  # optional extra `bench` (exudyn)

        say("Exudyn side-by-side ...")
        with blas_threads(1):
            cmp = compare()
        details["exudyn"] = cmp
        ex_ratio, ex_acc = cmp.get("speed_ratio"), cmp.get("accuracy", {})
    else:
        details["exudyn"] = {"available": False, "message": "skipped (--no-exudyn)"}
    return {
        "beam_vehicle_rtf": float(details["beam_vehicle"]["rtf"]),
        "metro_vehicle_rtf": float(details["metro_vehicle"]["rtf"]),
        "fe_pipeline_s": float(fe),
        "sweep_speedup_2_workers": None if speed is None else float(speed),
        "exudyn_speed_ratio": ex_ratio,
        "exudyn_accuracy": ex_acc,
        "native_step_rtf": float(details["native_step"]["beam_vehicle"]["native_step_rtf"]),
        "rollout_speedup_2_threads": float(details["rollout"]["speedup_2_threads"]),
        "details": details,
    }


def _simulation_benches(details: dict, quick: bool, say) -> None:
    """The real-time-factor, native-step, rollout and plugin benchmarks into ``details``."""
    say("beam vehicle ...")
    details["beam_vehicle"] = beam_vehicle_rtf(2.0 if quick else 5.0)
    say("metro vehicle (kinematic track) ...")
    details["metro_vehicle_kinematic"] = metro_vehicle_rtf(1.0 if quick else 4.0)
    details["metro_vehicle_kinematic_native"] = metro_vehicle_rtf(1.0 if quick else 4.0, engine="native")
    say("metro vehicle on the wheel-rail contact ...")
    try:
        details["metro_vehicle"] = metro_contact_rtf(1.0 if quick else 3.0)
    except Exception as exc:  # the contact set-up belongs to other parts: fall back, say why
        details["metro_vehicle"] = dict(details["metro_vehicle_kinematic"],
                                        note=f"contact run failed ({type(exc).__name__}: {exc}); kinematic figure")
    say("metro vehicle on rigid rails at 0.5 ms (the former set-up) ...")
    details["metro_vehicle_rigid"] = metro_contact_rtf(1.0 if quick else 3.0, METRO_RIGID)
    say("native step (forces inside mj_step) vs the reference loop ...")
    details["native_step"] = native_step_bench(1.0 if quick else 3.0)
    say("batched rollouts on 1 and 2 threads ...")
    details["rollout"] = rollout_bench(8 if quick else 32, 1.0)
    say("exported engine plugin vs the in-process callback ...")
    details["plugin"] = plugin_bench(1.0)
    if not quick:
        say("metro cost breakdown ...")
        details["metro_breakdown"] = metro_cost_breakdown()
