"""Command-line interface: ``railflex COMMAND ...``.

Each command lives next to the code it drives, in a module exposing
``register(subparsers) -> None`` that adds its parser and sets ``func`` (a callable taking the
parsed ``argparse.Namespace`` and returning an exit code). The list below is explicit so that
``railflex --help`` shows exactly the commands that exist.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys

__all__ = ["main", "build_parser"]

# Modules providing ``register(subparsers)``; one line per command family.
_COMMAND_MODULES: tuple[str, ...] = (
    "railflex.flexbody.cli",
    "railflex.scenarios.cli",
    "railflex.comfort.cli",
    "railflex.exchange.cli",
    "railflex.mjcf.cli",
    "railflex.track.cli",
    "railflex.scenarios.occupancy_cli",
    "railflex.tuning.cli",
    "railflex.carbody.cli",
    "railflex.scenarios.metro_ride",
    "railflex.scenarios.control_study",
    "railflex.scenarios.native_cli",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="railflex",
        description="Rail vehicles with a flexible car body and active vibration control (MuJoCo).",
    )
    from railflex.version import __version__

    parser.add_argument("--version", action="version", version=f"railflex {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module_name in _COMMAND_MODULES:
        importlib.import_module(module_name).register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    from railflex.errors import RailflexError

    # SIGTERM unwinds like Ctrl-C: sweeps shut their worker pools down, runs record failed.json
    previous = signal.signal(signal.SIGTERM, _terminated)
    try:
        return int(args.func(args) or 0)
    except RailflexError as exc:  # one line, no traceback; 2 for bad input (see railflex.errors)
        print(f"railflex {args.command}: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt as exc:  # one line, no traceback; 128 + signal number
        print(f"railflex {args.command}: interrupted", file=sys.stderr)
        return 128 + int(getattr(exc, "signal", signal.SIGINT))
    finally:
        signal.signal(signal.SIGTERM, previous)


def _terminated(signum, frame):
    exc = KeyboardInterrupt("terminated (SIGTERM)")
    exc.signal = signum
    raise exc


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
