"""Record the metrics of every scenario at its shipped defaults, shortened, for the pipeline
regression test (``tests/test_pipeline_baseline.py``).

Run from the repository root with the project's venv: ``python tests/baseline/record.py``.
Re-record only on purpose (a physics change), and say so in the commit message.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

# scenario -> overrides of the short run (shipped defaults otherwise)
SHORT_RUNS: dict[str, list[str]] = {
    "cantilever": ["duration=0.4"],
    "beam-vehicle": ["duration=2.5", "weakened_duration=2.5", "settle=1.0"],
    "carbody-alone": ["duration=1.0", "settle=0.5"],
    "metro-straight": ["duration=2.5", "settle=1.0", "cases=nominal,stiff2,load50"],
    "metro-curve": ["duration=2.5", "settle=1.0", "cases=regular,fault1,fault2", "fault2_time_s=1.5"],
    "occupancy": ["loads=[0.0, 100.0]", "distributions=[\"mid\"]"],
    "modal-synthesis": ["studies=[\"ladder-frame\"]", "frame_elements_per_metre=6.0", "frame_modes=8"],
    "bounce": [],
}

BASELINE = Path(__file__).with_name("metrics.json")


def record(names=None) -> dict:
    from railflex.scenarios.runner import run_scenario

    out = {}
    for name, overrides in SHORT_RUNS.items():
        if names and name not in names:
            continue
        t0 = time.perf_counter()
        result, _ = run_scenario(name, overrides=overrides, recording=False, figures=False)
        # the run identity (config hash, source revision) is not a result: it changes with every commit
        metrics = {k: v for k, v in result.metrics.items() if k != "run"}
        out[name] = {"overrides": overrides, "metrics": metrics}
        print(f"{name}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return out


if __name__ == "__main__":
    data = record(sys.argv[1:])
    if BASELINE.exists() and sys.argv[1:]:
        old = json.loads(BASELINE.read_text())
        old.update(data)
        data = old
    BASELINE.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
