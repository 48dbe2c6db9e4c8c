"""A railflex vehicle stepped in communication intervals: the model behind a vehicle FMU.

:class:`PlantSpec` says which vehicle (``beam-vehicle``, ``carbody-alone``, ``metro-vehicle``),
which case (plant variant) and which inputs (actuator voltages, or actuator forces for the
fault cases); :func:`plant_variables` lists the FMU's variables (names, causality, units,
descriptions); :class:`VehiclePlant` builds the vehicle through the scenarios' own pipeline
functions and advances it by :meth:`VehiclePlant.do_step`. Nothing here depends on an FMI
library: the FMU slave (:mod:`railflex.fmi.slave_vehicle`) only forwards to this class.

Timing of the outputs at a communication point t (each variable's description says which):

- state outputs at t exactly: strain sensor signals ``sensor.<s>``, modal coordinates
  ``modal.q<k>``/``modal.qd<k>``, actuator strokes ``actuator.<a>.stroke`` (all relative to
  the static equilibrium: gauges zeroed with the car at rest) and actuator forces
  ``actuator.<a>.force`` = f_v U - k_st s (voltage U held over the last interval, stroke s at t);
- step outputs: floor accelerations ``floor.<p>.acc_x|y|z`` and air-spring forces
  ``air_spring_<i>_<side>.fx|fy|fz`` are railflex's recorded sample of the last MuJoCo time
  step of the interval, [t - dt, t) (dt the vehicle's time step): the same numbers a
  railflex run records at time t - dt.

Inputs are held over each communication interval (zero-order hold, as railflex's runtime
controllers are): voltages are clipped to each stack's limits, forces are applied exactly
(voltage = force / gain, no limit), as in :class:`railflex.mjcf.simulate.Simulation`.

Public names: :class:`PlantSpec`, :class:`Variable`, :class:`VehiclePlant`, :func:`plant_variables`,
:data:`MODELS`, :data:`CASES`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from railflex.errors import InputError
from railflex.mjcf.build import BuildOptions
from railflex.mjcf.simulate import Simulation
from railflex.mjcf.track_excitation import track_input
from railflex.scenarios import beam_vehicle, carbody_alone, metro_common
from railflex.scenarios.beam_vehicle import BeamVehicleConfig
from railflex.scenarios.carbody_alone import CarbodyAloneConfig
from railflex.scenarios.metro_straight import MetroStraightConfig

__all__ = ["PlantSpec", "Variable", "VehiclePlant", "plant_variables", "MODELS", "CASES"]

Model = Literal["beam-vehicle", "carbody-alone", "metro-vehicle"]
MODELS: tuple[str, ...] = ("beam-vehicle", "carbody-alone", "metro-vehicle")
# plant variants by option: the car-body cases of each scenario (carbody-alone: force pattern)
CASES: dict[str, tuple[str, ...]] = {
    "beam-vehicle": ("nominal", "weakened"),
    "carbody-alone": ("bending", "torsion"),
    "metro-vehicle": ("nominal", "stiff1", "stiff2", "lowered", "load50", "load100"),
}
_AXES = ("x", "y", "z")


@dataclass(frozen=True)
class Variable:
    """One FMU variable. causality: input | output | parameter; kind: Real | Integer | String;
    timing (outputs): "state" (value at the communication point) or "step" (last time step)."""

    name: str
    causality: Literal["input", "output", "parameter"]
    unit: str = ""
    description: str = ""
    kind: Literal["Real", "Integer", "String"] = "Real"
    start: float | int | str | None = None


@dataclass(frozen=True)
class PlantSpec:
    """What a vehicle FMU simulates, with the defaults of its parameters.

    model : beam-vehicle | carbody-alone | metro-vehicle. case : a plant variant of
    :data:`CASES`. inputs : "voltage" (actuator commands, V) or "force" (N, fault cases).
    speed : m/s. track_spectrum / track_level : the irregularity spectrum
    ``f"{track_spectrum}-{track_level}"`` (:mod:`railflex.track.irregularities`: erri-b176 with
    low|high, fra with 1..6); carbody-alone: white-noise forces instead (``force_rms_n``).
    seed : realisation of the irregularities (white noise). communication_step : s, a
    multiple of the vehicle's time step. duration : s, length of the synthesised track or
    forcing (the experiment's stop time replaces it when the master sets one).
    """

    model: str = "metro-vehicle"
    case: str = "nominal"
    inputs: Literal["voltage", "force"] = "voltage"
    speed: float | None = None
    track_spectrum: str = "erri-b176"
    track_level: str | None = None
    seed: int = 1
    communication_step: float = 1e-3
    duration: float | None = None
    force_rms_n: float | None = None

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise InputError(f"FMU model: expected one of {list(MODELS)}, got '{self.model}'")
        if self.case not in CASES[self.model]:
            raise InputError(f"FMU case of {self.model}: expected one of {list(CASES[self.model])}, got '{self.case}'")
        if self.inputs not in ("voltage", "force"):
            raise InputError(f"FMU inputs: expected 'voltage' or 'force', got '{self.inputs}'")
        if not self.communication_step > 0:
            raise InputError(f"communication_step: expected > 0 s, got {self.communication_step}")

    def scenario_config(self):
        """The scenario configuration this FMU runs (defaults, with the spec's parameters)."""
        if self.model == "beam-vehicle":
            cfg = BeamVehicleConfig()
            track = replace(cfg.track, **_given(speed=self.speed, level=self.track_level))
            return replace(cfg, seed=int(self.seed), track=track, **_given(duration=self.duration))
        if self.model == "carbody-alone":
            return replace(CarbodyAloneConfig(), seed=int(self.seed),
                           **_given(speed=self.speed, duration=self.duration, force_rms_n=self.force_rms_n))
        cfg = MetroStraightConfig()
        track = replace(cfg.track, **_given(speed=self.speed, level=self.track_level))
        return replace(cfg, seed=int(self.seed), track=track, **_given(duration=self.duration))

    def resolved(self) -> PlantSpec:
        """The spec with every default filled in from the scenario configuration."""
        cfg = self.scenario_config()
        if self.model == "carbody-alone":
            return replace(self, speed=float(cfg.speed), duration=float(cfg.duration),
                           force_rms_n=float(cfg.force_rms_n), track_level=self.track_level or "")
        return replace(self, speed=float(cfg.track.speed), track_level=str(cfg.track.level),
                       duration=float(cfg.duration), force_rms_n=self.force_rms_n or 0.0)


def _given(**values) -> dict:
    return {k: v for k, v in values.items() if v is not None}


@dataclass(frozen=True, eq=False)
class _Built:
    vehicle: object
    simulation: Simulation
    excitation: dict
    timestep: float


def _build(spec: PlantSpec) -> _Built:
    """The vehicle, its Simulation and its excitation, through the scenario pipeline."""
    cfg = spec.scenario_config()
    if spec.model == "beam-vehicle":
        design = beam_vehicle.build_design(cfg, spec.case)
        vehicle, _ = beam_vehicle.case_vehicle(cfg, design, "uncontrolled")
        sim = Simulation(vehicle)
        excitation = {"track_input": _track(spec, cfg, ("vertical",))}
        return _Built(vehicle, sim, excitation, float(cfg.timestep))
    design = metro_common.build_design(cfg.control)
    if spec.model == "carbody-alone":
        options = BuildOptions(timestep=cfg.timestep, mode="carbody_alone")
        vehicle, externals, _ = metro_common.case_vehicle(design, "nominal", options=options)
        excitation = carbody_alone.excitation(cfg, design, spec.case)
    else:
        options = BuildOptions(timestep=cfg.timestep)
        vehicle, externals, _ = metro_common.case_vehicle(design, spec.case, options=options)
        excitation = {"track_input": _track(spec, cfg, cfg.track.channels)}
    return _Built(vehicle, Simulation(vehicle, force_elements=externals), excitation, float(cfg.timestep))


def _track(spec: PlantSpec, cfg, channels):
    """The scenario's kinematic track input, with the spec's spectrum name (same call as the
    scenarios' ``excitation``: their track is ``erri-b176-{level}``)."""
    t = cfg.track
    return track_input(spectrum=f"{spec.track_spectrum}-{t.level}", speed=t.speed, duration=cfg.duration,
                       seed=cfg.seed, channels=tuple(channels), wavelength_min_m=t.wavelength_min_m,
                       wavelength_max_m=t.wavelength_max_m)[0]


def plant_variables(spec: PlantSpec, vehicle=None) -> tuple[Variable, ...]:
    """The FMU's variables in value-reference order: parameters, inputs, outputs.
    ``vehicle``: the built vehicle (built from ``spec`` when None)."""
    spec = spec.resolved()
    if vehicle is None:
        vehicle = _build(spec).vehicle
    v = vehicle
    out: list[Variable] = [
        Variable("speed", "parameter", "m/s", "vehicle speed (carbody-alone: sets the bogie-2 delay 2a/v)",
                 start=float(spec.speed or 0.0)),
        Variable("track_spectrum", "parameter", "", "irregularity spectrum family (erri-b176 | fra); "
                 "unused by carbody-alone", kind="String", start=spec.track_spectrum),
        Variable("track_level", "parameter", "", "spectrum level: erri-b176 low|high, fra 1..6; unused by "
                 "carbody-alone", kind="String", start=str(spec.track_level or "")),
        Variable("seed", "parameter", "", "random realisation of the irregularities (carbody-alone: white noise)",
                 kind="Integer", start=int(spec.seed)),
        Variable("communication_step", "parameter", "s", "communication step size, a multiple of the vehicle "
                 "time step; every doStep must use it", start=float(spec.communication_step)),
        Variable("duration", "parameter", "s", "length in time of the synthesised track or forcing; the "
                 "experiment's stop time replaces it when the master sets one", start=float(spec.duration or 0.0)),
    ]
    if spec.model == "carbody-alone":
        out.append(Variable("force_rms_n", "parameter", "N", "RMS of the white-noise force per air spring",
                            start=float(spec.force_rms_n or 0.0)))
    for a in v.actuators:
        if spec.inputs == "voltage":
            out.append(Variable(f"voltage.{a.name}", "input", "V", f"voltage command of stack actuator {a.name}, "
                                "held over the communication step, clipped to the stack's limits", start=0.0))
        else:
            out.append(Variable(f"force.{a.name}", "input", "N", f"force of stack actuator {a.name} (fault case), "
                                "held over the communication step, applied without voltage limit", start=0.0))
    for s in v.sensors:
        unit = "" if s.unit in ("1", "-") else s.unit
        out.append(Variable(f"sensor.{s.name}", "output", unit, f"strain sensor {s.name} signal at t, zeroed at "
                            "the static equilibrium (state)"))
    for fp in v.floor_points:
        for ax in _AXES:
            out.append(Variable(f"floor.{fp.name}.acc_{ax}", "output", "m/s2",
                                f"floor point {fp.name} acceleration, world {ax} (rigid + elastic, without "
                                "gravity), last time step of the interval [t - dt, t) (step)"))
    body = getattr(v, "body", None)
    for k in range(v.n_modes):
        label = f"{body.labels[k]}, {body.frequencies_hz[k]:.3f} Hz" if body is not None else f"mode {k}"
        out.append(Variable(f"modal.q{k}", "output", "", f"modal coordinate {k} ({label}) at t, relative to the "
                            "static equilibrium (state)"))
    for k in range(v.n_modes):
        out.append(Variable(f"modal.qd{k}", "output", "1/s", f"modal velocity {k} at t (state)"))
    for a in v.actuators:
        out.append(Variable(f"actuator.{a.name}.force", "output", "N", f"stack {a.name} force f_v U - k_st s at t "
                            "(U held over the last interval) (state)"))
        out.append(Variable(f"actuator.{a.name}.stroke", "output", "m", f"stack {a.name} elongation at t, relative "
                            "to the static equilibrium (state)"))
    for name in _spring_outputs(v):
        out.append(Variable(name, "output", "N", f"air-spring force {name} (world axes), last time step of the "
                            "interval [t - dt, t) (step)"))
    return tuple(out)


def _spring_outputs(vehicle) -> list[str]:
    return [n for n in vehicle.output_names if n.startswith("air_spring")]


@dataclass
class _Hold:
    """A controller that holds the FMU's input voltages over one communication step."""

    dt: float
    voltage: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def reset(self) -> None:
        pass

    def __call__(self, t, y, q, qd) -> np.ndarray:
        return self.voltage


class VehiclePlant:
    """A railflex vehicle advanced by communication steps (see the module docstring).

    ``spec`` : the resolved :class:`PlantSpec` (parameters as set by the master);
    ``stop_time`` : the experiment's stop time, or None (``spec.duration`` then).
    After construction the state is the static equilibrium at t = 0; :meth:`outputs`
    gives the output values (dict by name) at the current communication point.
    """

    def __init__(self, spec: PlantSpec, *, stop_time: float | None = None) -> None:
        if stop_time is not None and stop_time > 0:
            spec = replace(spec, duration=float(stop_time))
        self.spec = spec.resolved()
        built = _build(self.spec)
        self.vehicle, self.simulation, self.excitation = built.vehicle, built.simulation, built.excitation
        self.timestep = built.timestep
        n_per = self.spec.communication_step / self.timestep
        if abs(n_per - round(n_per)) > 1e-9 * max(1.0, n_per) or round(n_per) < 1:
            raise InputError(f"communication_step: expected a multiple of the vehicle's time step {self.timestep} s, "
                             f"got {self.spec.communication_step}")
        v = self.vehicle
        self.n_act = len(v.actuators)
        self.inputs = np.zeros(self.n_act)
        self._hold = _Hold(self.spec.communication_step, np.zeros(self.n_act))
        self._q0 = v.qpos0[v.mode_qadr].copy()
        self._y0 = v.sen_C @ self._q0
        self._s0 = v.act_G @ self._q0
        self._springs = [v.output_names.index(n) for n in _spring_outputs(v)]
        self._applied = np.zeros(self.n_act)  # voltages held over the last interval
        self._last_acc = np.zeros((len(v.floor_points), 3))
        self._last_springs = np.zeros(len(self._springs))
        self.time = 0.0
        self._started = False
        self.simulation.reset()

    def input_names(self) -> list[str]:
        kind = "voltage" if self.spec.inputs == "voltage" else "force"
        return [f"{kind}.{a.name}" for a in self.vehicle.actuators]

    def do_step(self, current_time: float, step_size: float) -> None:
        """Advance from ``current_time`` by ``step_size`` (= communication_step) with the inputs
        held (:attr:`inputs`: voltages V or forces N per actuator)."""
        h = self.spec.communication_step
        if abs(step_size - h) > 1e-9 * h:
            raise InputError(f"doStep: expected the communication step {h} s, got {step_size}")
        if abs(current_time - self.time) > 1e-9 * max(1.0, h):
            raise InputError(f"doStep: expected current time {self.time} s, got {current_time}")
        kw = dict(self.excitation)
        v = self.vehicle
        if self.n_act and self.spec.inputs == "voltage":
            self._hold.voltage = np.asarray(self.inputs, dtype=float).copy()
            kw["controller"] = self._hold
        elif self.n_act:
            forces = np.asarray(self.inputs, dtype=float).copy()
            kw["actuator_forces"] = lambda t: forces
            kw["hold_forces"] = True  # held over the communication step, like the voltages
        res = self.simulation.run(h, record_every=1, reset=not self._started, **kw)
        self._started = True
        self._applied = res.voltage[-1].copy() if self.n_act else self._applied
        self._last_acc = res.floor_acc[-1].copy()
        self._last_springs = res.element_forces[-1, self._springs].copy()
        self.time = float(self.simulation.data.time)
        del v

    def outputs(self) -> dict[str, float]:
        """Output values at the current communication point, by variable name."""
        v, d = self.vehicle, self.simulation.data
        q = d.qpos[v.mode_qadr]
        qd = self.simulation.velocity()[v.mode_dadr]  # at the communication point (not half a step before)
        out: dict[str, float] = {}
        y = v.sen_C @ q - self._y0
        for s, val in zip(v.sensors, y):
            out[f"sensor.{s.name}"] = float(val)
        for i, fp in enumerate(v.floor_points):
            for j, ax in enumerate(_AXES):
                out[f"floor.{fp.name}.acc_{ax}"] = float(self._last_acc[i, j])
        for k in range(v.n_modes):
            out[f"modal.q{k}"] = float(q[k] - self._q0[k])
        for k in range(v.n_modes):
            out[f"modal.qd{k}"] = float(qd[k])
        stroke = v.act_G @ q
        force = v.act_fv * self._applied - v.act_k * stroke
        for j, a in enumerate(v.actuators):
            out[f"actuator.{a.name}.force"] = float(force[j])
            out[f"actuator.{a.name}.stroke"] = float(stroke[j] - self._s0[j])
        for name, val in zip(_spring_outputs(v), self._last_springs):
            out[name] = float(val)
        return out
