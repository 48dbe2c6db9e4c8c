"""Compiled force elements (railflex.compiled): the compiled run loop with element kernels
gives the same results as the Python loop that calls every element's ``apply``; the protocol
works for any element (a user-written kernel); the speed-up is measured (benchmark)."""

import time

import numba
import numpy as np
import pytest

from railflex.errors import ModelError
from railflex.mjcf.build import BuildOptions, build_vehicle
from railflex.compiled import KERNEL_SIGNATURE, CompiledKernel, ctx_f64, ctx_i64, pack_arrays
from railflex.mjcf.parameters import manchester_params, metro_params
from railflex.mjcf.simulate import Simulation

WHEELSETS = [f"wheelset_{k}" for k in range(1, 5)]


@pytest.fixture(scope="module")
def metro_body():
    from railflex.flexbody.library import load_body

    return load_body("metro-carbody")


def _curve_vehicle(params, body, speed, *, dt=1e-3):
    from railflex.track import WheelRailContact, seed_curve
    from railflex.track.irregularities import synthesize_irregularities
    from railflex.track.rig import rolling_qvel

    v = build_vehicle(params, body, options=BuildOptions(mode="free", timestep=dt))
    irr = synthesize_irregularities("erri-b176-high", length_m=300.0, step_m=0.25, seed=5)
    contact = WheelRailContact("wr", WHEELSETS, seed_curve(), irregularities=irr.faded(start_m=52.0, length_m=10.0),
                               origin_s_m=42.0, travel_direction="-x")
    sim = Simulation(v, force_elements=[contact],  # settles on the contact (mode "free"), then rolls
                     start=lambda s: s.with_initial_state(qvel=rolling_qvel(s.model, s.qpos0, [-speed, 0.0, 0.0],
                                                                            wheelsets=WHEELSETS,
                                                                            radius=params.wheel_radius)))
    return sim.vehicle, contact, sim


def test_contact_in_compiled_loop_equals_python_loop(metro_body):
    # flexible metro vehicle entering the seed curve's transition on DB-high irregularities:
    # flange contact, creep saturation, all modes excited
    v, contact, sim = _curve_vehicle(metro_params(), metro_body, 22.22)
    fast = sim.run(1.0, record_every=5)
    assert sim._element_kernels() is not None
    flags_fast = contact.flag_counts.copy()
    slow = Simulation(v, force_elements=[contact], compiled_elements=False).run(1.0, record_every=5)
    from railflex.track import WHEEL_OUTPUTS

    n_out = len(WHEEL_OUTPUTS)
    w = fast.extra["wr.wheels"]
    assert w.shape == slow.extra["wr.wheels"].shape == (200, 8 * n_out)
    assert np.ptp(w[:, WHEEL_OUTPUTS.index("Y")::n_out]) > 5e3  # lateral forces really act (curve entry)
    np.testing.assert_allclose(fast.qpos, slow.qpos, rtol=0, atol=1e-12)
    np.testing.assert_allclose(w, slow.extra["wr.wheels"], rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(fast.floor_acc, slow.floor_acc, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(fast.element_forces, slow.element_forces, rtol=1e-9, atol=1e-6)
    assert np.array_equal(contact.flag_counts - flags_fast, flags_fast)  # same flags counted per step


def test_passenger_attachment_in_compiled_loop_equals_python_loop(metro_body):
    from railflex.mjcf.track_input import harmonic_track
    from railflex.passengers.occupancy import Occupancy, placements
    from railflex.passengers.vehicle import build_occupied_vehicle

    ov = build_occupied_vehicle(metro_params(), metro_body, placements(metro_body, Occupancy(40.0)))
    track = harmonic_track(20.0, wavelength=2.5, amplitude=1e-3, length=200.0)  # 8 Hz: bending
    res = {}
    for compiled in (True, False):
        sim = Simulation(ov.vehicle, force_elements=ov.externals, compiled_elements=compiled)
        res[compiled] = sim.run(0.6, track_input=track, record_every=2)
    a, b = res[True], res[False]
    f = b.extra["passengers.support_force"]
    assert np.abs(f).max() > 10.0
    np.testing.assert_allclose(a.extra["passengers.support_force"], f, rtol=0, atol=1e-8 * np.abs(f).max())
    np.testing.assert_allclose(a.qpos, b.qpos, rtol=0, atol=1e-12)
    acc = np.abs(b.floor_acc).max()
    np.testing.assert_allclose(a.floor_acc, b.floor_acc, rtol=0, atol=1e-9 * acc)


def _spring_body(t, qpos_p, qvel_p, xpos, xmat, qfrc_p, nq, nv, nbody, ctx):
    _spring(numba.carray(qpos_p, (nq,)), numba.carray(qvel_p, (nv,)), numba.carray(qfrc_p, (nv,)),
            ctx_i64(ctx, 0, 1), ctx_f64(ctx, 1, 1), ctx_f64(ctx, 2, 1), t)


@numba.njit
def _spring(qpos, qvel, qfrc, adr, par, out, t):
    # vertical spring-damper from the ground to a free body plus a ramp force: par = k, d, z0, rate
    f = -par[0] * (qpos[adr[0] + 2] - par[2]) - par[1] * qvel[adr[1] + 2] + par[3] * t
    qfrc[adr[1] + 2] += f
    out[0] = f


class _Spring:
    """A user force element with a Python apply and a compiled kernel (the protocol's example)."""

    name = "spring"

    def __init__(self, body, k, d, rate):
        self.body, self.par, self.out = body, np.array([k, d, 0.0, rate]), np.zeros(1)

    def bind(self, vehicle):
        self.adr = np.array([vehicle.qpos_address(self.body), vehicle.dof_address(self.body)], np.int64)
        self.par[2] = vehicle.qpos0[self.adr[0] + 2]

    def apply(self, vehicle, data, t):
        f = -self.par[0] * (data.qpos[self.adr[0] + 2] - self.par[2]) - self.par[1] * data.qvel[self.adr[1] + 2]
        f += self.par[3] * t
        data.qfrc_applied[self.adr[1] + 2] += f
        self.out[0] = f

    def outputs(self):
        return {"spring.force": self.out.copy()}

    def compiled(self, vehicle):
        fn = numba.cfunc(KERNEL_SIGNATURE)(_spring_body)
        arrays = (self.adr, self.par, self.out)
        return CompiledKernel(address=int(fn.address), context=pack_arrays(*arrays),
                              outputs=(("spring.force", self.out),), keep=(fn, arrays))


def test_user_kernel_matches_its_python_apply_and_the_closed_form():
    # car body of a kinematic vehicle on an extra ground spring, pushed by a ramp force: both
    # loops agree, and the quasi-static body height follows the added stiffness
    params = manchester_params()
    v = build_vehicle(params, None, options=BuildOptions(mode="kinematic"))
    el = _Spring("carbody", k=2e6, d=0.0, rate=2e4)
    res = {c: Simulation(v, force_elements=[el], compiled_elements=c).run(2.0, record_every=10) for c in (True, False)}
    a, b = res[True], res[False]
    np.testing.assert_allclose(a.qpos, b.qpos, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.extra["spring.force"], b.extra["spring.force"], rtol=1e-12, atol=1e-9)
    # independent check: quasi-static ramp, the spring in parallel with the vertical suspension
    # (4 air springs in series with 8 primary springs on the fixed wheelsets)
    k_susp = 1.0 / (1.0 / (4 * params.secondary.air_spring_stiffness[2]) + 1.0 / (8 * params.primary.stiffness[2]))
    z = a.qpos[:, 2] - v.qpos0[2]
    late = a.time > 1.0
    dz_dt = np.polyfit(a.time[late], z[late], 1)[0]
    assert dz_dt == pytest.approx(2e4 / (k_susp + 2e6), rel=0.03)


def test_pack_arrays_and_kernel_reject_bad_input():
    with pytest.raises(ModelError, match="float64 or int64"):
        pack_arrays(np.zeros(3, np.float32))
    with pytest.raises(ModelError, match="C-contiguous"):
        pack_arrays(np.zeros((3, 4))[:, ::2])
    with pytest.raises(ModelError, match="address"):
        CompiledKernel(address=0, context=pack_arrays(np.zeros(1)))
    with pytest.raises(ModelError, match="output 'x'"):
        CompiledKernel(address=1, context=pack_arrays(np.zeros(1)), outputs=(("x", np.zeros((2, 2))),))
    ctx = pack_arrays(np.zeros((2, 3)), np.arange(4, dtype=np.int64))
    assert ctx.reshape(2, 6)[:, 1:4].tolist() == [[2, 2, 3], [1, 4, 0]]


@pytest.mark.benchmark
def test_metro_with_contact_compiled_speedup(metro_body):
    # metro vehicle (29 modes, 71 DOF) with the wheel-rail contact on the seed curve, 1 ms
    v, contact, sim = _curve_vehicle(metro_params(), metro_body, 22.22)
    sim.run(0.05)  # compile / load the cached loop
    cpu = {}
    for compiled in (True, False):
        s = Simulation(v, force_elements=[contact], compiled_elements=compiled)
        t0 = time.process_time()
        s.run(3.0, record_every=10)
        cpu[compiled] = (time.process_time() - t0) / 3000 * 1e6
    speedup = cpu[False] / cpu[True]
    assert speedup > 1.5, f"compiled {cpu[True]:.1f} us/step, Python {cpu[False]:.1f} us/step"


def test_bare_views_share_data_shape_and_strides():
    # railflex.compiled.bare: the same array (or every array of a tuple) without its reference
    # count; a strided view keeps its strides, writes reach the caller's array
    from railflex.compiled import bare

    @numba.njit
    def use(a, pair):
        b = bare(a)
        x, ix = bare(pair)
        b[1, 0] = -1.0
        x[2] = 7.0
        return b.shape[0], b.shape[1], b.strides[0], b.strides[1], b.sum(), ix[3]

    base = np.arange(24.0).reshape(4, 6)
    a = base[::2, 1::2]  # not contiguous
    x, ix = np.zeros(3), np.arange(5)
    n0, n1, s0, s1, total, i3 = use(a, (x, ix))
    assert (n0, n1, s0, s1) == (2, 3, a.strides[0], a.strides[1])
    assert base[2, 1] == -1.0 and x[2] == 7.0 and i3 == 3
    assert total == pytest.approx(a.sum())

    @numba.njit
    def scalar(v):
        return bare(v)

    with pytest.raises(numba.core.errors.TypingError):
        scalar(1.0)
