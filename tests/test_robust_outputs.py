"""Consistent outputs: damping as a ratio in JSON, the run's variant order in reports, the
real-time factor without the loop's compilation."""

import json

import pytest

from railflex.cli import main


def _damping_values(obj, path=""):
    if isinstance(obj, dict):
        for k, v in obj.items():
            if "damping" in k and isinstance(v, (int, float)):
                yield f"{path}.{k}", float(v)
            else:
                yield from _damping_values(v, f"{path}.{k}")
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _damping_values(v, f"{path}[{i}]")


@pytest.mark.parametrize("argv", [["linearize", "beam-vehicle", "--json"], ["modes", "beam-carbody", "--json"]])
def test_damping_in_json_is_a_ratio(argv, capsys):
    assert main(argv) == 0
    values = list(_damping_values(json.loads(capsys.readouterr().out)))
    assert values, "the output holds damping values"
    assert all(0.0 <= v < 1.0 for _, v in values), [x for x in values if not 0.0 <= x[1] < 1.0]


def test_report_keeps_the_variant_order_of_the_run(tmp_path):
    from railflex.scenarios.results import load_results
    from railflex.scenarios.runner import run_scenario

    order = ["observer", "uncontrolled"]  # not the alphabetical or the registry order
    result, folder = run_scenario("carbody-alone", overrides=["duration=0.6", "settle=0.1", "cases=[\"torsion\", \"bending\"]",
                                                             f"variants={json.dumps(order)}"],
                                  out_dir=tmp_path / "r", recording=False, figures=False)
    back = load_results(folder)
    assert list(back.metrics["cases"]) == ["torsion", "bending"]
    assert list(back.metrics["cases"]["bending"]["variants"]) == order
    assert [(r.case, r.variant) for r in back.runs] == [(r.case, r.variant) for r in result.runs]


def test_wall_time_leaves_the_compiled_loop_out():
    from railflex.mjcf.beam_body import free_free_beam_body
    from railflex.mjcf.build import build_vehicle
    from railflex.mjcf.parameters import beam_params
    from railflex.mjcf.simulate import Simulation

    from railflex.mjcf import simulate

    params = beam_params()
    sim = Simulation(build_vehicle(params, free_free_beam_body(mass=params.carbody.mass, n_modes=3)))
    simulate._LOOP_ENTRIES.clear()  # as in a fresh process: the loop is loaded (from numba's cache)
    res = sim.run(0.2)
    assert res.compile_time > 0.0 and res.wall_time > 0.0
    assert res.steps == 200
    # the next run with the same kinds of arguments reuses the loop's entry point: nothing loaded
    again = sim.run(0.2)
    assert again.compile_time == 0.0 and again.wall_time > 0.0


def test_loop_entry_key_separates_every_numba_type():
    """The run loop's entry points are cached by a cheap key of the arguments: arguments with
    the same key must have the same numba type (else a wrong entry point would be called)."""
    import itertools

    import numba
    import numpy as np

    from railflex.mjcf.simulate import _arg_key

    base = np.zeros((4, 3))
    ro = np.zeros(5)
    ro.setflags(write=False)
    samples = [base, np.zeros((4, 3), order="F"), base[:, 1], base[::2], np.zeros(5), ro, np.zeros(5, np.int64),
               np.zeros(0), np.zeros((1, 1)), 3, 2**40, 1.5, True, np.int64(2), np.float64(1.0),
               (np.zeros(2), np.zeros(2)), (np.zeros(2), ro), (np.zeros(2),)]
    for a, b in itertools.combinations(samples, 2):
        if _arg_key(a) == _arg_key(b):
            assert numba.typeof(a) == numba.typeof(b), (a, b)
    assert _arg_key(base) != _arg_key(base[:, 1]) and _arg_key(np.zeros(5)) != _arg_key(ro)
