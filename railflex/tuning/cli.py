"""Commands ``railflex tune | sweep | bench | place`` (registered by ``railflex.cli``).

- ``railflex tune SCENARIO --trials N [--storage URL] [--study NAME] [--out DIR]
  [--set key=value ...] [--points p1,p2] [--seed S] [--threads N] [--json]``: Optuna study (SQLite
  ``OUT/study.db`` by default; the same command again continues it), Pareto summary on
  stdout, ``OUT/pareto.json`` and ``OUT/pareto.png``.
- ``railflex sweep SCENARIO --grid key=v1,v2 [--grid ...] [--set key=value ...] [--out DIR]
  [--workers N | --address tcp://host:port] [--threads N] [--retry-failed] [--json]``: grid sweep with
  per-run folders; rerun to resume. ``--threads N`` (tune, sweep): N native runs at once on
  threads (the cases of a trial; the points of a worker). Exit code 1 when a run failed (all runs are still done).
- ``railflex bench [--json] [--quick] [--no-exudyn]``: benchmarks (see :mod:`.bench`).
- ``railflex place [--count N] [--duration S] [--json]``: Gramian-based stack placement on
  the metro car body, verified by closed-loop ``carbody-alone`` runs.

Public names: :func:`register`.
"""

from __future__ import annotations

import json
import sys

from railflex.errors import ConfigError

__all__ = ["register"]


def register(subparsers) -> None:
    """Add the tuning commands to the ``railflex`` argument parser."""
    p = subparsers.add_parser("tune", help="tune the controller with Optuna (multi-objective, resumable)",
                              description="Multi-objective controller tuning (comfort vs actuator force and stroke) "
                                          "with closed-loop stability on all plant variants as a constraint.")
    p.add_argument("scenario", help="carbody-alone or metro-straight")
    p.add_argument("--trials", type=int, required=True, help="trials to add to the study")
    p.add_argument("--storage", metavar="URL", help="Optuna storage (default sqlite:///OUT/study.db)")
    p.add_argument("--study", metavar="NAME", help="study name (default tune-SCENARIO)")
    p.add_argument("--out", metavar="DIR", help="output folder (default results/tune-SCENARIO)")
    p.add_argument("--set", dest="overrides", metavar="KEY=VALUE", action="append", default=[],
                   help="configuration field fixed for every trial (repeatable), e.g. --set duration=3")
    p.add_argument("--points", metavar="P1,P2", help="floor points of the comfort objective (default all nine)")
    p.add_argument("--seed", type=int, default=0, help="sampler seed")
    p.add_argument("--linear", action="store_true",
                   help="metro-straight: evaluate trials on the linearised vehicle in the frequency domain "
                        "(~0.1 s each, exact where the stacks do not saturate; the study keeps this fidelity)")
    p.add_argument("--threads", type=int, default=1, metavar="N",
                   help="run the cases of each trial at once on N threads on the native engine (plain mj_step "
                        "with railflex's forces inside it; same metrics as the reference loop to ~1e-10); "
                        "default 1: one by one on the reference loop")
    p.add_argument("--json", action="store_true", help="print the summary JSON only")
    p.set_defaults(func=_cmd_tune)

    p = subparsers.add_parser("sweep", help="parameter sweep on a process pool or a Dask cluster",
                              description="Run a scenario over the Cartesian product of --grid axes; one results "
                                          "folder per run; failures recorded; rerun the command to resume.")
    p.add_argument("scenario", help="scenario name (see `railflex list`)")
    p.add_argument("--grid", metavar="KEY=V1,V2", action="append", required=True,
                   help="an axis of the grid (repeatable); values as TOML text")
    p.add_argument("--set", dest="overrides", metavar="KEY=VALUE", action="append", default=[],
                   help="override for every run (repeatable)")
    p.add_argument("--out", metavar="DIR", help="sweep folder (default results/sweep-SCENARIO)")
    p.add_argument("--workers", type=int, default=None, help="local worker processes (default: CPU count; 0 = inline)")
    p.add_argument("--address", metavar="URL", help="Dask distributed scheduler (tcp://host:port) instead of the pool")
    p.add_argument("--retry-failed", action="store_true", help="run points that failed before again")
    p.add_argument("--figures", action="store_true", help="write figures into every run folder")
    p.add_argument("--threads", type=int, default=1, metavar="N",
                   help="run N points at once in each worker (or inline) on threads, on the native engine "
                        "(plain mj_step with railflex's forces inside it; same metrics as the reference loop to "
                        "~1e-10; scenarios with a native engine only, not with --figures); default 1: one point "
                        "at a time on the reference loop")
    p.add_argument("--json", action="store_true", help="print the sweep summary JSON only")
    p.set_defaults(func=_cmd_sweep)

    p = subparsers.add_parser("bench", help="speed benchmarks (real-time factors, FE pipeline, sweep speed-up, Exudyn)",
                              description="Benchmarks of the hot paths; see railflex.tuning.bench.")
    p.add_argument("--json", action="store_true", help="print the JSON object only")
    p.add_argument("--quick", action="store_true", help="short runs, no sweep")
    p.add_argument("--no-exudyn", action="store_true", help="skip the Exudyn side-by-side run")
    p.set_defaults(func=_cmd_bench)

    p = subparsers.add_parser("place", help="Gramian-based actuator/sensor placement, verified in closed loop",
                              description="Choose stack actuator + collocated sensor segments on the metro car "
                                          "body's lower side sills for the design modes; verify by carbody-alone runs.")
    p.add_argument("--count", type=int, default=12, help="number of stacks (default 12, as the seed)")
    p.add_argument("--duration", type=float, default=3.0, help="verification run length, s (default 3)")
    p.add_argument("--no-verify", action="store_true", help="skip the closed-loop verification")
    p.add_argument("--json", action="store_true", help="print the JSON result only")
    p.set_defaults(func=_cmd_place)


def _overrides_dict(items) -> dict:
    from railflex.scenarios.config import parse_override

    return dict(parse_override(o) for o in items)


def _cmd_tune(args) -> int:
    from railflex.tuning.evaluate import Evaluator
    from railflex.tuning.tune import tune

    points = [p.strip() for p in args.points.split(",")] if args.points else None
    evaluator = Evaluator(args.scenario, points=points, threads=args.threads)
    out = args.out or f"results/tune-{args.scenario}"
    _, summary = tune(args.scenario, trials=args.trials, storage=args.storage, study_name=args.study, out_dir=out,
                      overrides=_overrides_dict(args.overrides), seed=args.seed, evaluator=evaluator,
                      progress=not args.json, fidelity="linear" if args.linear else "mujoco")
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(f"study {summary['study']}: {summary['trials']} trials ({summary['feasible']} feasible, "
          f"{summary['failed']} failed); results in {out}")
    print(f"{'trial':>5}  {'comfort m/s^2':>13}  {'force RMS kN':>12}  {'stroke RMS um':>13}  parameters")
    for r in summary["pareto"]:
        v = r["values"]
        tag = " (default)" if r["default"] else ""
        params = ", ".join(f"{k}={x:.3g}" for k, x in r["params"].items())
        print(f"{r['trial']:>5}  {v['comfort']:>13.4f}  {v['force'] / 1e3:>12.2f}  {v['stroke'] * 1e6:>13.2f}  "
              f"{params}{tag}")
    if summary["dominating_default"]:
        print(f"trials dominating the default design: {summary['dominating_default']}")
    return 0


def _cmd_sweep(args) -> int:
    from railflex.tuning.sweep import parse_grid, run_sweep

    if args.address and args.workers is not None:
        raise ConfigError("--workers: not used with --address (the Dask cluster has its own workers)")
    grid = parse_grid(args.grid)
    out = args.out or f"results/sweep-{args.scenario}"
    summary = run_sweep(args.scenario, grid, out_dir=out, overrides=args.overrides, workers=args.workers,
                        address=args.address, progress=not args.json, retry_failed=args.retry_failed,
                        figures=args.figures, threads=args.threads)
    if args.json:
        print(json.dumps(summary, indent=2, default=str))
    else:
        c = summary["counts"]
        print(f"sweep {args.scenario}: {c['ok']} ok, {c['failed']} failed, {c['pending']} pending "
              f"({summary['engine']}); folder {out}")
        for r in summary["points"]:
            if r.get("status") != "ok":
                print(f"  {r['id']} {r['point']}: {r.get('error', r.get('status'))}", file=sys.stderr)
    return 1 if summary["counts"]["failed"] or summary["counts"]["pending"] else 0


def _cmd_bench(args) -> int:
    from railflex.tuning.bench import run_bench

    log = None if args.json else (lambda msg: print(msg, file=sys.stderr))
    res = run_bench(quick=args.quick, exudyn=not args.no_exudyn, log=log)
    if args.json:
        print(json.dumps(res, indent=2, default=float))
        return 0
    for key in ("beam_vehicle_rtf", "metro_vehicle_rtf", "fe_pipeline_s", "sweep_speedup_2_workers",
                "exudyn_speed_ratio"):
        v = res[key]
        print(f"{key:<26} {'null' if v is None else f'{v:.3g}'}")
    ex = res["details"].get("exudyn", {})
    if ex.get("message"):
        print(f"exudyn: {ex['message']}")
    return 0


def _cmd_place(args) -> int:
    from railflex.tuning.evaluate import Evaluator
    from railflex.tuning.placement import choose_placement, layout_scores, segment_gramians, span_candidates, \
        verify_placement

    ev = Evaluator("carbody-alone")
    design = ev.design()
    body, modes = design.body, list(design.modes)
    default = [tuple(p) for p in design.placement[0]]
    cand = span_candidates(body, default)
    G = segment_gramians(body, cand, modes)
    chosen = choose_placement(body, cand, modes, args.count, gramians=G)
    h_def, s_def = layout_scores(*G, [cand.index(p) for p in default])
    res = {"modes": list(chosen.modes), "candidates": len(cand),
           "default": {"segments": default, "hankel": h_def.tolist(), "score": s_def},
           "gramian": {"segments": [list(p) for p in chosen.segments], "hankel": list(chosen.hankel),
                       "score": chosen.score}}
    if not args.no_verify:
        res["closed_loop"] = verify_placement(ev, {"default": default, "gramian": chosen.segments},
                                              params={"duration": float(args.duration)})
    if args.json:
        print(json.dumps(res, indent=2))
        return 0
    print(f"design modes {res['modes']}, {len(cand)} candidate segments")
    for name in ("default", "gramian"):
        h = ", ".join(f"{x:.3g}" for x in res[name]["hankel"])
        print(f"{name:>8}: score {res[name]['score']:.3f}, Hankel per mode {h}")
    if "closed_loop" in res:
        cl = res["closed_loop"]
        print(f"closed loop ({args.duration:g} s, carbody-alone, observer): uncontrolled comfort "
              f"{cl['uncontrolled_comfort']:.4f} m/s^2")
        for name in ("default", "gramian"):
            r = cl[name]
            print(f"{name:>8}: comfort {r['comfort']:.4f} m/s^2, force RMS {r['force_rms_n'] / 1e3:.2f} kN, "
                  f"stroke RMS {r['stroke_rms_m'] * 1e6:.2f} um, margin {r['min_margin_per_s']:.3f} 1/s")
    print("gramian segments:", res["gramian"]["segments"])
    return 0
