"""Evaluation API for tuning loops: ``evaluate(scenario, params) -> metrics``.

An :class:`Evaluator` runs a tunable scenario (one whose registry entry names a pipeline:
``carbody-alone`` (seed 10.3.1), ``metro-straight`` (10.3.2.1), and any scenario registered
the same way, :mod:`railflex.scenarios.registry`) for one set of design parameters and returns
:class:`Metrics`. It runs nothing of its own: the design, the vehicles, the runs and the
per-case metrics are the scenario's pipeline functions (``build_design``, ``run_case``,
``linear_case``, ``stability_margins``), the same that ``railflex run`` calls, so an
evaluation gives the metrics of ``railflex run`` for the same configuration and variant.

It keeps what is expensive and does not change between calls:

- controller designs by the control configuration (LRU, ``max_designs``);
- built vehicles with their compiled MuJoCo model and Simulation, the linear vehicles, the
  plant models of the stability check and the excitation (LRU, ``max_simulations``): a new
  call only resets the MuJoCo data, the numba loop is compiled once per process.

Each call runs every configured case of the scenario with the evaluator's ``variant``
(the scenario's own ``variants`` field is not used). Nothing is written or recorded unless
asked (``record=True`` returns the merged run arrays). No global state: the caches live in the
evaluator (module-level :func:`evaluate` takes one, or builds a throw-away one). The reference
run sets no callbacks (the mjcf kernel calls ``mj_step`` from numba); the native engine
(``threads`` > 1 or ``engine="native"``) installs railflex's passive callback for its runs and
restores the previous one after them, so nothing is left set after a call.

Parameters (``params`` mapping): any configuration key of the scenario, dotted
(``"control.rate_hz"``, ``"duration"``, ``"seed"``, ``"control.mode_damping"``), value as a
Python value or TOML text. Short aliases of the control keys (:data:`SPECIAL_KEYS`):
``"mode_damping"`` (target damping per design mode), ``"observer_weights"`` (LQ observer
process-noise std per design mode, 6.17-6.18), ``"actuator_pairs"``, ``"sensor_pairs"``
(placement as (node_m, node_n) pairs; default: the body's node sets, seed 9.3.2).

:meth:`Evaluator.linear` evaluates the same parameters on the linearised vehicle in the
frequency domain (scenarios whose pipeline has ``linear_case``: metro-straight): about 0.1 s per
design once the vehicle is linearised, exact where the stacks do not saturate, with Davenport
peak estimates; a screen for tuning loops before the MuJoCo evaluation.

Public names: :class:`Metrics`, :class:`Evaluator`, :func:`evaluate`, :data:`SPECIAL_KEYS`,
:func:`supported`.
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from railflex.actuators.piezo import actuator_limits
from railflex.errors import ConfigError
from railflex.scenarios.config import apply_overrides
from railflex.scenarios.pipeline import BuildCache, check_engine, run_prepared, run_prepared_threads
from railflex.scenarios.registry import get_entry, tunable_names
from railflex.scenarios.result import FLOOR_POINTS
from railflex.scenarios.runner import resolve_config
from railflex.scenarios.vehicle_series import METRIC_FIELDS

__all__ = ["Metrics", "Evaluator", "evaluate", "supported", "SPECIAL_KEYS", "VARIANTS"]

#: aliases of control keys accepted in ``params``
SPECIAL_KEYS = {"mode_damping": "control.mode_damping", "observer_weights": "control.observer_weights",
                "actuator_pairs": "control.actuator_pairs", "sensor_pairs": "control.sensor_pairs"}
VARIANTS = ("observer", "full_state", "uncontrolled")


def supported() -> list[str]:
    """The tunable scenarios (registry entries with a pipeline)."""
    return tunable_names()


@dataclass(frozen=True)
class Metrics:
    """Result of one evaluation.

    comfort : mean ISO 2631 Wk weighted RMS of a_z over the chosen floor points and cases, m/s^2.
    force_max_n : largest actuator force over cases (after ``settle``), N.
    stroke_max_m : largest dynamic actuator stroke, m.
    force_rms_n, stroke_rms_m : RMS over time and actuators (mean square averaged over
        cases), N and m.
    per_case : {case: the scenario's variant metrics (``weighted_rms``, ``rms``,
        ``actuator_force_max_n``, ``actuator_stroke_max_m``, ``actuator_force_rms_n``,
        ``actuator_stroke_rms_m``, ...) plus ``"rtf"``}.
    sim_s, wall_s : simulated time (all cases) and wall time of the MuJoCo runs, s.
    runs : the merged run arrays per case when ``record=True``, else empty.
    """

    comfort: float
    force_max_n: float
    stroke_max_m: float
    force_rms_n: float
    stroke_rms_m: float
    per_case: dict
    sim_s: float
    wall_s: float
    runs: dict = field(default_factory=dict, repr=False, compare=False)

    def as_dict(self) -> dict:
        return {"comfort": self.comfort, "force_max_n": self.force_max_n, "stroke_max_m": self.stroke_max_m,
                "force_rms_n": self.force_rms_n, "stroke_rms_m": self.stroke_rms_m, "per_case": self.per_case,
                "sim_s": self.sim_s, "wall_s": self.wall_s}


def _toml_text(value) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(json.dumps(v) if isinstance(v, str) else _toml_text(v) for v in value) + "]"
    if isinstance(value, (np.integer, int)):
        return str(int(value))
    return repr(float(value))


class Evaluator:
    """Cached evaluations of one tunable scenario (see the module docstring).

    Parameters
    ----------
    scenario : a tunable scenario name (:func:`supported`).
    base : configuration dataclass of the scenario, or None for the shipped TOML.
    variant : "observer" (ZRmB, default) or "full_state" (ZRoB) or "uncontrolled".
    points : floor points of the comfort objective (default: all nine).
    point_weights : weights of ``points`` (default equal).
    max_designs : controller designs kept (least recently used dropped): a tuning loop makes
        a new design per trial, so the cache must not grow with the number of calls.
    max_simulations : built vehicles, linear models and excitations kept (LRU).
    threads : the cases of one evaluation run at once on this many threads, on the native
        engine (:func:`railflex.scenarios.pipeline.run_prepared_threads`: plain ``mj_step`` with
        railflex's forces inside it, the compiled loops without the GIL; the metrics equal the
        reference loop's to ~1e-10 relative and equal the same native runs one by one exactly).
        Default 1: one by one on ``engine``.
    engine : "reference" (default with one thread: the Simulation's compiled loop) or "native";
        more than one thread always runs native.
    """

    def __init__(self, scenario: str, base=None, *, variant: str = "observer", points: Sequence[str] | None = None,
                 point_weights: Sequence[float] | None = None, max_designs: int = 16,
                 max_simulations: int = 8, threads: int = 1, engine: str | None = None) -> None:
        entry = get_entry(scenario)
        if not entry.pipeline:
            raise ConfigError(f"scenario: expected a tunable scenario (one of {supported()}), got '{scenario}'")
        if variant not in VARIANTS:
            raise ConfigError(f"variant: expected one of {list(VARIANTS)}, got '{variant}'")
        self.scenario = scenario
        self.pipeline = entry.pipeline_module()
        self.variant = variant
        self.base = base if base is not None else resolve_config(scenario)
        if not isinstance(self.base, entry.config_type()):
            raise ConfigError(f"base: expected {entry.config_type().__name__}, got {type(self.base).__name__}")
        self.points = tuple(points) if points else tuple(FLOOR_POINTS)
        bad = [p for p in self.points if p not in FLOOR_POINTS]
        if bad:
            raise ConfigError(f"points: expected names from {list(FLOOR_POINTS)}, got {bad}")
        w = np.ones(len(self.points)) if point_weights is None else np.asarray(point_weights, float)
        if w.shape != (len(self.points),) or np.any(w < 0) or w.sum() <= 0:
            raise ConfigError(f"point_weights: expected {len(self.points)} non-negative weights, got {point_weights}")
        self.point_weights = w / w.sum()
        if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
            raise ConfigError(f"threads: expected an integer >= 1, got {threads!r}")
        self.threads = int(threads)
        if engine is not None:
            check_engine(engine)
            if engine == "reference" and self.threads > 1:
                raise ConfigError(f"engine: threads = {self.threads} run on the native engine, got 'reference'")
        self.engine = engine or ("native" if self.threads > 1 else "reference")
        if self.engine == "native" and not hasattr(self.pipeline, "prepare_case"):
            raise ConfigError(f"engine: the pipeline of '{scenario}' has no prepare_case (no native engine)")
        self.designs = BuildCache(max_designs)  # LRU: every tuning trial is a new design
        self.builds = BuildCache(max_simulations + 8)  # vehicles, linear models, plants, excitations
        self.calls = 0

    def cache_sizes(self) -> dict:
        return {"designs": len(self.designs), "builds": len(self.builds)}

    def config(self, params: Mapping | None = None):
        """The scenario configuration with the keys of ``params`` applied (aliases resolved)."""
        over = {SPECIAL_KEYS.get(k, k): _toml_text(v) for k, v in (params or {}).items()}
        return apply_overrides(self.base, over) if over else self.base

    def design(self, params: Mapping | None = None):
        """The scenario's design (its pipeline's ``build_design``) for ``params``; cached by
        the control configuration."""
        return self._design(self.config(params))

    def _design(self, cfg):
        return self.designs.get(cfg.control, lambda: self.pipeline.build_design(cfg))

    # ------------------------------------------------------------------------------ evaluate
    def __call__(self, params: Mapping | None = None, *, record: bool = False) -> Metrics:
        """Run every configured case of the scenario for ``params`` (see the module docstring)."""
        cfg = self.config(params)
        design = self._design(cfg)
        per_case, runs, wall, sim_s = {}, {}, 0.0, 0.0
        if hasattr(self.pipeline, "prepare_case"):  # prepared here, run (on the threads), finished here
            # without record only the metrics: the run arrays and series they are made of (the
            # other channels' FIR decimation and series were a sixth of a metro evaluation)
            lean = not record
            filtered = METRIC_FIELDS if lean else None
            preps = [self.pipeline.prepare_case(cfg, design, case, self.variant, cache=self.builds)
                     for case in cfg.cases]
            if self.engine == "native":
                outs = run_prepared_threads(preps, self.threads, filtered=filtered)
            else:
                outs = [run_prepared(p, filtered=filtered) for p in preps]
            results = [self.pipeline.finish_case(cfg, p, o, metrics_only=lean) for p, o in zip(preps, outs)]
        else:
            results = [self.pipeline.run_case(cfg, design, case, self.variant, cache=self.builds)
                       for case in cfg.cases]
        for case, r in zip(cfg.cases, results):
            m = dict(r.metrics)
            m["rtf"] = cfg.duration / max(r.arrays["wall_time"], 1e-12)
            per_case[case] = m
            wall += r.arrays["wall_time"]
            sim_s += cfg.duration
            if record:
                runs[case] = r.arrays
        self.calls += 1
        return self._metrics(per_case, sim_s=sim_s, wall_s=wall, runs=runs)

    def _metrics(self, per_case: dict, *, sim_s: float, wall_s: float, runs=None) -> Metrics:
        """Metrics of the per-case metrics: comfort of the weighted points averaged over the
        cases, peaks the largest, RMS values as the root of the mean square over cases."""
        def case_values(key):
            return [m.get(key) or 0.0 for m in per_case.values()]

        comfort = [float(np.dot(self.point_weights, [m["weighted_rms"][p] for p in self.points]))
                   for m in per_case.values()]
        return Metrics(comfort=float(np.mean(comfort)), force_max_n=float(max(case_values("actuator_force_max_n"))),
                       stroke_max_m=float(max(case_values("actuator_stroke_max_m"))),
                       force_rms_n=float(np.sqrt(np.mean(np.square(case_values("actuator_force_rms_n"))))),
                       stroke_rms_m=float(np.sqrt(np.mean(np.square(case_values("actuator_stroke_rms_m"))))),
                       per_case=per_case, sim_s=sim_s, wall_s=wall_s, runs=runs or {})

    def force_limit_n(self, params: Mapping | None = None) -> float:
        """The smallest blocked force of the design's actuators (N): the saturation limit."""
        return float(actuator_limits(list(self.design(params).actuators))["max_force"].min())

    # ------------------------------------------------------------------ frequency domain
    def linear(self, params: Mapping | None = None) -> Metrics:
        """The same evaluation on the linearised vehicle in the frequency domain (the
        pipeline's ``linear_case``: floor PSDs for the configured track spectrum, the runtime
        controller chain as continuous states, no sampling, no voltage limits). Comfort,
        force and stroke RMS as in :meth:`__call__`; the peaks are Davenport's expected maxima
        of a Gaussian response over ``duration - settle``
        (:meth:`~railflex.ride.RidePSD.expected_peak`). Exact for a loop that does not
        saturate (tests/test_tuning_evaluate.py compares it with :meth:`__call__`); a design
        whose predicted peak force exceeds the stacks' limit will saturate in the time domain.
        ``sim_s`` is 0 and ``wall_s`` the time of the evaluation."""
        linear_case = getattr(self.pipeline, "linear_case", None)
        if linear_case is None:
            raise ConfigError(f"linear: expected a scenario with a frequency-domain model (track input), "
                              f"got '{self.scenario}'")
        t0 = time.perf_counter()
        cfg = self.config(params)
        design = self._design(cfg)
        span = cfg.duration - cfg.settle
        per_case = {}
        for case in cfg.cases:
            res = linear_case(cfg, design, case, self.variant, cache=self.builds)
            w, r = res.rms(), res.rms(weighting=None)
            m: dict[str, Any] = {"weighted_rms": {p: w[p] for p in self.points}, "rms": {p: r[p] for p in self.points},
                 "actuator_force_max_n": None, "actuator_stroke_max_m": None,
                 "actuator_force_rms_n": None, "actuator_stroke_rms_m": None, "rtf": None}
            if self.variant != "uncontrolled":
                fr, sr = res.force_rms(), res.stroke_rms()
                m.update(actuator_force_max_n=float(res.expected_peak("force", span).max()),
                         actuator_stroke_max_m=float(res.expected_peak("stroke", span).max()),
                         actuator_force_rms_n=float(np.sqrt(np.mean(fr**2))),
                         actuator_stroke_rms_m=float(np.sqrt(np.mean(sr**2))))
            per_case[case] = m
        self.calls += 1
        return self._metrics(per_case, sim_s=0.0, wall_s=time.perf_counter() - t0)

    # ----------------------------------------------------------------------------- stability
    def stability_margins(self, params: Mapping | None = None, *, plants: Sequence[str] = ("nominal", "stiff1",
                          "stiff2", "lowered"), sampled: bool = True) -> dict[str, float]:
        """Closed-loop stability margin -max Re(s) (1/s, > 0 stable) of the design of ``params``
        on each plant variant's linear modal model (the pipeline's ``stability_margins``; seed
        10.3: the controller designed on the nominal car runs on every variant). ``sampled``:
        the sampled-data loop of the runtime controller as implemented, else the continuous
        loop."""
        cfg = self.config(params)
        design = self._design(cfg)
        return self.pipeline.stability_margins(cfg, design, self.variant, plants=plants, sampled=sampled,
                                               cache=self.builds)


def evaluate(scenario: str, params: Mapping | None = None, *, evaluator: Evaluator | None = None,
             record: bool = False, base=None, variant: str = "observer", points: Sequence[str] | None = None,
             point_weights: Sequence[float] | None = None) -> Metrics:
    """Evaluate ``scenario`` for ``params`` (see the module docstring).

    Pass the same ``evaluator`` (an :class:`Evaluator` of that scenario) to reuse its
    compiled models across calls; without one a fresh evaluator is built (and dropped) from
    ``base``, ``variant``, ``points`` and ``point_weights``.
    """
    if evaluator is None:
        evaluator = Evaluator(scenario, base, variant=variant, points=points, point_weights=point_weights)
    elif evaluator.scenario != scenario:
        raise ConfigError(f"evaluator: built for '{evaluator.scenario}', asked for '{scenario}'")
    return evaluator(params, record=record)
