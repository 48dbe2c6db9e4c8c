"""``beam-vehicle`` (seed 9.2, 10.2): beam car body on two bogies, straight track, 35 m/s.

Cases: ``nominal`` (uniform hollow beam, b 2500, h 400, t 35 mm, 19.70 m) and ``weakened``
(door cut-outs). Variants: ``uncontrolled`` (flexible), ``observer`` (pole placement of the
first five vertical bending modes to 30 % damping, Luenberger observer, 6 stack actuators,
12 strain sensors: 6 collocated, 6 elsewhere; ZRmB), ``full_state`` (the same gain on the
true modal states, ZRoB; optional), ``rigid`` (rigid car body of the same mass and inertia).
Track: synthetic ERRI B176 irregularities (vertical; level "low" by default: the seed's
measured Hannover-Wuerzburg sample is not available), v = 35 m/s, 50 s (30 s weakened).
Metrics at three points on the beam: ``centre`` (x = 0), ``point2`` and ``point3`` (the
seed's Bild 10.7 is lost; defaults: over bogie 1 and over bogie 2, on the top face as the
library body's "floor_points"; configurable).

Car body: ``load_body("beam-carbody")`` / ``"beam-carbody-weakened"`` when the library has
them; otherwise the closed-form free-free Euler-Bernoulli beam of railflex.mjcf.beam_body
(vertical bending only, first frequency 8.29 Hz / 6.04 Hz from Tab 9.2 / 9.3; the result's
notes say which was used). Actuators and sensors are stacks under the beam (on rigid arms
``h/2`` below the axis nodes, :func:`~railflex.flexbody.arm_nodes.with_arm_nodes`),
placed where the design modes strain most.

Integration: MuJoCo step ``timestep`` (default 1 ms) with the controller at 1 kHz; the
floor accelerations are recorded at 1 kHz as means over two sampling intervals
(:func:`railflex.mjcf.chunked.interval_mean_acceleration`) and FIR-decimated to
the 500 Hz output. Measured (10 s, nominal; weighted RMS at the centre, uncontrolled /
ZRmB / ZRoB): 0.0619 / 0.0529 / 0.0500 m/s^2 at 0.25 ms, 0.0618 / 0.0528 / 0.0500 at 0.5 ms,
0.0617 / 0.0528 / 0.0499 at 1 ms. An earlier note here called 1 ms unstable with 30 % damping on
VB5 (~110 Hz): that was the recorded point samples of the acceleration, not the loop; point
samples of a controlled run fold the actuators' zero-order-hold harmonics into the comfort
band (0.25 ms step, samples at the 1 kHz controller rate: centre 0.40 m/s^2; at 2 kHz:
0.046, 12 % below the converged 0.053).

Pipeline: :func:`build_design` (per case: body, stacks, controller) -> :func:`case_vehicle` ->
:func:`run_case` (with :func:`excitation`; = :func:`prepare_case`, the run on the "reference" or
"native" engine, :func:`finish_case`) -> metrics; the benchmarks call the same functions.

Public names: :class:`BeamVehicleConfig`, :class:`TrackConfig`, :class:`ControlConfig`,
:class:`BeamDesign`, :func:`run` and the pipeline functions above.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from railflex.actuators.piezo import StackActuator, StackSensor
from railflex.actuators.placement import choose_stack_segments
from railflex.constants import CONTROLLER_RATE_HZ, TRACK_WAVELENGTH_MAX_M, TRACK_WAVELENGTH_MIN_M
from railflex.control.design import Observer, StateFeedback, luenberger_observer, modal_velocity_feedback
from railflex.control.runtime import runtime_controller
from railflex.control.statespace import compress_sensors, modal_state_space
from railflex.control.zeroed import ZeroedController
from railflex.errors import ConfigError, InputError, ModelError
from railflex.flexbody.arm_nodes import with_arm_nodes
from railflex.flexbody.body import FlexibleBody
from railflex.flexbody.library import load_body
from railflex.mjcf.beam_body import free_free_beam_body
from railflex.mjcf.build import BuildOptions, FloorPoint, build_vehicle
from railflex.mjcf.parameters import beam_params
from railflex.mjcf.vehicle import VehicleParams
from railflex.mjcf.simulate import Simulation
from railflex.mjcf.track_excitation import track_input
from railflex.scenarios.checks import (check_band, check_distinct, check_filters, check_output_rate,
                                       check_rate_multiple, check_settle)
from railflex.scenarios.config import param
from railflex.scenarios.pipeline import PreparedCase, check_engine, run_prepared
from railflex.scenarios.result import Result, Run, metrics_object
from railflex.scenarios.signals import spectra_of
from railflex.scenarios.vehicle_series import actuator_series, case_metrics, vehicle_scene, vehicle_series

__all__ = ["BeamVehicleConfig", "TrackConfig", "ControlConfig", "BeamDesign", "run", "build_design", "case_duration",
           "excitation", "case_vehicle", "make_controller", "run_case", "prepare_case", "finish_case"]

Variant = Literal["uncontrolled", "observer", "full_state", "rigid"]
Case = Literal["nominal", "weakened"]
POINTS = ("centre", "point2", "point3")


@dataclass(frozen=True)
class TrackConfig:
    """Straight track with synthetic irregularities (ERRI B176)."""

    level: Literal["low", "high"] = param("low", doc="ERRI B176 'low' or 'high'")
    speed: float = param(35.0, gt=0.0, le=100.0, unit="m/s")
    wavelength_min_m: float = param(TRACK_WAVELENGTH_MIN_M, gt=0.0, unit="m", doc="shortest wavelength synthesised")
    wavelength_max_m: float = param(TRACK_WAVELENGTH_MAX_M, gt=0.0, unit="m")

    def validate(self) -> None:
        check_band("track.", "wavelength_min_m", self.wavelength_min_m, "wavelength_max_m", self.wavelength_max_m, "m")


@dataclass(frozen=True)
class ControlConfig:
    """Controller design (seed 9.2.4)."""

    n_design_modes: int = param(5, ge=1, le=10, doc="first vertical bending modes to damp")
    target_damping: float = param(0.3, gt=0.0, lt=1.0, doc="2 % -> 30 % (pole placement)")
    observer_speed: float = param(3.0, ge=1.0, le=20.0, doc="Luenberger poles x faster than the closed loop")
    rate_hz: float = param(CONTROLLER_RATE_HZ, ge=100.0, le=10000.0, unit="Hz")
    n_actuators: int = param(6, ge=1, le=12, doc="stack actuators")
    n_extra_sensors: int = param(6, ge=0, le=12, doc="sensors besides the collocated ones")
    lowpass_hz: float | None = param(None, gt=0.0, unit="Hz", doc="sensor low-pass (off: the 190 Hz of 9.3.4 is the metro's)")
    highpass_hz: float | None = param(None, gt=0.0, unit="Hz", doc="state high-pass (off: sensors are zeroed at rest)")
    sensor_source: Literal["measured", "reduced_c"] = param("reduced_c",
                                                            doc="seed 9.2.4: observer fed with the reduced C (measured: FRM spill-over destabilises)")

    def validate(self) -> None:
        check_filters("control.", rate_hz=self.rate_hz, lowpass_hz=self.lowpass_hz, highpass_hz=self.highpass_hz)


@dataclass(frozen=True)
class BeamVehicleConfig:
    """Configuration of ``beam-vehicle`` (shipped: configs/beam-vehicle.toml)."""

    duration: float = param(50.0, gt=0.0, le=600.0, unit="s", doc="run length of the nominal case")
    weakened_duration: float = param(30.0, gt=0.0, le=600.0, unit="s", doc="run length of the weakened case")
    settle: float = param(2.0, ge=0.0, unit="s", doc="start-up excluded from the metrics")
    seed: int = param(1, ge=0, doc="random phases of the track irregularities")
    cases: tuple[Case, ...] = ("nominal", "weakened")
    variants: tuple[Variant, ...] = param(("uncontrolled", "observer", "rigid"),
                                          doc="also available: 'full_state' (ZRoB)")
    points_x_m: tuple[float, ...] = param((0.0, -6.567, 6.567), unit="m", doc="x of centre, point2, point3 (top face)")
    timestep: float = param(1e-3, gt=0.0, le=1e-3, unit="s", doc="MuJoCo time step")
    output_rate_hz: float = param(500.0, ge=200.0, le=4000.0, unit="Hz", doc="recorded sample rate")
    exaggeration: float = param(100.0, gt=0.0, doc="deformation scale in the 3D view")
    track: TrackConfig = param(TrackConfig())
    control: ControlConfig = param(ControlConfig())

    def validate(self) -> None:
        if len(self.points_x_m) != 3:
            raise ConfigError(f"points_x_m: expected 3 positions (centre, point2, point3), got {len(self.points_x_m)}")
        for name in ("cases", "variants"):
            check_distinct(name, getattr(self, name))
        check_output_rate("output_rate_hz", self.output_rate_hz, self.timestep)
        check_rate_multiple("control.rate_hz", self.control.rate_hz, self.timestep)
        for name, d in (("duration", self.duration), ("weakened_duration", self.weakened_duration)):
            check_settle(name, d, self.settle)


def _case_body(case: str, params):
    """(FlexibleBody, source text) of the case, library body first."""
    name = "beam-carbody" if case == "nominal" else "beam-carbody-weakened"
    try:
        return load_body(name), f"library body '{name}'"
    except (ImportError, AttributeError, InputError, ValueError) as exc:
        f1 = 8.29 if case == "nominal" else 6.04  # seed Tab 9.2 / 9.3
        body = free_free_beam_body(mass=params.carbody.mass, n_modes=6, first_frequency_hz=f1,
                                   name=f"{name}-closed-form")
        return body, (f"closed-form Euler-Bernoulli beam (6 vertical bending modes, f1 = {f1} Hz; "
                      f"'{name}' not available: {type(exc).__name__})")


def _vertical_bending_modes(body, count: int) -> list[int]:
    """The first ``count`` eigenmodes labelled vertical bending (or, unlabelled, mostly along z)."""
    picked = []
    for k in np.argsort(body.frequencies_hz):
        if body.kinds[k] != "eigen":
            continue
        shape = body.Phi[:, :, k]
        if body.labels[k] == "vertical bending" or (
                body.labels[k] == "unclassified" and np.sum(shape[:, 2] ** 2) > 0.8 * np.sum(shape**2)):
            picked.append(int(k))
        if len(picked) == count:
            return picked
    raise ConfigError(f"control.n_design_modes: the body has only {len(picked)} vertical bending modes, got {count}")


@dataclass(frozen=True, eq=False)
class BeamDesign:
    """One case's car body, stack layout and controller design (:func:`build_design`).

    params : the beam vehicle's parameters. body : the car body (with rigid-arm nodes where
    the stacks sit off the axis). source : text naming the body. actuators, sensors : stacks
    and strain sensors. modes : design-mode indices. layout : how the stacks were placed.
    feedback, observer : state feedback and Luenberger observer on the sensor combinations
    ``sensor_combination`` (T). points : the three floor points. actuator_x_m : x of each stack.
    """

    params: VehicleParams
    body: FlexibleBody
    source: str
    actuators: tuple[StackActuator, ...]
    sensors: tuple[StackSensor, ...]
    modes: tuple[int, ...]
    layout: str
    feedback: StateFeedback
    observer: Observer
    sensor_combination: np.ndarray
    points: tuple[FloorPoint, ...]
    actuator_x_m: tuple[float, ...]


def build_design(cfg: BeamVehicleConfig, case: str) -> BeamDesign:
    """Everything a case needs: params, body with arm nodes, actuators, sensors, design."""
    params = beam_params()
    body0, source = _case_body(case, params)
    c = cfg.control
    half_height = 0.2 if case == "nominal" else 0.125  # h = 400 / 250 mm (seed 9.2)
    if "actuators" in body0.node_sets and "sensors" in body0.node_sets:
        # the library body carries the seed's layout (and FRMs at the actuator pairs)
        body = body0
        act_ids, sen_ids = body.node_set("actuators"), body.node_set("sensors")
        act_pairs = list(zip(act_ids[0::2], act_ids[1::2]))[: c.n_actuators]
        sen_pairs = list(zip(sen_ids[0::2], sen_ids[1::2]))
        sen_pairs = sen_pairs[: len(act_pairs)] + sen_pairs[len(act_pairs):][: c.n_extra_sensors]
        modes = _vertical_bending_modes(body, c.n_design_modes)
        layout = "node sets 'actuators'/'sensors' of the body"
    else:
        body = with_arm_nodes(body0, (0.0, 0.0, -half_height))
        arm = body.node_set("arm_nodes")
        xs = body.coords[body.node_index(arm), 0]
        arm = [arm[i] for i in np.argsort(xs)]
        modes = _vertical_bending_modes(body, c.n_design_modes)
        act_pairs = choose_stack_segments(body, arm, modes, c.n_actuators)
        extra = choose_stack_segments(body, arm, modes, c.n_extra_sensors, exclude=act_pairs) if c.n_extra_sensors else []
        sen_pairs = list(act_pairs) + list(extra)
        layout = "chosen where the design modes strain most (rigid arms under the axis)"
    actuators = tuple(StackActuator(f"a{i + 1}", m, n) for i, (m, n) in enumerate(act_pairs))
    sensors = tuple(StackSensor(f"s{i + 1}", m, n) for i, (m, n) in enumerate(sen_pairs))
    plant = modal_state_space(body, list(actuators), list(sensors))
    plant_c, T = compress_sensors(plant, modes)
    feedback = modal_velocity_feedback(plant_c, modes, damping=c.target_damping)
    observer = luenberger_observer(plant_c, modes, feedback=feedback, speed=c.observer_speed)
    points = tuple(FloorPoint(name, (float(x), 0.0, half_height)) for name, x in zip(POINTS, cfg.points_x_m))
    return BeamDesign(params=params, body=body, source=source, actuators=actuators, sensors=sensors,
                      modes=tuple(int(k) for k in modes), layout=layout, feedback=feedback, observer=observer,
                      sensor_combination=T, points=points,
                      actuator_x_m=tuple(float(body.coords[body.node_index([m])[0], 0]) for m, _ in act_pairs))


def case_duration(cfg: BeamVehicleConfig, case: str) -> float:
    """s, the run length of ``case`` (the weakened case runs ``weakened_duration``)."""
    return min(cfg.duration, cfg.weakened_duration) if case == "weakened" else cfg.duration


def excitation(cfg: BeamVehicleConfig, case: str) -> dict:
    """``{"track_input": KinematicTrack}``: vertical ERRI B176 irregularities of ``cfg.track``."""
    t = cfg.track
    trk, _ = track_input(spectrum=f"erri-b176-{t.level}", speed=t.speed, duration=case_duration(cfg, case),
                         seed=cfg.seed, channels=("vertical",), wavelength_min_m=t.wavelength_min_m,
                         wavelength_max_m=t.wavelength_max_m)
    return {"track_input": trk}


def case_vehicle(cfg: BeamVehicleConfig, design: BeamDesign, variant: str):
    """(vehicle, note): the vehicle of ``variant`` ("rigid": rigid car body, no stacks), and a
    note when it had to be built without gravity (else None)."""
    rigid = variant == "rigid"
    build_kw = dict(actuators=design.actuators if not rigid else (),
                    sensors=design.sensors if not rigid else (), floor_points=design.points)
    try:
        return build_vehicle(design.params, design.body, options=BuildOptions(timestep=cfg.timestep, rigid=rigid),
                             **build_kw), None
    except ModelError as exc:
        if "preload" not in str(exc):
            raise
        # linear suspension: without gravity only the static sag is missing, the response
        # to the track input is the same; the notes say so
        vehicle = build_vehicle(design.params, design.body,
                                options=BuildOptions(timestep=cfg.timestep, rigid=rigid, gravity=False), **build_kw)
        return vehicle, f"built without gravity ({exc})"


def make_controller(cfg, design: BeamDesign, variant, vehicle):
    """The runtime controller of ``variant`` ("observer": ZRmB, "full_state": ZRoB) for
    ``vehicle`` built from ``design`` (:func:`build_design`), or None."""
    if variant not in ("observer", "full_state"):
        return None

    c = cfg.control
    q0 = vehicle.qpos0[vehicle.mode_qadr]
    inner = runtime_controller(
        design.body, design.feedback, design.observer if variant == "observer" else None,
        mode="ZRmB" if variant == "observer" else "ZRoB", dt=1.0 / c.rate_hz,
        lowpass_hz=c.lowpass_hz, highpass_hz=c.highpass_hz, sensor_source=c.sensor_source,
    )
    return ZeroedController(inner, T=design.sensor_combination, y0=vehicle.sen_C @ q0, q0=q0)


def prepare_case(cfg: BeamVehicleConfig, design: BeamDesign, case: str, variant: str, *,
                 excitation: dict) -> PreparedCase:
    """One (case, variant) run, ready to run (:class:`~railflex.scenarios.pipeline.PreparedCase`:
    the vehicle's Simulation, the track input ``excitation``, the controller, the case's
    duration and recording; ``note`` says when the vehicle was built without gravity)."""
    fs = cfg.output_rate_hz
    steps_per_sample = int(round(1.0 / (fs * cfg.timestep)))
    record_every = max(1, steps_per_sample // 2)  # record at >= 2 x the output rate, then FIR-decimate
    vehicle, note = case_vehicle(cfg, design, variant)
    inputs = {"track_input": excitation["track_input"], "controller": make_controller(cfg, design, variant, vehicle)}
    return PreparedCase(case=case, variant=variant, simulation=Simulation(vehicle), inputs=inputs,
                        duration=case_duration(cfg, case), record_every=record_every,
                        decimate=steps_per_sample // record_every, desc=f"beam-vehicle {case}/{variant}",
                        active=variant in ("observer", "full_state"), note=note)


def finish_case(cfg: BeamVehicleConfig, prep: PreparedCase, out):
    """(series, metrics, vehicle, run arrays, note or None) of the run arrays ``out`` of ``prep``."""
    fs = cfg.output_rate_hz
    vehicle = prep.vehicle
    q_static = vehicle.qpos0[vehicle.mode_qadr] if vehicle.n_modes else None
    springs = [n for n in vehicle.output_names if n.startswith("air_spring") and n.endswith(".fz")]
    series = vehicle_series(vehicle, out, points=POINTS, fs=fs, track=prep.inputs["track_input"],
                            element_outputs=springs, modal_reference=q_static)
    metrics = case_metrics(vehicle, out, series, points=POINTS, settle_index=int(round(cfg.settle * fs)),
                           active=prep.active)
    if prep.active:
        series = actuator_series(series, vehicle, active=True)
    return series, metrics, vehicle, out, prep.note


def run_case(cfg: BeamVehicleConfig, design: BeamDesign, case: str, variant: str, *, excitation: dict,
             progress: bool = False, engine: str = "reference"):
    """One (case, variant) run on ``engine`` ("reference" or "native",
    :func:`railflex.scenarios.pipeline.run_prepared`): (series, metrics, vehicle, run arrays,
    note or None)."""
    check_engine(engine)
    prep = prepare_case(cfg, design, case, variant, excitation=excitation)
    return finish_case(cfg, prep, run_prepared(prep, engine=engine, progress=progress))


def run(cfg: BeamVehicleConfig, *, progress: bool = False, engine: str = "reference") -> Result:
    """Run every configured case and variant on ``engine`` ("reference" or "native")."""
    check_engine(engine)
    fs = cfg.output_rate_hz
    runs, notes, timing, scene = [], [], [], None
    cases: dict[str, dict] = {}
    for case in cfg.cases:
        duration = case_duration(cfg, case)
        design = build_design(cfg, case)
        inputs = excitation(cfg, case)
        variants = {}
        for variant in cfg.variants:
            series, metrics, vehicle, out, note = run_case(cfg, design, case, variant, excitation=inputs,
                                                           progress=progress, engine=engine)
            if note:
                notes.append(f"- `{case}/{variant}`: {note}.")
            variants[variant] = metrics
            timing.append(f"{case}/{variant} {duration / max(out['wall_time'], 1e-9):.1f}x")
            start = int(round(cfg.settle * fs))
            spectra = spectra_of(series, [f"floor/{p}/acc_z" for p in POINTS], fs, start=start, segment_s=4.0)
            runs.append(Run(case=case, variant=variant, series=series, spectra=spectra))
            if scene is None and variant != "rigid":
                scene = vehicle_scene(vehicle, exaggeration=cfg.exaggeration,
                                      beam_section=(1.25, 0.2 if case == "nominal" else 0.125))
        cases[case] = {"variants": variants, "duration_s": duration, "car_body": design.source,
                       "design_modes": list(design.modes),
                       "actuator_x_m": [round(x, 3) for x in design.actuator_x_m]}
        notes.append(f"- `{case}`: {duration:g} s, car body: {design.source}; actuators ({design.layout}) at "
                     f"x = {', '.join(f'{x:.2f}' for x in design.actuator_x_m)} m; design modes {list(design.modes)}.")
    metrics_obj = metrics_object("beam-vehicle", cases)
    text = (f"Straight track, ERRI B176 '{cfg.track.level}' (vertical), v = {cfg.track.speed:g} m/s; metrics "
            f"from t = {cfg.settle:g} s. Points: centre x = {cfg.points_x_m[0]:g} m, point2 x = "
            f"{cfg.points_x_m[1]:g} m, point3 x = {cfg.points_x_m[2]:g} m.\n" + "\n".join(notes)
            + "\n\nReal-time factors of the MuJoCo runs: " + ", ".join(timing) + ".")
    return Result(scenario="beam-vehicle", config=cfg, metrics=metrics_obj, runs=tuple(runs), scene=scene, notes=text)
