"""``railflex view NAME`` and ``railflex export NAME --format mjcf --out DIR``: a scenario's run
as a MuJoCo-native model (:mod:`railflex.scenarios.native_case`).

- ``railflex view NAME [--case C] [--variant V] [--duration S] [--set K=V] [--config F]
  [--video FILE] [--no-realtime]``: MuJoCo's interactive viewer on the run, every railflex
  force and the controller inside ``mj_step``. Without a display it says so and writes a short
  video (animated GIF, offscreen renderer; ``MUJOCO_GL=egl`` headless) instead.
- ``railflex export NAME --format mjcf --out DIR [--case C] [--variant V] [--duration S]
  [--set K=V] [--config F]``: the MJCF, the engine plugin library and its data
  (:mod:`railflex.mjcf.plugin_export`); a MuJoCo user loads it without railflex.
"""

from __future__ import annotations

import argparse
import os
import sys

__all__ = ["register", "cmd_view", "export_mjcf_command", "add_case_arguments"]

_VIDEO_SECONDS = 5.0


def add_case_arguments(p, *, with_case: bool = True, with_duration: bool = True) -> None:
    """The run-selection options of ``view`` and ``export --format mjcf`` (a parser or group)."""
    if with_case:
        p.add_argument("--case", default=None, help="plant case (default: the scenario's first)")
    p.add_argument("--variant", default=None, choices=("uncontrolled", "full_state", "observer"),
                   help="controller variant (default observer)")
    if with_duration:
        p.add_argument("--duration", type=float, default=None, metavar="S", help="default: the scenario's")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="configuration override (repeatable), as for 'railflex run'")
    p.add_argument("--config", dest="config_path", default=None, metavar="FILE", help="TOML replacing the shipped one")


def _native_case(args):
    from railflex.scenarios.native_case import scenario_native

    return scenario_native(args.name, config_path=args.config_path, overrides=args.overrides, case=args.case,
                           variant=args.variant, duration=args.duration)


def cmd_view(args: argparse.Namespace) -> int:
    """Open a scenario's run in MuJoCo's viewer (railflex's dynamics inside mj_step)."""
    from railflex.mjcf.native_view import has_display, render_gif, view

    nc = _native_case(args)
    print(f"{nc.scenario} {nc.case}/{nc.variant}: {nc.duration:g} s at {nc.native.dt * 1e3:g} ms steps", file=sys.stderr)
    if has_display() and args.video is None:
        view(nc.native, duration=nc.duration, realtime=not args.no_realtime)
        return 0
    path = args.video or f"{nc.scenario}-{nc.case}-{nc.variant}.gif"
    if args.video is None:
        print("view: no display (DISPLAY/WAYLAND_DISPLAY unset); writing a short video instead with the offscreen "
              f"renderer (MUJOCO_GL={os.environ.get('MUJOCO_GL', 'unset')})", file=sys.stderr)
    seconds = min(nc.duration, _VIDEO_SECONDS if args.video_seconds is None else args.video_seconds)
    out = render_gif(nc.native, path, duration=seconds)
    print(f"{out}: {seconds:g} s of the run")
    return 0


def export_mjcf_command(args: argparse.Namespace) -> int:
    """``railflex export NAME --format mjcf --out DIR``."""
    from railflex.mjcf.plugin_export import DEFAULT_CPU, export_mjcf

    args.name = args.source
    nc = _native_case(args)
    ex = export_mjcf(nc.native, args.out, cpu=args.cpu or DEFAULT_CPU)
    print(f"{ex.directory}: {ex.xml.name}, {ex.library.name}, {ex.data.name} ({nc.scenario} {nc.case}/{nc.variant}, "
          f"{ex.n_steps} steps of {ex.dt * 1e3:g} ms; plugin {ex.plugin_name})")
    return 0


def register(subparsers) -> None:
    from railflex.scenarios.native_case import native_scenarios

    v = subparsers.add_parser("view", help="a scenario's run in MuJoCo's viewer (railflex forces inside mj_step)",
                              description=cmd_view.__doc__, epilog=f"scenarios: {', '.join(native_scenarios())}")
    v.add_argument("name", metavar="NAME", help="scenario")
    add_case_arguments(v)
    v.add_argument("--video", default=None, metavar="FILE.gif", help="write a video instead of opening the viewer")
    v.add_argument("--video-seconds", type=float, default=None, metavar="S",
                   help=f"length of the video (default {_VIDEO_SECONDS:g} s or the run)")
    v.add_argument("--no-realtime", action="store_true", help="step as fast as possible in the viewer")
    v.set_defaults(func=cmd_view)
