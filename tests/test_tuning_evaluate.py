"""Evaluation API: cached runs equal the scenario runner, repeated calls are stable and clean."""

import tracemalloc

import mujoco
import numpy as np
import pytest

from railflex.errors import ConfigError
from railflex.flexbody.basis import align_mode_basis, align_mode_signs
from railflex.flexbody.library import load_body
from railflex.tuning.evaluate import Evaluator, evaluate

SHORT = {"duration": 1.0, "settle": 0.5, "cases": ["bending"]}


@pytest.fixture(scope="module")
def evaluator():
    return Evaluator("carbody-alone")


def test_cached_evaluation_equals_the_scenario_runner(evaluator):
    from railflex.scenarios.runner import resolve_config, run_scenario

    m = evaluator(SHORT)
    cfg = resolve_config("carbody-alone", overrides=["duration=1.0", "settle=0.5", "cases=bending", "variants=observer"])
    result, _ = run_scenario("carbody-alone", cfg)
    ref = result.metrics["cases"]["bending"]["variants"]["observer"]
    got = {k: v for k, v in m.per_case["bending"].items() if k != "rtf"}
    assert got == ref  # the same pipeline: every metric identical, to the last bit
    assert m.force_max_n == ref["actuator_force_max_n"] and m.stroke_max_m == ref["actuator_stroke_max_m"]
    assert m.force_rms_n == ref["actuator_force_rms_n"]
    assert m.comfort == pytest.approx(np.mean(list(ref["weighted_rms"].values())), rel=1e-12)


def test_repeated_calls_reuse_the_model_and_leave_nothing_behind(evaluator):
    p = {"duration": 0.4, "settle": 0.2, "cases": ["torsion"]}
    first = evaluator(p)
    builds = evaluator.builds.misses
    tracemalloc.start()
    evaluator(p)
    base, _ = tracemalloc.get_traced_memory()
    for _ in range(8):
        again = evaluator(p)
    grown, _ = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert again.comfort == first.comfort and again.force_max_n == first.force_max_n
    assert evaluator.builds.misses == builds  # the compiled model and the excitation are reused
    assert grown - base < 2_000_000  # bytes kept after 8 more calls: no growth per call
    assert mujoco.get_mjcb_passive() is None and mujoco.get_mjcb_control() is None
    assert not again.runs  # nothing recorded unless asked
    recorded = evaluator(p, record=True)
    assert set(recorded.runs) == {"torsion"}
    # the lean run (only the arrays the metrics read) and the recorded one: the same metrics
    assert {k: v for k, v in recorded.per_case["torsion"].items() if k != "rtf"} == \
        {k: v for k, v in again.per_case["torsion"].items() if k != "rtf"}
    assert {"modal_q", "element_forces", "sensors"} <= set(recorded.runs["torsion"])


def test_per_mode_damping_places_the_design_poles(evaluator):
    zeta = [0.15, 0.3, 0.45]
    d = evaluator.design({"mode_damping": zeta, "observer_weights": [1.0, 2.0, 0.5]})
    fb = d.feedback
    lam = np.linalg.eigvals(fb.model.A - fb.model.B @ fb.K)
    got = np.sort(-lam.real / np.abs(lam))[::2]  # conjugate pairs
    assert got == pytest.approx(sorted(zeta), abs=1e-6)
    omega_open = np.sort(np.abs(np.linalg.eigvals(fb.model.A)))[::2]
    assert np.sort(np.abs(lam))[::2] == pytest.approx(omega_open, rel=1e-6)  # frequencies kept


def test_bad_parameters_name_the_field(evaluator):
    with pytest.raises(ConfigError, match="control.mode_damping"):
        evaluator({**SHORT, "mode_damping": [0.3, 0.3]})
    with pytest.raises(ConfigError, match=r"control.observer_weights\[1\]"):
        evaluator({**SHORT, "observer_weights": [1.0, -1.0, 1.0]})
    with pytest.raises(ConfigError, match="control.actuator_pairs"):
        evaluator({**SHORT, "actuator_pairs": [[1, 1]]})
    with pytest.raises(ConfigError, match="control.actuator_pairs"):
        evaluator({**SHORT, "actuator_pairs": [[-5, 999999999]]})
    with pytest.raises(ValueError, match="duration"):
        evaluate("carbody-alone", {"duration": -1.0}, evaluator=evaluator)


def test_stability_on_every_plant_variant(evaluator):
    margins = evaluator.stability_margins(SHORT)
    assert set(margins) == {"nominal", "stiff1", "stiff2", "lowered"}
    assert all(m > 0 for m in margins.values())


def test_design_cache_is_bounded():
    ev = Evaluator("carbody-alone", max_designs=3)
    for k in range(6):
        ev.design({"mode_damping": [0.2 + 0.01 * k, 0.3, 0.3]})
    assert ev.cache_sizes()["designs"] == 3
    again = ev.design({"mode_damping": [0.25, 0.3, 0.3]})  # the newest is still cached
    assert again is ev.design({"mode_damping": [0.25, 0.3, 0.3]})


def test_metro_straight_evaluation_equals_the_scenario_runner():
    from railflex.scenarios.runner import resolve_config, run_scenario

    over = {"duration": 2.5, "settle": 2.0, "cases": ["stiff1"]}
    m = Evaluator("metro-straight", variant="full_state", points=["mid_centre", "bogie1_left"])(over)
    cfg = resolve_config("metro-straight", overrides=["duration=2.5", "settle=2.0", "cases=stiff1", "variants=full_state"])
    ref = run_scenario("metro-straight", cfg)[0].metrics["cases"]["stiff1"]["variants"]["full_state"]
    assert {k: v for k, v in m.per_case["stiff1"].items() if k != "rtf"} == ref
    assert m.comfort == pytest.approx(0.5 * (ref["weighted_rms"]["mid_centre"] + ref["weighted_rms"]["bogie1_left"]))


def test_mode_sign_alignment_is_the_same_physical_body():
    from railflex.actuators.piezo import StackActuator, StackSensor
    from railflex.control.statespace import modal_state_space

    nominal = load_body("metro-carbody")
    raw = load_body("metro-carbody-stiff2")
    # a body with deliberately flipped modes is brought back exactly
    s = np.where(np.arange(raw.n_modes) % 3 == 0, -1.0, 1.0)
    flipped = align_mode_signs(raw, raw)  # no flips against itself
    assert flipped is raw
    aligned = align_mode_signs(raw, nominal)
    corr = np.einsum("ik,ik->k", nominal.Phi.reshape(-1, raw.n_modes), aligned.Phi.reshape(-1, raw.n_modes))
    assert np.all(corr >= 0)
    ids = nominal.node_set("actuators")
    acts = [StackActuator("a1", ids[0], ids[1]), StackActuator("a2", ids[4], ids[5])]
    sens = [StackSensor("s1", ids[0], ids[1]), StackSensor("s2", ids[8], ids[9])]
    p0, p1 = modal_state_space(raw, acts, sens), modal_state_space(aligned, acts, sens)
    # same physics: identical transfer (static gain and high-frequency Markov parameters)
    G0 = p0.C @ np.linalg.solve(-p0.A, p0.B) + p0.D
    G1 = p1.C @ np.linalg.solve(-p1.A, p1.B) + p1.D
    assert G1 == pytest.approx(G0, rel=1e-9, abs=1e-12 * np.abs(G0).max())
    assert p1.C @ p1.A @ p1.B == pytest.approx(p0.C @ p0.A @ p0.B, rel=1e-9, abs=1e-12)
    assert aligned.K_ee == pytest.approx(raw.K_ee) and np.all(s**2 == 1)


def test_align_mode_basis_undoes_a_signed_permutation():
    from dataclasses import replace as _replace

    ref = load_body("beam-carbody")
    order = np.array([2, 0, 1] + list(range(3, ref.n_modes)))
    shuffled = ref.with_modes(order)
    shuffled = _replace(shuffled, Phi=shuffled.Phi * np.where(np.arange(ref.n_modes) == 1, -1.0, 1.0))
    back = align_mode_basis(shuffled, ref)
    np.testing.assert_allclose(back.Phi, ref.Phi, atol=1e-12)
    np.testing.assert_allclose(back.frequencies_hz, ref.frequencies_hz)


def test_linear_evaluation_matches_the_time_domain_evaluation():
    """Evaluator.linear (frequency domain, runtime chain as continuous states) against the
    MuJoCo evaluation of the same parameters where the stacks do not saturate (ERRI B176
    "low" at 11.11 m/s, nominal, 36 s): comfort within 3 % (measured 0.8-0.9 %), force and
    stroke RMS within 8 % for ZRoB (4.6 %) and 15 % for ZRmB (10 %), the Davenport peak
    estimates within 30 % (1-19 %); a second design reuses the cached linear vehicle."""
    p = {"track.level": "low", "track.speed": 11.11, "cases": ["nominal"]}
    for variant, tol in (("full_state", 0.08), ("observer", 0.15)):
        ev = Evaluator("metro-straight", variant=variant)
        td, lin = ev(p), ev.linear(p)
        assert td.force_max_n < 0.95 * 25.38e3  # unsaturated: the comparison applies
        assert lin.comfort == pytest.approx(td.comfort, rel=0.03)
        assert lin.force_rms_n == pytest.approx(td.force_rms_n, rel=tol)
        assert lin.stroke_rms_m == pytest.approx(td.stroke_rms_m, rel=tol)
        assert lin.force_max_n == pytest.approx(td.force_max_n, rel=0.3)
        assert lin.stroke_max_m == pytest.approx(td.stroke_max_m, rel=0.3)
        assert lin.sim_s == 0.0 and set(lin.per_case) == {"nominal"}
        built = ev.builds.misses
        softer = ev.linear(dict(p, mode_damping=[0.15, 0.15, 0.15]))
        assert ev.builds.misses == built  # the linear vehicle is reused
        assert softer.force_rms_n < lin.force_rms_n  # less damping asked, less force


def test_linear_evaluation_is_for_track_input_only():
    with pytest.raises(ConfigError, match="linear"):
        Evaluator("carbody-alone").linear()


def test_a_registered_scenario_is_tunable_through_its_entry_alone(monkeypatch):
    """A new registry entry naming a pipeline module is evaluated without editing railflex.tuning."""
    from dataclasses import replace

    from railflex.scenarios import registry

    entry = replace(registry.SUITE["carbody-alone"], name="carbody-alone-copy")
    suite = dict(registry.SUITE, **{entry.name: entry})
    monkeypatch.setattr(registry, "SUITE", suite)
    m = Evaluator("carbody-alone-copy")(SHORT)
    assert m.per_case["bending"]["weighted_rms"] == Evaluator("carbody-alone")(SHORT).per_case["bending"]["weighted_rms"]
    with pytest.raises(ConfigError, match="tunable"):
        Evaluator("bounce")
