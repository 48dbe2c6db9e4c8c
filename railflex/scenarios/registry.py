"""The explicit scenario registry (dm_control ``SUITE`` style).

Each entry names the function ``run(cfg, *, progress=False) -> Result``, its configuration
dataclass and the TOML file shipped in ``railflex/scenarios/configs/``. Modules are imported
only when a scenario is used, so a scenario whose dependencies are broken is listed as
unavailable instead of breaking ``railflex list``.

Every scenario is sweepable through its entry (``railflex sweep`` runs ``run`` with overrides).
A scenario is *tunable* (``railflex tune``, :class:`railflex.tuning.evaluate.Evaluator`) when its
entry names a ``pipeline`` module with the pipeline functions::

    build_design(cfg) -> design
    run_case(cfg, design, case, variant, *, cache=None, progress=False, engine="reference") -> CaseRun
    stability_margins(cfg, design, variant, *, plants, sampled=True, cache=None) -> {plant: 1/s}
    linear_case(cfg, design, case, variant, *, cache=None) -> RidePSD       (optional)
    prepare_case(cfg, design, case, variant, *, cache=None) -> PreparedCase  (optional, with
    finish_case(cfg, prep, arrays, *, metrics_only=False) -> CaseRun
                                                  finish_case: native engine, threads; pipeline.py;
                                                  metrics_only: the floor series only)

A scenario whose ``run`` takes ``engine`` ("reference" or "native") runs natively in
``railflex sweep --threads N``.

and its config has ``cases``, ``duration``, ``settle`` and a ``control`` section of
:class:`railflex.scenarios.metro_common.MetroControlConfig`. Registering such an entry is all
a new scenario needs; nothing in ``railflex.tuning`` names scenarios.

Public names: :class:`ScenarioEntry`, :data:`SUITE`, :func:`scenario_names`,
:func:`get_entry`, :func:`tunable_names`.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from importlib import resources
from types import MappingProxyType

from railflex.errors import ConfigError

__all__ = ["ScenarioEntry", "SUITE", "scenario_names", "get_entry", "tunable_names"]


@dataclass(frozen=True)
class ScenarioEntry:
    """One registered scenario.

    Parameters
    ----------
    name : registry name (``railflex run NAME``).
    run : ``"module:function"`` of ``run(cfg, *, progress=False) -> Result``.
    config_class : ``"module:Class"`` of the frozen configuration dataclass.
    config_file : TOML file name in ``railflex/scenarios/configs/`` (or ``"package:file"``).
    summary : one line for ``railflex list``.
    seed_section : where the study is in the seed ("10.2") or "" for tool scenarios.
    owner : the part whose code the scenario needs (or that provides it).
    pipeline : module with the pipeline functions (see the module docstring), or "" when the
        scenario is not tunable.
    """

    name: str
    run: str
    config_class: str
    config_file: str
    summary: str
    seed_section: str = ""
    owner: str = "scenarios"
    pipeline: str = ""

    def _load(self, target: str):
        module_name, _, attr = target.partition(":")
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            raise ConfigError(
                f"scenario '{self.name}': not available yet (module {exc.name} missing; needs [{self.owner}])"
            ) from None
        try:
            return getattr(module, attr)
        except AttributeError:
            raise ConfigError(f"scenario '{self.name}': {module_name} has no '{attr}' yet (needs [{self.owner}])") from None

    def pipeline_module(self):
        """The pipeline module (ConfigError when the scenario has none: not tunable)."""
        if not self.pipeline:
            raise ConfigError(f"scenario: expected a tunable scenario ({', '.join(tunable_names())}), got '{self.name}'")
        return importlib.import_module(self.pipeline)

    def run_function(self):
        return self._load(self.run)

    def config_type(self) -> type:
        return self._load(self.config_class)

    def available(self) -> tuple[bool, str]:
        """(True, "") when the run function and config class import; else (False, reason)."""
        try:
            self.run_function()
            self.config_type()
        except ConfigError as exc:
            return False, str(exc).split(": ", 1)[-1]
        except ImportError as exc:  # a dependency of the part is broken
            return False, f"import failed ({exc})"
        return True, ""

    def default_config_text(self) -> str:
        package, _, filename = self.config_file.rpartition(":")
        package = package or "railflex.scenarios.configs"
        try:
            return resources.files(package).joinpath(filename).read_text(encoding="utf-8")
        except (FileNotFoundError, ModuleNotFoundError):
            raise ConfigError(f"scenario '{self.name}': default config '{filename}' not found in {package}") from None


def _entry(*args, **kwargs) -> tuple[str, ScenarioEntry]:
    e = ScenarioEntry(*args, **kwargs)
    return e.name, e


SUITE: MappingProxyType = MappingProxyType(dict([
    _entry("cantilever", "railflex.scenarios.cantilever:run", "railflex.scenarios.cantilever:CantileverConfig",
           "cantilever.toml", "steel cantilever, 3 patch actuators, LQR + Luenberger; harmonic tip force",
           "10.1", owner="control"),
    _entry("beam-vehicle", "railflex.scenarios.beam_vehicle:run", "railflex.scenarios.beam_vehicle:BeamVehicleConfig",
           "beam-vehicle.toml", "beam car body on two bogies, straight track, 35 m/s; uncontrolled/observer/rigid",
           "10.2", owner="mjcf"),
    _entry("carbody-alone", "railflex.scenarios.carbody_alone:run",
           "railflex.scenarios.carbody_alone:CarbodyAloneConfig", "carbody-alone.toml",
           "metro car body on its secondary springs, filtered white-noise forces; ZRoB/ZRmB", "10.3.1",
           owner="metro-carbody", pipeline="railflex.scenarios.carbody_alone"),
    _entry("metro-straight", "railflex.scenarios.metro_straight:run",
           "railflex.scenarios.metro_straight:MetroStraightConfig", "metro-straight.toml",
           "metro vehicle, straight track DB high, 80 km/h; six plant cases", "10.3.2.1", owner="mjcf",
           pipeline="railflex.scenarios.metro_straight"),
    _entry("metro-curve", "railflex.scenarios.metro_curve:run", "railflex.scenarios.metro_curve:MetroCurveConfig",
           "metro-curve.toml", "metro vehicle in the R 250 m curve; Y/Q; actuator faults", "10.3.2.2",
           owner="track"),
    _entry("occupancy", "railflex.scenarios.occupancy:run", "railflex.scenarios.occupancy:OccupancyConfig",
           "occupancy.toml", "passenger load 0-100 %: vehicle frequencies and damping (Tab 7.3)", "7.4",
           owner="passengers"),
    _entry("modal-synthesis", "railflex.scenarios.modal_synthesis:run", "railflex.scenarios.modal_synthesis:ModalSynthesisConfig",
           "modal-synthesis.toml", "component mode synthesis vs full FE (Tab 8.1-8.5)", "8", owner="synthesis"),
    # Tool scenario: a runner self-check with a closed-form answer; needs no other part.
    _entry("bounce", "railflex.scenarios.bounce:run", "railflex.scenarios.bounce:BounceConfig",
           "bounce.toml", "car-body bounce on the secondary suspension, multisine input, skyhook (closed form)",
           "", owner="scenarios"),
]))


def scenario_names() -> list[str]:
    """Registered names in registry order."""
    return list(SUITE)


def get_entry(name: str) -> ScenarioEntry:
    """The entry called ``name``; ConfigError listing the names otherwise."""
    try:
        return SUITE[name]
    except KeyError:
        raise ConfigError(f"scenario name: expected one of {scenario_names()}, got '{name}'") from None


def tunable_names() -> list[str]:
    """Names of the scenarios with a pipeline (tunable), in registry order."""
    return [name for name, e in SUITE.items() if e.pipeline]
