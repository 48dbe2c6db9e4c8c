"""``carbody-alone`` (seed 10.3.1): the metro car body on its air springs, forced at the springs.

The car body stands on its four air springs, whose lower ends are fixed to the ground at
the bogie positions (no bogies). Vertical forces act at the four spring points: white noise
low-passed at ``cutoff_hz`` (10 Hz, 4th-order Butterworth), the same signal at bogie 2
delayed by the front-to-rear passing time ``t_i = 2 a / v``; 5 s. Two patterns (cases; the
seed's Bild 10.14/10.15 are lost, the patterns follow their names):

- ``bending``: all four springs in phase (left = right) -> bounce, pitch, vertical bending;
- ``torsion``: left and right in opposition, bogie 2 with the opposite sign of bogie 1
  -> roll and the car body's torsion / diagonal distortion.

Variants: ``uncontrolled``, ``full_state`` (ZRoB), ``observer`` (LQ observer, ZRmB), the
controller of :mod:`railflex.scenarios.metro_common`. Metrics at the nine floor points.

Pipeline (the functions ``railflex run`` and the tuning evaluator call): :func:`build_design`,
:func:`excitation`, :func:`run_case` (= :func:`prepare_case`, the run on an engine, :func:`finish_case`),
:func:`stability_margins`.

Public names: :class:`CarbodyAloneConfig`, :func:`run`, :func:`spring_forces` and the pipeline
functions above.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.signal import butter, sosfilt

from railflex.constants import METRO_SPEED_M_S
from railflex.mjcf.build import BuildOptions
from railflex.scenarios import metro_common
from railflex.scenarios.config import param
from railflex.scenarios.metro_common import CaseRun, MetroControlConfig, MetroDesign, check_run_timing
from railflex.scenarios.pipeline import BuildCache, PreparedCase, check_engine, run_prepared
from railflex.scenarios.result import FLOOR_POINTS, Result, Run, Series, metrics_object
from railflex.scenarios.signals import spectra_of
from railflex.scenarios.vehicle_series import vehicle_scene

__all__ = ["CarbodyAloneConfig", "run", "spring_forces", "build_design", "excitation", "run_case", "prepare_case",
           "finish_case", "stability_margins"]

Variant = Literal["uncontrolled", "full_state", "observer"]
Pattern = Literal["bending", "torsion"]
# sign per air spring (1_left, 1_right, 2_left, 2_right) of the pattern
PATTERNS = {"bending": (1.0, 1.0, 1.0, 1.0), "torsion": (1.0, -1.0, -1.0, 1.0)}


@dataclass(frozen=True)
class CarbodyAloneConfig:
    """Configuration of ``carbody-alone`` (shipped: configs/carbody-alone.toml)."""

    duration: float = param(5.0, gt=0.0, le=600.0, unit="s", doc="seed: 5 s")
    settle: float = param(0.5, ge=0.0, unit="s", doc="start-up excluded from the metrics")
    seed: int = param(1, ge=0, doc="white-noise realisation")
    cases: tuple[Pattern, ...] = ("bending", "torsion")
    variants: tuple[Variant, ...] = param(("uncontrolled", "full_state", "observer"),
                                          doc="ZRoB = full_state, ZRmB = observer")
    force_rms_n: float = param(5000.0, gt=0.0, unit="N", doc="RMS of the force per air spring")
    cutoff_hz: float = param(10.0, gt=0.0, le=100.0, unit="Hz", doc="low-pass of the white noise")
    speed: float = param(METRO_SPEED_M_S, gt=0.0, unit="m/s", doc="for the delay t_i = 2 a / v of bogie 2")
    timestep: float = param(2.5e-4, gt=0.0, le=1e-3, unit="s")
    output_rate_hz: float = param(1000.0, ge=200.0, le=2000.0, unit="Hz")
    exaggeration: float = param(100.0, gt=0.0)
    control: MetroControlConfig = param(MetroControlConfig())

    def validate(self) -> None:
        check_run_timing(self)


def spring_forces(cfg: CarbodyAloneConfig, pattern: str, delay_s: float):
    """``point_forces(t) -> (N, 4, 3)`` N (world axes) of the pattern, and the noise w(t) grid."""
    fs = 2000.0
    n = int(np.ceil((cfg.duration + 1.0) * fs)) + 1
    tg = np.arange(n) / fs - 1.0  # one second of filter start-up before t = 0
    w = sosfilt(butter(4, cfg.cutoff_hz, fs=fs, output="sos"), np.random.default_rng(cfg.seed).standard_normal(n))
    w *= cfg.force_rms_n / np.sqrt(np.mean(w[tg >= 0] ** 2))
    signs = np.asarray(PATTERNS[pattern])

    def forces(t):
        t = np.asarray(t, dtype=float).reshape(-1)
        w1 = np.interp(t, tg, w, left=0.0)
        w2 = np.interp(t - delay_s, tg, w, left=0.0)
        out = np.zeros((t.size, 4, 3))
        out[:, 0, 2], out[:, 1, 2] = signs[0] * w1, signs[1] * w1
        out[:, 2, 2], out[:, 3, 2] = signs[2] * w2, signs[3] * w2
        return out

    return forces, tg, w


def build_design(cfg: CarbodyAloneConfig) -> MetroDesign:
    """The controller design of ``cfg.control`` on the nominal empty car body."""
    return metro_common.build_design(cfg.control)


def bogie_delay_s(cfg: CarbodyAloneConfig, design: MetroDesign) -> float:
    """s, the front-to-rear passing time ``t_i = 2 a / v`` of bogie 2."""
    return 2.0 * design.vehicle_params.bogie_semi_spacing / cfg.speed


def excitation(cfg: CarbodyAloneConfig, design: MetroDesign, case: str, *, cache: BuildCache | None = None) -> dict:
    """``{"point_forces": f}``: the spring forces of pattern ``case``."""
    delay = bogie_delay_s(cfg, design)

    def build():
        return spring_forces(cfg, case, delay)[0]

    key = ("forces", case, cfg.seed, cfg.duration, cfg.force_rms_n, cfg.cutoff_hz, delay)
    return {"point_forces": build() if cache is None else cache.get(key, build)}


def prepare_case(cfg: CarbodyAloneConfig, design: MetroDesign, case: str, variant: str, *,
                 cache: BuildCache | None = None) -> PreparedCase:
    """One (pattern, variant) run of the nominal car body on its air springs, ready to run
    (:func:`railflex.scenarios.metro_common.prepare_case`)."""
    return metro_common.prepare_case(cfg, design, "nominal", variant, excitation=excitation(cfg, design, case, cache=cache),
                                     options=BuildOptions(timestep=cfg.timestep, mode="carbody_alone"),
                                     desc=f"carbody-alone {case}/{variant}", cache=cache)


def finish_case(cfg: CarbodyAloneConfig, prep: PreparedCase, out, *, metrics_only: bool = False) -> CaseRun:
    """Series and metrics of the run arrays ``out`` of :func:`prepare_case`'s run
    (:func:`railflex.scenarios.metro_common.finish_case`; ``metrics_only``: the floor series only)."""
    return metro_common.finish_case(cfg, prep, out, metrics_only=metrics_only)


def run_case(cfg: CarbodyAloneConfig, design: MetroDesign, case: str, variant: str, *,
             cache: BuildCache | None = None, progress: bool = False, engine: str = "reference") -> CaseRun:
    """One (pattern, variant) run of the nominal car body on its air springs, on ``engine``
    ("reference" or "native", :func:`railflex.scenarios.pipeline.run_prepared`)."""
    check_engine(engine)
    prep = prepare_case(cfg, design, case, variant, cache=cache)
    return finish_case(cfg, prep, run_prepared(prep, engine=engine, progress=progress))


def stability_margins(cfg: CarbodyAloneConfig, design: MetroDesign, variant: str, *, plants: Sequence[str],
                      sampled: bool = True, cache: BuildCache | None = None) -> dict[str, float]:
    """:func:`railflex.scenarios.metro_common.stability_margins` of the design."""
    return metro_common.stability_margins(design, variant, plants=plants, sampled=sampled, cache=cache)


def run(cfg: CarbodyAloneConfig, *, progress: bool = False, engine: str = "reference") -> Result:
    """Run every configured pattern and variant on ``engine`` ("reference" or "native")."""
    check_engine(engine)
    design = build_design(cfg)
    delay = bogie_delay_s(cfg, design)
    fs = cfg.output_rate_hz
    start = int(round(cfg.settle * fs))
    cache = BuildCache(max_items=4)
    runs, scene, timing = [], None, []
    cases: dict[str, dict] = {}
    for case in cfg.cases:
        forces = excitation(cfg, design, case, cache=cache)["point_forces"]
        variants = {}
        for variant in cfg.variants:
            r = run_case(cfg, design, case, variant, cache=cache, progress=progress, engine=engine)
            series, m, vehicle, out = r.series, r.metrics, r.vehicle, r.arrays
            t = series.axis
            f = forces(t)
            ch = dict(series.channels)
            ch["excitation/force_bogie1_left"] = f[:, 0, 2]
            ch["excitation/force_bogie2_left"] = f[:, 2, 2]
            units = dict(series.units, **{"excitation/force_bogie1_left": "N", "excitation/force_bogie2_left": "N"})
            series = Series(axis=t, channels=ch, units=units)
            variants[variant] = m
            spectra = spectra_of(series, [f"floor/{p}/acc_z" for p in FLOOR_POINTS], fs, start=start, segment_s=2.0)
            runs.append(Run(case=case, variant=variant, series=series, spectra=spectra))
            timing.append(f"{case}/{variant} {cfg.duration / max(out['wall_time'], 1e-9):.1f}x")
            if scene is None:
                scene = vehicle_scene(vehicle, exaggeration=cfg.exaggeration)
        cases[case] = {"variants": variants}
    metrics = metrics_object("carbody-alone", cases)
    notes = (f"Car body on its air springs (ground-fixed), vertical spring forces: white noise low-passed at "
             f"{cfg.cutoff_hz:g} Hz, {cfg.force_rms_n:g} N RMS per spring, bogie 2 delayed by {delay:.3f} s "
             f"(2a / v, v = {cfg.speed:g} m/s); patterns: bending (all in phase), torsion (left/right and "
             f"bogie 1/2 opposed). Real-time factors: " + ", ".join(timing) + ".")
    return Result(scenario="carbody-alone", config=cfg, metrics=metrics, runs=tuple(runs), scene=scene, notes=notes)
