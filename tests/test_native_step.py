"""Native step (railflex.mjcf.native): plain ``mujoco.mj_step`` on a railflex vehicle gives the
reference loop's dynamics (Simulation.run) to round-off -- beam vehicle and metro vehicle,
kinematic track and wheel-rail contact, passive and closed loop -- and the global callback is
never left installed."""

import mujoco
import numpy as np
import pytest

from railflex.errors import InputError, ModelError
from railflex.mjcf.build import BuildOptions, build_vehicle
from railflex.mjcf.native import (
    NUMERIC_NAME,
    native_model,
    native_simulation,
    passive_callback,
)
from railflex.mjcf.simulate import Simulation


def plain_steps(nm, n, data=None):
    """qpos, qvel (n, .) at the start of each of ``n`` plain ``mujoco.mj_step`` calls."""
    d = nm.new_data() if data is None else data
    qp = np.zeros((n, nm.model.nq))
    qv = np.zeros((n, nm.model.nv))
    with passive_callback():
        for k in range(n):
            qp[k] = d.qpos
            qv[k] = d.qvel
            mujoco.mj_step(nm.model, d)
    return qp, qv, d


def rel(a, b):
    return float(np.abs(a - b).max() / np.abs(b).max())


@pytest.mark.parametrize("controlled", [False, True])
def test_beam_vehicle_plain_mj_step_equals_reference_loop(beam, controlled):
    v, trk, make = beam
    T = 3.0
    sim = Simulation(v)
    ref = sim.run(T, controller=make() if controlled else None, track_input=trk)
    nm = native_model(sim.vehicle, duration=T, track_input=trk, controller=make() if controlled else None)
    qp, qv, d = plain_steps(nm, ref.steps)
    assert np.abs(ref.modal_q).max() > 1e-3  # the car body really bends
    assert rel(qp, ref.qpos) < 1e-12
    assert rel(qv, ref.qvel) < 1e-9
    if controlled:
        assert np.abs(ref.voltage).max() > 10.0
        np.testing.assert_allclose(nm.voltages(d), ref.voltage[-1], rtol=0, atol=1e-6 * np.abs(ref.voltage).max())
    assert mujoco.get_mjcb_passive() is None


def test_series_elements_and_repeated_evaluation(beam):
    # mj_forward at the same time recomputes from the same state: stepping is unchanged
    v, trk, _ = beam
    sim = Simulation(v)
    assert v.n_series > 0
    ref = sim.run(0.3, track_input=trk)
    nm = native_model(sim.vehicle, duration=0.3, track_input=trk)
    d = nm.new_data()
    qp = np.zeros((ref.steps, nm.model.nq))
    with passive_callback():
        for k in range(ref.steps):
            mujoco.mj_forward(nm.model, d)
            mujoco.mj_forward(nm.model, d)
            qp[k] = d.qpos
            mujoco.mj_step(nm.model, d)
    assert rel(qp, ref.qpos) < 1e-12
    # a reset starts again from the initial series states
    nm.reset_data(d)
    qp2, _, _ = plain_steps(nm, ref.steps, d)
    assert rel(qp2, ref.qpos) < 1e-12


@pytest.fixture(scope="module")
def metro_design():
    from railflex.scenarios.metro_common import build_design
    from railflex.scenarios.runner import resolve_config

    cfg = resolve_config("metro-curve")
    return cfg, build_design(cfg.control)


def test_metro_kinematic_plain_mj_step_equals_reference_loop(metro_design):
    from railflex.mjcf.track_input import harmonic_track
    from railflex.scenarios.metro_curve import make_controller

    cfg, design = metro_design
    v = build_vehicle(design.vehicle_params, design.body, options=BuildOptions(timestep=1e-3),
                      actuators=design.actuators, sensors=design.sensors)
    track = harmonic_track(20.0, wavelength=2.5, amplitude=1e-3, length=200.0)  # 8 Hz: bending
    T = 1.5
    sim = Simulation(v)
    ref = sim.run(T, track_input=track, controller=make_controller(cfg, design, "observer", "regular", v))
    nm = native_model(sim.vehicle, duration=T, track_input=track,
                      controller=make_controller(cfg, design, "observer", "regular", v))
    qp, qv, _ = plain_steps(nm, ref.steps)
    assert np.abs(ref.voltage).max() > 1.0
    assert rel(qp, ref.qpos) < 1e-12
    assert rel(qv, ref.qvel) < 1e-9


@pytest.mark.parametrize("controlled, track", [(False, "rigid"), (True, "rigid"), (True, "flexible")])
def test_metro_on_wheel_rail_contact_plain_mj_step_equals_reference_loop(metro_design, controlled, track):
    import dataclasses

    from railflex.scenarios.metro_curve import make_controller, rolling_simulation

    cfg, design = metro_design
    cfg = dataclasses.replace(cfg, track=track)
    vehicle, sim, _ = rolling_simulation(cfg, design)
    assert sim.force_elements[0].settings.track == track
    T = 1.0

    def ctl():
        return make_controller(cfg, design, "observer", "regular", vehicle) if controlled else None

    ref = sim.run(T, controller=ctl())
    nm = native_simulation(sim, T, controller=ctl())
    qp, qv, _ = plain_steps(nm, ref.steps)
    assert rel(qp, ref.qpos) < 1e-12  # measured 3e-15
    assert rel(qv, ref.qvel) < 1e-9  # measured 1.5e-13


def test_carbody_alone_point_forces(metro_design):
    _, design = metro_design
    v = build_vehicle(design.vehicle_params, design.body, options=BuildOptions(mode="carbody_alone"))
    rng = np.random.default_rng(3)
    amp = rng.normal(size=(v.n_point_forces, 3)) * 2e3

    def forces(t):
        return np.sin(2 * np.pi * 9.0 * np.asarray(t))[:, None, None] * amp[None]

    sim = Simulation(v)
    ref = sim.run(1.0, point_forces=forces)
    nm = native_model(sim.vehicle, duration=1.0, point_forces=forces)
    qp, qv, _ = plain_steps(nm, ref.steps)
    assert rel(qp, ref.qpos) < 1e-12
    assert rel(qv, ref.qvel) < 1e-9


def test_callback_leaves_other_models_alone_and_is_restored(beam):
    v, trk, _ = beam
    nm = native_model(v, duration=0.1, track_input=trk)
    assert nm.model.numeric(NUMERIC_NAME).data.shape == (2,)
    other = mujoco.MjModel.from_xml_string("<mujoco><worldbody><body><freejoint/><geom size='.1'/></body>"
                                           "</worldbody></mujoco>")
    a, b = mujoco.MjData(other), mujoco.MjData(other)
    for _ in range(50):
        mujoco.mj_step(other, a)
    with passive_callback():
        for _ in range(50):
            mujoco.mj_step(other, b)
    np.testing.assert_array_equal(a.qpos, b.qpos)
    with pytest.raises(RuntimeError), passive_callback():
        raise RuntimeError("boom")
    assert mujoco.get_mjcb_passive() is None
    # without the callback the native model is MuJoCo's own model: no railflex forces
    d = mujoco.MjData(nm.model)
    d.qpos[:] = v.qpos0
    mujoco.mj_forward(nm.model, d)
    assert np.all(d.userdata == 0.0)


def test_native_model_input_checks(beam):
    v, _trk, make = beam
    with pytest.raises(InputError, match="duration"):
        native_model(v, duration=0.0)
    with pytest.raises(ModelError, match="compiled kernel"):
        native_model(v, duration=0.1, force_elements=[object()])
    ctl = make()
    ctl.dt = 1.5e-3  # not a multiple of the 1 ms step
    with pytest.raises(InputError, match="controller.dt"):
        native_model(v, duration=0.1, controller=ctl)


def test_past_the_table_holds_the_last_row_and_flags(beam):
    from railflex.mjcf.native import FLAG_BEYOND_TABLE

    v, trk, _ = beam
    nm = native_model(v, duration=0.01, track_input=trk)
    _, _, d = plain_steps(nm, nm.n_steps + 5)
    assert nm.flags(d) & FLAG_BEYOND_TABLE


def test_viewer_needs_a_display_and_gif_renders_offscreen(beam, tmp_path, monkeypatch):
    from railflex.mjcf import native_view

    v, trk, _ = beam
    nm = native_model(v, duration=0.2, track_input=trk)
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(InputError, match="no display"):
        native_view.view(nm)
    try:
        out = native_view.render_gif(nm, tmp_path / "beam.gif", duration=0.2, fps=20, width=64, height=48)
    except InputError as exc:
        assert "MUJOCO_GL" in str(exc)  # no offscreen OpenGL in this process: the message says what to do
    else:
        assert out.stat().st_size > 0
    assert mujoco.get_mjcb_passive() is None


def test_native_models_of_one_vehicle_share_a_template_but_not_their_arrays(beam):
    """The recompiled model is reused while the vehicle's model is unchanged (a copy per native
    model), and rebuilt when one of its arrays changed."""
    v, trk, _ = beam
    a = native_model(v, duration=0.5, track_input=trk)
    b = native_model(v, duration=0.5, track_input=trk)
    assert a.model is not b.model
    a.model.dof_damping[0] += 1.0  # a copy: the other native model and the next one keep their own
    assert b.model.dof_damping[0] == v.model.dof_damping[0]
    c = native_model(v, duration=0.5, track_input=trk)
    assert c.model.dof_damping[0] == v.model.dof_damping[0]
    old = float(v.model.dof_damping[0])
    try:
        v.model.dof_damping[0] = old + 2.0  # the vehicle's own model changed: not the cached template
        assert native_model(v, duration=0.5, track_input=trk).model.dof_damping[0] == old + 2.0
    finally:
        v.model.dof_damping[0] = old
    assert native_model(v, duration=0.5, track_input=trk).model.dof_damping[0] == old
