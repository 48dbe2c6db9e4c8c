"""Step-matched modal mass and damping (railflex.mjcf.parts.step_matched_factors, BuildOptions.
step_matched_modes), against closed forms of the continuous modal oscillator
``m q'' + d q' + k q = F``: MuJoCo's semi-implicit Euler step of one slide joint, its damping
split half implicit (joint damping) / half explicit (an applied force at the start-of-step
velocity), as the build splits the comfort-relevant modes."""

import copy
import dataclasses

import mujoco
import numpy as np
import pytest

from railflex.errors import ModelError
from railflex.flexbody.library import load_body
from railflex.mjcf.build import BuildOptions, build_vehicle
from railflex.mjcf.equilibrium import physical_vehicle
from railflex.mjcf.linearize import linearize, vehicle_modes
from railflex.mjcf.parameters import beam_params
from railflex.mjcf.parts import step_matched_factors

H = 1e-3
M, OMEGA, ZETA = 1.0, 2 * np.pi * 40.0, 0.02  # omega dt = 0.25, inside the split-damping range
K, D = M * OMEGA**2, 2 * ZETA * OMEGA * M


def _oscillator(mass, damping_implicit):
    spec = mujoco.MjSpec()
    spec.option.timestep = H
    spec.option.gravity = np.zeros(3)
    b = spec.worldbody.add_body()
    b.mass, b.inertia, b.explicitinertial = 1e-9, np.full(3, 1e-9), True
    j = b.add_joint()
    j.type = mujoco.mjtJoint.mjJNT_SLIDE
    j.axis = np.array([0.0, 0.0, 1.0])
    j.armature = mass
    j.stiffness = np.array([K, 0.0, 0.0])
    j.damping = np.array([damping_implicit, 0.0, 0.0])
    return spec.compile()


def _run(matched: bool, force, seconds: float, q0: float = 0.0):
    fm, fd = step_matched_factors(np.array([OMEGA * H])) if matched else (np.ones(1), np.ones(1))
    m = _oscillator(M * fm[0] + 1e-9, 0.5 * D * fd[0])
    d = mujoco.MjData(m)
    d.qpos[0] = q0
    n = int(round(seconds / H))
    q = np.empty(n + 1)
    q[0] = d.qpos[0]
    for i in range(n):
        d.qfrc_applied[0] = force(d.time) - 0.5 * D * fd[0] * d.qvel[0]
        mujoco.mj_step(m, d)
        q[i + 1] = d.qpos[0]
    return np.arange(n + 1) * H, q


def _amplitude(t, q, w):
    """Amplitude of the w-component of q by least squares (sin, cos, offset)."""
    A = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    c, *_ = np.linalg.lstsq(A, q, rcond=None)
    return float(np.hypot(c[0], c[1]))


def test_factors_are_one_at_zero_and_grow_as_the_closed_form():
    fm, fd = step_matched_factors(np.array([0.0, 0.3]))
    assert fm[0] == 1.0 and fd[0] == 1.0
    assert fm[1] == pytest.approx(1 + 0.3**2 / 12, rel=1e-4)  # (x/2)^2 / sin^2(x/2)
    assert fd[1] == pytest.approx(1 + 0.3**2 / 6, rel=1e-3)  # x / sin x
    with pytest.raises(ModelError, match="omega"):
        step_matched_factors(np.array([np.pi]))


def test_resonance_amplitude_is_exact_with_matched_mass_and_damping():
    """Forced at its natural frequency the continuous oscillator answers F / (omega d); the
    matched step within 0.005 % (measured 8e-6), the plain step 0.18 % off (its resonance is
    (omega dt)^2/24 = 0.26 % high, a tenth of the half bandwidth, and its damping (omega dt)^2/6
    short, which partly cancel)."""
    F = 1.0
    exact = F / (OMEGA * D)
    errs = {}
    for matched in (True, False):
        t, q = _run(matched, lambda tt: F * np.sin(OMEGA * tt), 3.0)
        sel = t > 2.0  # 2 s = 10 decay times 1/(zeta omega)
        errs[matched] = abs(_amplitude(t[sel], q[sel], OMEGA) / exact - 1)
    assert errs[True] < 5e-5, errs
    assert errs[False] > 1e-3, errs


def test_free_vibration_has_the_natural_frequency_and_statics_are_unchanged():
    """Undamped free vibration: the matched step's period is 2 pi / omega (counted over 80
    periods from zero crossings); a constant force gives the static deflection F / k."""
    fm, _ = step_matched_factors(np.array([OMEGA * H]))
    m = _oscillator(M * fm[0] + 1e-9, 0.0)
    d = mujoco.MjData(m)
    d.qpos[0] = 1e-3
    n = int(round(80 * 2 * np.pi / OMEGA / H)) + 50
    q = np.empty(n)
    for i in range(n):
        mujoco.mj_step(m, d)
        q[i] = d.qpos[0]
    # the step puts positions at t = (i+1) H
    t = (np.arange(n) + 1) * H
    up = np.flatnonzero((q[:-1] < 0) & (q[1:] >= 0))
    tc = t[up] - q[up] * H / (q[up + 1] - q[up])  # linear interpolation of the crossings
    period = (tc[-1] - tc[0]) / (len(tc) - 1)
    assert period == pytest.approx(2 * np.pi / OMEGA, rel=2e-4)  # plain step: 0.26 % short
    t2, q2 = _run(True, lambda tt: 7.0, 3.0)
    assert q2[-1] == pytest.approx(7.0 / K, rel=1e-6)


@pytest.fixture(scope="module")
def beam_pair():
    body = load_body("beam-carbody")
    out = {}
    for matched in (True, False):
        out[matched] = build_vehicle(beam_params(), body, options=BuildOptions(step_matched_modes=matched))
    return out


def test_vehicle_gets_matched_mass_and_linearisation_stays_physical(beam_pair):
    on, off = beam_pair[True], beam_pair[False]
    dadr = on.mode_dadr
    # exactly the modes with split damping (omega dt <= 0.3: below 48 Hz) get the larger mass
    grew = on.model.dof_armature[dadr] > off.model.dof_armature[dadr] * (1 + 1e-9)
    omega_dt = H * np.sqrt(off.model.jnt_stiffness[off.model.dof_jntid[dadr]] / off.physical_mode_mass)
    np.testing.assert_array_equal(grew, omega_dt <= 0.3)
    assert 3 <= grew.sum() < len(dadr)
    np.testing.assert_array_equal(physical_vehicle(on).model.dof_armature[dadr], on.physical_mode_mass)
    np.testing.assert_allclose(linearize(on), linearize(off), rtol=0, atol=1e-6 * np.abs(linearize(off)).max())
    f_on = [mo.frequency_hz for mo in vehicle_modes(on)]
    f_off = [mo.frequency_hz for mo in vehicle_modes(off)]
    np.testing.assert_allclose(f_on, f_off, rtol=1e-7)


def test_folded_damping_is_eulers_implicit_damping(beam_pair):
    """The build folds the joints' implicit damping into their armature (M + dt D, with
    MuJoCo's EULERDAMP off, railflex.mjcf.parts.fold_implicit_damping): plain mj_step then
    follows the same trajectory as MuJoCo's own implicit damping (armature M, EULERDAMP on),
    from a state exciting every mode; physical_vehicle unfolds it."""
    v = beam_pair[True]
    m = v.model
    assert v.damping_folded and m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_EULERDAMP
    plain = copy.copy(m)
    plain.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_EULERDAMP)
    plain.dof_armature[:] -= m.opt.timestep * m.dof_damping
    assert np.all(plain.dof_armature[v.mode_dadr] < m.dof_armature[v.mode_dadr])
    phys = physical_vehicle(v).model
    assert not phys.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_EULERDAMP
    rigid = np.setdiff1d(np.arange(m.nv), v.mode_dadr)
    np.testing.assert_array_equal(phys.dof_armature[rigid], plain.dof_armature[rigid])
    rng = np.random.default_rng(3)
    runs = []
    for model in (m, plain):
        d = mujoco.MjData(model)
        d.qpos[:] = v.qpos0
        d.qvel[v.mode_dadr] = rng.normal(size=len(v.mode_dadr)) * 1e-3 if not runs else runs[0][2]
        q0 = d.qvel[v.mode_dadr].copy()
        for _ in range(400):
            mujoco.mj_step(model, d)
        runs.append((d.qpos.copy(), d.qvel.copy(), q0))
    scale = np.abs(runs[1][1][v.mode_dadr]).max()
    assert scale > 1e-6  # still moving
    np.testing.assert_allclose(runs[0][0], runs[1][0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(runs[0][1], runs[1][1], rtol=0, atol=1e-10 * scale)


def test_ride_state_space_is_the_physical_one(beam_pair):
    """railflex.ride's linear model (A and its track and actuator input columns) does not see
    the step matching: equal with and without it (the input columns were once taken on the
    step-matched model, so off by the mass factor against A)."""
    from railflex.ride import track_state_space
    from railflex.scenarios import beam_vehicle as bv
    from railflex.scenarios.runner import resolve_config

    cfg = resolve_config("beam-vehicle")
    design = bv.build_design(cfg, "nominal")  # with the seed's six stacks: B_ctrl drives the modes

    def state_space(matched):
        v = build_vehicle(design.params, design.body, options=BuildOptions(step_matched_modes=matched),
                          actuators=design.actuators, sensors=design.sensors)
        return track_state_space(v)

    on, off = state_space(True), state_space(False)
    assert np.abs(off.B_ctrl).max() > 0
    for name in ("A", "B_track", "B_ctrl"):
        a, b = getattr(on, name), getattr(off, name)
        assert a.shape == b.shape
        if not b.size:
            continue
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-6 * max(np.abs(b).max(), 1e-300), err_msg=name)


def test_a_changed_step_is_refused(beam_pair):
    # the model belongs to its step (step-matched modes, folded implicit damping): running it at
    # another step would be quietly wrong, so Simulation and the native model refuse it
    import dataclasses

    from railflex.mjcf.native import native_model
    from railflex.mjcf.simulate import Simulation

    v = beam_pair[True]
    m = copy.copy(v.model)
    m.opt.timestep = 2 * v.options.timestep
    bad = dataclasses.replace(v, model=m)
    with pytest.raises(ModelError, match="timestep"):
        Simulation(bad)
    with pytest.raises(ModelError, match="timestep"):
        native_model(bad, duration=0.1)
    Simulation(v)  # its own step is fine


def test_physical_vehicle_unfolds_only_what_was_folded(beam_pair):
    # physical_vehicle is idempotent, and a spec whose EULERDAMP the user switched off
    # (edit_spec) is not folded, so nothing is taken out of its armature
    v = beam_pair[True]
    once = physical_vehicle(v)
    twice = physical_vehicle(once)
    np.testing.assert_array_equal(twice.model.dof_armature, once.model.dof_armature)
    assert not once.damping_folded

    def explicit_damping(spec, inputs):
        spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_EULERDAMP)

    own = build_vehicle(beam_params(), load_body("beam-carbody"), edit_spec=explicit_damping)
    assert not own.damping_folded
    rigid = np.setdiff1d(np.arange(own.model.nv), own.mode_dadr)
    np.testing.assert_array_equal(physical_vehicle(own).model.dof_armature[rigid], own.model.dof_armature[rigid])
    np.testing.assert_allclose(own.model.dof_armature[own.mode_dadr], v.model.dof_armature[v.mode_dadr]
                               - H * v.model.dof_damping[v.mode_dadr], rtol=1e-14)


def test_physical_model_refuses_armature_changes_mujoco_would_ignore(beam_pair):
    """MuJoCo keeps the mass of "simple" DOFs (a free body's) from compile time (dof_M0): a
    runtime armature change there does nothing (checked on a one-joint model). The physical
    model of a vehicle whose folded damping sits on such a DOF is refused, not silently wrong."""
    x = ('<mujoco><option gravity="0 0 0"/><worldbody><body><joint type="slide" axis="0 1 0"/>'
         '<geom size="0.1" mass="2"/></body></worldbody></mujoco>')
    m = mujoco.MjModel.from_xml_string(x)
    d = mujoco.MjData(m)
    d.qfrc_applied[0] = 1.0
    assert m.dof_simplenum[0] > 0
    m.dof_armature[0] = 2.0
    mujoco.mj_forward(m, d)
    assert d.qacc[0] == pytest.approx(0.5)  # ignored: 1 N / 2 kg
    mujoco.mj_setConst(m, d)
    mujoco.mj_forward(m, d)
    assert d.qacc[0] == pytest.approx(0.25)  # after mj_setConst: 1 N / (2 + 2) kg
    on = beam_pair[True]
    simple = np.flatnonzero(on.model.dof_simplenum > 0)
    assert simple.size and on.damping_folded
    bad = dataclasses.replace(on, model=copy.copy(on.model))
    bad.model.dof_damping[simple[0]] = 10.0  # folded damping on a simple DOF: its removal would be ignored
    with pytest.raises(ModelError, match="simple DOFs"):
        physical_vehicle(bad)
