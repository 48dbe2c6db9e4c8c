"""Run a registered scenario: resolve its configuration, run it, write the results folder.

Resolution order of a configuration: the TOML shipped with the scenario, replaced as a whole
by ``config_path`` when given, then ``overrides`` (``key=value``, dotted keys). Everything is
validated before the run starts, so a bad file or override fails at once naming the field.

A run that fails (:class:`~railflex.errors.SimulationError`, e.g. a diverged simulation) or is
interrupted (``KeyboardInterrupt``) leaves ``failed.json`` in its folder and no
``metrics.json`` or ``COMPLETE`` (:func:`railflex.scenarios.results.write_failure`); the
exception goes on to the caller. An interrupt that came through a simulation carries its
simulated time as ``sim_time_s``.

Public names: :func:`resolve_config`, :func:`run_scenario`, :func:`default_out_dir`.
"""

from __future__ import annotations

import inspect
import os
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

from railflex.errors import ConfigError, SimulationError
from railflex.scenarios.config import apply_overrides, load_toml
from railflex.scenarios.identity import run_identity
from railflex.scenarios.pipeline import check_engine
from railflex.scenarios.registry import get_entry
from railflex.scenarios.result import Result
from railflex.scenarios.vehicle_series import hidden_vibration_note

__all__ = ["resolve_config", "run_scenario", "default_out_dir"]


def resolve_config(name: str, *, config_path: str | os.PathLike | None = None, overrides: Sequence[str] = ()):
    """The validated configuration dataclass of scenario ``name``.

    Parameters
    ----------
    name : registry name.
    config_path : a TOML file replacing the shipped default (all keys optional).
    overrides : ``"key.sub=value"`` strings applied last.
    """
    entry = get_entry(name)
    cls = entry.config_type()
    if config_path is not None:
        cfg = load_toml(cls, config_path)
    else:
        cfg = load_toml(cls, f"<{entry.config_file}>", text=entry.default_config_text())
    if overrides:
        cfg = apply_overrides(cfg, overrides)
    return cfg


def default_out_dir(name: str) -> Path:
    """``results/NAME-YYYYmmdd-HHMMSS`` under the current directory."""
    return Path("results") / f"{name}-{time.strftime('%Y%m%d-%H%M%S')}"


def run_scenario(
    name: str,
    cfg=None,
    *,
    config_path: str | os.PathLike | None = None,
    overrides: Sequence[str] = (),
    out_dir: str | os.PathLike | None = None,
    recording: bool = True,
    figures: bool = True,
    progress: bool = False,
    engine: str = "reference",
) -> tuple[Result, Path | None]:
    """Run scenario ``name`` and (when ``out_dir`` is given) write its results folder.

    ``cfg`` (a config dataclass) takes precedence over ``config_path``; overrides apply to
    either. Returns ``(result, folder or None)``; ``result.metrics["run"]`` is the run identity
    (:func:`railflex.scenarios.identity.run_identity`, plus the ``engine``). ``engine``: "reference" (the compiled
    run loop) or "native" (plain ``mj_step`` with railflex's forces inside it,
    :func:`railflex.scenarios.pipeline.run_prepared`; for scenarios whose ``run`` takes it).
    """
    check_engine(engine)
    entry = get_entry(name)
    if cfg is None:
        cfg = resolve_config(name, config_path=config_path, overrides=overrides)
    else:
        if not isinstance(cfg, entry.config_type()):
            raise ConfigError(f"config: expected {entry.config_type().__name__} for '{name}', got {type(cfg).__name__}")
        if overrides:
            cfg = apply_overrides(cfg, overrides)
    run = entry.run_function()
    kwargs = {}
    if engine != "reference":  # checked before the results folder is touched
        if "engine" not in inspect.signature(run).parameters:
            raise ConfigError(f"engine: scenario '{name}' runs on the reference loop only, got '{engine}'")
        kwargs["engine"] = engine
    if out_dir is not None:
        from railflex.scenarios.results import start_results

        # before the run: never lose a long run to a bad --out, never leave an old result in place
        start_results(out_dir)
    t0 = time.perf_counter()
    try:
        result = run(cfg, progress=progress, **kwargs)
        elapsed = time.perf_counter() - t0
        if not isinstance(result, Result):
            raise ConfigError(f"scenario '{name}': run() returned {type(result).__name__}, expected Result")
        result = replace(result, metrics={**result.metrics, "run": {**run_identity(name, cfg), "engine": engine}})
        warn = hidden_vibration_note(result.metrics)
        if warn:
            result = replace(result, notes=(result.notes + "\n\n" if result.notes else "") + warn)
        folder = None
        if out_dir is not None:
            from railflex.scenarios.results import write_results

            folder = write_results(result, out_dir, recording=recording, figures=figures,
                                   elapsed_s=round(elapsed, 3))
    except SimulationError as exc:
        if out_dir is not None:
            _record_failure(out_dir, name, cfg, "failed", exc, getattr(exc, "time_s", None),
                            getattr(exc, "details", None))
        raise
    except KeyboardInterrupt as exc:
        if out_dir is not None:
            _record_failure(out_dir, name, cfg, "interrupted", exc, getattr(exc, "sim_time_s", None), None)
        raise
    return result, folder


def _record_failure(out_dir, name, cfg, status, exc, time_s, details) -> None:
    from railflex.scenarios.results import write_failure

    error = str(exc) if status == "failed" else "interrupted"
    write_failure(out_dir, status=status, error=f"{type(exc).__name__}: {error}", scenario=name, time_s=time_s,
                  details=details, identity=run_identity(name, cfg))
