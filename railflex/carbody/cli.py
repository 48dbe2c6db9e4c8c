"""``railflex calibrate-carbody``: FE model updating of the metro car body to target frequencies."""

from __future__ import annotations

import argparse
import json
from dataclasses import replace

__all__ = ["register"]


def _parse_target(text: str) -> tuple[str | int, float]:
    label, _, value = text.rpartition("=")
    if not label:
        raise argparse.ArgumentTypeError(f"target: expected LABEL=HZ or INDEX=HZ (e.g. 'torsion=9.9', '3=11.1'), got '{text}'")
    try:
        hz = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"target '{text}': frequency '{value}' is not a number") from None
    if label.isdigit():
        return int(label), hz  # elastic-mode index, 0 = first
    return label.replace("_", " "), hz


def _parse_shift(text: str) -> tuple[str, float]:
    label, _, value = text.rpartition("=")
    if not label or label.isdigit():
        raise argparse.ArgumentTypeError(f"lowered: expected LABEL=CHANGE (e.g. 'vertical_bending=-0.17'), got '{text}'")
    try:
        change = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"lowered '{text}': change '{value}' is not a number") from None
    if not -1.0 < change < 1.0:
        raise argparse.ArgumentTypeError(f"lowered '{text}': expected a relative change between -1 and 1, got {change}")
    return label.replace("_", " "), change


def _run(args: argparse.Namespace) -> int:
    import numpy as np

    from railflex.carbody.calibrate import (DEFAULT_KNOBS, DEFAULT_TARGETS, TAB_8_5_KNOBS, TAB_8_5_TARGETS, TAB_8_5_WEIGHTS,
                                            calibrate)
    from railflex.carbody.metro_fe import MetroCarParams
    from railflex.carbody.variants import LOWERED_MASSES

    p = MetroCarParams() if args.mesh_size is None else replace(MetroCarParams(), mesh_size=args.mesh_size)
    targets = args.target or (TAB_8_5_TARGETS if args.tab_8_5 else DEFAULT_TARGETS)
    weights = TAB_8_5_WEIGHTS if args.tab_8_5 and not args.target else None
    knobs = args.knobs or (TAB_8_5_KNOBS if args.tab_8_5 else DEFAULT_KNOBS)
    mass_targets = tuple((LOWERED_MASSES, label, change) for label, change in (args.lowered or ()))
    res = calibrate(p, knobs=knobs, targets=targets, weights=weights, mass_targets=mass_targets,
                    max_evaluations=args.max_evaluations, workers=args.workers)
    out = {
        "values": res.values,
        "targets": [{"label": lab, "target_hz": t, "frequency_hz": float(f), "error": float(e)}
                    for (lab, t), f, e in zip(targets, res.target_frequencies_hz, res.errors)],
        "modes": [{"frequency_hz": float(f), "label": lab} for f, lab in zip(res.frequencies_hz, res.labels)],
        # a label missing among the computed modes has no shift: null, not NaN (strict JSON)
        "lowered": [{"label": lab, "target_change": c, "change": float(a) if np.isfinite(a) else None}
                    for (_, lab, c), a in zip(mass_targets, res.mass_changes)],
        "mass_kg": p.total_mass,
        "evaluations": res.n_evaluations,
        "success": res.success,
    }
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for k, v in res.values.items():
            print(f"{k:20s} {v:.6g}")
        for t in out["targets"]:
            name = t["label"] if isinstance(t["label"], str) else f"elastic mode {t['label'] + 1}"
            print(f"{name:22s} {t['frequency_hz']:7.3f} Hz (target {t['target_hz']:.3f}, error {100 * t['error']:+.2f} %)")
        for t in out["lowered"]:
            got = "  (mode not found)" if t["change"] is None else f"{100 * t['change']:+7.2f} %"
            print(f"lowered {t['label']:14s} {got} (target {100 * t['target_change']:+.2f} %)")
    return 0


def register(subparsers) -> None:
    ps = subparsers.add_parser("calibrate-carbody", help="fit metro car-body parameters to target mode frequencies")
    ps.add_argument("--knobs", nargs="+", help="MetroCarParams fields to adjust (default: wall_skin ring_frame_scale cab_end_skin)")
    ps.add_argument("--target", nargs="+", type=_parse_target,
                    help="LABEL=HZ in mode order, e.g. vertical_bending=8.6 diagonal_distortion=9.375 torsion=9.9, "
                         "or INDEX=HZ for an elastic mode by index (0 = first), e.g. 3=11.1")
    ps.add_argument("--tab-8-5", action="store_true",
                    help="the shipped calibration: the seed's Tab 8.5 column A (first ten modes) and a 17th mode at 25 Hz, "
                         "with its weights and knobs (--knobs / --target override)")
    ps.add_argument("--lowered", nargs="+", type=_parse_shift,
                    help="mass-modification targets: relative changes of labelled modes when the lowered variant's masses "
                         "are added, e.g. vertical_bending=-0.17 diagonal_distortion=-0.07 (seed 9.3)")
    ps.add_argument("--workers", type=int, default=1, help="processes for the finite-difference Jacobian")
    ps.add_argument("--mesh-size", type=float, default=None, help="element size inside the optimiser (m)")
    ps.add_argument("--max-evaluations", type=int, default=30)
    ps.add_argument("--json", action="store_true")
    ps.set_defaults(func=_run)
