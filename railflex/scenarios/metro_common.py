"""The metro vehicle set-up shared by carbody-alone, metro-straight and metro-curve (seed 9.3).

- car bodies: ``metro-carbody`` (nominal) and the plant variants ``metro-carbody-stiff1``,
  ``-stiff2``, ``-lowered`` of the library; load cases ``load50``/``load100`` put 45 standing
  2-DOF passengers (railflex.passengers, seed 7.4) on the nominal car body.
- 12 stack actuators and 12 collocated strain sensors from the body's node sets
  ``actuators``/``sensors`` (lower side sills at the inner three door openings, seed 9.3.2).
- controller, always designed on the nominal empty car body (seed 10.3.2.1): pole placement
  of the first vertical bending, diagonal distortion and torsion modes to 30 % damping
  (minimum-norm modal velocity feedback,
  :func:`~railflex.control.design.modal_velocity_feedback`), reduced-order LQ
  observer of those modes; runtime at 1 kHz with the 190 Hz sensor low-pass and the
  1.675 Hz high-pass on the reconstructed states (seed 9.3.4). The observer is fed with the
  reduced C of the observed modes by default (the seed's idealisation, 9.2.4 Bild 9.13): with
  the measured signals of the 12 collocated sensors (``sensor_source = "measured"``) the
  observer saw the local FRM deformation under its own actuators and gave no reduction
  (measured on a 4 s nominal run: mid_centre 0.154 vs 0.154 m/s^2 uncontrolled).
- actuator authority: the 12 stacks cannot deliver the modal forces the seed's +28 % damping
  asks for on this car body under ERRI B176 "high" (measured, nominal, 12 s, 22.22 m/s: the
  linear law on the uncontrolled response asks 4-8 kV RMS per stack against the 1000 V
  limit; the RMS modal damping force needed for distortion and torsion, 16.0 and 14.7, equals
  the capacity of all 12 stacks at full force with the best signs, 17.2 and 15.5
  N kg^-1/2; measured with the earlier 0.4 m actuator spans: the shipped 1.2 m spans give each
  stack a longer modal lever, and the loop still saturates, peak 25.4 kN in every controlled
  metro-straight run; the linear ideal ZRoB of :mod:`railflex.scenarios.metro_ride` asks
  7-17 kN RMS per stack with the 1.2 m spans, mostly from the cross-level and alignment channels
  through torsion and distortion). The loop therefore runs saturated most of the time. Two runtime choices make
  that saturation benign (defaults): ``saturation = "scale"`` scales the command vector as
  a whole, so the modal force keeps its design direction (per-actuator clipping bent it
  and gave mid_centre -24 % instead of -37 % weighted RMS), and a 25 Hz first-order
  ``output_lowpass_hz`` on the command removes the 1 kHz switching steps that excited the
  high-frequency modes (plain RMS 0.30 -> 0.13 m/s^2 mid_centre, uncontrolled 0.15).
- plant variants (``stiff1``, ``stiff2``, ``lowered``) have their own modal bases: the
  controller's true modal states (ZRoB) and reduced-C signals are the plant's deformation
  expressed in the nominal design basis (:func:`plant_basis`), so mode signs or order of a
  variant's eigensolution do not matter (a sign-flipped copy of the nominal body gives the
  identical closed loop, tested).
- the nine floor points from the body's ``floor:NAME`` node sets.

The pipeline (one path from configuration to metrics; ``railflex run``, the tuning evaluator,
the sweeps, ``ride-psd`` and the benchmarks all go through it):

    cfg.control -> build_design -> MetroDesign
    MetroDesign + case -> case_vehicle (cached by the caller's BuildCache) -> run_case -> CaseRun
    run_case = prepare_case (Simulation, inputs, controller, duration) -> run on the engine
               ("reference" loop or "native" mj_step) -> finish_case (series, metrics)
    CaseRun.metrics: ISO 2631 Wk weighted and plain RMS per floor point, actuator peaks and RMS

Public names: :class:`MetroControlConfig`, :class:`MetroDesign`, :class:`CaseRun`,
:func:`design_modes`, :func:`build_design`, :func:`floor_points`, :func:`case_vehicle`,
:func:`metro_controller`, :func:`metro_linear_loop`, :func:`plant_basis`, :func:`run_case`,
:func:`prepare_case`, :func:`finish_case`, :func:`case_simulation`, :func:`stability_margins`, :func:`check_run_timing`, :data:`METRO_CASES`,
:data:`CASE_BODIES`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np

from railflex.actuators.piezo import StackActuator, StackSensor
from railflex.constants import CONTROLLER_RATE_HZ, SENSOR_LOWPASS_HZ, STATE_HIGHPASS_HZ
from railflex.control.design import Observer, StateFeedback, lq_observer, modal_velocity_feedback
from railflex.control.output_feedback import OutputFeedbackDesign, design_output_feedback, sampled_margin
from railflex.control.fmu_runtime import check_controller_fmu, fmu_controller
from railflex.control.robustness import closed_loop_modes, sampled_closed_loop_modes
from railflex.control.runtime import runtime_controller
from railflex.control.statespace import ModalModel, compress_sensors, modal_state_space
from railflex.control.zeroed import ZeroedController
from railflex.errors import ConfigError, InputError
from railflex.flexbody.basis import align_mode_basis, modal_basis_map
from railflex.flexbody.body import FlexibleBody
from railflex.flexbody.library import load_body
from railflex.mjcf.build import BuildOptions, FloorPoint, Vehicle, build_vehicle
from railflex.mjcf.parameters import VehicleParams, metro_params
from railflex.mjcf.simulate import Simulation
from railflex.passengers.occupancy import Occupancy, placements
from railflex.passengers.vehicle import build_occupied_vehicle
from railflex.ride import with_output_feedback, with_runtime_controller
from railflex.scenarios.checks import check_distinct, check_filters, check_output_rate, check_rate_multiple, check_settle
from railflex.scenarios.config import param
from railflex.scenarios.pipeline import BuildCache, PreparedCase, check_engine, run_prepared
from railflex.scenarios.result import FLOOR_POINTS, Series
from railflex.scenarios.synthesis_config import SynthesisConfig
from railflex.scenarios.vehicle_series import actuator_series, case_metrics, floor_series, vehicle_series

__all__ = ["check_run_timing", "MetroControlConfig", "MetroDesign", "CaseRun", "design_modes", "build_design",
           "floor_points", "case_vehicle", "case_simulation", "metro_controller", "metro_linear_loop", "plant_basis", "run_case",
           "prepare_case", "finish_case",
           "case_metrics", "stability_margins", "METRO_CASES", "CASE_BODIES", "DESIGN_BODY"]

METRO_CASES = ("nominal", "stiff1", "stiff2", "lowered", "load50", "load100")
DESIGN_BODY = "metro-carbody"
CASE_BODIES = {"nominal": DESIGN_BODY, "stiff1": "metro-carbody-stiff1", "stiff2": "metro-carbody-stiff2",
               "lowered": "metro-carbody-lowered", "load50": DESIGN_BODY, "load100": DESIGN_BODY}
_LOADS = {"load50": 50.0, "load100": 100.0}
NodePairs = tuple[tuple[int, int], ...]


@dataclass(frozen=True)
class MetroControlConfig:
    """Controller of the metro car body (seed 9.3.4)."""

    method: Literal["pole_placement", "lqr", "h2", "hinf"] = param(
        "pole_placement", doc="pole_placement: the seed's design; lqr / h2 / hinf: dynamic output feedback on the "
                              "measured strain sensors (control.synthesis), run by the 'observer' variant")
    synthesis: SynthesisConfig = param(SynthesisConfig(), doc="weights and order of the lqr / h2 / hinf designs")
    design_labels: tuple[str, ...] = param(("vertical bending", "diagonal distortion", "torsion"),
                                           doc="first mode of each label is a design mode")
    target_damping: float = param(0.3, gt=0.0, lt=1.0, doc="2 % -> 30 %")
    rate_hz: float = param(CONTROLLER_RATE_HZ, ge=100.0, le=10000.0, unit="Hz")
    lowpass_hz: float | None = param(SENSOR_LOWPASS_HZ, gt=0.0, unit="Hz", doc="sensor low-pass (seed 9.3.4)")
    highpass_hz: float | None = param(STATE_HIGHPASS_HZ, gt=0.0, unit="Hz", doc="state high-pass (seed 9.3.4)")
    observer_snr: float = param(100.0, gt=0.0, doc="LQ observer: sensor signal-to-noise ratio")
    sensor_source: Literal["measured", "reduced_c"] = param("reduced_c",
                                                            doc="seed idealisation; 'measured' feeds the 12 strain signals (see metro_common)")
    saturation: Literal["clip", "scale"] = param("scale", doc="command vector scaled as a whole into the "
                                                   "voltage limits, or each actuator clipped")
    output_lowpass_hz: float | None = param(25.0, gt=0.0, unit="Hz", doc="first-order low-pass on the command")
    mode_damping: tuple[float, ...] | None = param(None, gt=0.0, lt=1.0,
                                                   doc="target damping per design mode, one per design_labels "
                                                       "(overrides target_damping)")
    observer_weights: tuple[float, ...] | None = param(None, gt=0.0,
                                                       doc="LQ observer process-noise std per design mode, one per "
                                                           "design_labels (6.17-6.18; default 1 each)")
    actuator_pairs: NodePairs | None = param(None, ge=0, doc="stack actuators as (node_m, node_n) kept-node pairs "
                                                            "(default: the body's 'actuators' node set, seed 9.3.2)")
    sensor_pairs: NodePairs | None = param(None, ge=0, doc="strain sensors as (node_m, node_n) kept-node pairs "
                                                          "(default: the body's 'sensors' node set)")
    kind: Literal["builtin", "fmu"] = param("builtin", doc="control law of the controlled variants: the built-in "
                                                           "modal controller or the FMU 'fmu' (railflex.control.fmu_runtime)")
    fmu: str | None = param(None, doc="controller FMU (FMI 2.0 co-simulation, outputs voltage.<a>) for kind = "
                                      "'fmu'; a path relative to the working directory")

    def validate(self) -> None:
        check_filters("control.", rate_hz=self.rate_hz, lowpass_hz=self.lowpass_hz, highpass_hz=self.highpass_hz,
                      output_lowpass_hz=self.output_lowpass_hz)
        n = len(self.design_labels)
        for name in ("mode_damping", "observer_weights"):
            values = getattr(self, name)
            if values is not None and len(values) != n:
                raise ConfigError(f"control.{name}: expected {n} values (one per design label), got {len(values)}")
        for name in ("actuator_pairs", "sensor_pairs"):
            pairs = getattr(self, name)
            if pairs is not None and (not pairs or any(m == n_ for m, n_ in pairs)):
                raise ConfigError(f"control.{name}: expected a non-empty list of pairs of distinct nodes, got "
                                  f"{[list(p) for p in pairs]}")
        if self.kind not in ("builtin", "fmu"):
            raise ConfigError(f"control.kind: expected 'builtin' or 'fmu', got '{self.kind}'")
        if self.kind == "fmu":
            if not self.fmu:
                raise ConfigError("control.fmu: expected the path of a controller FMU for control.kind = 'fmu', got none")
            try:
                check_controller_fmu(self.fmu)
            except InputError as exc:
                raise ConfigError(str(exc)) from None

    def damping(self) -> tuple[float, ...]:
        """Target damping of each design mode."""
        if self.mode_damping is not None:
            return tuple(float(z) for z in self.mode_damping)
        return (float(self.target_damping),) * len(self.design_labels)

    def weights(self) -> tuple[float, ...]:
        """LQ observer process-noise std of each design mode."""
        if self.observer_weights is not None:
            return tuple(float(w) for w in self.observer_weights)
        return (1.0,) * len(self.design_labels)


@dataclass(frozen=True, eq=False)
class MetroDesign:
    """The controller design on the nominal empty car body (seed 9.3.4), as built by
    :func:`build_design`.

    body : the design car body. vehicle_params : the metro vehicle's parameters.
    actuators, sensors : the stack actuators and strain sensors (their node pairs: ``placement``).
    modes : design-mode indices into the body's modes.
    feedback : minimum-norm modal velocity feedback to the target damping per design mode.
    observer : reduced-order LQ observer of the design modes.
    sensor_combination : T (r, n_sensors), the sensor combinations the controller reads
        (:func:`railflex.control.statespace.compress_sensors`).
    floor_points : the nine seed floor points of ``body``.
    placement : (actuator pairs, sensor pairs).
    control : the configuration the design was built from.
    output_feedback : the lqr / h2 / hinf design of ``control.method`` (None for pole_placement),
        :mod:`railflex.control.output_feedback`; the 'observer' variant runs it.
    """

    body: FlexibleBody
    vehicle_params: VehicleParams
    actuators: tuple[StackActuator, ...]
    sensors: tuple[StackSensor, ...]
    modes: tuple[int, ...]
    feedback: StateFeedback
    observer: Observer
    sensor_combination: np.ndarray
    floor_points: tuple[FloorPoint, ...]
    placement: tuple[NodePairs, NodePairs]
    control: MetroControlConfig
    output_feedback: OutputFeedbackDesign | None = None


@dataclass(frozen=True, eq=False)
class CaseRun:
    """One (case, variant) run: recorded channels, metrics, the vehicle, the merged run arrays."""

    case: str
    variant: str
    series: Series
    metrics: dict
    vehicle: Vehicle
    arrays: dict


def check_run_timing(cfg) -> None:
    """Checks shared by the metro scenario configs (``cases``, ``variants``, ``timestep``,
    ``output_rate_hz``, ``duration``, ``settle``, ``control.rate_hz``): distinct case/variant
    names, an output rate of 1/(k timestep) with k even (the decimation filter needs it),
    duration > settle, a controller rate of 1/(k timestep) (:mod:`railflex.scenarios.checks`)."""
    for name in ("cases", "variants"):
        check_distinct(name, getattr(cfg, name))
    check_output_rate("output_rate_hz", cfg.output_rate_hz, cfg.timestep)
    check_settle("duration", cfg.duration, cfg.settle)
    check_rate_multiple("control.rate_hz", cfg.control.rate_hz, cfg.timestep)


def design_modes(body: FlexibleBody, labels: Sequence[str]) -> tuple[int, ...]:
    """Index of the lowest eigenmode of each label (ConfigError naming a label the body lacks)."""
    modes = []
    for label in labels:
        hits = [k for k in np.argsort(body.frequencies_hz) if body.labels[k] == label and body.kinds[k] == "eigen"]
        if not hits:
            raise ConfigError(f"control.design_labels: body '{body.name}' has no '{label}' mode")
        modes.append(int(hits[0]))
    return tuple(modes)


def _node_pairs(body: FlexibleBody, pairs: NodePairs | None, node_set: str, field: str) -> NodePairs:
    if pairs is None:
        ids = body.node_set(node_set)
        return tuple((int(m), int(n)) for m, n in zip(ids[0::2], ids[1::2]))
    known = set(int(i) for i in body.node_ids)
    bad = [list(p) for p in pairs if p[0] not in known or p[1] not in known]
    if bad:
        raise ConfigError(f"control.{field}: expected pairs of kept nodes of '{body.name}', got {bad}")
    return tuple((int(m), int(n)) for m, n in pairs)


def build_design(control: MetroControlConfig, *, body: FlexibleBody | None = None) -> MetroDesign:
    """The controller design of ``control`` on the nominal empty car body (or ``body``):
    stacks and sensors at ``control.actuator_pairs``/``sensor_pairs`` (default: the body's
    node sets), per-mode target damping by minimum-norm modal velocity feedback, LQ
    observer with per-mode process-noise weights on the sensor combinations T y."""
    body = load_body(DESIGN_BODY) if body is None else body
    act = _node_pairs(body, control.actuator_pairs, "actuators", "actuator_pairs")
    sen = _node_pairs(body, control.sensor_pairs, "sensors", "sensor_pairs")
    actuators = tuple(StackActuator(f"a{i + 1}", m, n) for i, (m, n) in enumerate(act))
    sensors = tuple(StackSensor(f"s{i + 1}", m, n) for i, (m, n) in enumerate(sen))
    modes = design_modes(body, control.design_labels)
    plant = modal_state_space(body, list(actuators), list(sensors))
    plant_c, T = compress_sensors(plant, modes)
    feedback = modal_velocity_feedback(plant_c, modes, damping=np.asarray(control.damping()))
    observer = lq_observer(plant_c, modes, snr=control.observer_snr, process_noise=np.asarray(control.weights()))
    fps = floor_points(body)
    dyn = None
    if control.method != "pole_placement":
        syn = control.synthesis
        dyn = design_output_feedback(body, actuators, sensors, floor_nodes=[int(fp.node) for fp in fps if fp.node is not None],
                                     load_nodes=body.node_set("secondary_springs"), method=control.method,
                                     weights=syn.weights(None if control.method == "lqr" else "Wk"), order=syn.order,
                                     gamma_factor=syn.gamma_factor, dt=1.0 / control.rate_hz,
                                     form=syn.controller_form)
    return MetroDesign(body=body, vehicle_params=metro_params(), actuators=actuators, sensors=sensors, modes=modes,
                       feedback=feedback, observer=observer, sensor_combination=T, floor_points=fps,
                       placement=(act, sen), control=control, output_feedback=dyn)


def floor_points(body: FlexibleBody) -> tuple[FloorPoint, ...]:
    """The nine seed floor points (FloorPoint tuple) from the body's ``floor:NAME`` node sets."""
    pts = []
    for name in FLOOR_POINTS:
        node = body.node_set(f"floor:{name}")[0]
        xyz = body.coords[body.node_index([node])[0]]
        pts.append(FloorPoint(name, (float(xyz[0]), float(xyz[1]), float(xyz[2])), node=int(node)))
    return tuple(pts)


def case_vehicle(design: MetroDesign, case: str, *, options: BuildOptions, extra_elements=(), force_points=(),
                 body: FlexibleBody | None = None):
    """(vehicle, force elements, case body text) of one plant case; actuators and sensors
    are built into every flexible case (the uncontrolled variant leaves them at 0 V).
    ``body``: a FlexibleBody replacing the case's car body (same kept nodes), or None."""
    if case not in CASE_BODIES:
        raise ConfigError(f"case: expected one of {list(CASE_BODIES)}, got '{case}'")
    if body is None:
        body = design.body if CASE_BODIES[case] == DESIGN_BODY else load_body(CASE_BODIES[case])
    kw = dict(actuators=design.actuators, sensors=design.sensors, floor_points=floor_points(body),
              extra_elements=extra_elements, force_points=force_points)
    if case in _LOADS:
        occ = Occupancy(load_percent=_LOADS[case])
        ov = build_occupied_vehicle(design.vehicle_params, body, placements(body, occ), options=options, **kw)
        return ov.vehicle, tuple(ov.externals), f"metro-carbody with {occ.load_mass:.0f} kg of standing passengers"
    return build_vehicle(design.vehicle_params, body, options=options, **kw), (), CASE_BODIES[case]


def metro_controller(design: MetroDesign, control: MetroControlConfig, variant: str, vehicle, *, faults=()):
    """The runtime controller of ``variant`` ("full_state": ZRoB, "observer": ZRmB) wrapped
    in :class:`ZeroedController` for ``vehicle`` (its static state), or None. With
    ``control.kind = "fmu"`` the law is the controller FMU's
    (:func:`railflex.control.fmu_runtime.fmu_controller`; modal inputs only for "full_state").
    ``faults`` with the "uncontrolled" variant: the stacks deliver the fault forces only (the
    built-in ZRmB chain with its control output off, as a faulty stack on a passive car)."""
    if variant not in ("full_state", "observer"):
        if not faults:
            return None
        q0 = vehicle.qpos0[vehicle.mode_qadr]
        inner = runtime_controller(
            design.body, design.feedback, design.observer, mode="ZRmB", dt=1.0 / control.rate_hz,
            lowpass_hz=control.lowpass_hz, highpass_hz=control.highpass_hz, sensor_source=control.sensor_source,
            faults=tuple(faults), saturation=control.saturation, output_lowpass_hz=control.output_lowpass_hz,
            t_on=float("inf"))
        return ZeroedController(inner, T=design.sensor_combination, y0=vehicle.sen_C @ q0, q0=q0,
                                basis=plant_basis(design, vehicle), stroke_rows=vehicle.act_G)
    q0 = vehicle.qpos0[vehicle.mode_qadr]
    if control.kind == "fmu":  # the FMU's law; saturation, faults and limits as below (railflex.control.fmu_runtime)
        ctl = fmu_controller(control.fmu, design.body, design.actuators, design.sensors, dt=1.0 / control.rate_hz,
                             faults=tuple(faults), saturation=control.saturation, full_state=variant == "full_state")
        return ZeroedController(ctl, y0=vehicle.sen_C @ q0, q0=q0, basis=plant_basis(design, vehicle),
                                stroke_rows=vehicle.act_G)
    if variant == "observer" and design.output_feedback is not None:  # lqr / h2 / hinf on the 12 measured sensors
        dyn = design.output_feedback.runtime(design.body, design.actuators, dt=1.0 / control.rate_hz,
                                             saturation=control.saturation, faults=tuple(faults))
        return ZeroedController(dyn, y0=vehicle.sen_C @ q0, q0=q0, basis=plant_basis(design, vehicle),
                                stroke_rows=vehicle.act_G)
    inner = runtime_controller(
        design.body, design.feedback, design.observer if variant == "observer" else None,
        mode="ZRmB" if variant == "observer" else "ZRoB", dt=1.0 / control.rate_hz,
        lowpass_hz=control.lowpass_hz, highpass_hz=control.highpass_hz, sensor_source=control.sensor_source,
        faults=tuple(faults), saturation=control.saturation,
        output_lowpass_hz=control.output_lowpass_hz,
    )
    return ZeroedController(inner, T=design.sensor_combination, y0=vehicle.sen_C @ q0, q0=q0,
                            basis=plant_basis(design, vehicle), stroke_rows=vehicle.act_G)


def metro_linear_loop(design: MetroDesign, control: MetroControlConfig, variant: str, vehicle, open_loop, *,
                      feedback: StateFeedback | None = None):
    """The linear counterpart of :func:`metro_controller`: the runtime chain of ``variant``
    ("full_state": ZRoB, "observer": ZRmB; filters of ``control``) closed around
    ``open_loop`` (:func:`railflex.ride.track_state_space` of ``vehicle``) as continuous
    states, :func:`railflex.ride.with_runtime_controller`; ``open_loop`` itself for any
    other variant. ``feedback``: a StateFeedback replacing the design's (e.g. one mode's
    columns only)."""
    if variant not in ("full_state", "observer"):
        return open_loop
    if variant == "observer" and design.output_feedback is not None and feedback is None:
        return with_output_feedback(open_loop, vehicle, design.output_feedback.controller)
    return with_runtime_controller(open_loop, vehicle, feedback or design.feedback,
                                   observer=design.observer if variant == "observer" else None,
                                   basis=plant_basis(design, vehicle), sensor_lowpass_hz=control.lowpass_hz,
                                   highpass_hz=control.highpass_hz, output_lowpass_hz=control.output_lowpass_hz)


def plant_basis(design: MetroDesign, vehicle):
    """:func:`~railflex.flexbody.basis.modal_basis_map` of the vehicle's car body into the
    design body's basis (None for the design body itself): the ZRoB states and the reduced-C
    sensor signals of a plant variant are its physical deformation in the design basis,
    never its own modal coordinates by index."""
    body = getattr(vehicle, "body", None)
    return None if body is None else modal_basis_map(body, design.body)


def _is_active(variant: str, faults) -> bool:
    return variant in ("full_state", "observer") or bool(faults)


def case_simulation(design: MetroDesign, case: str, *, options: BuildOptions, body: FlexibleBody | None = None,
                    cache: BuildCache | None = None):
    """(vehicle, Simulation) of one plant case (:func:`case_vehicle`), kept in ``cache`` by
    case, options and placement (a replaced ``body`` is never cached)."""

    def build():
        vehicle, externals, _ = case_vehicle(design, case, options=options, body=body)
        return vehicle, Simulation(vehicle, force_elements=externals)

    if cache is None or body is not None:
        return build()
    return cache.get(("simulation", case, options, design.placement), build)


def prepare_case(cfg, design: MetroDesign, case: str, variant: str, *, excitation: Mapping[str, Any],
                 options: BuildOptions | None = None, desc: str = "", faults=(), body: FlexibleBody | None = None,
                 cache: BuildCache | None = None) -> PreparedCase:
    """One (case, variant) run of the metro vehicle, ready to run
    (:class:`~railflex.scenarios.pipeline.PreparedCase`): the case's Simulation (cached in
    ``cache``), its controller (with ``faults``), the inputs ``excitation``, ``cfg.duration``
    and the recording of ``cfg.output_rate_hz``. Arguments as :func:`run_case`; the MJCF export
    and the viewer build their native model from it (:meth:`PreparedCase.native`)."""
    fs = cfg.output_rate_hz
    steps = int(round(1.0 / (fs * cfg.timestep)))
    record_every = max(1, steps // 2)
    options = options or BuildOptions(timestep=cfg.timestep)
    vehicle, sim = case_simulation(design, case, options=options, body=body, cache=cache)
    inputs = dict(excitation)
    inputs["controller"] = metro_controller(design, cfg.control, variant, vehicle, faults=faults)
    return PreparedCase(case=case, variant=variant, simulation=sim, inputs=inputs, duration=float(cfg.duration),
                        record_every=record_every, decimate=steps // record_every, desc=desc,
                        active=_is_active(variant, faults))


def finish_case(cfg, prep: PreparedCase, out: dict, *,
                element_filter: Callable[[str], bool] | None = None, metrics_only: bool = False) -> CaseRun:
    """The :class:`CaseRun` (series, metrics) of the run arrays ``out`` of ``prep``
    (:func:`railflex.scenarios.pipeline.run_prepared`). ``metrics_only``: the series hold only
    the floor channels the metrics are made of (:func:`~railflex.scenarios.vehicle_series.floor_series`),
    and ``out`` needs only the low-passed
    :data:`~railflex.scenarios.vehicle_series.METRIC_FIELDS` (the tuning evaluator's inner loop);
    the metrics are the same."""
    fs = cfg.output_rate_hz
    vehicle = prep.vehicle
    if metrics_only:
        series = floor_series(out, points=FLOOR_POINTS, fs=fs)
    else:
        q_static = vehicle.qpos0[vehicle.mode_qadr]
        keep = element_filter or (lambda n: n.startswith("air_spring") and n.endswith(".fz"))
        elements = [n for n in vehicle.output_names if keep(n)]
        series = vehicle_series(vehicle, out, points=FLOOR_POINTS, fs=fs, track=prep.inputs.get("track_input"),
                                element_outputs=elements, modal_reference=q_static)
    metrics = case_metrics(vehicle, out, series, points=FLOOR_POINTS, settle_index=int(round(cfg.settle * fs)),
                           active=prep.active)
    series = actuator_series(series, vehicle, active=prep.active)
    return CaseRun(case=prep.case, variant=prep.variant, series=series, metrics=metrics, vehicle=vehicle,
                   arrays=dict(out))


def run_case(cfg, design: MetroDesign, case: str, variant: str, *, excitation: Mapping[str, Any],
             options: BuildOptions | None = None, progress: bool = False, desc: str = "", faults=(),
             element_filter: Callable[[str], bool] | None = None, body: FlexibleBody | None = None,
             cache: BuildCache | None = None, engine: str = "reference") -> CaseRun:
    """One (case, variant) run of the metro vehicle (the only one: scenarios, tuning and
    benchmarks call this): :func:`prepare_case`, run on ``engine``
    (:func:`railflex.scenarios.pipeline.run_prepared`: "reference" or "native"), :func:`finish_case`.

    cfg : the scenario configuration (``duration``, ``settle``, ``timestep``,
        ``output_rate_hz``, ``control``).
    excitation : run inputs (``{"track_input": KinematicTrack}`` or ``{"point_forces": f}``).
    options : BuildOptions (default: kinematic track input at ``cfg.timestep``).
    body : a car body replacing the case's (:func:`case_vehicle`).
    cache : keeps built vehicles and their Simulation across calls (by case, options,
        placement); a new run only resets the MuJoCo data.
    """
    check_engine(engine)
    prep = prepare_case(cfg, design, case, variant, excitation=excitation, options=options, desc=desc, faults=faults,
                        body=body, cache=cache)
    out = run_prepared(prep, engine=engine, progress=progress)
    return finish_case(cfg, prep, out, element_filter=element_filter)


def stability_margins(design: MetroDesign, variant: str, *, plants: Sequence[str] = ("nominal", "stiff1", "stiff2",
                      "lowered"), sampled: bool = True, cache: BuildCache | None = None) -> dict[str, float]:
    """Closed-loop stability margin -max Re(s) (1/s, > 0 stable) of ``design`` on each plant
    variant's linear modal model (seed 10.3: the controller designed on the nominal car runs
    on every variant; each variant's modes aligned to the design body's order and signs,
    :func:`railflex.flexbody.basis.align_mode_basis`). ``sampled``: the sampled-data loop of
    the runtime controller as implemented (rate, filters, observer;
    :func:`railflex.control.robustness.sampled_closed_loop_modes`), else the continuous loop."""
    c = design.control
    cache = cache if cache is not None else BuildCache()
    observer = design.observer if variant == "observer" else None
    out = {}
    for name in plants:
        if name not in CASE_BODIES or name in _LOADS:
            raise InputError(f"plants: expected names from nominal, stiff1, stiff2, lowered, got '{name}'")

        def plant_model(name=name) -> ModalModel:
            body = design.body if CASE_BODIES[name] == DESIGN_BODY else align_mode_basis(
                load_body(CASE_BODIES[name]), design.body)
            plant = modal_state_space(body, list(design.actuators), list(design.sensors))
            T = design.sensor_combination
            return replace(plant, C=T @ plant.C, D=T @ plant.D, Cq=T @ plant.Cq, sensors=design.feedback.model.sensors)

        if variant == "observer" and design.output_feedback is not None:  # lqr / h2 / hinf: all 12 sensors
            def raw_model(name=name) -> ModalModel:
                body = design.body if CASE_BODIES[name] == DESIGN_BODY else align_mode_basis(
                    load_body(CASE_BODIES[name]), design.body)
                return modal_state_space(body, list(design.actuators), list(design.sensors))

            raw = cache.get(("plant-raw", name, design.placement), raw_model)
            dyn = design.output_feedback.runtime(design.body, design.actuators, dt=1.0 / c.rate_hz)
            out[name] = sampled_margin(raw.A, raw.B, raw.C, dyn)
            continue
        plant = cache.get(("plant", name, design.placement), plant_model)
        if sampled and variant != "uncontrolled":
            ctrl = runtime_controller(design.body, design.feedback, observer,
                                      mode="ZRmB" if observer is not None else "ZRoB", dt=1.0 / c.rate_hz,
                                      lowpass_hz=c.lowpass_hz, highpass_hz=c.highpass_hz,
                                      sensor_source=c.sensor_source)
            with np.errstate(invalid="ignore", divide="ignore"):  # log(0) of dead filter states
                res = sampled_closed_loop_modes(plant, ctrl, plant_name=name)
        else:
            res = closed_loop_modes(plant, design.feedback, observer, plant_name=name)
        out[name] = float(res.margin)
    return out
