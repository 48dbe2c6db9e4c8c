"""Run API: time simulation of a built vehicle with track input, controller and recording.

Usage::

    from railflex.mjcf import build_vehicle, Simulation, KinematicTrack
    vehicle = build_vehicle(beam_params(), load_body("beam-carbody"))
    sim = Simulation(vehicle)
    res = sim.run(10.0, track_input=KinematicTrack(speed=35.0, s=s, vertical=z))
    res.floor_acc[:, res.floor_index("mid_centre"), 2]   # vertical acceleration, m/s^2

Controller protocol (implemented by ``railflex.control.runtime``): an object with ``dt``
(controller period, s, a multiple of the time step), ``reset()``, and
``__call__(t, sensors, modal_q, modal_qd) -> voltages (n_act,)``. It is called at
``t = 0, dt, 2 dt, ...`` with the state at that instant; the voltages are clipped to the
actuators' limits and held (zero-order hold) until the next call. ``sensors`` (n_s,) are
the piezo sensor signals ``C q`` in the units of ``railflex.actuators.piezo.output_matrix``
(the same rows); ``modal_q``/``modal_qd`` the true modal states (n,) (seed's "state
feedback without observer").

Compiled controllers: a controller may also provide ``compiled()`` returning a
:class:`railflex.compiled.CompiledController` (a C function of the same signal chain on
the controller's own state arrays) or None. When the loop is compiled, the run then goes in
blocks of up to 20000 steps in one compiled call each, which calls the controller every
``dt`` at the same instants with the same arguments (``sen_C q``, modal q, qd at the step
start), clips and holds the voltages -- the same results to round-off
(tests/test_control_compiled.py), without a return to Python per controller period.
:class:`railflex.control.runtime.RuntimeController` and
:class:`railflex.control.zeroed.ZeroedController` provide it (noise and faults
included). ``Simulation(compiled_controller=False)``, controllers without ``compiled()``,
``actuator_forces`` and the Python loop call the controller from Python once per period.

Fault cases: ``actuator_forces(t) -> (n_act,)`` in N (N m for patches) replaces the
controller: the force is applied exactly (voltage = force / gain, no voltage limit), sampled
at every step as a continuous signal; ``hold_forces=True`` holds it like a controller's
voltages instead (piecewise constant: the step where it changes integrates the mean of before
and after, :func:`railflex.mjcf.kernel.held_mean`), e.g. inputs held over co-simulation steps.

Track input: ``track_input.wheelset_motion(t (N,), x (4,)) -> (N, 4, 6)`` with columns
``(y, z, roll, y', z', roll')`` (m, rad, m/s, rad/s) of wheelsets at body x positions
``x`` (see :class:`railflex.mjcf.track_input.KinematicTrack`), used in "kinematic" mode.
Prescribed point forces (mode "carbody_alone", seed 10.3.1): ``point_forces(t (N,)) ->
(N, n_points, 3)`` N in world axes at ``vehicle``'s force points (the four air-spring
points on the car body by default, order air_spring_1_left, 1_right, 2_left, 2_right).

Time stepping: MuJoCo ``Euler`` (semi-implicit, joint damping implicit; the low modes' damping
split half implicit / half explicit for second-order accuracy, :mod:`railflex.mjcf.build`) at
``vehicle.options.timestep``; all built-in forces are evaluated from the state at the start
of each step by the compiled kernel and the loop calls MuJoCo's C ``mj_step`` from numba,
so a passive run has no Python per step. External :class:`~railflex.mjcf.forces.ForceElement`
s that provide a compiled kernel (:mod:`railflex.compiled`: the wheel-rail contact,
the passengers' floor attachment) run inside the same compiled loop; if any element has no
kernel (or ``Simulation(compiled_elements=False)``) the run steps in Python, calling every
element's ``apply`` -- same forces, same order, same results (tests/test_mjcf_compiled.py).

Speed (measured, tests/test_mjcf_benchmark.py, beam vehicle 15 modes + 6 FRMs, 39 DOF,
kinematic track, 1 ms): 17 us per step of CPU time with recording of every step (58x real
time per CPU second), 15 us (68x) recording every 5th step; ``mj_step`` itself is 7 us,
the compiled force kernel + recording the rest. Metro vehicle (29 modes, 71 DOF) in mode
"free" on the wheel-rail contact (tests/test_mjcf_compiled.py, 1 ms, CPU time): 23 us per
step with the contact kernel in the compiled loop (44x real time), 47 us in the Python loop;
with 45 passengers (137 DOF) 42 us instead of 174 us. Piezo actuators: as MuJoCo fixed
tendons + motors (``BuildOptions(piezo="tendon")``) the 12 stacks of the metro car body
raised ``mj_step`` from 21 to 55 us (the tendons' position kinematics); the default
``piezo="kernel"`` adds their forces in the compiled kernel instead (same results to
~1e-10 relative, tests/test_mjcf_piezo_kernel.py). Measured on the kinematic metro vehicle
with 12 stacks (47 DOF, 1 ms, CPU time): ``mj_step`` 21.1 -> 8.9 us, passive run 29.6 ->
18.4 us per step, with a 1 kHz controller 52.7 -> 41.4 us per step; beam vehicle with 4
stacks 14.9 -> 13.4 us; the controlled metro-straight evaluation (ZRmB + LQ observer at
1 kHz, railflex.tuning.bench.metro_vehicle_rtf) 81 -> 59 us per step (3.1x -> 4.2x real time).
Compiled controller in the loop (``compiled()``, above) instead of a Python call per period
(130-200 us per call plus ~50 us hand-over per chunk), measured at the shipped 0.25 ms with
the 1 kHz ZRmB controllers of :mod:`railflex.tuning.bench` (CPU time, shared 2-core machine;
ranges over repeated runs): beam vehicle 34-53 -> 20-27 us per step (4.7-7.3x -> 9.2-12.6x
real time), metro-straight evaluation 74-83 -> 32-38 us (3.0-3.4x -> 6.7-7.9x), metro on the
wheel-rail contact 76-87 -> 38-43 us (2.9-3.3x -> 5.9-6.7x); ``metro_cost_breakdown``: the
controlled run now costs what the passive run costs (116-122 vs 115-132 ms CPU per simulated
second, before 300-380), so the controller is no longer the bottleneck: what remains is
``mj_step`` (~8-15 us at these sizes) and the force kernel and recording. At the shipped
steps of today (beam-vehicle and metro-straight 1 ms, metro-curve 0.5 ms; see
:mod:`railflex.tuning.bench` for the current figures and what blocks the targets) the beam
vehicle runs at 34-53x, the contact metro vehicle at 11-19x real time. Another 2x would need the
force kernel as a MuJoCo C plugin (one pass over the data, no numba call boundary), fewer
attachment points (shared points of dampers and springs), an implicit wheel-rail normal contact
(the contact vehicle needs <= 0.5 ms), and batching of independent runs over cores.
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from railflex.actuators import piezo
from railflex.compiled import in_apply_order
from railflex.errors import InputError
from railflex.mjcf import kernel
from railflex.mjcf.health import HealthLimits, HealthMonitor, quiet_mujoco_warnings

__all__ = ["Result", "Simulation", "record_arrays", "records_result"]


#: compiled entry points of kernel.run_loop by :func:`_arg_key` of its arguments
_LOOP_ENTRIES: dict = {}


def _arg_key(a):
    """What numba's type of an argument depends on, cheaply: for an array its dtype, rank,
    layout, writability and alignment; for a tuple its items'; else the Python type."""
    if isinstance(a, np.ndarray):
        f = a.flags
        return (type(a), a.dtype.str, a.ndim, f.c_contiguous, f.f_contiguous, f.writeable, f.aligned)
    if isinstance(a, tuple):
        return tuple(_arg_key(x) for x in a)
    return type(a)


@dataclass
class Result:
    """Recorded time series (N samples). Shapes in brackets; SI units; world axes.

    time [N] s; floor_names [nf]; floor_pos/vel/acc [N, nf, 3] (m, m/s, m/s^2; rigid +
    elastic, acceleration without gravity); modal_q, modal_qd [N, n]; qpos [N, nq],
    qvel [N, nv] (full MuJoCo state); element_names [ne], element_forces [N, ne] (see
    ``Vehicle.output_names``); actuator_names, voltage, actuator_force (f_v U - k_st s, N),
    actuator_stroke (elongation s, m) [N, n_act]; sensor_names, sensors [N, n_s];
    extra: ForceElement outputs; wall_time s (without compile_time: loading or compiling
    the numba loop, timed apart); steps.
    """

    time: np.ndarray
    floor_names: tuple[str, ...]
    floor_pos: np.ndarray
    floor_vel: np.ndarray
    floor_acc: np.ndarray
    modal_q: np.ndarray
    modal_qd: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    element_names: tuple[str, ...]
    element_forces: np.ndarray
    actuator_names: tuple[str, ...]
    voltage: np.ndarray
    actuator_force: np.ndarray
    actuator_stroke: np.ndarray
    sensor_names: tuple[str, ...]
    sensors: np.ndarray
    extra: dict = field(default_factory=dict)
    wall_time: float = 0.0
    steps: int = 0
    compile_time: float = 0.0

    def floor_index(self, name: str) -> int:
        try:
            return self.floor_names.index(name)
        except ValueError:
            raise InputError(f"floor point: expected one of {self.floor_names}, got '{name}'") from None

    def element(self, name: str) -> np.ndarray:
        """Recorded signal of one element output (``"air_spring_1_left.fz"``), [N]."""
        try:
            return self.element_forces[:, self.element_names.index(name)]
        except ValueError:
            raise InputError(f"element output: expected one of {self.element_names[:8]}..., got '{name}'") from None

    @property
    def real_time_factor(self) -> float:
        span = float(self.time[-1] - self.time[0]) if self.time.size > 1 else 0.0
        return span / self.wall_time if self.wall_time > 0 else float("inf")


def record_arrays(vehicle, nrec: int) -> dict:
    """The record arrays of a run of ``vehicle`` with ``nrec`` samples (``r_t``, ``r_qpos``, ...;
    what :func:`railflex.mjcf.kernel.record_state` / ``record_outputs`` fill). ``r_t`` starts as
    NaN: it marks the samples a failed run did not reach."""
    m = vehicle.model
    nf, ne = len(vehicle.floor_points), len(vehicle.output_names)
    n_act, n_sen = len(vehicle.actuators), len(vehicle.sensors)
    return dict(
        r_t=np.full(nrec, np.nan), r_qpos=np.zeros((nrec, m.nq)), r_qvel=np.zeros((nrec, m.nv)),
        r_fpos=np.zeros((nrec, nf, 3)), r_fvel=np.zeros((nrec, nf, 3)), r_facc=np.zeros((nrec, nf, 3)),
        r_el=np.zeros((nrec, ne)), r_volt=np.zeros((nrec, n_act)), r_aforce=np.zeros((nrec, n_act)),
        r_stroke=np.zeros((nrec, n_act)), r_sens=np.zeros((nrec, n_sen)),
    )


def records_result(vehicle, rec: dict, extra: dict, *, wall_time: float, steps: int, compile_time: float) -> Result:
    """The :class:`Result` of the record arrays ``rec`` (:func:`record_arrays`) and the
    force-element outputs ``extra`` of a run of ``vehicle``."""
    v = vehicle
    qp = rec["r_qpos"]
    return Result(
        time=rec["r_t"], floor_names=tuple(fp.name for fp in v.floor_points),
        floor_pos=rec["r_fpos"], floor_vel=rec["r_fvel"], floor_acc=rec["r_facc"],
        modal_q=qp[:, v.mode_qadr], modal_qd=rec["r_qvel"][:, v.mode_dadr], qpos=qp, qvel=rec["r_qvel"],
        element_names=v.output_names, element_forces=rec["r_el"],
        actuator_names=tuple(a.name for a in v.actuators), voltage=rec["r_volt"],
        actuator_force=rec["r_aforce"], actuator_stroke=rec["r_stroke"],
        sensor_names=tuple(x.name for x in v.sensors), sensors=rec["r_sens"],
        extra={k: np.asarray(val) for k, val in extra.items()}, wall_time=wall_time, steps=steps,
        compile_time=compile_time,
    )


def _ceil_div(a: int, b: int) -> int:
    return -(-a // b)


class Simulation:
    """Time simulation of a :class:`~railflex.mjcf.build.Vehicle` (see the module docstring).

    Parameters
    ----------
    vehicle : built vehicle.
    force_elements : external :class:`~railflex.mjcf.forces.ForceElement` s (bound here).
    compiled_elements : run elements that provide a compiled kernel inside the compiled loop
        (default); False forces the Python loop (reference path).
    compiled_controller : run a controller that provides ``compiled()`` inside the compiled
        loop (default, when the loop is compiled); False calls its Python ``__call__`` once
        per controller period (reference path).
    settle : solve the static preloads with the force elements first
        (:meth:`~railflex.mjcf.build.Vehicle.settled_with`); default (None): in mode "free"
        with gravity when the vehicle has not been settled yet, so the free vehicle starts in
        equilibrium on the rails. The settled vehicle is ``self.vehicle`` (the one given is
        not changed).
    start : optional ``f(vehicle) -> vehicle`` applied after settling; its result is the
        vehicle every run starts from, e.g. rolling at speed from the settled pose:
        ``lambda v: v.with_initial_state(qvel=rolling_qvel(v.model, v.qpos0, ...))``.
    health : bounds of the run-health checks (:mod:`railflex.mjcf.health`, after every
        compiled chunk or every ~2000 steps): a run that leaves them raises
        :class:`~railflex.errors.DivergenceError`; None switches the checks off. MuJoCo's
        auto-reset on a bad acceleration is switched off on the model either way (it
        restarted the vehicle from the model's default pose at t = 0, silently).
    """

    def __init__(self, vehicle, *, force_elements: Sequence = (), compiled_elements: bool = True,
                 settle: bool | None = None, compiled_controller: bool = True,
                 start: Callable | None = None, health: HealthLimits | None = HealthLimits()) -> None:
        self.force_elements = in_apply_order(force_elements)
        self.compiled_elements = bool(compiled_elements)
        self.compiled_controller = bool(compiled_controller)
        for el in self.force_elements:
            el.bind(vehicle)
        if settle is None:
            settle = (self.force_elements and vehicle.options.mode == "free" and vehicle.options.gravity
                      and not vehicle.settled)
        if settle:
            vehicle = vehicle.settled_with(self.force_elements)
        if start is not None:
            vehicle = start(vehicle)
        self.vehicle = vehicle
        self.model = vehicle.model
        vehicle.check_timestep()
        self.health = health
        self.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
        self.data = mujoco.MjData(self.model)
        acts = vehicle.actuators
        lim = piezo.actuator_limits(acts) if acts else {"voltage_min": np.zeros(0), "voltage_max": np.zeros(0)}
        self._vmin, self._vmax = lim["voltage_min"], lim["voltage_max"]
        self._max_stroke = (piezo.actuator_limits(acts)["max_stroke"] if acts else np.zeros(0))
        self.reset()

    def reset(self) -> None:
        """Back to the initial (static-equilibrium) state at t = 0."""
        v = self.vehicle
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = v.qpos0
        self.data.qvel[:] = v.qvel0
        self.aux = v.aux0.copy()
        # actuator voltages (V): MuJoCo's ctrl for tendon motors, else the kernel's own array
        self._ctrl = np.zeros(len(v.actuators)) if v.piezo_kernel else self.data.ctrl
        self._ctrl_before = np.zeros(len(v.actuators))  # held during the last step (kernel.held_mean)
        self._qvel_before = self.data.qvel.copy()  # the last step's velocity (kernel.mid_velocity); none: qvel
        mujoco.mj_forward(self.model, self.data)
        for el in self.force_elements:  # element states that follow the pose (e.g. contact arc length)
            if hasattr(el, "reset"):
                el.reset(self.data)

    def velocity(self) -> np.ndarray:
        """(nv,) the velocity at the current time: MuJoCo's ``qvel`` is the half step's before
        (semi-implicit Euler), extrapolated to now with the last step's
        (:func:`railflex.mjcf.kernel.mid_velocity`; after a reset ``qvel``). What the dampers
        take and what a controller or host samples as the modal velocities."""
        out = np.empty(self.model.nv)
        kernel.mid_velocity(self.data.qvel, self._qvel_before, out)
        return out

    # ------------------------------------------------------------------------------------
    def run(
        self,
        duration: float,
        *,
        controller=None,
        track_input=None,
        point_forces: Callable | None = None,
        actuator_forces: Callable | None = None,
        hold_forces: bool = False,
        record_every: int = 1,
        reset: bool = True,
    ) -> Result:
        """Simulate ``duration`` s from the initial state (or the current one, ``reset=False``:
        then the controller is not reset either, so a run can be continued in pieces).

        Returns a :class:`Result` sampled every ``record_every`` steps.
        """
        v = self.vehicle
        m, d = self.model, self.data
        dt = float(m.opt.timestep)
        if not duration > 0:
            raise InputError(f"duration: expected > 0 s, got {duration}")
        if int(record_every) < 1:
            raise InputError(f"record_every: expected an integer >= 1, got {record_every}")
        if reset:
            self.reset()
        n_steps = int(round(duration / dt))
        n_act, n_sen, nm = len(v.actuators), len(v.sensors), v.n_modes
        if hold_forces and actuator_forces is None:
            raise InputError("hold_forces: expected together with actuator_forces (the forces to hold), got none")
        if (controller is not None or actuator_forces is not None) and n_act == 0:
            raise InputError("controller/actuator_forces: the vehicle has no actuators")
        if track_input is not None and v.n_prescribed == 0:
            raise InputError("track_input: only for mode 'kinematic' (the vehicle has no prescribed wheelsets)")
        if point_forces is not None and v.n_point_forces == 0:
            raise InputError("point_forces: the vehicle has no force points")
        n_per = n_steps
        if controller is not None:
            n_per = int(round(float(controller.dt) / dt))
            if n_per < 1 or abs(n_per * dt - float(controller.dt)) > 1e-9 * max(1.0, controller.dt):
                raise InputError(f"controller.dt: expected a multiple of the time step {dt} s, got {controller.dt}")
            if reset:
                controller.reset()
        elif actuator_forces is not None:
            n_per = 1
        step_addr = kernel.mj_step_address()
        kernels = self._element_kernels() if step_addr else None
        loop = kernel.run_loop if kernels is not None else None
        cctl = None  # compiled controller: called from the loop every n_per steps
        if controller is not None and loop is not None and self.compiled_controller:
            make = getattr(controller, "compiled", None)
            cctl = make() if make is not None else None
            if cctl is not None:
                for name, want, have in zip(("sensors", "modal coordinates", "actuators"), cctl.sizes,
                                            (n_sen, nm, n_act)):
                    if want >= 0 and want != have:
                        raise InputError(f"controller.compiled(): expected {want} {name}, the vehicle has {have}")
        if controller is None and actuator_forces is None or cctl is not None:
            chunk = min(n_steps, 20000)
        else:
            chunk = n_per

        nrec = (n_steps + record_every - 1) // record_every
        rec = record_arrays(v, nrec)
        extra: dict[str, list] = {}
        if kernels is not None:
            ext_fn = np.array([k.address for k in kernels], np.int64)
            ext_ctx = np.array([k.context.ctypes.data for k in kernels], np.int64)
            outs = [(name, arr) for k in kernels for name, arr in k.outputs]
            ext_oaddr = np.array([a.ctypes.data for _, a in outs], np.int64)
            ext_olen = np.array([a.size for _, a in outs], np.int64)
            r_ext = np.zeros((nrec, int(ext_olen.sum())))
            kin_addr = kernel.mj_function_address("mj_kinematics") if any(k.needs_kinematics for k in kernels) else 0
            mj_addr = np.array([a.ctypes.data for a in (d.qpos, d.qvel, d.xpos, d.xmat, d.qfrc_applied)], np.int64)
            mj_dims = np.array([m.nq, m.nv, m.nbody], np.int64)
        el_out = np.zeros(v.n_kernel_outputs)
        nl_Ls = m.tendon_lengthspring[v.nl_id, 0].copy() if v.nl_id.size else np.zeros(0)
        aux_rate = np.zeros(v.n_series)
        ctrl = self._ctrl
        piezo_on = bool(v.piezo_kernel)
        ctl_y, ctl_q, ctl_qd, ctl_u = np.zeros(n_sen), np.zeros(nm), np.zeros(nm), np.zeros(n_act)
        ctl_addr = np.zeros(6, np.int64)
        if cctl is not None:
            ctl_addr[:] = (cctl.address, cctl.context.ctypes.data, ctl_y.ctypes.data, ctl_q.ctypes.data,
                           ctl_qd.ctypes.data, ctl_u.ctypes.data)
        vmin = np.ascontiguousarray(self._vmin, dtype=float)
        vmax = np.ascontiguousarray(self._vmax, dtype=float)
        ri = 0
        t_start = float(d.time)
        # step k of the run is at time t_base + (k_base + k) dt: on the step grid k dt exactly (as
        # in the native engine), not the accumulated MuJoCo time, whose rounding (1e-13 s after a
        # few thousand steps) can put an input sample across a track-grid node (where the linear
        # interpolant's velocity jumps) or a controller call across a fault's start time, so that
        # results would depend on how a run is cut into chunks; off the grid (a run started at an
        # arbitrary time) t_start + k dt
        k_start = int(round(t_start / dt))
        if abs(t_start - k_start * dt) <= 1e-6 * dt:
            t_base, k_base = 0.0, k_start
        else:
            t_base, k_base = t_start, 0
        block = max(chunk, min(n_steps, 10000))  # inputs are evaluated in blocks of steps
        presc_blk = pf_blk = None
        b0 = b1 = 0
        fixed = None  # loop arguments that do not change between chunks
        entry = None
        mode_q = d.qpos
        monitor = None if self.health is None else HealthMonitor(m, d, v, rec, limits=self.health,
                                                                    max_stroke=self._max_stroke)
        checked_s = 0
        compile_time = 0.0
        mj_messages: list[str] = [] if monitor is None else monitor.messages
        wall0 = _time.perf_counter()
        s = 0
        try:
            with quiet_mujoco_warnings(mj_messages):
                while s < n_steps:
                    n = min(chunk, n_steps - s)
                    t0 = t_base + (k_base + s) * dt
                    if s + n > b1:  # next block of prescribed inputs
                        b0, b1 = s, min(n_steps, s + max(block, n))
                        tt = t_base + dt * np.arange(k_base + b0, k_base + b1)
                        presc_blk = np.zeros((b1 - b0, v.n_prescribed, 6))
                        if track_input is not None:
                            presc_blk[:] = np.asarray(track_input.wheelset_motion(tt, v.wheelset_x), float).reshape(
                                b1 - b0, v.n_prescribed, 6)
                        pf_blk = (np.asarray(point_forces(tt), float).reshape(b1 - b0, v.n_point_forces, 3)
                                  if point_forces is not None else np.zeros((b1 - b0, v.n_point_forces, 3)))
                    if cctl is not None:
                        if cctl.prepare is not None:  # controller calls at the multiples of n_per in s .. s + n - 1
                            cctl.prepare(_ceil_div(s + n, n_per) - _ceil_div(s, n_per))
                    elif controller is not None or actuator_forces is not None:
                        q = mode_q[v.mode_qadr]
                        if actuator_forces is not None:
                            f = np.asarray(actuator_forces(t0), float).reshape(n_act)
                            ctrl[:] = f / v.act_fv
                            if not hold_forces:
                                self._ctrl_before[:] = ctrl  # a point value of the signal at t0, not held
                        else:
                            y = v.sen_C @ q
                            u = np.asarray(controller(t0, y, q, self.velocity()[v.mode_dadr]), float).reshape(n_act)
                            ctrl[:] = np.minimum(np.maximum(u, self._vmin), self._vmax)
                    presc = presc_blk[s - b0:s - b0 + n]
                    pf = pf_blk[s - b0:s - b0 + n]
                    if loop is not None:
                        if fixed is None:
                            fixed = (v.tables, v.work, el_out, aux_rate, int(record_every))
                            tail = (ctrl, v.act_G, v.act_fv, v.act_k, v.sen_C, v.cb_qadr, v.cb_dadr, v.fp_r, v.fp_phi,
                                    rec["r_t"], rec["r_qpos"], rec["r_qvel"], rec["r_fpos"], rec["r_fvel"], rec["r_facc"],
                                    rec["r_el"], rec["r_volt"], rec["r_aforce"], rec["r_stroke"], rec["r_sens"],
                                    d.ten_length, d.ten_velocity, v.nl_id, v.nl_k, v.nl_d, nl_Ls,
                                    kin_addr, ext_fn, ext_ctx, mj_addr, mj_dims, ext_oaddr, ext_olen, r_ext,
                                    piezo_on, ctl_addr, n_per, k_base, t_base, ctl_y, ctl_q, ctl_qd, ctl_u, vmin,
                                    vmax, self._ctrl_before, self._qvel_before)
                            head = (step_addr, m._address, d._address)
                            state = (d.qpos, d.qvel, d.qacc, d.qfrc_applied, self.aux)
                        args = head + (n, dt) + state + (presc, pf) + fixed + (ri, s, t0) + tail
                        try:
                            if entry is None:
                                # the compiled entry point for these argument types, called directly
                                # (skips numba's dispatch, whose typing of the 60-odd arguments costs
                                # more than a short chunk); looked up once per kind of arguments
                                key = _arg_key(args)
                                entry = _LOOP_ENTRIES.get(key)
                                if entry is None:
                                    # a call of 0 steps compiles or loads the cached loop, timed
                                    # apart: wall_time (and the real-time factor) is the simulation's own
                                    warm0 = _time.perf_counter()
                                    loop(*(head + (0, dt) + args[len(head) + 2:]))
                                    compile_time += _time.perf_counter() - warm0
                                    import numba

                                    cres = loop.overloads.get(tuple(numba.typeof(a) for a in args))
                                    entry = cres.entry_point if cres is not None else loop
                                    if cres is not None:
                                        _LOOP_ENTRIES[key] = entry
                            ri = entry(*args)
                        except ArithmeticError as exc:  # a division by zero on a diverged state (numba raises)
                            if monitor is None:
                                raise
                            monitor.check(ri + int(np.isfinite(rec["r_t"][ri:]).sum()), t0 + n * dt, error=exc)
                        for k in kernels:
                            if k.after_chunk is not None:
                                k.after_chunk(t0 + n * dt)
                    else:
                        ri = self._python_steps(n, s, dt, t0, presc, pf, el_out, aux_rate, record_every, ri, rec, extra)
                    s += n
                    if monitor is not None and (s - checked_s >= 2000 or s >= n_steps):
                        monitor.check(ri, t_start + s * dt)  # DivergenceError on a failed run
                        checked_s = s
        except KeyboardInterrupt as exc:  # the simulated time of the interrupt, for the caller's message
            if getattr(exc, "sim_time_s", None) is None:
                exc.sim_time_s = t_start + s * dt
            raise
        wall = _time.perf_counter() - wall0 - compile_time
        if loop is not None:
            o = 0
            for (name, _), ln in zip(outs, ext_olen):
                extra[name] = r_ext[:ri, o:o + ln]
                o += ln
        return records_result(v, rec, extra, wall_time=wall, steps=n_steps, compile_time=compile_time)

    def _element_kernels(self):
        """Compiled kernels of all force elements, or None if one has none (Python loop)."""
        if not self.force_elements:
            return ()
        if not self.compiled_elements:
            return None
        kernels = []
        for el in self.force_elements:
            k = el.compiled(self.vehicle) if hasattr(el, "compiled") else None
            if k is None:
                return None
            kernels.append(k)
        return tuple(kernels)

    def _python_steps(self, n, s0, dt, t0, presc, pf, el_out, aux_rate, record_every, ri, rec, extra):
        v, m, d = self.vehicle, self.model, self.data
        nrec = rec["r_t"].shape[0]
        qfrc = np.zeros(m.nv)
        nl_Ls = m.tendon_lengthspring[v.nl_id, 0].copy() if v.nl_id.size else np.zeros(0)
        no_ext, no_rec = np.zeros(0, np.int64), np.zeros((nrec, 0))  # element outputs: ``extra``, from Python
        scratch = (np.empty((3, 3)), np.empty((8, 3)), np.empty(v.n_modes))  # kernel.record_outputs
        held = self._ctrl.copy()
        step_ctrl = np.empty_like(held)
        vmid = np.empty(m.nv)
        for k in range(n):
            t = t0 + k * dt
            kernel.mid_velocity(d.qvel, self._qvel_before, vmid)
            kernel.compute_forces(v.tables, d.qpos, d.qvel, vmid, self.aux, presc[k], pf[k], qfrc, aux_rate, el_out,
                                  v.work, dt)
            kernel.held_mean(self._ctrl_before, self._ctrl, step_ctrl)
            held[:] = self._ctrl
            if v.piezo_kernel:
                kernel.piezo_forces(d.qpos, v.mode_qadr, v.mode_dadr, step_ctrl, v.act_G, v.act_fv, v.act_k, qfrc)
            else:  # tendon motors: MuJoCo's ctrl takes the step's voltages, the held ones come back after it
                self._ctrl[:] = step_ctrl
            d.qfrc_applied[:] = qfrc
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            for el in self.force_elements:
                el.apply(v, d, t)
            record = (s0 + k) % record_every == 0 and ri < nrec
            if record:
                kernel.record_state(ri, t, d.qpos, d.qvel, rec["r_t"], rec["r_qpos"], rec["r_qvel"])
                for el in self.force_elements:
                    for name, val in el.outputs().items():
                        extra.setdefault(name, []).append(np.asarray(val, float).copy())
            self._qvel_before[:] = d.qvel
            mujoco.mj_step(m, d)
            self._ctrl[:] = held
            self._ctrl_before[:] = held
            self.aux[:] = aux_rate
            if record:  # the compiled loops' recording (kernel.record_outputs)
                kernel.record_outputs(ri, el_out, no_ext, no_ext, d.ten_length, d.ten_velocity, v.nl_id, v.nl_k,
                                      v.nl_d, nl_Ls, d.qacc, v.tables[5], v.tables[6], v.cb_qadr, v.cb_dadr, v.fp_r,
                                      v.fp_phi, self._ctrl, v.act_G, v.act_fv, v.act_k, v.sen_C, rec["r_qpos"],
                                      rec["r_qvel"], rec["r_el"], no_rec, rec["r_fpos"], rec["r_fvel"], rec["r_facc"],
                                      rec["r_volt"], rec["r_aforce"], rec["r_stroke"], rec["r_sens"], *scratch)
                ri += 1
        return ri
