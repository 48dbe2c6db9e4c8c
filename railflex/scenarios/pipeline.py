"""What the scenario pipelines share: a cache of built objects for repeated runs.

Every vehicle scenario runs config -> design -> vehicle -> run -> metrics through its own
public functions (``build_design``, ``run_case``, ``case_metrics``; the metro scenarios in
:mod:`railflex.scenarios.metro_common`). A caller that runs many designs (the tuning
evaluator, a benchmark) passes a :class:`BuildCache` so that built vehicles, their compiled
MuJoCo models and linear models are reused; a one-off run passes none.

A run is prepared (``prepare_case``: the Simulation, its inputs, the controller, the duration
and recording; :class:`PreparedCase`) apart from running it (:func:`run_prepared`), so the
engine is the caller's choice: ``"reference"`` (the Simulation's compiled run loop, the default)
or ``"native"`` (the same vehicle stepped by plain ``mj_step`` with railflex's forces inside it,
:mod:`railflex.mjcf.native_run`; the same results to round-off, tests/test_native_run.py), and
the MJCF export or a viewer can build their native model from the same preparation.

Public names: :class:`BuildCache`, :class:`PreparedCase`, :func:`run_prepared`,
:func:`run_prepared_threads`, :func:`check_engine`, :data:`ENGINES`.
"""

from __future__ import annotations

import functools
from collections import OrderedDict
from collections.abc import Callable, Hashable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

from railflex.errors import ConfigError, InputError
from railflex.mjcf.chunked import run_chunked
from railflex.mjcf.native_run import NativeRun, native_run, run_threads

__all__ = ["BuildCache", "PreparedCase", "run_prepared", "run_prepared_threads", "check_engine", "ENGINES"]

#: run engines: the Simulation's compiled loop, or plain mj_step on the native model
ENGINES = ("reference", "native")

T = TypeVar("T")


class BuildCache:
    """Least-recently-used store of built objects by a key of what shapes them.

    Parameters
    ----------
    max_items : entries kept; the least recently used is dropped beyond it (a tuning loop
        makes a new design per trial, so the cache must not grow with the number of calls).
    """

    def __init__(self, max_items: int = 8) -> None:
        if int(max_items) < 1:
            raise InputError(f"max_items: expected >= 1, got {max_items}")
        self.max_items = int(max_items)
        self._items: OrderedDict[Hashable, Any] = OrderedDict()
        self.hits = 0
        self.misses = 0

    def get(self, key: Hashable, build: Callable[[], T]) -> T:
        """The object stored under ``key``, built by ``build()`` on a miss."""
        if key in self._items:
            self._items.move_to_end(key)
            self.hits += 1
            return self._items[key]
        self.misses += 1
        value = build()
        self._items[key] = value
        while len(self._items) > self.max_items:
            self._items.popitem(last=False)
        return value

    def __len__(self) -> int:
        return len(self._items)

    def clear(self) -> None:
        self._items.clear()


def check_engine(engine: str) -> str:
    """``engine`` if it is one of :data:`ENGINES`, else a ConfigError naming it."""
    if engine not in ENGINES:
        raise ConfigError(f"engine: expected one of {list(ENGINES)}, got {engine!r}")
    return engine


@dataclass(frozen=True, eq=False)
class PreparedCase:
    """One (case, variant) run of a scenario, ready to run (a pipeline's ``prepare_case``).

    simulation : the :class:`~railflex.mjcf.simulate.Simulation` (its settled vehicle and force
        elements; may be shared through a BuildCache with other cases).
    inputs : the run's inputs, ``Simulation.run`` keywords: ``controller`` (or None) and
        ``track_input`` or ``point_forces``.
    duration : s. record_every, decimate : recording and decimation (:func:`run_chunked`).
    desc : progress-bar text. active : a controller or fault drives the stacks.
    note : a remark on how the vehicle was built (or None).
    """

    case: str
    variant: str
    simulation: Any
    inputs: Mapping[str, Any]
    duration: float
    record_every: int = 1
    decimate: int = 1
    desc: str = ""
    active: bool = False
    note: str | None = None

    @property
    def vehicle(self):
        return self.simulation.vehicle

    def native(self, *, private: bool = False) -> NativeRun:
        """The :class:`~railflex.mjcf.native_run.NativeRun` of this run (a native model of the
        simulation's vehicle with these inputs, tabulated over ``duration``); ``private``: on
        copies of the force elements, so that runs sharing the simulation can go at once."""
        return native_run(self.simulation, self.duration, private=private, **dict(self.inputs))


def run_prepared(prep: PreparedCase, *, engine: str = "reference", progress: bool = False,
                 private: bool = False, runner: NativeRun | None = None, filtered=None) -> dict:
    """Run ``prep`` on ``engine`` (:data:`ENGINES`): the merged run arrays of
    :func:`railflex.mjcf.chunked.run_chunked` (identical keys for both engines). ``private``
    (native only): the run's own copies of the force elements (:meth:`PreparedCase.native`).
    ``runner``: a NativeRun of ``prep`` built beforehand (``prep.native(...)``; engine native):
    concurrent runs build theirs in one thread, then run them on many. ``filtered``: the
    low-passed run arrays to keep (:func:`run_chunked`; default all; the metrics need only
    :data:`railflex.scenarios.vehicle_series.METRIC_FIELDS`)."""
    check_engine(engine)
    if runner is not None and engine != "native":
        raise InputError("runner: a NativeRun is for engine 'native'")
    if runner is None:
        runner = prep.simulation if engine == "reference" else prep.native(private=private)
    return run_chunked(runner, prep.duration, progress=progress, desc=prep.desc, record_every=prep.record_every,
                       decimate=prep.decimate, filtered=filtered, **dict(prep.inputs))


def run_prepared_threads(preps: Sequence[PreparedCase], threads: int, *, filtered=None) -> list[dict]:
    """The run arrays of every prepared run, on the native engine, ``threads`` at a time
    (:func:`railflex.mjcf.native_run.run_threads`): each run on its own native model and copies
    of the force elements (preparations may share a Simulation; each has its own controller);
    the native models are built here, in the calling thread. Equal to the same native runs one by one
    (tests/test_native_threads.py). ``filtered``: as :func:`run_prepared`."""
    runners = [p.native(private=True) for p in preps]
    return run_threads([functools.partial(run_prepared, p, engine="native", runner=r, filtered=filtered)
                        for p, r in zip(preps, runners)],
                       threads)
