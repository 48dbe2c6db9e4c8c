"""Parameter sweeps of a registered scenario: local process pool or Dask distributed.

A sweep is the Cartesian product of ``--grid key=v1,v2`` axes (configuration keys of the
scenario, values as TOML text) on top of fixed ``--set`` overrides. Every point runs
:func:`railflex.scenarios.runner.run_scenario` in its own folder::

    OUT/sweep.json                  grid, points and their status (rewritten as runs finish)
    OUT/runs/0003-<hash>/status.json {"status": "ok"|"failed", "overrides", "metrics" | "error",
                                      "traceback", "elapsed_s", "host"}
    OUT/runs/0003-<hash>/result/    the scenario's results folder (ok runs)

A failed point is recorded with its error and traceback, never dropped; the sweep goes on.

Run identity. Before any worker starts, every point's configuration is resolved (shipped
defaults + ``--set`` + the grid values) and validated, so a grid with an unknown key or an
invalid value fails at once; points whose resolved configurations are equal (duplicate grid
values, ``1`` and ``1.0`` of a float field) run once. Each point's ``status.json`` records the
hash of the configuration it ran (:func:`railflex.scenarios.identity.config_hash`), the
resolved configuration itself, the railflex version and the source revision. Running the
same sweep again skips a point only when its ``status.json`` holds the hash asked for now
(finished: ok or failed; ``retry_failed=True`` runs the failed ones again); a point whose
recorded configuration differs (another ``--set``, another default) is recomputed, and
``sweep.json`` names the keys that changed. A worker that resolves a different
configuration than the parent (another railflex version on a cluster node) fails its point
instead of recording results under the parent's labels. A run whose worker process died is
recorded as failed in ``sweep.json`` (and ``lost.json``) but has no ``status.json``: it runs
again on resume. The run id hashes the point's grid values, so adding an axis value keeps the
finished runs.

Engines: ``workers`` processes of a local :class:`concurrent.futures.ProcessPoolExecutor`
(spawned: no state is inherited from the parent), ``workers=0`` in this process, or a Dask
``distributed`` scheduler at ``address`` (``tcp://host:port``; the workers must see
``OUT``). A worker that dies (a crash in compiled code) fails only its own run. A run that
fails (e.g. a diverged simulation, :class:`~railflex.errors.DivergenceError`) is a failed
point with the one-line reason in ``error`` and the details (simulated time, cause, DOF) in
``failure``; the sweep goes on.

Processes: a pool worker ends within about a second when its parent is gone (killed, even
with SIGKILL: a watchdog thread in each worker polls the parent pid); a parent stopped by
Ctrl-C or SIGTERM terminates its workers before it exits. A Dask address is checked
(``tcp://host:port``, ``tls://``, ``ws://`` or a scheduler file) and connected to within
:data:`DASK_CONNECT_TIMEOUT_S` before any folder is made.

Threads (``threads`` / ``--threads N``): each worker (or the inline loop) runs batches of N
points at once on threads, every point's runs on the native engine (plain ``mj_step`` with
railflex's forces inside it, :mod:`railflex.mjcf.native_run`; the compiled loops release the
GIL), :func:`run_points`; the metrics equal the reference loop's to ~1e-10 relative.

Public names: :func:`parse_grid`, :func:`grid_points`, :func:`run_id`, :func:`run_sweep`,
:func:`run_point`, :func:`run_points`, :func:`load_sweep`.
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import itertools
import json
import os
import re
import shutil
import socket
import time
import traceback
from collections.abc import Mapping, Sequence
from pathlib import Path

from railflex.carbody._blas import blas_threads
from railflex.errors import ConfigError
from railflex.mjcf.native_run import run_threads
from railflex.scenarios.identity import config_differences, config_hash, flat_config, run_identity
from railflex.scenarios.registry import get_entry
from railflex.scenarios.runner import resolve_config, run_scenario

__all__ = ["parse_grid", "grid_points", "run_id", "run_sweep", "run_point", "run_points", "load_sweep",
           "DASK_CONNECT_TIMEOUT_S"]

DASK_CONNECT_TIMEOUT_S = 5.0  # s: an unreachable scheduler is an error after this long
_WATCHDOG_PERIOD_S = 0.5


def parse_grid(specs: Sequence[str]) -> dict[str, list[str]]:
    """``["a=1,2", "b.c=x,y"]`` -> ``{"a": ["1", "2"], "b.c": ["x", "y"]}``.

    A value list in brackets stays one value (``cases=[bending]`` or ``"cases=[a, b]"``),
    separate values with ``;`` inside one: ``cases=[bending];[torsion]``.
    """
    grid: dict[str, list[str]] = {}
    for spec in specs:
        key, sep, raw = str(spec).partition("=")
        key = key.strip()
        if not sep or not key or not raw.strip():
            raise ConfigError(f"grid: expected key=v1,v2,..., got '{spec}'")
        if key in grid:
            raise ConfigError(f"grid: key '{key}' given twice")
        raw = raw.strip()
        if raw.startswith("["):
            values = [v.strip() for v in raw.split(";")]
        else:
            values = [v.strip() for v in raw.split(",")]
        if any(not v for v in values):
            raise ConfigError(f"grid: empty value in '{spec}'")
        grid[key] = list(dict.fromkeys(values))  # a value given twice runs once
    if not grid:
        raise ConfigError("grid: expected at least one key=v1,v2 axis")
    return grid


def grid_points(grid: Mapping[str, Sequence[str]]) -> list[dict[str, str]]:
    """The Cartesian product as a list of ``{key: value}`` (first axis slowest)."""
    keys = list(grid)
    return [dict(zip(keys, combo)) for combo in itertools.product(*(grid[k] for k in keys))]


def run_id(index: int, point: Mapping[str, str]) -> str:
    """``NNNN-<8 hex>``: position in the grid and a hash of the point's overrides."""
    text = json.dumps(sorted(point.items()))
    return f"{index:04d}-{hashlib.sha1(text.encode()).hexdigest()[:8]}"


def _write_json(path: Path, obj) -> None:
    tmp = path.with_suffix(path.suffix + f".tmp{os.getpid()}")
    tmp.write_text(json.dumps(obj, indent=2, default=str), encoding="utf-8")
    os.replace(tmp, path)


def run_point(scenario: str, overrides: Sequence[str], folder: str, figures: bool = False,
              expected_hash: str | None = None, engine: str = "reference") -> dict:
    """Run one point into ``folder`` and write its ``status.json``; returns the status dict.

    ``expected_hash``: the configuration hash the caller resolved for this point; a worker
    that resolves another configuration fails the point (ConfigError) instead of running it.
    ``engine``: "reference" or "native" (:func:`railflex.scenarios.runner.run_scenario`).
    Every exception is caught and recorded (this is the function the pool or Dask workers
    execute)."""
    folder_p = Path(folder)
    folder_p.mkdir(parents=True, exist_ok=True)
    t0, c0 = time.perf_counter(), time.process_time()
    status = {"scenario": scenario, "overrides": list(overrides), "host": socket.gethostname(), "pid": os.getpid()}
    if engine != "reference":
        status["engine"] = engine
    try:
        cfg = resolve_config(scenario, overrides=list(overrides))
        status.update(run_identity(scenario, cfg), config=flat_config(cfg))
        if expected_hash is not None and status["config_hash"] != expected_hash:
            raise ConfigError(f"worker on {status['host']}: resolved configuration {status['config_hash']}, the sweep "
                              f"asked for {expected_hash} (another railflex version or shipped default?)")
        with blas_threads(1):
            result, _ = run_scenario(scenario, cfg, out_dir=folder_p / "result", recording=False, figures=figures,
                                     engine=engine)
        status.update(status="ok", metrics=result.metrics)
    except Exception as exc:  # recorded, never dropped
        status.update(status="failed", error=f"{type(exc).__name__}: {exc}", traceback=traceback.format_exc())
        if getattr(exc, "details", None):
            status["failure"] = exc.details
    status["elapsed_s"] = round(time.perf_counter() - t0, 3)
    status["cpu_s"] = round(time.process_time() - c0, 3)
    _write_json(folder_p / "status.json", status)
    return status


def run_points(scenario: str, points: Sequence[tuple], figures: bool = False, threads: int = 1) -> list[dict]:
    """Run a batch of points ``(overrides, folder, expected_hash)`` at once on ``threads``
    threads, each on the native engine (:func:`run_point`; the compiled loops release the GIL);
    returns their status dicts in order. What the pool or Dask workers execute with ``--threads``.
    One BLAS-thread limit around the batch: each point's own (:func:`run_point`) restores what it
    found, and threads leave in any order."""
    with blas_threads(1):
        return run_threads([functools.partial(run_point, scenario, ov, folder, figures, h, "native")
                            for ov, folder, h in points], max(1, int(threads)))


def load_sweep(out_dir: str | os.PathLike) -> dict:
    """The ``sweep.json`` of a sweep folder."""
    path = Path(out_dir) / "sweep.json"
    if not path.is_file():
        raise ConfigError(f"sweep folder: no sweep.json in '{out_dir}'")
    return json.loads(path.read_text(encoding="utf-8"))


def _read_status(folder: Path) -> dict | None:
    try:
        return json.loads((folder / "status.json").read_text(encoding="utf-8"))
    except (FileNotFoundError, json.JSONDecodeError):
        return None


def run_sweep(
    scenario: str,
    grid: Mapping[str, Sequence[str]],
    *,
    out_dir: str | os.PathLike,
    overrides: Sequence[str] = (),
    workers: int | None = None,
    address: str | None = None,
    progress: bool = False,
    retry_failed: bool = False,
    figures: bool = False,
    threads: int = 1,
) -> dict:
    """Run the sweep (see the module docstring); returns the ``sweep.json`` content.

    Parameters
    ----------
    scenario : registry name.
    grid : ``{key: [values as TOML text]}`` (:func:`parse_grid`).
    out_dir : sweep folder (created; reused to resume).
    overrides : fixed ``key=value`` overrides of every point.
    workers : local processes (default: ``os.cpu_count()``), 0 = in this process.
    address : Dask scheduler address; when given, ``workers`` is ignored.
    retry_failed : run points whose earlier run failed again.
    threads : points run at once in each worker (or inline), on threads and the native engine
        (:func:`run_points`; scenarios whose run has an engine); 1 (default): one at a time on
        the reference loop. Not with ``figures`` (matplotlib is not thread-safe).
    """
    entry = get_entry(scenario)  # ConfigError for an unknown name, before anything starts
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise ConfigError(f"threads: expected an integer >= 1, got {threads!r}")
    if threads > 1:
        if figures:
            raise ConfigError("threads: not with figures (matplotlib is not thread-safe); use --workers")
        if "engine" not in inspect.signature(entry.run_function()).parameters:
            raise ConfigError(f"threads: scenario '{scenario}' has no native engine (threads run native runs)")
    client = _dask_client(address) if address else None  # an unreachable scheduler: no folder made
    try:
        return _sweep(scenario, grid, out_dir=out_dir, overrides=overrides, workers=workers, address=address,
                      client=client, progress=progress, retry_failed=retry_failed, figures=figures, threads=threads)
    finally:
        if client is not None:
            client.close()


def _sweep(scenario, grid, *, out_dir, overrides, workers, address, client, progress, retry_failed, figures,
           threads=1) -> dict:
    out = Path(out_dir).resolve()
    rows, duplicates, by_hash = [], [], {}
    for i, p in enumerate(grid_points(grid)):
        ov = list(overrides) + [f"{k}={v}" for k, v in p.items()]
        try:  # every point resolved and validated before any worker starts
            cfg = resolve_config(scenario, overrides=ov)
        except ConfigError as exc:
            raise ConfigError(f"grid point {p}: {exc}") from None
        h = config_hash(scenario, cfg)
        if h in by_hash:  # the same configuration as an earlier point: it runs once
            duplicates.append({"point": p, "same_as": by_hash[h]})
            continue
        rid = run_id(i, p)
        by_hash[h] = rid
        rows.append({"id": rid, "point": p, "overrides": ov, "folder": str(out / "runs" / rid), "config_hash": h,
                     "_config": flat_config(cfg)})
    (out / "runs").mkdir(parents=True, exist_ok=True)
    todo = []
    for row in rows:
        config = row.pop("_config")
        st = _read_status(Path(row["folder"]))
        if st is not None and st.get("config_hash") != row["config_hash"]:
            # a result of other settings: never reported under this point's labels
            row["recomputed"] = {"changed_keys": config_differences(st.get("config") or {}, config),
                                 "was_hash": st.get("config_hash")}
            _discard_point(Path(row["folder"]))
            st = None
        if st is not None and (st.get("status") == "ok" or not retry_failed):
            row["status"], row["resumed"] = st.get("status"), True
        else:
            todo.append(row)
    engine = f"dask:{address}" if address else ("inline" if workers == 0 else f"pool:{workers or os.cpu_count()}")
    meta = {"scenario": scenario, "grid": {k: list(v) for k, v in grid.items()}, "overrides": list(overrides),
            "engine": engine, "points": rows, "duplicates": duplicates}
    if threads > 1:
        meta["threads"] = threads

    def finish(row, status):
        row["status"] = status.get("status", "failed")
        row["elapsed_s"] = status.get("elapsed_s")
        if row["status"] != "ok":
            row["error"] = status.get("error", "unknown error")
        _write_json(out / "sweep.json", _summary(meta))

    _write_json(out / "sweep.json", _summary(meta))
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(rows), initial=len(rows) - len(todo), desc=f"sweep {scenario}", unit="run",
                   dynamic_ncols=True)
    t0 = time.perf_counter()
    try:
        if not todo:
            pass
        elif client is not None:
            _run_dask(scenario, todo, client, figures, finish, bar, threads)
        elif workers == 0:
            for batch in _batches(todo, threads):
                statuses = (run_points(scenario, _point_args(batch), figures, threads) if threads > 1 else
                            [run_point(scenario, batch[0]["overrides"], batch[0]["folder"], figures,
                                       batch[0]["config_hash"])])
                for row, status in zip(batch, statuses):
                    finish(row, status)
                    if bar is not None:
                        bar.update(1)
        else:
            _run_pool(scenario, todo, workers or os.cpu_count() or 1, figures, finish, bar, threads)
    finally:
        if bar is not None:
            bar.close()
    meta["wall_s"] = round(time.perf_counter() - t0, 3)
    summary = _summary(meta)
    _write_json(out / "sweep.json", summary)
    return summary


def _discard_point(folder: Path) -> None:
    """Remove a point's earlier status and results (of other settings) before it runs again."""
    for name in ("status.json", "lost.json"):
        (folder / name).unlink(missing_ok=True)
    if (folder / "result").is_dir():
        shutil.rmtree(folder / "result")


def _summary(meta: dict) -> dict:
    rows = meta["points"]
    counts = {s: sum(r.get("status") == s for r in rows) for s in ("ok", "failed")}
    counts["pending"] = sum(r.get("status") is None for r in rows)
    return dict(meta, counts=counts)


def _crash_status(row, exc) -> dict:
    """Status of a run whose worker died: recorded in ``lost.json`` and ``sweep.json``, but no
    ``status.json``, so a resumed sweep runs it again."""
    status = {"status": "failed", "overrides": row["overrides"], "error": f"worker lost: {type(exc).__name__}: {exc}",
              "traceback": "".join(traceback.format_exception(exc))}
    Path(row["folder"]).mkdir(parents=True, exist_ok=True)
    _write_json(Path(row["folder"]) / "lost.json", status)
    return status


_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")


def _one_thread_per_worker(parent_pid: int | None = None) -> None:
    """Pool initializer: one BLAS/OpenMP thread per worker process (set before numpy loads),
    and a watchdog thread that ends the worker when ``parent_pid`` is no longer its parent
    (the sweep was killed, even with SIGKILL, which runs no cleanup in the parent).

    Measured on the 2-core machine: with the default two BLAS threads per worker, two
    workers ran a carbody-alone point 3.8x slower each than one worker alone (threads
    spinning against each other), i.e. no speed-up at all."""
    for name in _THREAD_VARS:
        os.environ.setdefault(name, "1")
    if parent_pid is not None:
        import threading

        threading.Thread(target=_watch_parent, args=(int(parent_pid),), name="railflex-parent-watchdog",
                         daemon=True).start()


def _watch_parent(parent_pid: int) -> None:
    """Poll the parent pid; when the worker was re-parented (its parent died), exit at once
    (``os._exit``: a running simulation holds no lock that a clean exit would need)."""
    while True:
        if os.getppid() != parent_pid:
            os._exit(1)
        time.sleep(_WATCHDOG_PERIOD_S)


def _batches(todo: list, threads: int) -> list[list]:
    """The points in batches of ``threads`` (one batch runs on one worker's threads)."""
    n = max(1, int(threads))
    return [todo[i:i + n] for i in range(0, len(todo), n)]


def _point_args(batch) -> list[tuple]:
    return [(row["overrides"], row["folder"], row["config_hash"]) for row in batch]


def _submit_batch(submit, scenario, batch, figures, threads):
    """``submit(...)`` of one batch: :func:`run_points` on its threads, or :func:`run_point`
    for a one-thread batch (the default, unchanged path)."""
    if threads > 1:
        return submit(run_points, scenario, _point_args(batch), figures, threads)
    row = batch[0]
    return submit(run_point, scenario, row["overrides"], row["folder"], figures, row["config_hash"])


def _finish_batch(fut, batch, finish, bar) -> None:
    try:
        result = fut.result()
        statuses = result if isinstance(result, list) else [result]
    except Exception as exc:  # the worker process died or the task was lost
        statuses = [_crash_status(row, exc) for row in batch]
    for row, status in zip(batch, statuses):
        finish(row, status)
        if bar is not None:
            bar.update(1)


def _run_pool(scenario, todo, workers, figures, finish, bar, threads=1) -> None:
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    ctx = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(max_workers=int(workers), mp_context=ctx, initializer=_one_thread_per_worker,
                               initargs=(os.getpid(),))
    try:
        futures = {_submit_batch(pool.submit, scenario, batch, figures, threads): batch
                   for batch in _batches(todo, threads)}
        for fut in as_completed(futures):
            _finish_batch(fut, futures[fut], finish, bar)
    except BaseException:  # Ctrl-C, SIGTERM (railflex.cli), an error here: stop the workers, then go on
        _terminate_pool(pool)
        raise
    pool.shutdown(wait=True)


def _terminate_pool(pool) -> None:
    """Cancel what has not started and end the worker processes now (a running point is not
    waited for; it has no status.json, so a resumed sweep runs it again)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        if proc.is_alive():
            proc.terminate()
    for proc in processes:
        proc.join(timeout=5.0)
        if proc.is_alive():
            proc.kill()


_ADDRESS = re.compile(r"^(tcp|tls|ws|wss|inproc|ucx)://\[?[A-Za-z0-9_.:\-]+\]?:\d{1,5}/?$")


def _dask_client(address: str):
    """A connected ``distributed.Client``, or ConfigError within about
    :data:`DASK_CONNECT_TIMEOUT_S` naming the address (malformed, unreachable, no scheduler)."""
    try:
        from distributed import Client
    except ImportError:  # pragma: no cover - pinned dependency
        raise ConfigError("address: Dask distributed is not installed (pip install 'dask[distributed]')") from None
    text = str(address).strip()
    kwargs = {}
    if text.endswith(".json") and "://" not in text:
        if not Path(text).is_file():
            raise ConfigError(f"address: scheduler file '{text}' does not exist")
        kwargs["scheduler_file"] = text
    else:
        m = _ADDRESS.match(text)
        if m is None or not 0 < int(text.rstrip("/").rsplit(":", 1)[1]) < 65536:
            raise ConfigError(f"address: expected tcp://HOST:PORT (or tls://, ws://, or a scheduler .json file), "
                              f"got '{address}'")
        kwargs["address"] = text
    import logging

    log = logging.getLogger("distributed")
    level = log.level
    log.setLevel(logging.CRITICAL)  # the failed attempts are reported below, in one line
    try:
        return Client(timeout=DASK_CONNECT_TIMEOUT_S, **kwargs)
    except Exception as exc:
        reason = f"{type(exc).__name__}: {exc}".splitlines()[0][:200]
        raise ConfigError(f"address: no Dask scheduler reachable at '{address}' within "
                          f"{DASK_CONNECT_TIMEOUT_S:g} s ({reason})") from None
    finally:
        log.setLevel(level)


def _run_dask(scenario, todo, client, figures, finish, bar, threads=1) -> None:
    from distributed import as_completed

    futures = {}
    for batch in _batches(todo, threads):  # a batch of points per task (threads > 1: on the worker's threads)
        def submit(fn, *args, batch=batch):
            return client.submit(fn, *args, pure=False, key=f"railflex-{batch[0]['id']}-{time.time_ns()}")

        futures[_submit_batch(submit, scenario, batch, figures, threads)] = batch
    try:
        for fut in as_completed(list(futures)):
            _finish_batch(fut, futures[fut], finish, bar)
    except BaseException:  # Ctrl-C, SIGTERM: the scheduler drops the tasks nobody waits for
        client.cancel(list(futures))
        raise
