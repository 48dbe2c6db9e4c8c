"""A scenario's run as a MuJoCo-native model: what ``railflex export NAME --format mjcf`` and
``railflex view NAME`` build.

:func:`scenario_native` resolves the scenario's configuration (shipped TOML, ``--config``,
``--set``), builds its design and prepares one (case, variant) run exactly as ``railflex run``
does (the pipeline's ``prepare_case``), and returns the run's
:class:`~railflex.mjcf.native.NativeModel` (every railflex force and the controller inside
``mj_step``). Scenarios: those with a pipeline (carbody-alone, metro-straight; the tunable
ones), beam-vehicle and metro-curve (the vehicle on the wheel-rail contact).

Public names: :func:`scenario_native`, :func:`native_scenarios`, :class:`NativeCase`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

from railflex.errors import ConfigError, InputError
from railflex.scenarios.registry import get_entry, tunable_names

__all__ = ["NativeCase", "native_scenarios", "scenario_native"]

_EXTRA = ("beam-vehicle", "metro-curve")


@dataclass(frozen=True)
class NativeCase:
    """The native model of one prepared run and what it is."""

    scenario: str
    case: str
    variant: str
    duration: float
    native: object  # railflex.mjcf.native.NativeModel
    prepared: object  # railflex.scenarios.pipeline.PreparedCase


def native_scenarios() -> list[str]:
    """Scenario names :func:`scenario_native` accepts."""
    return list(tunable_names()) + [n for n in _EXTRA if n not in tunable_names()]


def scenario_native(name: str, *, config_path=None, overrides: Sequence[str] = (), case: str | None = None,
                    variant: str | None = None, duration: float | None = None) -> NativeCase:
    """The :class:`NativeCase` of scenario ``name`` (case: the first configured one by default;
    variant: "observer" for controlled scenarios; duration: the configured one, s)."""
    from railflex.scenarios.runner import resolve_config  # scenario runner (same layer)

    if name not in native_scenarios():
        raise ConfigError(f"scenario: expected one of {native_scenarios()}, got '{name}'")
    cfg = resolve_config(name, config_path=config_path, overrides=overrides)
    cases = list(getattr(cfg, "cases", ()) or ["nominal"])
    case = cases[0] if case is None else case
    if case not in cases:
        raise InputError(f"--case: expected one of {cases}, got '{case}'")
    variants = list(getattr(cfg, "variants", ()) or ["uncontrolled", "full_state", "observer"])
    variant = ("observer" if "observer" in variants else variants[-1]) if variant is None else variant
    if variant not in ("uncontrolled", "full_state", "observer"):
        raise InputError(f"--variant: expected uncontrolled, full_state or observer, got '{variant}'")
    if name == "beam-vehicle":
        from railflex.scenarios import beam_vehicle  # the beam pipeline (same layer)

        design = beam_vehicle.build_design(cfg, case)
        prep = beam_vehicle.prepare_case(cfg, design, case, variant, excitation=beam_vehicle.excitation(cfg, case))
    elif name == "metro-curve":
        from railflex.scenarios import metro_common, metro_curve  # the curve pipeline (same layer)

        prep = metro_curve.prepare_case(cfg, metro_common.build_design(cfg.control), case, variant)
    else:
        pipe = get_entry(name).pipeline_module()
        design = pipe.build_design(cfg)
        prep = pipe.prepare_case(cfg, design, case, variant)
    if duration is not None:
        if not duration > 0:
            raise InputError(f"--duration: expected > 0 s, got {duration}")
        prep = dataclasses.replace(prep, duration=float(duration))
    run = prep.native()
    return NativeCase(scenario=name, case=case, variant=variant, duration=float(prep.duration), native=run.native,
                      prepared=prep)
