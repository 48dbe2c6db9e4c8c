"""Benchmarks: the linear reference of the side-by-side problem, the Exudyn fallback, the bench JSON."""

import json

import numpy as np
import pytest
import scipy.linalg as sla

from railflex.tuning import exudyn_compare as ec


@pytest.fixture(scope="module")
def problem():
    return ec.linear_problem()


def test_linear_reference_frequencies_match_the_free_body(problem):
    # stiff springs aside, the suspended body's elastic frequencies stay close to the
    # free-free ones; the rigid modes sit at the secondary-suspension frequencies (~1 Hz)
    lam = sla.eigh(problem["K"], problem["M"], eigvals_only=True)
    f = np.sqrt(np.maximum(lam, 0)) / (2 * np.pi)
    assert np.sum(f < 3.0) == 6 and f[:6].min() > 0.3
    assert np.min(np.abs(f - problem["frequency_hz"])) / problem["frequency_hz"] < 0.02


def test_reference_solution_satisfies_the_equations(problem):
    t = np.arange(0, 0.2, 1e-4)
    y = ec.reference_response(problem, t)
    assert y[0] == pytest.approx(0.0, abs=1e-15)
    # independent check: implicit-midpoint integration of the same ODE at a tiny step
    M, K, D, b, c = (problem[k] for k in ("M", "K", "D", "b", "c"))
    N = M.shape[0]
    A = np.block([[np.zeros((N, N)), np.eye(N)], [-np.linalg.solve(M, K), -np.linalg.solve(M, D)]])
    Bv = np.concatenate([np.zeros(N), np.linalg.solve(M, b)])
    h, w = 2.5e-5, 2 * np.pi * problem["frequency_hz"]
    L = np.linalg.inv(np.eye(2 * N) - 0.5 * h * A)
    R = L @ (np.eye(2 * N) + 0.5 * h * A)
    z = np.zeros(2 * N)
    out = [0.0]
    for k in range(int(round(0.2 / h)) - 1):
        z = R @ z + L @ (h * Bv * np.sin(w * (k + 0.5) * h))
        if (k + 1) % 4 == 0:
            out.append(c @ z[:N])
    out = np.array(out)
    n = min(out.size, y.size)
    assert np.max(np.abs(out[:n] - y[:n])) < 2e-3 * np.max(np.abs(y))


def test_mujoco_vehicle_matches_the_independent_linear_reference(problem):
    t, y, _ = ec.railflex_response(problem, 1.0)
    ref = ec.reference_response(problem, t - t[0])
    assert np.sqrt(np.mean((y - ref) ** 2)) / np.sqrt(np.mean(ref**2)) < 0.01


def test_side_by_side_native_engine_equals_the_reference_loop(problem):
    """The benchmark's railflex side runs on the native engine; same response as the loop."""
    t_n, y_n, _ = ec.railflex_response(problem, 0.3, timestep=1e-3)
    t_r, y_r, _ = ec.railflex_response(problem, 0.3, timestep=1e-3, engine="reference")
    np.testing.assert_array_equal(t_n, t_r)
    assert np.max(np.abs(y_n - y_r)) < 1e-9 * np.max(np.abs(y_r))


def test_mujoco_vehicle_converges_at_second_order(problem):
    """With the modal damping split half implicit / half explicit (trapezoidal in the
    leapfrog reading of semi-implicit Euler) the error against the exact linear response
    falls ~4x per halved step; the step-matched modal mass and damping cut it 14x (measured
    0.017 / 0.0042 % at 1 / 0.5 ms over 2 s; without matching 0.24 / 0.059 %; all-implicit
    damping: 0.84 / 0.48 %, first order)."""
    errs = []
    for h in (1e-3, 5e-4):
        t, y, _ = ec.railflex_response(problem, 2.0, timestep=h)
        ref = ec.reference_response(problem, t - t[0])
        errs.append(np.sqrt(np.mean((y - ref) ** 2)) / np.sqrt(np.mean(ref**2)))
    assert errs[0] < 4e-4
    assert errs[0] / errs[1] > 3.0
    t, y, _ = ec.railflex_response(problem, 2.0, timestep=1e-3, step_matched=False)
    ref = ec.reference_response(problem, t - t[0])
    plain = np.sqrt(np.mean((y - ref) ** 2)) / np.sqrt(np.mean(ref**2))
    assert 0.001 < plain < 0.004 and plain > 8 * errs[0]


def test_cpu_at_error_interpolates_log_log():
    runs = [{"rel_rms_error": 0.01, "cpu_s": 1.0}, {"rel_rms_error": 0.04, "cpu_s": 0.5}]
    assert ec._cpu_at_error(runs, 0.02) == pytest.approx(np.sqrt(0.5))  # geometric midpoint
    assert ec._cpu_at_error(runs, 0.001) is None and ec._cpu_at_error(runs, 0.1) is None


def test_bench_degrades_without_exudyn(monkeypatch):
    import builtins

    real = builtins.__import__

    def no_exudyn(name, *args, **kwargs):
        if name == "exudyn" or name.startswith("exudyn."):
            raise ImportError("No module named 'exudyn'")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_exudyn)
    res = ec.compare()
    assert res["available"] is False and res["speed_ratio"] is None and "exudyn" in res["message"].lower()


@pytest.mark.benchmark
def test_exudyn_side_by_side():
    pytest.importorskip("exudyn")
    res = ec.compare()
    assert res["available"] and res["speed_ratio"] > 0
    assert res["accuracy"]["railflex_rel_rms_error"] < 0.01


@pytest.mark.benchmark
def test_bench_json_keys(capsys):
    from railflex.cli import main

    assert main(["bench", "--json", "--quick", "--no-exudyn"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("beam_vehicle_rtf", "metro_vehicle_rtf", "fe_pipeline_s"):
        assert isinstance(out[key], float) and out[key] > 0
    assert "sweep_speedup_2_workers" in out and out["exudyn_speed_ratio"] is None
    nat = out["details"]["native_step"]["beam_vehicle"]
    assert nat["native_step_over_mujoco"] == pytest.approx(nat["native_us_per_step"] / nat["mujoco_us_per_step"])
    roll = out["details"]["rollout"]
    assert roll["speedup_over_plain_mujoco"] == pytest.approx(roll["speedup_2_threads"]
                                                              / roll["plain_mujoco_speedup_2_threads"])
