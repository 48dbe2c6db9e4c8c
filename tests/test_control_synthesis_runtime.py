"""StateSpaceController (dynamic output feedback) in the compiled run loop against its Python
path, and the metro output-feedback designs' closed loops."""

import numpy as np
import pytest

from railflex.actuators.piezo import StackActuator, StackSensor
from railflex.actuators.placement import choose_stack_segments
from railflex.control.runtime import statespace_controller
from railflex.control.zeroed import ZeroedController
from railflex.flexbody.arm_nodes import with_arm_nodes
from railflex.mjcf.build import BuildOptions, build_vehicle
from railflex.mjcf.cli import seed_beam_body
from railflex.mjcf.parameters import beam_params
from railflex.mjcf.simulate import Simulation
from railflex.mjcf.track_input import KinematicTrack


@pytest.fixture(scope="module")
def rig():
    body = with_arm_nodes(seed_beam_body(n_modes=10, n_elements=20), (0.0, 0.0, -0.2))
    arm = body.node_set("arm_nodes")
    arm = [arm[i] for i in np.argsort(body.coords[body.node_index(arm), 0])]
    modes = [int(k) for k in np.argsort(body.frequencies_hz)[:3]]
    pairs = choose_stack_segments(body, arm, modes, 3)
    acts = [StackActuator(f"a{i}", m, n) for i, (m, n) in enumerate(pairs)]
    sens = [StackSensor(f"s{i}", m, n) for i, (m, n) in enumerate(pairs)]
    vehicle = build_vehicle(beam_params(), body, options=BuildOptions(timestep=5e-4), actuators=acts, sensors=sens)
    s = np.linspace(-60.0, 120.0, 3001)
    track = KinematicTrack(speed=30.0, s=s, vertical=4e-3 * np.sin(2 * np.pi * s / 23.0) + 2e-3 * np.sin(2 * np.pi * s / 4.1))
    return dict(body=body, acts=acts, vehicle=vehicle, track=track)


def _compiled_and_python(rig, saturation, gain, max_stroke=None):
    """((result, controller) Python, (result, controller) compiled) of one random dynamic
    output feedback on the rig's vehicle (``max_stroke``: the stacks' free stroke instead of
    theirs)."""
    rng = np.random.default_rng(1)
    n, ns, na = 6, 3, 3
    A = -np.diag(np.geomspace(5.0, 200.0, n)) + 3.0 * rng.standard_normal((n, n))
    By = gain * rng.standard_normal((n, ns))
    Bu = 0.1 * rng.standard_normal((n, na))
    C = rng.standard_normal((na, n))
    v = rig["vehicle"]
    q0 = v.qpos0[v.mode_qadr]
    out = []
    for compiled in (False, True):
        inner = statespace_controller(rig["body"], rig["acts"], A, By, Bu, C, np.zeros((na, ns)), dt=1e-3,
                                      saturation=saturation)
        if max_stroke is not None:
            inner.max_stroke[:] = max_stroke
        ctl = ZeroedController(inner, y0=v.sen_C @ q0, q0=q0)
        assert (ctl.compiled() is not None)
        res = Simulation(v, compiled_controller=compiled).run(1.0, controller=ctl, track_input=rig["track"],
                                                              record_every=2)
        out.append((res, inner))
    return out


def _assert_same(pair, *fields):
    (ra, ca), (rb, cb) = pair
    for a, b in [(ra.voltage, rb.voltage), (ra.floor_acc, rb.floor_acc)] + [(getattr(ca, f), getattr(cb, f))
                                                                           for f in fields]:
        assert np.max(np.abs(a - b)) <= 1e-8 * max(np.max(np.abs(a)), 1e-300)


@pytest.mark.parametrize("saturation, gain", [("clip", 1e7), ("scale", 1e9)])
def test_statespace_compiled_equals_python(rig, saturation, gain):
    pair = _compiled_and_python(rig, saturation, gain)
    ra = pair[0][0]
    assert np.abs(ra.voltage).max() > 10.0  # the controller does act
    _assert_same(pair, "x", "u_prev")
    if saturation == "scale":
        assert np.isclose(np.abs(ra.voltage).max(), 1000.0)  # saturates at the stack limit


def test_statespace_stroke_gate_compiled_equals_python(rig):
    """Strokes beyond a small free stroke: the stroke-limit gate (railflex.control.runtime.stroke_gate)
    acts, compiled = Python."""
    pair = _compiled_and_python(rig, "scale", 1e7, max_stroke=2e-7)
    ra = pair[0][0]
    beyond = np.abs(ra.actuator_stroke) >= 2e-7
    assert beyond.mean() > 0.05 and np.abs(ra.voltage).max() > 10.0
    _assert_same(pair, "x", "_gate")


@pytest.fixture(scope="module")
def metro_designs():
    from railflex.scenarios.metro_common import MetroControlConfig, build_design

    return {m: build_design(MetroControlConfig(method=m)) for m in ("h2",)}


def test_metro_designs_reduced_and_stable_on_all_car_bodies(metro_designs):
    from railflex.scenarios.metro_common import stability_margins

    for method, d in metro_designs.items():
        dyn = d.output_feedback
        assert dyn.controller.order == d.control.synthesis.order < dyn.full.order
        assert dyn.error <= dyn.bound * (1 + 1e-6)  # balanced truncation bound
        assert np.max(np.linalg.eigvals(dyn.full.A).real) < 0  # observer form: stable, so the bound applies
        margins = stability_margins(d, "observer")
        assert min(margins.values()) > 0, (method, margins)


def test_config_method_validated():
    from railflex.errors import ConfigError
    from railflex.scenarios.runner import resolve_config

    with pytest.raises(ConfigError, match="method"):
        resolve_config("metro-straight", overrides=["control.method=lqg"])
    cfg = resolve_config("metro-straight", overrides=["control.method=h2", "control.synthesis.order=20"])
    assert cfg.control.method == "h2" and cfg.control.synthesis.order == 20
