"""``metro-curve`` (seed 10.3.2.2): the metro vehicle through the R 250 m curve; Y/Q; faults.

Track (:func:`railflex.track.seed_curve`): 50 m straight, 50 m transition, 100 m of
R = 250 m with 0.15 m cant, 50 m transition, 150 m straight; v = 22.22 m/s (about 1 m/s^2
unbalanced lateral acceleration); synthetic ERRI B176 "high" irregularities (vertical,
alignment, cross-level; wavelengths 1-150 m as in metro-straight: with the synthesis default of
3-150 m nothing above 7.4 Hz reached the car body, uncontrolled mid_centre 0.067 m/s^2 and no
control gain; shipped (flexible track, 1 ms, 14 s, seed 1): mid_centre 0.1482 -> 0.0792
m/s^2 under ZRmB, Y/Q of wheelset 1 right 0.522 in both -- on rigid rails at 0.5 ms 0.146 ->
0.079 and 0.592, raised by the flange oscillation, see below), faded in over 20 m just ahead of the leading wheelset (the vehicle
starts on the perfect rails of its static equilibrium and is on the full irregularities from
t = 1.6 s; without the fade the rails under the wheels step by up to 5 mm at t = 0, the impact
rings the car body's 8.6 Hz bending well into the metrics and makes them depend on the time
step: see :class:`~railflex.track.WheelRailContact`; measured: mid-car weighted RMS 0.135 /
0.159 / 0.283 m/s^2 at 0.125 / 0.25 / 0.5 ms before, 0.0668 / 0.0676 / 0.0666 with the fade; 3-150 m
and the earlier anti-roll bars; now 0.1452 / 0.1459 / 0.1455).
The vehicle runs with free wheelsets on the wheel-rail contact of railflex.track (S1002 on
UIC60 1:40, table for the metro's 0.42 m wheels) on the flexible track (``track``: the rails
on the track's stiffness and damping, :mod:`railflex.track.contact`, "Flexible track"; on
``"rigid"`` rails the leading wheelsets at flange contact oscillate at 177 Hz on the Hertz
springs and their wheels lift for moments, which makes Y/Q move by a few percent with the
time step and the track seed), starting at s = 30 m on the first straight,
settled on the rails by railflex.mjcf when it can (else it settles dynamically, the notes say
so); the first ``settle`` seconds are excluded from the metrics.

Cases: ``regular``; ``fault1`` -- actuators driven with +-F_max sin(2 pi f_T t), 25 kN,
10 Hz, signs twisting the car body; ``fault2`` -- a step 0 -> 25 kN (twisting signs) at
t = 8.89 s (the seed's time of maximum Y/Q). The twisting pattern (seed Bild 10.69 is lost):
``+`` on the left sill and ``-`` on the right for x < 0, the reverse for x > 0. Variants:
``uncontrolled`` (with a fault the actuators still carry it, the control is off) and
``observer`` (ZRmB, the controller of :mod:`railflex.scenarios.metro_common`).

Metrics: Y/Q at the leading wheelset of each bogie (wheelset 1 and 3), left and right
(``y_over_q_max``: maximum of the 2 m sliding mean, EN 14363; the ``yq/...`` channels hold the
raw ratio; ``wheel_lift_s``: the time each of these wheels spent lifted, Q below
:data:`railflex.track.safety.LIFT_LOAD_N`, where Y/Q is undefined and counts as 0 -- the notes
list any lift), the nine floor points, actuator peaks, and per case the variation
(max - min) of each air-spring force, ``air_spring_force_variation_n``, and for the fault cases
the largest change of each air-spring force against the regular run,
``air_spring_force_change_vs_regular_n`` (the seed: about +-180 N under fault 1).

Public names: :class:`MetroCurveConfig`, :func:`run` (engine "reference" or "native"), :func:`prepare_case`,
:func:`twisting_signs`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from railflex.comfort.derailment import sliding_mean_over_distance
from railflex.constants import METRO_SPEED_M_S, TRACK_WAVELENGTH_MAX_M, TRACK_WAVELENGTH_MIN_M
from railflex.control.runtime import harmonic_fault, step_fault
from railflex.errors import ConfigError, DivergenceError, ModelError
from railflex.mjcf.build import BuildOptions, build_vehicle
from railflex.mjcf.simulate import Simulation
from railflex.scenarios.config import param
from railflex.scenarios.pipeline import PreparedCase, check_engine, run_prepared
from railflex.scenarios.metro_common import (
    MetroControlConfig,
    build_design,
    check_run_timing,
    floor_points,
    metro_controller,
)
from railflex.scenarios.result import FLOOR_POINTS, Result, Run, Series, metrics_object, variant_metrics
from railflex.scenarios.signals import spectra_of
from railflex.scenarios.vehicle_series import floor_metrics, hidden_vibration, vehicle_scene, vehicle_series
from railflex.track import WHEEL_OUTPUTS, WheelRailContact, safety_outputs, seed_curve, synthesize_irregularities
from railflex.track.safety import LIFT_LOAD_N
from railflex.track.contact import ContactOptions
from railflex.track.contact_geometry import WheelsetDimensions, build_contact_table
from railflex.track.profiles import s1002, uic60
from railflex.track.rig import rolling_qvel

__all__ = ["MetroCurveConfig", "run", "prepare_case", "twisting_signs", "contact_element", "make_controller",
           "rolling_simulation"]

Variant = Literal["uncontrolled", "observer"]
Case = Literal["regular", "fault1", "fault2"]
FADE_IN_M = 20.0  # m: irregularities faded in ahead of the leading wheelset (WheelRailContact.fade_in_m)
WHEELS = {"wheelset1_left": 0, "wheelset1_right": 1, "wheelset3_left": 4, "wheelset3_right": 5}
SUBSTEP_ABOVE_S = 5e-4
"""s: on rigid rails (``track = "rigid"``) above this time step the contact is sub-stepped
(``ContactOptions(normal="substep")``), up to it explicit; on the flexible track it is explicit
at every step. Measured on rigid rails over 14 s against the explicit contact at 0.125 ms (Y/Q of the four wheels,
Wk weighted RMS at the nine floor points, uncontrolled and observer): explicit 0.5 ms within
0.76 %, explicit 1 ms 3.6 % (Y/Q) and 1.8 % (Wk); sub-stepped 1 ms within 0.89 %, 19x real
time against 13-17.5x at the explicit 0.5 ms (controlled, ``railflex bench``; the contact's
sub-steps are about half of a 1 ms step). Those figures predate the trapezoidal creep step and
the dampers' velocity at the step's time (:mod:`railflex.track.contact`, "Trapezoidal creep
step"); with them the sub-stepped 1 ms on this seed (8.5 s) is within 1.0 % (Y/Q) and 0.21 %
(Wk) of 0.125 ms, and the explicit 1 ms Wk within 0.13 % (its Y/Q still over 2 % off). The shipped step
is 1 ms on the flexible track (4 seeds, 14 s, uncontrolled and observer, against 0.125 ms: Y/Q
within 0.33 %, Wk within 0.34 %; before those two changes 0.75 % and 1.03 %). Fault 2's 25 kN step used to set off a limit
cycle at 0.5 and 0.25 ms: the car body's 420-430 Hz modes overshot the stacks' free stroke, the
stroke limit cut the faulted voltages to 0 V and back every controller period, and the floor
rang at 500-1200 m/s^2 for the rest of the run (the output rate's decimation hid most of it: at
0.5 ms floor RMS 119-157 m/s^2 unweighted, at 0.25 ms below 1). The faulted commands' stroke
limit is now a gate behind the output low-pass (:mod:`railflex.control.runtime`) and the
response dies out at every step (tests/test_scenarios_metro_curve.py).
On other track seeds (2-4) the Y/Q of single wheels moves by up to
2.25 % at the explicit 0.5 ms and 4.6 % at the sub-stepped 1 ms, 0.92 % at 0.25 ms: the wheels'
moments of lift (``wheel_lift_s``), see :mod:`railflex.track.contact`, "Sub-stepped contact"."""


@dataclass(frozen=True)
class MetroCurveConfig:
    """Configuration of ``metro-curve`` (shipped: configs/metro-curve.toml)."""

    duration: float = param(14.0, gt=0.0, le=20.0, unit="s", doc="from s = 30 m (the track ends at 400 m)")
    settle: float = param(2.0, ge=0.0, unit="s", doc="start-up excluded from the metrics")
    seed: int = param(1, ge=0)
    cases: tuple[Case, ...] = ("regular", "fault1", "fault2")
    variants: tuple[Variant, ...] = ("uncontrolled", "observer")
    speed: float = param(METRO_SPEED_M_S, gt=0.0, le=40.0, unit="m/s",
                         doc="80 km/h; about 1 m/s^2 unbalanced lateral acceleration")
    level: Literal["none", "low", "high"] = param("high", doc="ERRI B176 'high' irregularities ('none': perfect track)")
    friction: float = param(ContactOptions.friction, gt=0.0, le=1.0,
                            doc="wheel-rail friction: the contact's force law and the Nadal limit")
    track: Literal["rigid", "flexible"] = param("flexible",
                                                doc="rails: 'flexible' (on the track's stiffness and damping, "
                                                    "ContactOptions.track) or 'rigid' (its leading wheelsets then "
                                                    "oscillate at the flange and lift for moments)")
    fault_force_n: float = param(25000.0, gt=0.0, unit="N", doc="F_max of faults 1 and 2")
    fault_frequency_hz: float = param(10.0, gt=0.0, unit="Hz", doc="fault 1")
    fault2_time_s: float = param(8.89, ge=0.0, unit="s", doc="step of fault 2 (seed: time of max Y/Q)")
    timestep: float = param(1e-3, gt=0.0, le=1e-3, unit="s",
                            doc="MuJoCo time step (1 ms: Y/Q and Wk within 0.35 % of 0.125 ms on the flexible "
                                "track, 4 track seeds)")
    output_rate_hz: float = param(500.0, ge=200.0, le=2000.0, unit="Hz", doc="at most 1 / (2 timestep)")
    exaggeration: float = param(100.0, gt=0.0)
    control: MetroControlConfig = param(MetroControlConfig())

    def validate(self) -> None:
        check_run_timing(self)
        if self.speed * self.duration + 30.0 + 10.0 > 400.0:
            raise ConfigError(f"duration: expected speed x duration <= 360 m (the track ends at 400 m), got "
                              f"{self.speed * self.duration:.0f} m: shorten duration (at most "
                              f"{360.0 / self.speed:.2f} s at {self.speed:g} m/s) or lower speed")


def twisting_signs(design) -> tuple[float, ...]:
    """+1 / -1 per actuator: left sill + for x < 0, right sill - for x < 0, reversed for x > 0."""
    body = design.body
    signs = []
    for a in design.actuators:
        xyz = 0.5 * (body.coords[body.node_index([a.node_m])[0]] + body.coords[body.node_index([a.node_n])[0]])
        side = 1.0 if xyz[1] > 0 else -1.0
        half = 1.0 if xyz[0] < 0 else -1.0
        signs.append(side * half)
    return tuple(signs)


def contact_element(cfg, params):
    """The wheel-rail contact of the seed curve with ``cfg``'s irregularities (faded in) and
    track (``cfg.track``); on rigid rails sub-stepped above :data:`SUBSTEP_ABOVE_S`."""
    table = build_contact_table(s1002(), uic60(), dims=WheelsetDimensions(nominal_radius_m=params.wheel_radius))
    irr = None
    if cfg.level != "none":
        # the same wavelength band as metro-straight (1-150 m): the synthesis default starts at
        # 3 m, which at 22.22 m/s leaves nothing above 7.4 Hz to excite the car-body modes
        irr = synthesize_irregularities(f"erri-b176-{cfg.level}", length_m=450.0, step_m=0.1, seed=cfg.seed,
                                        channels=("vertical", "alignment", "cross-level"),
                                        wavelength_min_m=TRACK_WAVELENGTH_MIN_M,
                                        wavelength_max_m=TRACK_WAVELENGTH_MAX_M)
    track = seed_curve(final_straight_m=150.0)  # 400 m: the seed leaves the last straight open
    substep = cfg.track == "rigid" and cfg.timestep > SUBSTEP_ABOVE_S * (1 + 1e-9)
    settings = ContactOptions(friction=cfg.friction, track=cfg.track, normal="substep" if substep else "explicit")
    return WheelRailContact("wr", [f"wheelset_{k}" for k in range(1, 5)], track, irregularities=irr,
                            table=table, settings=settings, origin_s_m=30.0, travel_direction="-x", warn=False,
                            fade_in_m=FADE_IN_M)


def case_faults(cfg, design, case: str) -> tuple:
    """The actuator faults of ``case`` (seed 10.3.2.2): fault 1 a harmonic twisting force, fault 2
    a step of it at ``fault2_time_s``; none for "regular"."""
    signs = twisting_signs(design)
    if case == "fault1":
        return (harmonic_fault(signs, force=cfg.fault_force_n, frequency_hz=cfg.fault_frequency_hz),)
    if case == "fault2":
        return (step_fault(signs, force=cfg.fault_force_n, t_start=cfg.fault2_time_s),)
    return ()


def make_controller(cfg, design, variant, case, vehicle):
    """The runtime controller of ``variant`` with the faults of ``case``
    (:func:`railflex.scenarios.metro_common.metro_controller`), or None."""
    return metro_controller(design, cfg.control, variant, vehicle, faults=case_faults(cfg, design, case))


def rolling_simulation(cfg, design):
    """(vehicle, Simulation, note): the free metro vehicle on :func:`contact_element`, settled on
    the rails when the static solution succeeds (else it settles dynamically during ``settle``
    and ``note`` says so, otherwise ``note`` is None), rolling at ``cfg.speed`` from t = 0."""
    params = design.vehicle_params

    def build():
        return build_vehicle(params, design.body, options=BuildOptions(timestep=cfg.timestep, mode="free"),
                             actuators=design.actuators, sensors=design.sensors,
                             floor_points=floor_points(design.body))

    def rolling(vehicle):  # then roll at speed from the (settled) initial pose; a run resets to it
        return vehicle.with_initial_state(qvel=rolling_qvel(vehicle.model, vehicle.qpos0, [-cfg.speed, 0.0, 0.0],
                                                            wheelsets=[f"wheelset_{k}" for k in range(1, 5)],
                                                            radius=params.wheel_radius))

    note = None
    vehicle = build()
    try:  # settles on the rails (at rest)
        sim = Simulation(vehicle, force_elements=[contact_element(cfg, params)], start=rolling)
    except ModelError as exc:
        if "equilibrium" not in str(exc) and "preload" not in str(exc):
            raise
        vehicle = build()
        sim = Simulation(vehicle, force_elements=[contact_element(cfg, params)], settle=False, start=rolling)
        note = (f"static settling on the contact failed ({exc}); the vehicle settles dynamically during the "
                f"first {cfg.settle:g} s")
    return sim.vehicle, sim, note


def prepare_case(cfg: MetroCurveConfig, design, case: str, variant: str) -> PreparedCase:
    """One (case, variant) run, ready to run (:class:`~railflex.scenarios.pipeline.PreparedCase`):
    the rolling vehicle on the wheel-rail contact (:func:`rolling_simulation`, built afresh:
    the contact's state lives in its element), the controller with the case's faults, the
    duration and the recording; ``note`` is the settling note (or None)."""
    fs = cfg.output_rate_hz
    steps = int(round(1.0 / (fs * cfg.timestep)))
    record_every = max(1, steps // 2)
    vehicle, sim, note = rolling_simulation(cfg, design)
    ctl = make_controller(cfg, design, variant, case, vehicle)
    return PreparedCase(case=case, variant=variant, simulation=sim, inputs={"controller": ctl},
                        duration=float(cfg.duration), record_every=record_every, decimate=steps // record_every,
                        desc=f"metro-curve {case}/{variant}", active=ctl is not None, note=note)


def run(cfg: MetroCurveConfig, *, progress: bool = False, engine: str = "reference") -> Result:
    """Run every configured case and variant on ``engine`` ("reference" or "native",
    :func:`railflex.scenarios.pipeline.run_prepared`)."""
    check_engine(engine)
    design = build_design(cfg.control)
    params = design.vehicle_params
    fs = cfg.output_rate_hz
    start = int(round(cfg.settle * fs))
    runs, cases, timing, scene, settle_notes, lifted_runs = [], {}, [], None, [], []
    for case in cfg.cases:
        variants, variation, load_sums = {}, {}, {}
        for variant in cfg.variants:
            prep = prepare_case(cfg, design, case, variant)
            vehicle, note, ctl = prep.vehicle, prep.note, prep.inputs["controller"]
            if note and not settle_notes:
                settle_notes.append(note)
            try:
                out = run_prepared(prep, engine=engine, progress=progress)
            except DivergenceError as exc:
                raise _curve_divergence(cfg, exc) from None
            q_static = vehicle.qpos0[vehicle.mode_qadr]
            springs = [n for n in vehicle.output_names if n.startswith("air_spring") and n.endswith(".fz")]
            series = vehicle_series(vehicle, out, points=FLOOR_POINTS, fs=fs, element_outputs=springs,
                                    modal_reference=q_static)
            wheels = np.asarray(out["extra"]["wr.wheels"]).reshape(-1, 8, len(WHEEL_OUTPUTS))[: series.axis.size]
            q0 = float(np.mean(wheels[start:, :, 0]))
            safety = safety_outputs(wheels, static_wheel_load_n=q0, friction=cfg.friction)
            ch, units = dict(series.channels), dict(series.units)
            for name, i in WHEELS.items():
                ch[f"yq/{name}"] = safety["Y_over_Q"][:, i]
                units[f"yq/{name}"] = "1"
            series = Series(axis=series.axis, channels=ch, units=units)
            wrms, rms = floor_metrics(series, FLOOR_POINTS, start)
            active = ctl is not None
            force = stroke = None
            if active:
                force = float(np.abs(out["actuator_force"][start:]).max())
                stroke = float(np.ptp(out["actuator_stroke"][start:], axis=0).max() / 2.0)

            # EN 14363 processing: Y/Q as a sliding mean over 2 m of track, then its maximum
            yq = {name: float(np.abs(sliding_mean_over_distance(safety["Y_over_Q"][start:, i], fs, cfg.speed,
                                                                 distance=2.0)).max())
                  for name, i in WHEELS.items()}
            # the time each wheel spent lifted (Q below safety_outputs' q_min_n): its Y/Q is undefined
            # there (0 in the yq/ channels and the sliding mean), so the sliding mean alone can hide it
            lift = {name: float(np.count_nonzero(safety["lifted"][start:, i]) / fs) for name, i in WHEELS.items()}
            lifted_runs.extend(f"{case}/{variant} {name} {sec * 1e3:.0f} ms" for name, sec in lift.items() if sec > 0.0)
            wheel_load_sum = float(np.mean(np.sum(wheels[start:, :, 0], axis=1)))
            variants[variant] = variant_metrics(weighted_rms=wrms, rms=rms, actuator_force_max_n=force,
                                                actuator_stroke_max_m=stroke, y_over_q_max=yq,
                                                extra={"wheel_lift_s": lift, **hidden_vibration(out, start, rms)})
            load_sums[variant] = wheel_load_sum
            variation[variant] = {n.split(".")[0]: float(np.ptp(series[f"suspension/{n.replace('.', '/')}"][start:]))
                                  for n in springs}
            spectra = spectra_of(series, [f"floor/{p}/acc_z" for p in FLOOR_POINTS], fs, start=start, segment_s=4.0)
            runs.append(Run(case=case, variant=variant, series=series, spectra=spectra))
            timing.append(f"{case}/{variant} {cfg.duration / max(out['wall_time'], 1e-9):.1f}x")
            if scene is None:
                scene = _curve_scene(vehicle, series, cfg.exaggeration)
        cases[case] = {"variants": variants, "air_spring_force_variation_n": variation,
                       "nadal_limit": float(safety["nadal_limit"]), "mean_wheel_load_sum_n": load_sums,
                       "vehicle_weight_n": float(np.sum(vehicle.model.body_mass) * params.gravity)}
    # seed: under fault 1 each secondary spring force varies by only about +-180 N: the change
    # against the regular run (same track, same start) isolates the fault's share
    regular = {r.variant: r.series for r in runs if r.case == "regular"}
    for r in runs:
        if r.case != "regular" and r.variant in regular:
            ref = regular[r.variant]
            n = min(ref.axis.size, r.series.axis.size)
            delta = {}
            for name in r.series.names("suspension/air_spring"):
                d = r.series[name][start:n] - ref[name][start:n]
                delta[name.split("/")[1]] = float(np.abs(d).max())
            cases[r.case].setdefault("air_spring_force_change_vs_regular_n", {})[r.variant] = delta
    metrics = metrics_object("metro-curve", cases)
    notes = (f"Seed curve (R 250 m, 0.15 m cant) at {cfg.speed:g} m/s from s = 30 m, ERRI B176 '{cfg.level}', "
             f"wheel-rail contact S1002/UIC60; Y/Q (Nadal limit {float(safety['nadal_limit']):.2f} for mu = "
             f"{cfg.friction:g}, 70 deg flange) of wheelsets 1 and 3 from t = {cfg.settle:g} s. Actuator stroke: half "
             f"the peak-to-peak (free mode: no static reference). Faults: {cfg.fault_force_n / 1e3:g} kN, twisting "
             f"signs {twisting_signs(design)}. Real-time factors: " + ", ".join(timing) + "."
             + ("\n\n" + "; ".join(settle_notes) if settle_notes else "")
             + (f"\n\nWheels lifted (Q < {LIFT_LOAD_N / 1e3:g} kN; Y/Q undefined there, counted as 0 in its sliding mean; "
                f"``wheel_lift_s``): " + ", ".join(lifted_runs) + "." if lifted_runs else ""))
    return Result(scenario="metro-curve", config=cfg, metrics=metrics, runs=tuple(runs), scene=scene, notes=notes)


CURVE_RADIUS_M, CANT_M, CONTACT_BASE_M = 250.0, 0.15, 1.5  # Ref: railflex.track.seed_curve; 2 b0 of S1002/UIC60


def unbalanced_lateral_acceleration(speed: float, gravity: float = 9.81) -> float:
    """m/s^2 in the seed's arc: ``v^2 / R - g h / (2 b0)`` (cant h, contact base 2 b0);
    1.0 at the shipped 22.22 m/s."""
    return speed**2 / CURVE_RADIUS_M - gravity * CANT_M / CONTACT_BASE_M


def _curve_divergence(cfg, exc: DivergenceError) -> DivergenceError:
    """A divergence of the curve run with the physical reason when the speed is the cause.

    Measured (uncontrolled, ERRI B176 high): at 34 m/s (3.6 m/s^2 unbalanced) the inner wheel of
    wheelset 1 is unloaded (Q = 0) 11 % of the time from t = 1.5 s and the run completes; at
    40 m/s (5.4 m/s^2) the inner wheels of both bogies lift from t = 1.5 s, by t = 4.75 s seven of
    the eight wheels carry no load (the vehicle overturns off the rails) and the state diverges
    at about 4.6-5.1 s (MuJoCo: bad acceleration of a wheelset)."""
    a_q = unbalanced_lateral_acceleration(cfg.speed)
    if a_q <= 2.0:
        return exc
    hint = (f"{a_q:.1f} m/s^2 unbalanced lateral acceleration in the R {CURVE_RADIUS_M:g} m arc at {cfg.speed:g} m/s "
            f"(shipped 22.22 m/s: {unbalanced_lateral_acceleration(METRO_SPEED_M_S):.1f}): the inner wheels lift and "
            f"the vehicle overturns; lower speed")
    return DivergenceError(time_s=exc.time_s, cause=exc.cause, where=exc.where, timestep_s=exc.timestep_s, hint=hint,
                           details=dict(exc.details, hint=hint, unbalanced_lateral_acceleration_m_s2=a_q))


def _curve_scene(vehicle, series, exaggeration):
    """The vehicle scene with the track drawn along the car body's path (rails at +-0.7175 m)."""
    from dataclasses import replace

    scene = vehicle_scene(vehicle, exaggeration=exaggeration)
    x = series["pose/carbody/x"]
    y = series["pose/carbody/y"]
    path = np.column_stack([x, y, np.zeros_like(x)])[::20]
    d = np.gradient(path[:, :2], axis=0)
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
    normal = np.column_stack([-d[:, 1], d[:, 0], np.zeros(len(d))])
    return replace(scene, track=(path + 0.7175 * normal, path - 0.7175 * normal))
