"""``metro-straight`` (seed 10.3.2.1): the metro vehicle on straight track, 80 km/h, DB high.

Full vehicle (car body with 17 modes + 12 FRMs on two bogies, kinematic track input with
vertical profile, cross-level and alignment from synthetic ERRI B176 "high"
irregularities), v = 22.22 m/s, 36 s. Variants: ``uncontrolled``, ``full_state`` (state
feedback on the true modal states, ZRoB) and ``observer`` (reduced-order LQ observer,
ZRmB). Cases: the six plants ``nominal``, ``stiff1``, ``stiff2``, ``lowered``, ``load50``,
``load100``; the controller is always the one designed on the nominal empty car
(:mod:`railflex.scenarios.metro_common`). Metrics at the nine floor points: ISO 2631 Wk
weighted and plain RMS of a_z, peak actuator force and (dynamic) stroke; spectra at every
point.

The passenger cases add the 45 standing passengers as bodies with a compiled floor-attachment
force element (:mod:`railflex.passengers.bodies`), so they also run in the compiled loop.

Measured (36 s, seed 1, 1 ms step, ISO 2631 Wk weighted RMS of a_z in m/s^2, uncontrolled ->
ZRoB / ZRmB; 1.2 m actuator spans, :mod:`railflex.carbody.metro_fe`; anti-roll bars of
:func:`railflex.mjcf.parameters.metro_params`): nominal mid_centre 0.134 -> 0.066 / 0.069
(-51 / -49 %), mid sides 0.197 / 0.201 -> 0.104 / 0.108 and 0.111 / 0.115 (-47 / -43 %), bogie 1
centre 0.097 -> 0.094 / 0.094, bogie 1 sides 0.157 / 0.167 -> 0.118 / 0.129 and 0.123 / 0.134
(-24 / -21 %), bogie 2 centre 0.088 -> 0.086 / 0.086, bogie 2 sides 0.162 / 0.160 -> 0.117 /
0.116 and 0.124 / 0.122 (-28 / -23 %). Against the seed: mid-car gains more than its "up to
about 35 %"; over bogie 1 the centre is unchanged as in the seed, but the side points gain like
those over bogie 2; over bogie 2 the seed finds a gain like mid-car, we find it only at the side
points (torsion, distortion), not at the centre: our car body's first vertical bending has its
nodes at x = -5.4 / +5.4 m, just inboard of the bogie pivots (+-6.3 m), and 0.19 of its mid-car
amplitude at both pivots, so the elastic share over the bogie centres is small (8-10 % of their
weighted power at 7-11 Hz, ``railflex ride-psd``); the seed's end car is evidently far more
asymmetric. (Measured on the FE model: a heavier cab and front end move the node onto bogie 1
but raise the amplitude over bogie 2 only to 0.24, and the controlled runs got worse; see
:mod:`railflex.carbody.metro_fe`.) The 12 stacks saturate (peak 25.4 kN in every controlled
run but stiff2; the seed: < 10 kN with observer, < 25 kN without; the linear design asks 7-17
kN RMS per stack, see :mod:`railflex.scenarios.metro_common`); peak dynamic stroke 65 / 66 um
(seed < 100 um).

Time step (12 s, nominal): 0.25 and 1 ms give the same weighted RMS at all nine points within
0.0004 m/s^2 (0.3 %), uncontrolled and ZRoB (with the earlier anti-roll bars 0.125-1 ms agreed
within 0.5 %), so 1 ms is the default (with the floor accelerations recorded at 1 kHz as
two-interval means, :func:`railflex.scenarios.vehicle_common.interval_mean_acceleration`, and
decimated to 500 Hz). An earlier note found the saturated controlled runs 1.3-7.6 % apart
between 0.25 and 1 ms: that was the point-sampled accelerations folding the actuators'
zero-order-hold harmonics into the comfort band, not the integration.

Plant variants (36 s, same controller, designed on the nominal empty car; mid_centre / mid_left,
uncontrolled -> ZRoB / ZRmB): stiff1 0.099 -> 0.066 / 0.068, 0.132 -> 0.099 / 0.119 (works;
the observer less at the mid-car side walls); stiff2 0.067 -> 0.061 / 0.062, 0.088 -> 0.073 /
0.075, every point over the bogies within -2..0 % (seed: "no gain, no harm"; the stacks stay
below 16.3 / 19.9 kN); lowered 0.159 -> 0.080 / 0.081, 0.179 -> 0.156 / 0.150 (works mid-car,
and over bogie 2 better than the nominal, centre -14 % against -3 %: the seed's "sometimes
better than nominal"); load50 0.049 -> 0.045 / 0.046, 0.109 -> 0.080 / 0.085 and load100
0.036 -> 0.035 / 0.036, 0.086 -> 0.068 / 0.072 (the passengers already damp the bending; the
side points, torsion and distortion, still gain). The controller reads
each variant's modes in the nominal basis by a signed permutation
(:func:`railflex.scenarios.metro_common.plant_basis`,
:func:`railflex.scenarios.vehicle_common.modal_basis_map`); the sampled closed loops of all
four car bodies are stable (stability margin 1.68 / 1.80 / 1.94 / 1.57 1/s, nominal / stiff1
/ stiff2 / lowered, :meth:`railflex.tuning.evaluate.Evaluator.stability_margins`). An
earlier least-squares basis map made stiff2 limit-cycle at the side walls (mid_left 1.3 m/s^2).
The whole study (6 cases x 3 variants x 36 s, with recording and figures) takes about 2 min.

Force-budgeted design (``control.mode_damping``, found with the frequency-domain evaluation
``railflex tune metro-straight --linear`` / :meth:`railflex.tuning.evaluate.Evaluator.linear`
and checked here, nominal, 36 s, ZRmB): bending 30 %, distortion and torsion 4 % -> peak force
12.1 kN, stroke 27 um, mid_centre -50 %, mid sides -30 %, bogie sides -7..-9 %, bogie centres
-3 / -4 % (the seed's pattern over bogie 1 and its force scale); 30 / 6 / 6 % -> 20.4 kN,
mid sides -37 %, bogie sides -12..-14 %. The bending loop costs under 1 kN RMS; torsion and
distortion are what the stacks cannot afford at 30 %.

Frequency domain (``railflex ride-psd``, :mod:`railflex.scenarios.metro_ride`; the linearised
vehicle reproduces these uncontrolled weighted RMS values within 2 % at the centre points and
4 % for the left/right means): the balance of the two
bands mid-car is set by the shortest track wavelength, which the seed does not state (1-150 m
here: 81 % of mid_centre's weighted power at 7-11 Hz; 3-150 m: 8 %, mid_centre 0.058 m/s^2 and
no control gain), and the side points and the stack demand by the cross-level channel through
the anti-roll bars (see that module for the measured sensitivities).

Public names: :class:`MetroStraightConfig`, :class:`MetroTrackConfig`, :func:`run`,
:func:`run_metro_case`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from railflex.errors import ConfigError
from railflex.scenarios.config import param
from railflex.scenarios.metro_common import MetroControlConfig, check_run_timing, metro_case_vehicle, metro_controller, metro_design
from railflex.scenarios.result import FLOOR_POINTS, Result, Run, Series, metrics_object, variant_metrics
from railflex.scenarios.signals import spectra_of
from railflex.scenarios.vehicle_common import floor_metrics, run_chunked, track_input, vehicle_scene, vehicle_series

__all__ = ["MetroStraightConfig", "MetroTrackConfig", "run", "run_metro_case"]

Variant = Literal["uncontrolled", "full_state", "observer"]
Case = Literal["nominal", "stiff1", "stiff2", "lowered", "load50", "load100"]


@dataclass(frozen=True)
class MetroTrackConfig:
    """Straight track, synthetic ERRI B176 irregularities."""

    level: Literal["low", "high"] = "high"
    speed: float = param(22.22, gt=0.0, le=60.0, unit="m/s", doc="80 km/h")
    channels: tuple[Literal["vertical", "cross-level", "alignment"], ...] = ("vertical", "cross-level", "alignment")
    wavelength_min_m: float = param(1.0, gt=0.0, unit="m")
    wavelength_max_m: float = param(150.0, gt=0.0, unit="m")


@dataclass(frozen=True)
class MetroStraightConfig:
    """Configuration of ``metro-straight`` (shipped: configs/metro-straight.toml)."""

    duration: float = param(36.0, gt=0.0, le=600.0, unit="s")
    settle: float = param(2.0, ge=0.0, unit="s", doc="start-up excluded from the metrics")
    seed: int = param(1, ge=0)
    cases: tuple[Case, ...] = ("nominal", "stiff1", "stiff2", "lowered", "load50", "load100")
    variants: tuple[Variant, ...] = ("uncontrolled", "full_state", "observer")
    timestep: float = param(1e-3, gt=0.0, le=1e-3, unit="s", doc="MuJoCo time step")
    output_rate_hz: float = param(500.0, ge=200.0, le=2000.0, unit="Hz")
    exaggeration: float = param(100.0, gt=0.0, doc="deformation scale of the 3D view")
    track: MetroTrackConfig = param(MetroTrackConfig())
    control: MetroControlConfig = param(MetroControlConfig())

    def validate(self) -> None:
        check_run_timing(self)
        per = 1.0 / (self.control.rate_hz * self.timestep)
        if abs(per - round(per)) > 1e-6:
            raise ConfigError(f"control.rate_hz: expected 1/(k timestep) for an integer k, got {self.control.rate_hz:g}")


def run_metro_case(cfg, design, case: str, variant: str, *, track, progress: bool, desc: str,
                   options=None, faults=(), point_forces=None, element_filter=None, body=None):
    """One (case, variant) run of the metro vehicle; returns (Series, metrics dict, vehicle, run
    arrays). ``body``: a car body replacing the case's (:func:`metro_case_vehicle`)."""
    from railflex.mjcf.build import BuildOptions
    from railflex.mjcf.simulate import Simulation

    fs = cfg.output_rate_hz
    steps = int(round(1.0 / (fs * cfg.timestep)))
    record_every = max(1, steps // 2)
    options = options or BuildOptions(timestep=cfg.timestep)
    vehicle, externals, _ = metro_case_vehicle(design, case, options=options, variant=variant, body=body)
    sim = Simulation(vehicle, force_elements=externals)
    kwargs = {"controller": metro_controller(design, cfg.control, variant, vehicle, faults=faults)}
    if track is not None:
        kwargs["track_input"] = track
    if point_forces is not None:
        kwargs["point_forces"] = point_forces
    out = run_chunked(sim, cfg.duration, progress=progress, desc=desc, record_every=record_every,
                      decimate=steps // record_every, **kwargs)
    q_static = vehicle.qpos0[vehicle.mode_qadr]
    keep = element_filter or (lambda n: n.startswith("air_spring") and n.endswith(".fz"))
    elements = [n for n in vehicle.output_names if keep(n)]
    series = vehicle_series(vehicle, out, points=FLOOR_POINTS, fs=fs, track=track, element_outputs=elements,
                            modal_reference=q_static)
    start = int(round(cfg.settle * fs))
    wrms, rms = floor_metrics(series, FLOOR_POINTS, start)
    force = stroke = None
    if variant in ("full_state", "observer") or faults:
        static = vehicle.act_G @ q_static
        force = float(np.abs(out["actuator_force"][start:]).max())
        stroke = float(np.abs(out["actuator_stroke"][start:] - static[None, :]).max())
        ch = dict(series.channels)
        for j, act in enumerate(vehicle.actuators):
            ch[f"actuator/{act.name}/stroke"] = ch[f"actuator/{act.name}/stroke"] - static[j]
        series = Series(axis=series.axis, channels=ch, units=series.units)
    else:  # actuators idle: do not clutter the results with zero traces
        ch = {k: v for k, v in series.channels.items() if not k.startswith("actuator/")}
        series = Series(axis=series.axis, channels=ch, units=series.units)
    metrics = variant_metrics(weighted_rms=wrms, rms=rms, actuator_force_max_n=force, actuator_stroke_max_m=stroke)
    return series, metrics, vehicle, out


def run(cfg: MetroStraightConfig, *, progress: bool = False) -> Result:
    """Run every configured case and variant (controller designed once, on the nominal car)."""
    design = metro_design(cfg.control)
    t = cfg.track
    trk, _ = track_input(spectrum=f"erri-b176-{t.level}", speed=t.speed, duration=cfg.duration, seed=cfg.seed,
                         channels=t.channels, wavelength_min_m=t.wavelength_min_m, wavelength_max_m=t.wavelength_max_m)
    fs = cfg.output_rate_hz
    start = int(round(cfg.settle * fs))
    runs, cases, timing, scene = [], {}, [], None
    for case in cfg.cases:
        variants = {}
        for variant in cfg.variants:
            series, m, vehicle, out = run_metro_case(cfg, design, case, variant, track=trk, progress=progress,
                                                     desc=f"metro-straight {case}/{variant}")
            variants[variant] = m
            spectra = spectra_of(series, [f"floor/{p}/acc_z" for p in FLOOR_POINTS], fs, start=start, segment_s=4.0)
            runs.append(Run(case=case, variant=variant, series=series, spectra=spectra))
            timing.append(f"{case}/{variant} {cfg.duration / max(out['wall_time'], 1e-9):.1f}x")
            if scene is None:
                scene = vehicle_scene(vehicle, exaggeration=cfg.exaggeration)
        cases[case] = {"variants": variants}
    metrics = metrics_object("metro-straight", cases)
    notes = (f"Straight track, ERRI B176 '{t.level}' ({', '.join(t.channels)}), v = {t.speed:g} m/s, {cfg.duration:g} s; "
             f"metrics from t = {cfg.settle:g} s. Controller on the nominal empty car: design modes "
             f"{design['modes']} ({', '.join(cfg.control.design_labels)}) to "
             f"{' / '.join(f'{z:.0%}' for z in cfg.control.damping())} damping, "
             f"LQ observer, {len(design['actuators'])} stack actuators, {len(design['sensors'])} strain sensors.\n\n"
             "Real-time factors of the MuJoCo runs: " + ", ".join(timing) + ".")
    return Result(scenario="metro-straight", config=cfg, metrics=metrics, runs=tuple(runs), scene=scene, notes=notes)
