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
two-interval means, :func:`railflex.mjcf.chunked.interval_mean_acceleration`, and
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
:func:`railflex.flexbody.basis.modal_basis_map`); the sampled closed loops of all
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

Pipeline (the functions ``railflex run``, the tuning evaluator, ``ride-psd`` and the
benchmarks call): :func:`build_design`, :func:`excitation`, :func:`run_case` (= :func:`prepare_case`, the run
on an engine, :func:`finish_case`), :func:`linear_vehicle`, :func:`track_psd`, :func:`linear_case`,
:func:`stability_margins`.

Public names: :class:`MetroStraightConfig`, :class:`MetroTrackConfig`, :func:`run` and the
pipeline functions above.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

from railflex.constants import METRO_SPEED_M_S, TRACK_WAVELENGTH_MAX_M, TRACK_WAVELENGTH_MIN_M
from railflex.mjcf.build import BuildOptions
from railflex.mjcf.track_excitation import track_input
from railflex.ride import ride_psd, track_state_space
from railflex.scenarios import metro_common
from railflex.scenarios.checks import check_band
from railflex.scenarios.config import param
from railflex.scenarios.metro_common import (
    CaseRun,
    MetroControlConfig,
    MetroDesign,
    check_run_timing,
    metro_linear_loop,
)
from railflex.scenarios.pipeline import BuildCache, PreparedCase, check_engine, run_prepared
from railflex.scenarios.result import FLOOR_POINTS, Result, Run, metrics_object
from railflex.scenarios.signals import spectra_of
from railflex.scenarios.vehicle_series import vehicle_scene

__all__ = ["MetroStraightConfig", "MetroTrackConfig", "run", "build_design", "excitation", "run_case", "prepare_case",
           "finish_case", "linear_vehicle",
           "track_psd", "linear_case", "stability_margins"]

Variant = Literal["uncontrolled", "full_state", "observer"]
Case = Literal["nominal", "stiff1", "stiff2", "lowered", "load50", "load100"]


@dataclass(frozen=True)
class MetroTrackConfig:
    """Straight track, synthetic ERRI B176 irregularities."""

    level: Literal["low", "high"] = param("high", doc="DB high = ERRI B176 'high' (very poor track)")
    speed: float = param(METRO_SPEED_M_S, gt=0.0, le=60.0, unit="m/s", doc="80 km/h")
    channels: tuple[Literal["vertical", "cross-level", "alignment"], ...] = ("vertical", "cross-level", "alignment")
    wavelength_min_m: float = param(TRACK_WAVELENGTH_MIN_M, gt=0.0, unit="m")
    wavelength_max_m: float = param(TRACK_WAVELENGTH_MAX_M, gt=0.0, unit="m")

    @property
    def spectrum(self) -> str:
        """The irregularity spectrum's name (railflex.track.irregularities)."""
        return f"erri-b176-{self.level}"

    def validate(self) -> None:
        check_band("track.", "wavelength_min_m", self.wavelength_min_m, "wavelength_max_m", self.wavelength_max_m, "m")


@dataclass(frozen=True)
class MetroStraightConfig:
    """Configuration of ``metro-straight`` (shipped: configs/metro-straight.toml)."""

    duration: float = param(36.0, gt=0.0, le=600.0, unit="s", doc="seed: 36 s")
    settle: float = param(2.0, ge=0.0, unit="s", doc="start-up excluded from the metrics")
    seed: int = param(1, ge=0, doc="random phases of the track irregularities")
    cases: tuple[Case, ...] = ("nominal", "stiff1", "stiff2", "lowered", "load50", "load100")
    variants: tuple[Variant, ...] = param(("uncontrolled", "full_state", "observer"),
                                          doc="full_state = ZRoB, observer = ZRmB (LQ observer)")
    timestep: float = param(1e-3, gt=0.0, le=1e-3, unit="s", doc="MuJoCo time step")
    output_rate_hz: float = param(500.0, ge=200.0, le=2000.0, unit="Hz",
                                  doc="recorded samples (recorded at 1 kHz, interval means, FIR-decimated)")
    exaggeration: float = param(100.0, gt=0.0, doc="deformation scale of the 3D view")
    track: MetroTrackConfig = param(MetroTrackConfig())
    control: MetroControlConfig = param(MetroControlConfig())

    def validate(self) -> None:
        check_run_timing(self)


def build_design(cfg: MetroStraightConfig) -> MetroDesign:
    """The controller design of ``cfg.control`` on the nominal empty car body."""
    return metro_common.build_design(cfg.control)


def excitation(cfg: MetroStraightConfig, design: MetroDesign, case: str, *, cache: BuildCache | None = None) -> dict:
    """``{"track_input": KinematicTrack}``: the synthetic irregularities of ``cfg.track`` (the
    same for every case)."""
    t = cfg.track

    def build():
        return track_input(spectrum=t.spectrum, speed=t.speed, duration=cfg.duration, seed=cfg.seed,
                           channels=t.channels, wavelength_min_m=t.wavelength_min_m,
                           wavelength_max_m=t.wavelength_max_m)[0]

    track = build() if cache is None else cache.get(("track", cfg.seed, cfg.duration, t), build)
    return {"track_input": track}


def prepare_case(cfg: MetroStraightConfig, design: MetroDesign, case: str, variant: str, *,
                 cache: BuildCache | None = None) -> PreparedCase:
    """One (case, variant) run on the irregular straight track, ready to run
    (:func:`railflex.scenarios.metro_common.prepare_case`)."""
    return metro_common.prepare_case(cfg, design, case, variant, excitation=excitation(cfg, design, case, cache=cache),
                                     options=BuildOptions(timestep=cfg.timestep),
                                     desc=f"metro-straight {case}/{variant}", cache=cache)


def finish_case(cfg: MetroStraightConfig, prep: PreparedCase, out, *, metrics_only: bool = False) -> CaseRun:
    """Series and metrics of the run arrays ``out`` of :func:`prepare_case`'s run
    (:func:`railflex.scenarios.metro_common.finish_case`; ``metrics_only``: the floor series only)."""
    return metro_common.finish_case(cfg, prep, out, metrics_only=metrics_only)


def run_case(cfg: MetroStraightConfig, design: MetroDesign, case: str, variant: str, *,
             cache: BuildCache | None = None, progress: bool = False, engine: str = "reference") -> CaseRun:
    """One (case, variant) run on the irregular straight track, on ``engine`` ("reference" or
    "native", :func:`railflex.scenarios.pipeline.run_prepared`)."""
    check_engine(engine)
    prep = prepare_case(cfg, design, case, variant, cache=cache)
    return finish_case(cfg, prep, run_prepared(prep, engine=engine, progress=progress))


def linear_vehicle(cfg: MetroStraightConfig, design: MetroDesign, case: str, *, cache: BuildCache | None = None):
    """(vehicle, open-loop linear model) of one case: the vehicle of :func:`run_case`
    linearised about its static equilibrium with its track and actuator inputs
    (:func:`railflex.ride.track_state_space`); cached like the simulations."""
    cache = cache if cache is not None else BuildCache()
    options = BuildOptions(timestep=cfg.timestep)
    vehicle, sim = metro_common.case_simulation(design, case, options=options, cache=cache)
    open_loop = cache.get(("linear", case, options, design.placement),
                          lambda: track_state_space(vehicle, externals=sim.force_elements))
    return vehicle, open_loop


def track_psd(cfg: MetroStraightConfig, model):
    """:func:`railflex.ride.ride_psd` of a linear model on ``cfg.track``'s irregularities."""
    t = cfg.track
    return ride_psd(model, spectrum=t.spectrum, speed=t.speed, channels=t.channels,
                    wavelength_min_m=t.wavelength_min_m, wavelength_max_m=t.wavelength_max_m)


def linear_case(cfg: MetroStraightConfig, design: MetroDesign, case: str, variant: str, *,
                cache: BuildCache | None = None):
    """The same case on the linearised vehicle in the frequency domain: a RidePSD of the
    runtime chain of ``variant`` closed around :func:`linear_vehicle`
    (:func:`railflex.scenarios.metro_common.metro_linear_loop`)."""
    vehicle, open_loop = linear_vehicle(cfg, design, case, cache=cache)
    return track_psd(cfg, metro_linear_loop(design, cfg.control, variant, vehicle, open_loop))


def stability_margins(cfg: MetroStraightConfig, design: MetroDesign, variant: str, *, plants: Sequence[str],
                      sampled: bool = True, cache: BuildCache | None = None) -> dict[str, float]:
    """:func:`railflex.scenarios.metro_common.stability_margins` of the design."""
    return metro_common.stability_margins(design, variant, plants=plants, sampled=sampled, cache=cache)


def run(cfg: MetroStraightConfig, *, progress: bool = False, engine: str = "reference") -> Result:
    """Run every configured case and variant (controller designed once, on the nominal car) on
    ``engine`` ("reference" or "native")."""
    check_engine(engine)
    design = build_design(cfg)
    t = cfg.track
    fs = cfg.output_rate_hz
    start = int(round(cfg.settle * fs))
    cache = BuildCache(max_items=4)  # the track and the case being run
    runs, timing, scene = [], [], None
    cases: dict[str, dict] = {}
    for case in cfg.cases:
        variants = {}
        for variant in cfg.variants:
            r = run_case(cfg, design, case, variant, cache=cache, progress=progress, engine=engine)
            variants[variant] = r.metrics
            spectra = spectra_of(r.series, [f"floor/{p}/acc_z" for p in FLOOR_POINTS], fs, start=start, segment_s=4.0)
            runs.append(Run(case=case, variant=variant, series=r.series, spectra=spectra))
            timing.append(f"{case}/{variant} {cfg.duration / max(r.arrays['wall_time'], 1e-9):.1f}x")
            if scene is None:
                scene = vehicle_scene(r.vehicle, exaggeration=cfg.exaggeration)
        cases[case] = {"variants": variants}
    metrics = metrics_object("metro-straight", cases)
    notes = (f"Straight track, ERRI B176 '{t.level}' ({', '.join(t.channels)}), v = {t.speed:g} m/s, {cfg.duration:g} s; "
             f"metrics from t = {cfg.settle:g} s. Controller on the nominal empty car: design modes "
             f"{list(design.modes)} ({', '.join(cfg.control.design_labels)}) to "
             f"{' / '.join(f'{z:.0%}' for z in cfg.control.damping())} damping, "
             f"LQ observer, {len(design.actuators)} stack actuators, {len(design.sensors)} strain sensors.\n\n"
             "Real-time factors of the MuJoCo runs: " + ", ".join(timing) + ".")
    return Result(scenario="metro-straight", config=cfg, metrics=metrics, runs=tuple(runs), scene=scene, notes=notes)
