"""A native model (:mod:`railflex.mjcf.native`) run like a :class:`~railflex.mjcf.simulate.Simulation`:
the same :class:`~railflex.mjcf.simulate.Result`, from plain ``mj_step`` calls.

:class:`NativeRun` steps a :class:`~railflex.mjcf.native.NativeModel` from compiled code
(:func:`railflex.mjcf.kernel.native_loop`, no GIL, no Python per step) and records, around each
``mj_step``, exactly what the reference loop (:func:`railflex.mjcf.kernel.run_loop`) records --
through the same compiled helpers (:func:`~railflex.mjcf.kernel.record_state` before the step,
:func:`~railflex.mjcf.kernel.record_outputs` after it): time, qpos/qvel at the step start, the
built-in element outputs the callback wrote to its ``userdata`` block, the native tendon links'
forces, the compiled force-element kernels' outputs, the floor kinematics from the step's
``qacc``, the actuators' stroke, held voltage and force, and the sensors. Runs go in compiled
chunks of up to 20000 steps with the run-health checks (:class:`~railflex.mjcf.health.HealthMonitor`)
and the kernels' ``after_chunk`` hooks after each, as :meth:`Simulation.run` does; the run's
inputs (track input, point forces, controller) are the native model's own, tabulated when it
was built. ``run`` has :meth:`Simulation.run`'s signature, so
:func:`railflex.mjcf.chunked.run_chunked` runs a NativeRun as it runs a Simulation::

    nm = native_simulation(sim, duration, track_input=trk, controller=ctl)
    res = NativeRun(nm).run(duration, track_input=trk, controller=ctl)   # == sim.run(...)

Agreement with the reference loop: the forces are the same kernels, summed into
``qfrc_passive`` instead of ``qfrc_applied`` (round-off), and the kernels and controller see
MuJoCo's accumulated ``data.time``; measured (tests/test_native_run.py) every recorded array
within ~1e-12 of its largest value, the scenario metrics within 1e-9 relative.

Cost, measured side by side on the shared 2-core machine (load 2.9-3.9, so ranges): the
same as the reference loop with the same recording -- controlled beam vehicle at 1 ms 17-26
us per step (reference 20-26), controlled metro vehicle on the wheel-rail contact at 0.5 ms
60-61 us (reference 61); :func:`railflex.mjcf.native_batch.step_native`, which records
qpos/qvel only, is the faster native figure of :mod:`railflex.mjcf.native`. Two beam runs of
20 s on 2 threads against one by one: 0.8-1.66x (the machine's other load decides).

Threads: :func:`run_threads` runs independent callables (each building and running its own
NativeRun) on a ThreadPoolExecutor; the compiled loop and the callback release the GIL.
A native model with force elements or a controller keeps their state per object, so every
concurrent run needs its own model, force elements (:func:`private_elements`) and controller.

Public names: :class:`NativeRun`, :func:`native_run`, :func:`private_elements`, :func:`run_threads`.
"""

from __future__ import annotations

import copy
import time as _time
from collections.abc import Callable, Iterable, Sequence

import mujoco
import numba
import numpy as np

from railflex.actuators import piezo
from railflex.errors import InputError, ModelError
from railflex.mjcf import kernel
from railflex.mjcf.health import HealthLimits, HealthMonitor, quiet_mujoco_warnings
from railflex.mjcf.native import NativeModel, native_callback, native_simulation, passive_callback
from railflex.mjcf.simulate import Result, record_arrays, records_result

__all__ = ["NativeRun", "native_run", "private_elements", "run_threads"]

_CHUNK = 20000  # steps per compiled call (as Simulation.run): health checks and hooks in between


class NativeRun:
    """Runs of one :class:`~railflex.mjcf.native.NativeModel` with :meth:`Simulation.run`'s
    interface (module docstring). ``health``: the run-health bounds (None: no checks).
    ``model``, ``data``, ``vehicle``: the native model, its MjData, the vehicle."""

    def __init__(self, native: NativeModel, *, health: HealthLimits | None = HealthLimits()) -> None:
        if not isinstance(native, NativeModel):
            raise InputError(f"native: expected a NativeModel, got {type(native).__name__}")
        self.native = native
        self.model = native.model
        self.vehicle = native.vehicle
        self.health = health
        self.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
        self.data = native.new_data()
        v = self.vehicle
        self._max_stroke = piezo.actuator_limits(v.actuators)["max_stroke"] if v.actuators else np.zeros(0)
        self._fresh = True  # native_model() has just reset and prepared the controller
        lay = native.layout
        u = self.data.userdata
        self._out = u[lay.out:lay.out + v.n_kernel_outputs]
        self._ctrl = u[lay.ctrl:lay.ctrl + len(v.actuators)]
        self._kernels = tuple(native.keep[1]) if len(native.keep) > 1 else ()
        self._outs = [(name, arr) for k in self._kernels for name, arr in k.outputs]

    def reset(self) -> None:
        """Back to the initial state at t = 0 (MuJoCo state, userdata, force-element states)."""
        self.native.reset_data(self.data)

    def _check_inputs(self, controller, track_input, point_forces, actuator_forces) -> None:
        nm = self.native
        if actuator_forces is not None:
            raise InputError("actuator_forces: not available on the native engine (use the reference loop)")
        own_inputs = (("controller", controller, nm.controller), ("track_input", track_input, nm.track_input),
                      ("point_forces", point_forces, nm.point_forces))
        for name, given, own in own_inputs:
            if given is not own:
                raise InputError(f"{name}: a native run uses its model's own (given to native_model); "
                                 f"got {'none' if given is None else 'another one'}")

    def _restart_controller(self) -> None:
        ctl = self.native.controller
        if ctl is None:
            return
        ctl.reset()
        cctl = self.native.keep[2]
        if cctl is not None and cctl.prepare is not None:
            every = round(float(ctl.dt) / self.native.dt)
            cctl.prepare(-(-self.native.n_steps // every))

    def run(self, duration: float, *, controller=None, track_input=None, point_forces: Callable | None = None,
            actuator_forces: Callable | None = None, hold_forces: bool = False, record_every: int = 1,
            reset: bool = True) -> Result:
        """``duration`` s from the initial state (or the current one, ``reset=False``), sampled
        every ``record_every`` steps: the :class:`Result` of :meth:`Simulation.run` with the same
        arguments. ``controller``, ``track_input``, ``point_forces`` must be the native model's
        own (or None when it has none); ``actuator_forces`` is not available natively."""
        nm, v, m, d = self.native, self.vehicle, self.model, self.data
        dt = nm.dt
        if not duration > 0:
            raise InputError(f"duration: expected > 0 s, got {duration}")
        if int(record_every) < 1:
            raise InputError(f"record_every: expected an integer >= 1, got {record_every}")
        self._check_inputs(controller, track_input, point_forces, actuator_forces)
        if reset:
            self.reset()
            if not self._fresh:
                self._restart_controller()
        self._fresh = False
        n_steps = int(round(duration / dt))
        k0 = int(round(float(d.time) / dt))
        if k0 + n_steps > nm.n_steps:  # past the tabulated inputs the last row would be held: refuse
            raise InputError(f"duration: the native model tabulates its inputs for {(nm.n_steps - 1) * dt:g} s "
                             f"(native_model(duration=...)); a run to t = {(k0 + n_steps) * dt:g} s goes past them")
        every = int(record_every)
        nrec = (n_steps + every - 1) // every
        rec = record_arrays(v, nrec)
        ext_oaddr = np.array([a.ctypes.data for _, a in self._outs], np.int64)
        ext_olen = np.array([a.size for _, a in self._outs], np.int64)
        r_ext = np.zeros((nrec, int(ext_olen.sum())))
        nl_Ls = m.tendon_lengthspring[v.nl_id, 0].copy() if v.nl_id.size else np.zeros(0)
        tab = v.tables
        fixed = (d.qpos, d.qvel, d.qacc, self._out, ext_oaddr, ext_olen, d.ten_length, d.ten_velocity, v.nl_id,
                 v.nl_k, v.nl_d, nl_Ls, tab[5], tab[6], v.cb_qadr, v.cb_dadr, v.fp_r, v.fp_phi, self._ctrl,
                 v.act_G, v.act_fv, v.act_k, v.sen_C, rec["r_t"], rec["r_qpos"], rec["r_qvel"], rec["r_el"], r_ext,
                 rec["r_fpos"], rec["r_fvel"], rec["r_facc"], rec["r_volt"], rec["r_aforce"], rec["r_stroke"],
                 rec["r_sens"])
        head = (kernel.mj_step_address(), m._address, d._address)
        if head[0] == 0:  # pragma: no cover - platform without the bundled shared library
            raise ModelError("native run: MuJoCo's C mj_step is not reachable from compiled code")
        monitor = None if self.health is None else HealthMonitor(m, d, v, rec, limits=self.health,
                                                                    max_stroke=self._max_stroke)
        messages: list[str] = [] if monitor is None else monitor.messages
        t_start = float(d.time)
        warm0 = _time.perf_counter()
        native_callback()  # compiled once per process (the wrapper; its core is disk-cached)
        kernel.native_loop(*(head + (0, dt, t_start, 0, every, 0) + fixed))  # compiles or loads the cache
        compile_time = _time.perf_counter() - warm0
        cres = kernel.native_loop.overloads.get(tuple(numba.typeof(a) for a in head + (0, dt, t_start, 0, every, 0)
                                                      + fixed))
        loop = cres.entry_point if cres is not None else kernel.native_loop  # skips the dispatch per chunk
        ri, s = 0, 0
        wall0 = _time.perf_counter()
        try:
            with quiet_mujoco_warnings(messages), passive_callback():
                while s < n_steps:
                    n = min(_CHUNK, n_steps - s)
                    t0 = t_start + s * dt
                    ri = loop(*(head + (n, dt, t0, s, every, ri) + fixed))
                    for k in self._kernels:
                        if k.after_chunk is not None:
                            k.after_chunk(t0 + n * dt)
                    s += n
                    if monitor is not None:
                        monitor.check(ri, t_start + s * dt)  # DivergenceError on a failed run
        except KeyboardInterrupt as exc:  # the simulated time of the interrupt, for the caller's message
            if getattr(exc, "sim_time_s", None) is None:
                exc.sim_time_s = t_start + s * dt
            raise
        wall = _time.perf_counter() - wall0
        extra, o = {}, 0
        for (name, _), ln in zip(self._outs, ext_olen):
            extra[name] = r_ext[:ri, o:o + ln]
            o += int(ln)
        return records_result(v, rec, extra, wall_time=wall, steps=n_steps, compile_time=compile_time)


def private_elements(elements: Sequence) -> tuple:
    """Copies of bound force elements whose run state is their own: each a shallow copy with
    its numpy arrays, lists, dicts and sets copied (the compiled protocol keeps an element's
    state in arrays of the element, :mod:`railflex.compiled`), sharing everything else (track
    tables, the bound vehicle's data). Concurrent native runs of one Simulation's elements
    (the wheel-rail contact's arc lengths, the passengers' support forces) each use their own."""
    out = []
    for el in elements:
        c = copy.copy(el)
        for name, val in vars(el).items():
            if isinstance(val, np.ndarray):
                setattr(c, name, val.copy())
            elif isinstance(val, (list, dict, set)):
                setattr(c, name, copy.copy(val))
        out.append(c)
    return tuple(out)


def native_run(sim, duration: float, *, controller=None, track_input=None, point_forces: Callable | None = None,
               private: bool = False) -> NativeRun:
    """The :class:`NativeRun` of a :class:`~railflex.mjcf.simulate.Simulation` for runs of up to
    ``duration`` s with these inputs (its vehicle, force elements and health bounds;
    ``private``: on copies of its force elements, :func:`private_elements`, so that several runs
    of one Simulation can go at once)."""
    elements = private_elements(sim.force_elements) if private else sim.force_elements
    if private:
        nm = native_simulation(_ElementsOf(sim, elements), duration, track_input=track_input,
                               point_forces=point_forces, controller=controller)
    else:
        nm = native_simulation(sim, duration, track_input=track_input, point_forces=point_forces,
                               controller=controller)
    return NativeRun(nm, health=sim.health)


class _ElementsOf:
    """A Simulation's vehicle with other force elements (for :func:`native_simulation`)."""

    def __init__(self, sim, elements) -> None:
        self.vehicle = sim.vehicle
        self.force_elements = tuple(elements)


def run_threads(tasks: Iterable[Callable], threads: int) -> list:
    """The results of the callables ``tasks`` (in order), run on ``threads`` threads (1: one by
    one in this thread). Meant for native runs, whose compiled loops release the GIL; the
    passive callback stays installed while the pool runs. The first exception is raised after
    the pool has finished.

    MuJoCo's warning handler is process-global too: each run's own capture
    (:func:`~railflex.mjcf.health.quiet_mujoco_warnings`) restores what it found, and runs on
    threads leave in any order, so the pool holds one capture around them all: the handler is
    the caller's again afterwards (during the pool a warning's text may land in another run's
    list; the health checks themselves read each run's own ``data.warning`` counters)."""
    tasks = list(tasks)
    threads = int(threads)
    if threads < 1:
        raise InputError(f"threads: expected an integer >= 1, got {threads}")
    if threads == 1 or len(tasks) <= 1:
        return [t() for t in tasks]
    from concurrent.futures import ThreadPoolExecutor

    with (quiet_mujoco_warnings([]), passive_callback(),
          ThreadPoolExecutor(max_workers=min(threads, len(tasks))) as pool):
        futures = [pool.submit(t) for t in tasks]
        return [f.result() for f in futures]
