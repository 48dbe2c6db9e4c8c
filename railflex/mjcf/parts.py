"""MjSpec parts of the vehicle: scene, car body with its modal chain, bogies, wheelsets,
piezo tendons, native (tendon) links, compilation.

Each function adds one part to a ``mujoco.MjSpec`` and returns what the later stages need
as a frozen record; :func:`railflex.mjcf.build.build_vehicle` calls them in the order that
fixes the model's body and joint addresses (car body, modal chain, bogies, wheelsets, then
tendons). The physics of the modal chain and of the damping split is described in
:mod:`railflex.mjcf.build`.

Public names: :func:`new_spec`, :class:`CarBodyPart`, :func:`add_carbody`,
:func:`add_bogies`, :func:`add_wheelsets`, :class:`PiezoPart`, :func:`add_piezo`,
:func:`add_piezo_tendon`, :func:`add_native_links`, :func:`fold_implicit_damping`,
:func:`compile_spec`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from railflex.actuators import piezo
from railflex.errors import ModelError
from railflex.flexbody.body import FlexibleBody
from railflex.mjcf.elements import Link
from railflex.mjcf.options import BuildOptions
from railflex.mjcf.vehicle import VehicleParams, bogie_positions, wheelset_positions

__all__ = ["new_spec", "CarBodyPart", "add_carbody", "add_bogies", "add_wheelsets", "PiezoPart", "add_piezo",
           "add_piezo_tendon", "add_native_links", "fold_implicit_damping", "compile_spec"]

MODES_PER_BODY = 6  # MuJoCo's limit of joints per body
SPLIT_DAMPING_LIMIT = 0.3  # omega dt up to which the modal damping is split (railflex.mjcf.build)


def new_spec(params: VehicleParams, opts: BuildOptions) -> mujoco.MjSpec:
    """An MjSpec with the simulation options (step, integrator, gravity, no MuJoCo contact),
    a ground plane and a light."""
    spec = mujoco.MjSpec()
    spec.modelname = params.name.replace(" ", "_")
    spec.option.timestep = opts.timestep
    spec.option.integrator = {"Euler": mujoco.mjtIntegrator.mjINT_EULER,
                              "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST}[opts.integrator]
    spec.option.gravity = np.array([0.0, 0.0, -params.gravity if opts.gravity else 0.0])
    spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    world = spec.worldbody
    g = world.add_geom()
    g.type = mujoco.mjtGeom.mjGEOM_PLANE
    g.size = np.array([30.0, 5.0, 0.1])
    g.rgba = np.array([0.5, 0.5, 0.5, 1.0])
    g.contype = 0
    g.conaffinity = 0
    light = world.add_light()
    light.pos = np.array([0.0, 0.0, 20.0])
    return spec


def _inertia_about_com(body: FlexibleBody) -> np.ndarray:
    c = body.com
    return body.inertia - body.mass * (float(c @ c) * np.eye(3) - np.outer(c, c))


def _add_box(mjbody, size, rgba, pos=(0, 0, 0)):
    g = mjbody.add_geom()
    g.type = mujoco.mjtGeom.mjGEOM_BOX
    g.size = np.asarray(size, float)
    g.pos = np.asarray(pos, float)
    g.rgba = np.asarray(rgba, float)
    g.contype = 0
    g.conaffinity = 0
    g.mass = 0.0
    g.density = 0.0
    return g


def _free_body(parent, name, pos, mass, inertia, ipos=(0, 0, 0), full=None):
    b = parent.add_body()
    b.name = name
    b.pos = np.asarray(pos, float)
    b.mass = float(mass)
    b.ipos = np.asarray(ipos, float)
    if full is not None:
        b.fullinertia = np.array([full[0, 0], full[1, 1], full[2, 2], full[0, 1], full[0, 2], full[1, 2]])
    else:
        b.inertia = np.asarray(inertia, float)
    b.explicitinertial = True
    j = b.add_freejoint()
    j.name = f"{name}_free"
    return b


@dataclass(frozen=True, eq=False)
class CarBodyPart:
    """The car body as built: ``flexible`` (modal DOFs present), ``joint_names`` of the n
    modal slide joints, and per mode (n,) the physical modal mass M_kk and damping D_kk, the
    numerical stiff-mode damping (implicit) and the explicit share of the (step-matched)
    damping applied by the kernel (N s/m per unit modal coordinate)."""

    flexible: bool
    joint_names: tuple[str, ...]
    physical_mass: np.ndarray
    physical_damping: np.ndarray
    numerical_damping: np.ndarray
    explicit_damping: np.ndarray

    @property
    def n_modes(self) -> int:
        return len(self.joint_names)


def step_matched_factors(omega_dt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(mass factor, damping factor) per mode that make MuJoCo's semi-implicit Euler step of an
    uncoupled modal oscillator exact at its natural frequency (:mod:`railflex.mjcf.build`,
    "step-matched modes"): with ``x = omega dt`` the mass ``M (x/2)^2 / sin^2(x/2)`` puts the
    discrete resonance at ``omega`` (the step's symbol of ``q''`` is ``-(4/dt^2) sin^2(w dt/2)``)
    and the damping ``D x / sin x`` gives the exact resonance amplitude (the symbol of a velocity
    shared between the start and the end of the step is ``i sin(w dt)/dt`` in its imaginary
    part, whatever the share). Both are 1 at ``x = 0``; the stiffness (the static response) is
    untouched. Defined for ``0 <= x < pi``."""
    x = np.asarray(omega_dt, float)
    if np.any((x < 0) | (x >= np.pi)):
        raise ModelError(f"step_matched_factors: omega*dt expected in [0, pi), got max {float(np.max(x))}")
    # np.sinc(u) = sin(pi u) / (pi u): sin(x/2) / (x/2) and sin(x) / x, 1 at x = 0
    return 1.0 / np.sinc(x / (2 * np.pi)) ** 2, 1.0 / np.sinc(x / np.pi)


def add_carbody(spec: mujoco.MjSpec, params: VehicleParams, body: FlexibleBody | None,
                opts: BuildOptions) -> CarBodyPart:
    """Car body ``carbody`` (free joint, rigid mass and inertia of ``body`` or of
    ``params.carbody``) and, when flexible, its chain of nearly massless sibling bodies with
    one slide joint per mode (armature M_kk, stiffness K_kk, implicit share of the damping)."""
    flexible = body is not None and not opts.rigid and body.n_modes > 0
    zc = params.carbody_frame_height
    if body is not None:
        cb_mass, cb_com, cb_J = body.mass, np.array(body.com), _inertia_about_com(body)
    else:
        cb_mass = params.carbody.mass
        cb_com = np.array([0.0, 0.0, params.carbody.com_height - zc])
        cb_J = np.diag(params.carbody.inertia)
    cb = _free_body(spec.worldbody, "carbody", (0, 0, zc), cb_mass, None, ipos=cb_com, full=cb_J)
    length = 2 * params.bogie_semi_spacing + 5.0
    _add_box(cb, (length / 2, 1.4, 0.05), (0.8, 0.3, 0.2, 0.6), pos=(0, 0, cb_com[2]))

    n_modes = body.n_modes if flexible else 0
    omega = np.sqrt(np.maximum(np.diag(body.K_ee) * opts.modal_stiffness_scale, 0.0)) if flexible else np.zeros(0)
    phys_mass = np.diag(body.M_ee).astype(float) if flexible else np.zeros(0)
    phys_damping = np.diag(body.D_ee) * np.sqrt(opts.modal_stiffness_scale) if flexible else np.zeros(0)
    extra_damping = np.where(omega * opts.timestep > opts.stiff_mode_limit, opts.timestep * omega**2, 0.0)
    # step-matched mass and damping on the comfort-relevant modes (those with split damping)
    soft = omega * opts.timestep <= SPLIT_DAMPING_LIMIT
    mass_f, damp_f = np.ones(n_modes), np.ones(n_modes)
    if opts.step_matched_modes and n_modes:
        x = np.where(soft, opts.timestep * omega / np.sqrt(phys_mass), 0.0)  # omega above is sqrt(K), M = 1
        mass_f, damp_f = step_matched_factors(x)
    step_damping = phys_damping * damp_f
    # the explicit share of the damping, only on modes well inside the stability limit
    explicit_damping = np.where(soft, (1.0 - opts.implicit_damping_share) * step_damping, 0.0)
    parent = cb
    joint_names = []
    for k in range(n_modes):
        if k % MODES_PER_BODY == 0:
            child = cb.add_body()  # siblings: no fill-in between chain bodies in M
            child.name = f"carbody_modes_{k // MODES_PER_BODY}"
            child.mass = opts.chain_mass
            child.inertia = np.full(3, opts.chain_mass * 1e-3)
            child.explicitinertial = True
            child.ipos = np.array([0.0, 0.0, 1e-6])  # MJCF export drops an <inertial> at the origin
            parent = child
        j = parent.add_joint()
        j.type = mujoco.mjtJoint.mjJNT_SLIDE
        j.name = f"mode_{k}"
        j.axis = np.array([0.0, 0.0, 1.0])
        j.armature = float(phys_mass[k] * mass_f[k])
        j.stiffness = np.array([float(body.K_ee[k, k] * opts.modal_stiffness_scale), 0.0, 0.0])
        j.damping = np.array([float(step_damping[k] - explicit_damping[k] + extra_damping[k]), 0.0, 0.0])
        joint_names.append(j.name)
    return CarBodyPart(flexible=flexible, joint_names=tuple(joint_names), physical_mass=phys_mass,
                       physical_damping=phys_damping, numerical_damping=extra_damping,
                       explicit_damping=explicit_damping)


def add_bogies(spec: mujoco.MjSpec, params: VehicleParams) -> None:
    """Bogies ``bogie_1``, ``bogie_2`` (free joints) at :func:`~railflex.mjcf.vehicle.bogie_positions`."""
    for ib, xb in enumerate(bogie_positions(params)):
        bg = _free_body(spec.worldbody, f"bogie_{ib + 1}", (xb, 0, params.bogie.com_height), params.bogie.mass,
                        params.bogie.inertia)
        _add_box(bg, (1.4, 1.1, 0.15), (0.2, 0.3, 0.8, 1.0))


def add_wheelsets(spec: mujoco.MjSpec, params: VehicleParams, *, free: bool) -> None:
    """Wheelsets ``wheelset_1..4`` at :func:`~railflex.mjcf.vehicle.wheelset_positions`: free
    bodies (``free``, mode "free": forces from external elements) or mocap bodies driven by the
    track input (mode "kinematic")."""
    world = spec.worldbody
    for iw, xw in enumerate(wheelset_positions(params)):
        pos = (xw, 0.0, params.wheelset.com_height)
        if free:
            wb = _free_body(world, f"wheelset_{iw + 1}", pos, params.wheelset.mass, params.wheelset.inertia)
        else:
            wb = world.add_body()
            wb.name = f"wheelset_{iw + 1}"
            wb.pos = np.asarray(pos, float)
            wb.mocap = True
        gw = wb.add_geom()
        gw.type = mujoco.mjtGeom.mjGEOM_CYLINDER
        gw.size = np.array([params.wheel_radius, 0.75, 0.0])
        gw.quat = np.array([np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0])
        gw.rgba = np.array([0.3, 0.3, 0.3, 1.0])
        gw.contype = 0
        gw.conaffinity = 0
        gw.mass = 0.0


def add_piezo_tendon(spec: mujoco.MjSpec, name: str, row, joint_names, gain: float, k_st: float) -> None:
    """Fixed tendon ``piezo_<name>`` over the modal joints (coefficients ``row`` = g) with the
    stack stiffness ``k_st`` (N/m) and a motor ``name`` of gear ``gain`` (N/V, ctrl in V)."""
    t = spec.add_tendon()
    t.name = f"piezo_{name}"
    for k, c in enumerate(row):
        if c != 0.0:
            t.wrap_joint(joint_names[k], float(c))
    t.stiffness = np.array([k_st, 0.0, 0.0])
    act = spec.add_actuator()
    act.name = name
    act.target = t.name
    act.trntype = mujoco.mjtTrn.mjTRN_TENDON
    act.gear = np.array([gain, 0, 0, 0, 0, 0])
    act.ctrllimited = 0


@dataclass(frozen=True, eq=False)
class PiezoPart:
    """Piezo elements as built: actuator rows ``act_G`` (n_act, n), force per volt ``act_fv``
    (n_act,) N/V, stack stiffness ``act_k`` (n_act,) N/m, sensor rows ``sen_C`` (n_s, n);
    ``kernel``: the actuators act through the force kernel (no MuJoCo tendons)."""

    act_G: np.ndarray
    act_fv: np.ndarray
    act_k: np.ndarray
    sen_C: np.ndarray
    kernel: bool


def add_piezo(spec: mujoco.MjSpec, body: FlexibleBody | None, carbody: CarBodyPart, actuators: Sequence,
              sensors: Sequence, opts: BuildOptions) -> PiezoPart:
    """Rows of the piezo actuators and sensors (:mod:`railflex.actuators.piezo`); with
    ``opts.piezo == "tendon"`` the actuators also become fixed tendons + motors in ``spec``."""
    n = carbody.n_modes
    in_kernel = opts.piezo == "kernel" and len(actuators) > 0
    act_G, act_fv, act_k = [], [], []
    for a in actuators:
        row = piezo.element_row(body, a)
        k_st = a.stack.stiffness if isinstance(a, piezo.StackActuator) and a.include_stiffness else 0.0
        act_G.append(row)
        act_fv.append(a.gain)
        act_k.append(k_st)
        if not in_kernel:
            add_piezo_tendon(spec, a.name, row, carbody.joint_names, a.gain, k_st)
    sen_C = [piezo.sensor_row(body, s) for s in sensors]
    return PiezoPart(act_G=np.array(act_G, float).reshape(len(actuators), n), act_fv=np.array(act_fv, float),
                     act_k=np.array(act_k, float), sen_C=np.array(sen_C, float).reshape(len(sensors), n),
                     kernel=bool(in_kernel))


def add_native_links(spec: mujoco.MjSpec, elements: Sequence, rigid_bodies: set[str]) -> tuple[Link, ...]:
    """Links between two rigid bodies with joints (or the ground), as MuJoCo spatial tendons:
    stiffness/damping along the current site-to-site line is exactly the Link force law
    (damping then implicit in Euler). MuJoCo has no exact native bushing, Maxwell element,
    clearance table or anti-roll bar, so those stay in the kernel. Returns the native links."""
    native = []
    for e in elements:
        if isinstance(e, Link) and all(ep.body in rigid_bodies and ep.node is None for ep in (e.a, e.b)):
            t = spec.add_tendon()
            t.name = e.name
            for tag, ep in (("a", e.a), ("b", e.b)):
                parent = spec.worldbody if ep.body == "world" else spec.body(ep.body)
                site = parent.add_site()
                site.name = f"{e.name}_{tag}"
                site.pos = np.asarray(ep.point, float)
                t.wrap_site(site.name)
            t.stiffness = np.array([e.stiffness, 0.0, 0.0])
            t.damping = np.array([e.damping, 0.0, 0.0])
            native.append(e)
    return tuple(native)


def fold_implicit_damping(spec: mujoco.MjSpec) -> bool:
    """With the ``Euler`` integrator, put every joint's implicit damping into its armature:
    MuJoCo's Euler step solves ``(M + dt diag(D)) qacc = f`` with the damping force ``-D qvel``
    in ``f`` (its EULERDAMP); armature ``a + dt D`` with EULERDAMP off is the same matrix, so
    the same step, without the second factorisation of the mass matrix in every step
    (measured: mj_step of the metro vehicle 11.3 -> 8.5 us, of the beam vehicle 7.5 -> 6.6 us).
    ``qacc`` of mj_forward is then the step's own acceleration (the end-of-step damping force
    included) instead of the one at the start-of-step velocity. The EULERDAMP flag marks a
    folded spec (folding twice is a no-op); :func:`railflex.mjcf.equilibrium.physical_vehicle`
    unfolds for the continuous-time model. Returns whether it folded (the vehicle records it:
    ``Vehicle.damping_folded``; not when EULERDAMP was already off, e.g. by ``edit_spec``)."""
    if spec.option.integrator != mujoco.mjtIntegrator.mjINT_EULER:
        return False
    if spec.option.disableflags & int(mujoco.mjtDisableBit.mjDSBL_EULERDAMP):
        return False
    if any(np.any(np.asarray(j.damping).ravel()[1:]) for j in spec.joints):
        return False  # a nonlinear damping term: not a constant matrix, MuJoCo's own step stays
    h = float(spec.option.timestep)
    for j in spec.joints:
        d = float(np.asarray(j.damping).ravel()[0])
        if d:
            j.armature = float(j.armature + h * d)
    spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_EULERDAMP)
    return True


def compile_spec(spec: mujoco.MjSpec, params: VehicleParams) -> mujoco.MjModel:
    """Compile ``spec`` (the builder folds its implicit damping first,
    :func:`fold_implicit_damping`); without constraints, MuJoCo's constraint solver is disabled."""
    try:
        model = spec.compile()
    except Exception as exc:  # MuJoCo compile errors are ValueError with its message
        raise ModelError(f"vehicle '{params.name}': MuJoCo compile failed: {exc}") from None
    if (model.neq == 0 and not np.any(model.jnt_limited) and not np.any(model.tendon_limited)
            and not np.any(model.dof_frictionloss) and not np.any(model.tendon_frictionloss)):
        # contact is off and nothing else needs the constraint solver: skip its set-up in every
        # step (same dynamics; measured on the beam vehicle: mj_step 11.6 -> 9.4 us)
        model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    return model
