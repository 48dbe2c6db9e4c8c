"""Controller tuning on Optuna: multi-objective, constrained, resumable (SQLite).

Objectives (all minimised), from :class:`railflex.tuning.evaluate.Evaluator` runs of the
MuJoCo vehicle with the runtime controller (or, with ``fidelity="linear"`` / ``--linear`` on
metro-straight, from :meth:`~railflex.tuning.evaluate.Evaluator.linear`, the frequency-domain
model: about 0.1 s per trial, exact where the stacks do not saturate):

1. ``comfort``: ISO 2631 Wk weighted RMS of a_z, weighted mean over the chosen floor points
   and the scenario's cases, m/s^2;
2. ``force``: RMS actuator force (over time and actuators), N;
3. ``stroke``: RMS dynamic actuator stroke, m.

RMS, not peaks: with the seed's 5 kN RMS spring forces the default design drives the
stacks into their voltage limit, so the peak force sits at the saturation force (25.4 kN,
measured) for almost every design and cannot rank them; the peaks are kept in the trial's
``peaks`` attribute.

Run identity: a study records the hash of its base configuration (the scenario's config with
the fixed ``--set`` values, :mod:`railflex.scenarios.identity`); continuing it with other
settings is refused with the differing keys named, so one Pareto front never mixes trials
of different configurations.

Constraint: closed-loop stability of the sampled-data loop (runtime controller as
implemented: rate, filters, observer) on every plant variant (nominal, stiff1, stiff2,
lowered; seed 10.3; variant modes sign-aligned to the nominal ones, see
:class:`~railflex.tuning.evaluate.Evaluator`): ``-min margin <= 0``. An unstable design is not simulated; it is
stored with its margins and placeholder objectives (see :data:`UNSTABLE_VALUES`) and never
enters the Pareto front.

Parameters: target damping per design mode (``damping_1..r``, 0.05-0.6), LQ observer
process-noise weight per design mode (``observer_weight_1..r``, log 0.1-10), observer
sensor SNR (``observer_snr``, log 10-1000), controller rate (``rate_hz`` among the rates
that divide the time step: 500, 1000, 2000 Hz). The first trial of a new study is the
shipped default design (Optuna's ``enqueue_trial``), so the front always holds a design at
least as good as the default; the summary says whether another design dominates it.

Why Optuna: multi-objective TPE with constraints, trial storage in SQLite with
``load_if_exists`` (resume by running the same command again), and a study format other
tools read. Parallel or multi-machine tuning is Optuna's own mode: start the same
``railflex tune ... --storage URL --study NAME`` in several processes or on several hosts
against one database (SQLite for a few local processes, PostgreSQL/MySQL across hosts);
each adds its ``--trials``. Start one first: the default design is enqueued by whichever
process finds the study empty. Sampler: TPE (multivariate) -- with tens of trials NSGA-II has not left its
first generation.

Public names: :func:`tune`, :func:`search_space`, :func:`pareto_summary`,
:func:`pareto_figure`, :func:`default_storage`, :data:`OBJECTIVES`.
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from railflex.errors import ConfigError, SimulationError
from railflex.scenarios.identity import config_differences, config_hash, flat_config

__all__ = ["tune", "search_space", "trial_params", "pareto_summary", "pareto_figure", "default_storage",
           "OBJECTIVES", "UNSTABLE_VALUES"]

OBJECTIVES = ("comfort", "force", "stroke")
UNSTABLE_VALUES = (1e3, 1e9, 1.0)  # placeholder objectives of an unstable (infeasible) design
RATES_HZ = (500.0, 1000.0, 2000.0)


def default_storage(out_dir: str | Path) -> str:
    """``sqlite:///OUT/study.db`` (the folder is created)."""
    p = Path(out_dir)
    p.mkdir(parents=True, exist_ok=True)
    return f"sqlite:///{(p / 'study.db').as_posix()}"


def search_space(n_modes: int, timestep: float) -> dict:
    """The parameter space as ``{name: (kind, low|choices, high, log)}``; rates that are not
    1/(k timestep) for an integer k are left out."""
    rates = tuple(r for r in RATES_HZ if abs(1.0 / (r * timestep) - round(1.0 / (r * timestep))) < 1e-6)
    space = {}
    for i in range(n_modes):
        space[f"damping_{i + 1}"] = ("float", 0.05, 0.6, False)
    for i in range(n_modes):
        space[f"observer_weight_{i + 1}"] = ("float", 0.1, 10.0, True)
    space["observer_snr"] = ("float", 10.0, 1000.0, True)
    space["rate_hz"] = ("categorical", rates, None, False)
    return space


def trial_params(values: Mapping, n_modes: int) -> dict:
    """Evaluator parameters of one trial's sampled values."""
    return {
        "mode_damping": [float(values[f"damping_{i + 1}"]) for i in range(n_modes)],
        "observer_weights": [float(values[f"observer_weight_{i + 1}"]) for i in range(n_modes)],
        "control.observer_snr": float(values["observer_snr"]),
        "control.rate_hz": float(values["rate_hz"]),
    }


def _default_values(cfg, n_modes: int) -> dict:
    c = cfg.control
    out = {f"damping_{i + 1}": float(z) for i, z in enumerate(c.damping())}
    out.update({f"observer_weight_{i + 1}": 1.0 for i in range(n_modes)})
    out["observer_snr"] = float(c.observer_snr)
    out["rate_hz"] = float(c.rate_hz)
    return out


def _suggest(trial, space: dict) -> dict:
    values = {}
    for name, (kind, lo, hi, log) in space.items():
        if kind == "float":
            values[name] = trial.suggest_float(name, lo, hi, log=log)
        else:
            values[name] = trial.suggest_categorical(name, list(lo))
    return values


def tune(
    scenario: str,
    *,
    trials: int,
    storage: str | None = None,
    study_name: str | None = None,
    out_dir: str | Path = "results/tune",
    overrides: Mapping | None = None,
    points: Sequence[str] | None = None,
    seed: int = 0,
    evaluator=None,
    progress: bool = False,
    figure: bool = True,
    fidelity: str = "mujoco",
    threads: int = 1,
):
    """Run (or continue) a study of ``trials`` more trials; returns (study, summary dict).

    Parameters
    ----------
    scenario : a tunable scenario (:func:`railflex.tuning.evaluate.supported`).
    trials : number of trials to add (a resumed study keeps its earlier trials).
    storage : Optuna storage URL; default SQLite ``OUT/study.db``.
    study_name : default ``"tune-SCENARIO"``.
    out_dir : where ``pareto.json`` and ``pareto.png`` (and the default database) go.
    overrides : configuration keys fixed for every trial (e.g. ``{"duration": 2.0}``).
    points : floor points of the comfort objective (default all nine).
    evaluator : an :class:`~railflex.tuning.evaluate.Evaluator` to reuse (else built here).
    fidelity : "mujoco" (the time-domain runs) or "linear" (metro-straight only:
        :meth:`~railflex.tuning.evaluate.Evaluator.linear`, the frequency-domain model, about
        0.1 s per trial, exact where the stacks do not saturate; the trial's ``peaks`` are then
        Davenport estimates and its ``saturates`` attribute says whether the predicted peak
        force exceeds the stacks' limit). A study keeps the fidelity it was started with.
    threads : the cases of each trial's evaluation at once on this many threads, on the native
        engine (:class:`~railflex.tuning.evaluate.Evaluator` ``threads``; default 1: one by one
        on the reference loop); only for the evaluator built here.
    """
    import optuna

    from railflex.tuning.evaluate import Evaluator

    if int(trials) < 0:
        raise ConfigError(f"trials: expected >= 0, got {trials}")
    if fidelity not in ("mujoco", "linear"):
        raise ConfigError(f"fidelity: expected 'mujoco' or 'linear', got '{fidelity}'")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    storage = storage or default_storage(out)
    study_name = study_name or f"tune-{scenario}"
    if evaluator is None:
        evaluator = Evaluator(scenario, points=points, threads=threads)
    elif int(threads) != 1 and int(threads) != evaluator.threads:
        raise ConfigError(f"threads: the evaluator given runs {evaluator.threads} thread(s), got threads = {threads}")
    if fidelity == "linear" and not hasattr(evaluator.pipeline, "linear_case"):
        raise ConfigError(f"fidelity: 'linear' needs a scenario with a frequency-domain model (track input), "
                          f"got '{scenario}'")
    fixed = dict(overrides or {})
    cfg = evaluator.config(fixed)
    base_hash, base_config = config_hash(scenario, cfg), flat_config(cfg)
    n_modes = len(cfg.control.design_labels)
    space = search_space(n_modes, cfg.timestep)
    if float(cfg.control.rate_hz) not in space["rate_hz"][1]:
        raise ConfigError(f"control.rate_hz: the default {cfg.control.rate_hz:g} Hz is not among {space['rate_hz'][1]}")
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.TPESampler(seed=seed, multivariate=True,
                                         n_startup_trials=max(4, min(10, int(trials) // 3)))
    study = optuna.create_study(storage=storage, study_name=study_name, directions=["minimize"] * 3,
                                sampler=sampler, load_if_exists=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        study.set_metric_names(list(OBJECTIVES))
    if study.user_attrs.get("scenario") not in (None, scenario):
        raise ConfigError(f"study '{study_name}': holds scenario '{study.user_attrs['scenario']}', not '{scenario}'")
    if study.trials and study.user_attrs.get("fidelity", "mujoco") != fidelity:
        raise ConfigError(f"fidelity: study '{study_name}' was run with '{study.user_attrs.get('fidelity', 'mujoco')}', "
                          f"not '{fidelity}'")
    if study.trials and study.user_attrs.get("config_hash") != base_hash:
        # its trials were evaluated with other settings: continuing would mix them in one front
        changed = config_differences(study.user_attrs.get("config") or {}, base_config)
        raise ConfigError(f"study '{study_name}': its trials ran with another configuration (differing keys: "
                          f"{', '.join(changed) or 'unknown, an older study'}); give the same --set values, or "
                          f"another --study or --out")
    if not study.trials:
        study.set_user_attr("scenario", scenario)
        study.set_user_attr("fidelity", fidelity)
        study.set_user_attr("fixed", {k: _jsonable(v) for k, v in fixed.items()})
        study.set_user_attr("points", list(evaluator.points))
        study.set_user_attr("config_hash", base_hash)
        study.set_user_attr("config", base_config)
        study.enqueue_trial(_default_values(cfg, n_modes), user_attrs={"default": True})

    def objective(trial):
        values = _suggest(trial, space)
        params = dict(fixed, **trial_params(values, n_modes))
        margins = evaluator.stability_margins(params)
        worst = min(margins.values())
        trial.set_user_attr("margins", margins)
        if not (math.isfinite(worst) and worst > 0):
            trial.set_constraint("stability", -worst if math.isfinite(worst) else 1.0)
            return UNSTABLE_VALUES
        if fidelity == "linear":
            m = evaluator.linear(params)
            limit = evaluator.force_limit_n(params)
            trial.set_user_attr("saturates", bool(m.force_max_n > limit))
        else:
            try:
                m = evaluator(params)
            except SimulationError as exc:  # a failed trial with its reason; the study goes on
                trial.set_user_attr("failed", str(exc))
                trial.set_user_attr("failure", _jsonable_dict(getattr(exc, "details", {})))
                raise
            trial.set_user_attr("rtf", round(m.sim_s / max(m.wall_s, 1e-9), 2))
        trial.set_user_attr("peaks", {"force_max_n": m.force_max_n, "stroke_max_m": m.stroke_max_m})
        vals = (m.comfort, m.force_rms_n, m.stroke_rms_m)
        finite = all(math.isfinite(v) for v in vals)
        trial.set_constraint("stability", -worst if finite else 1.0)
        return vals if finite else UNSTABLE_VALUES

    study.optimize(objective, n_trials=int(trials), show_progress_bar=progress,
                   catch=(ValueError, FloatingPointError, SimulationError))
    summary = pareto_summary(study)
    (out / "pareto.json").write_text(json.dumps(summary, indent=2), encoding="utf-8")
    if figure and summary["pareto"]:
        pareto_figure(study, out / "pareto.png")
    return study, summary


def _jsonable_dict(d) -> dict:
    return json.loads(json.dumps(d, default=str))


def _jsonable(v):
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    return v


def _feasible(t) -> bool:
    c = t.constraints
    vals = list(c.values()) if isinstance(c, Mapping) else list(c or ())
    return t.values is not None and bool(vals) and all(v <= 0 for v in vals)


def _row(t) -> dict:
    return {"trial": t.number, "values": dict(zip(OBJECTIVES, t.values)), "params": dict(t.params),
            "default": bool(t.user_attrs.get("default", False)),
            "min_margin_per_s": min(t.user_attrs.get("margins", {"-": float("nan")}).values())}


def _dominates(a, b) -> bool:
    return all(x <= y for x, y in zip(a, b)) and any(x < y for x, y in zip(a, b))


def pareto_summary(study) -> dict:
    """Feasible Pareto front, the default design, the best-comfort design and counts."""
    import optuna

    done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    feas = [t for t in done if _feasible(t)]
    front = [t for t in feas if not any(_dominates(o.values, t.values) for o in feas)]
    default = next((t for t in done if t.user_attrs.get("default")), None)
    best = min(feas, key=lambda t: t.values[0]) if feas else None
    dominating = [t.number for t in feas if default is not None and _dominates(t.values, default.values)]
    return {
        "study": study.study_name, "scenario": study.user_attrs.get("scenario"), "objectives": list(OBJECTIVES),
        "trials": len(study.trials), "complete": len(done), "feasible": len(feas),
        "failed": sum(t.state == optuna.trial.TrialState.FAIL for t in study.trials),
        "failures": [{"trial": t.number, "reason": t.user_attrs.get("failed", "")}
                     for t in study.trials if t.state == optuna.trial.TrialState.FAIL],
        "pareto": sorted((_row(t) for t in front), key=lambda r: r["values"]["comfort"]),
        "default": _row(default) if default is not None else None,
        "best_comfort": _row(best) if best is not None else None,
        "dominating_default": dominating,
    }


def pareto_figure(study, path: str | Path) -> Path:
    """Comfort vs RMS actuator force of the feasible trials (colour: RMS stroke), front and
    default marked; drawn by :func:`railflex.viz.study_figures.pareto_figure`."""
    import optuna

    from railflex.viz.study_figures import pareto_figure as draw  # matplotlib: loaded when a figure is drawn

    done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE and _feasible(t)]
    front = [t for t in done if not any(_dominates(o.values, t.values) for o in done)]
    default = next((t.values for t in done if t.user_attrs.get("default")), None)
    path = Path(path)
    draw([t.values for t in done], [t.values for t in front], default,
         title=f"{study.study_name}: {len(done)} feasible trials", path=path)
    return path
