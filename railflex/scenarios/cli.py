"""Commands ``railflex list | run | report | replay`` (registered by ``railflex.cli``).

- ``railflex list [--json]``: registered scenarios, whether their parts are available.
- ``railflex run NAME [--config FILE] [--set key=value ...] [--out DIR] [--json]
  [--no-recording] [--no-figures]``: resolve and validate the configuration (fails before
  the run, naming the field), run with progress bars on stderr, write the results folder.
  With ``--json`` stdout carries the metrics object and nothing else. A failed run (e.g.
  diverged) exits 1 with one error line and leaves ``failed.json``, no ``COMPLETE``; Ctrl-C
  exits 130 with one line (``interrupted at t = ... s; partial results in DIR, not marked
  complete``).
- ``railflex report DIR``: figures and ``report.md`` from a results folder.
- ``railflex replay DIR_OR_RRD [--web]``: open the recording in the Rerun viewer (a separate
  process), or say how when there is no display.

Public names: :func:`register`.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

from railflex.errors import ConfigError, FileFormatError, SimulationError

__all__ = ["register"]


def register(subparsers) -> None:
    """Add the scenario commands to the ``railflex`` argument parser."""
    p = subparsers.add_parser("list", help="list the registered scenarios",
                              description="List the registered scenarios and whether their parts are available.")
    p.add_argument("--json", action="store_true", help="print a JSON list instead of a table")
    p.set_defaults(func=_cmd_list)

    p = subparsers.add_parser("run", help="run a scenario and write its results folder",
                              description="Run a registered scenario; writes config.toml, metrics.json, "
                                          "series/*.parquet, figures, recording.rrd and a COMPLETE marker.")
    p.add_argument("name", help="scenario name (see `railflex list`)")
    p.add_argument("--config", metavar="FILE", help="TOML file replacing the shipped configuration")
    p.add_argument("--set", dest="overrides", metavar="KEY=VALUE", action="append", default=[],
                   help="override a configuration field, dotted keys (repeatable), e.g. --set duration=5")
    p.add_argument("--out", metavar="DIR", help="results folder (default results/NAME-YYYYmmdd-HHMMSS)")
    p.add_argument("--json", action="store_true", help="print only the metrics JSON on stdout")
    p.add_argument("--no-recording", action="store_true", help="do not write recording.rrd")
    p.add_argument("--recording", choices=("default", "full"), default="default",
                   help="what recording.rrd holds: 'default' (100 samples/s, 3D over 5 s, the full channel set "
                        "for the first case; sized for a person to look at) or 'full' (every sample and channel, "
                        "3D over the whole run; several times larger)")
    p.add_argument("--no-figures", action="store_true", help="do not write figures and report.md")
    p.add_argument("--engine", default="reference", metavar="NAME",
                   help="reference (default: the compiled run loop) or native (every railflex force inside "
                        "MuJoCo's mj_step; same results to round-off; beam-vehicle, carbody-alone, metro-straight, metro-curve)")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bars on stderr (default: when stderr is a terminal)")
    p.set_defaults(func=_cmd_run)

    p = subparsers.add_parser("config", help="print a scenario's configuration with units and descriptions",
                              description="Print the configuration of a scenario as TOML (every key with its unit "
                                          "and description); a starting point for --config FILE, where only the "
                                          "keys that differ need to stay.")
    p.add_argument("name", help="scenario name (see `railflex list`)")
    p.add_argument("--config", metavar="FILE", help="TOML file replacing the shipped configuration")
    p.add_argument("--set", dest="overrides", metavar="KEY=VALUE", action="append", default=[],
                   help="override a configuration field, dotted keys (repeatable)")
    p.set_defaults(func=_cmd_config)

    p = subparsers.add_parser("report", help="figures and a Markdown summary from a results folder",
                              description="Write figures/*.png and report.md from a results folder.")
    p.add_argument("folder", metavar="DIR")
    p.set_defaults(func=_cmd_report)

    p = subparsers.add_parser("replay", help="open a run's Rerun recording",
                              description="Open recording.rrd of a results folder (or an .rrd file) in the Rerun viewer.")
    p.add_argument("path", metavar="DIR_OR_RRD")
    p.add_argument("--web", action="store_true", help="serve the web viewer over HTTP instead of the native one")
    p.add_argument("--port", type=int, default=9090, help="HTTP port of --web (default 9090)")
    p.add_argument("--grpc-port", type=int, default=0,
                   help="port of the viewer's data (gRPC) server with --web (default 0: a free port)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address --web listens on (default 127.0.0.1, this machine only; 0.0.0.0 for all "
                        "interfaces, which exposes the viewer to the network)")
    p.set_defaults(func=_cmd_replay)


def _cmd_config(args) -> int:
    from railflex.scenarios.config_docs import documented_toml
    from railflex.scenarios.registry import get_entry
    from railflex.scenarios.runner import resolve_config

    cfg = resolve_config(args.name, config_path=args.config, overrides=args.overrides)
    print(documented_toml(get_entry(args.name), cfg), end="")
    return 0


def _cmd_list(args) -> int:
    from railflex.scenarios.registry import SUITE

    rows = []
    for entry in SUITE.values():
        ok, reason = entry.available()
        rows.append({"name": entry.name, "available": ok, "seed_section": entry.seed_section,
                     "summary": entry.summary, "needs": entry.owner, "reason": reason})
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    width = max(len(r["name"]) for r in rows)
    for r in rows:
        section = f"seed {r['seed_section']}" if r["seed_section"] else "tool"
        status = "" if r["available"] else f"  [{r['reason']}]"
        print(f"{r['name']:<{width}}  {section:<14} {r['summary']}{status}")
    return 0


def _cmd_run(args) -> int:
    from railflex.scenarios.runner import default_out_dir, resolve_config, run_scenario

    cfg = resolve_config(args.name, config_path=args.config, overrides=args.overrides)  # fails early
    out = Path(args.out) if args.out else default_out_dir(args.name)
    progress = sys.stderr.isatty() if args.progress is None else args.progress
    try:
        result, folder = run_scenario(args.name, cfg, out_dir=out, recording=_recording_choice(args),
                                      figures=not args.no_figures, progress=progress, engine=args.engine)
    except SimulationError as exc:
        print(f"railflex run: error: {exc}; details in {out / 'failed.json'}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt as exc:
        t = getattr(exc, "sim_time_s", None)
        when = f"at t = {t:.3f} s" if t is not None else "outside the time simulation"
        print(f"interrupted {when}; partial results in {out}, not marked complete", file=sys.stderr)
        return 128 + int(getattr(exc, "signal", 2))  # 130 for Ctrl-C (SIGINT), 143 for SIGTERM
    if args.json:
        print(json.dumps(result.metrics, indent=2, sort_keys=True))
        return 0
    print(_text_summary(result.metrics))
    print(f"results: {folder}")
    if not args.no_recording:
        print(f"recording: {folder / 'recording.rrd'}  (railflex replay {folder})")
    return 0


def _recording_choice(args):
    if args.no_recording:
        return False
    if args.recording == "full":
        from railflex.viz.recording import RecordingOptions

        return RecordingOptions.full()
    return True


def _text_summary(metrics) -> str:
    from railflex.scenarios.result import frequency_study_rows, is_frequency_study

    lines = [f"scenario {metrics['scenario']}"]
    for case, body in metrics["cases"].items():
        variants = body.get("variants")
        if not variants:
            values = ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}" for k, v in body.items())
            lines.append(f"  {case}: {values}")
            continue
        if is_frequency_study(body):
            header, rows = frequency_study_rows(body)
            lines.append(f"  {case}: frequencies")
            lines += ["    " + "".join(f"{c:>24}" for c in header)]
            lines += ["    " + "".join(f"{c:>24}" for c in row) for row in rows]
            continue
        lines.append(f"  {case}: ISO 2631 Wk weighted RMS of a_z (m/s^2)")
        names = list(variants)
        points = list(dict.fromkeys(p for v in names for p in variants[v]["weighted_rms"]))
        lines.append("    " + f"{'point':<14}" + "".join(f"{v:>14}" for v in names))
        for p in points:
            vals = "".join(f"{variants[v]['weighted_rms'].get(p, float('nan')):>14.4g}" for v in names)
            lines.append(f"    {p:<14}{vals}")
    return "\n".join(lines)


def _cmd_report(args) -> int:
    from railflex.scenarios.results import load_results
    from railflex.viz.report import write_report

    result = load_results(args.folder)
    files = write_report(result, args.folder)
    print(f"report: {Path(args.folder) / 'report.md'} ({len(files) - 1} figures)")
    return 0


def _has_display() -> bool:
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _viewer_binary() -> list[str]:
    """The Rerun viewer executable of the installed ``rerun-sdk`` (``rerun_cli/rerun``), or
    ``python -m rerun`` when it is not found."""
    try:
        import rerun_cli

        exe = Path(rerun_cli.__file__).with_name("rerun.exe" if sys.platform == "win32" else "rerun")
        if exe.is_file() and os.access(exe, os.X_OK):
            return [str(exe)]
    except ImportError:  # pragma: no cover - a dependency of rerun-sdk
        pass
    return [sys.executable, "-m", "rerun"]


def _parent_death_signal():
    """``preexec_fn`` of the viewer (Linux): the kernel sends it SIGTERM when railflex dies,
    whatever kills railflex (SIGKILL included)."""
    import ctypes
    import signal

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGTERM), 0, 0, 0)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        pass


def _serve(cmd: list[str]) -> int:
    """Run the viewer server until it ends or railflex is stopped; it never outlives railflex
    (Ctrl-C, SIGTERM: terminated here; SIGKILL: by the parent-death signal on Linux)."""
    proc = subprocess.Popen(cmd, preexec_fn=_parent_death_signal if sys.platform.startswith("linux") else None)
    try:
        return proc.wait()
    except KeyboardInterrupt:
        return 0
    finally:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def _cmd_replay(args) -> int:
    path = Path(args.path)
    rrd = path / "recording.rrd" if path.is_dir() else path
    if not rrd.is_file():
        raise FileFormatError(f"replay: no recording at '{rrd}' (run without --no-recording, or give an .rrd file)")
    if rrd.suffix != ".rrd":
        raise ConfigError(f"replay path: expected a results folder or an .rrd file, got '{path}'")
    viewer = [sys.executable, "-m", "rerun"]
    if args.web:
        if not 0 <= int(args.port) < 65536:
            raise ConfigError(f"--port: expected 0..65535, got {args.port}")
        # the viewer binary itself (not the `python -m rerun` launcher, whose child would outlive it)
        cmd = _viewer_binary() + ["--serve-web", "--bind", str(args.host), "--port", str(args.grpc_port),
                                  "--web-viewer-port", str(args.port), str(rrd)]
        shown = "localhost" if args.host in ("127.0.0.1", "::1", "localhost") else args.host
        print(f"serving the Rerun web viewer for {rrd} at http://{shown}:{args.port} (Ctrl-C to stop)",
              file=sys.stderr)
        return _serve(cmd)
    if not _has_display():
        print(
            f"no display found (DISPLAY/WAYLAND_DISPLAY unset). To view {rrd}:\n"
            f"  - copy it to a machine with a display and run `rerun {rrd.name}` (pip install rerun-sdk==0.41.0), or\n"
            f"  - serve the web viewer from here: `railflex replay --web {args.path}` and open the printed URL\n"
            f"    (forward the port over ssh if needed), or\n"
            f"  - drag the file onto https://rerun.io/viewer (version 0.41)."
        )
        return 0
    subprocess.Popen(viewer + [str(rrd)], start_new_session=True)
    print(f"opened {rrd} in the Rerun viewer")
    return 0
