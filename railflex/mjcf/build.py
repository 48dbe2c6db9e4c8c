"""Build the MuJoCo vehicle (MjSpec, no XML templates) and the force-kernel tables.

:func:`build_vehicle` turns :class:`~railflex.mjcf.vehicle.VehicleParams`, an optional
:class:`~railflex.flexbody.body.FlexibleBody` and :class:`BuildOptions` into an immutable
:class:`Vehicle`: the compiled ``MjModel``, the ``MjSpec`` it came from (``vehicle.to_xml()``
is an MJCF file MuJoCo's viewer opens: ``python -m mujoco.viewer --mjcf=file.xml``), the
flat tables of the compiled force kernel and the static-equilibrium initial state.

It composes small per-part builders: the MjSpec parts of :mod:`railflex.mjcf.parts`
(:func:`~railflex.mjcf.parts.add_carbody` with its modal chain, ``add_bogies``,
``add_wheelsets``, ``add_piezo``, ``add_native_links``), the suspension layout of
:mod:`railflex.mjcf.vehicle`, the kernel packing of :mod:`railflex.mjcf.packing` (each
element kind packs its own table, found by a registry keyed by element type) and the static
preloads of :mod:`railflex.mjcf.equilibrium`.

Flexible car body (seed 2.1, DESIGN "facts"): a body with a free joint carrying the rigid
mass and inertia of the FlexibleBody (about its frame origin, CoM offset included), and a
set of nearly massless child bodies of the car body (siblings, at most 6 joints each: MuJoCo's
per-body limit) with
one slide joint per modal coordinate: ``armature = M_kk`` (1 for mass-normalised modes),
``stiffness = K_kk``, ``damping = D_kk`` (2.32). With mean-axis (free-free) modes
``C_t = C_r0 = 0`` (mass orthogonality), so the modal joints need no inertial coupling to
first order; gyroscopic/centrifugal terms (G_e, O_e) are neglected as in seed 8.1.
Attachment points use the exact kinematics of :mod:`railflex.mjcf.kernel`.

Stiff pseudo-modes: MuJoCo integrates joint stiffness explicitly, so a mode with
``omega dt > 2`` diverges. Modes with ``omega dt > BuildOptions.stiff_mode_limit`` get the
extra (implicitly integrated) joint damping ``dt K_kk``: with MuJoCo's implicit damping this
turns the semi-implicit step of that mode into a backward-Euler step in position
(unconditionally stable, exact static limit, strongly damped above ~1/dt). The
linearisation removes this numerical damping again.

Modal damping: on modes with ``omega dt <= 0.3`` (the car body's comfort-relevant modes; at
1 ms those below 48 Hz) the physical ``D_kk`` is split (``BuildOptions.implicit_damping_share``,
default 1/2): that share is MuJoCo joint damping (implicit, at the end-of-step velocity), the
rest an explicit force ``-D_kk qd`` of the kernel at the start-of-step velocity. Higher modes
keep all of it implicit: with the split on every mode the metro vehicle on the wheel-rail
contact at 1 ms left the contact table on the seed curve (its implicit damping of the
frequency response modes is part of what keeps that explicit contact stable). Read as a
leapfrog scheme (semi-implicit Euler's velocities sit at half steps), the half-and-half split
is the trapezoidal average and keeps the step second-order accurate; all-implicit damping is
first order. Measured on the Exudyn comparison problem (beam car body on air springs, forced
at its 8.28 Hz bending, 2 s, :mod:`railflex.tuning.exudyn_compare`): relative RMS error
against the exact linear response 0.255 % (all implicit) -> 0.015 % at 0.25 ms (a numpy
re-implementation of the step gives the same figures).

Step-matched modes (``BuildOptions.step_matched_modes``, default on): even second order, the
step puts a mode's resonance at ``(2/dt) arcsin(omega dt/2)``, i.e. ``(omega dt)^2/24`` too high
(0.37 % at 48 Hz and 1 ms), and its trapezoidal damping symbol ``sin(omega dt)/dt`` is
``(omega dt)^2/6`` short of ``omega``. On the modes with split damping MuJoCo gets the modal mass
``M_kk (x/2)^2/sin^2(x/2)`` and the damping ``D_kk x/sin x`` (``x = omega dt``,
:func:`~railflex.mjcf.parts.step_matched_factors`; at most +0.75 % and +1.5 %): the uncoupled
modal oscillator of the step then has the exact natural frequency and the exact resonance
amplitude, and the stiffness, so the quasi-static response, is the physical one (the idea of
frequency pre-warping, as in the bilinear transform with pre-warping). The remaining error
is the coupling through the suspension, still second order. Measured on the Exudyn
comparison problem: relative RMS error 0.24 % -> 0.017 % at 1 ms, 0.015 % -> 0.001 % at
0.25 ms. The linearisation (:func:`railflex.mjcf.equilibrium.state_jacobian`) restores
the physical mass and damping.

Implicit joint damping in the step: MuJoCo's Euler integrator factorises ``M + dt diag(D)``
once more per step for it; :func:`railflex.mjcf.parts.fold_implicit_damping` (before
``compile_spec``) gives the joints armature ``+ dt D`` with EULERDAMP off instead, the same
matrix and so the same step with one factorisation (plain ``mj_step`` of the metro vehicle
11.3 -> 8.5 us). ``qacc`` is then the step's own acceleration. The continuous-time users
(linearisation, static equilibrium, mass matrices) work on
:func:`railflex.mjcf.equilibrium.physical_vehicle`, which unfolds it.

Default step (measured, tests/test_mjcf_timestep.py): 1 ms with MuJoCo's semi-implicit
``Euler``. On the seed beam with 15 modes + 6 FRMs (266-1005 Hz) the FRMs are made implicit,
everything else stays explicit; floor-acceleration RMS differs from a 0.125 ms reference
by 0.1-0.9 %, and with all stiffnesses explicit the same model diverges within 0.02 s.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from railflex.errors import ModelError
from railflex.flexbody.body import FlexibleBody
from railflex.mjcf.built_vehicle import Vehicle
from railflex.mjcf.elements import Bushing, Endpoint
from railflex.mjcf.equilibrium import solve_preloads
from railflex.mjcf.options import BuildOptions, FloorPoint, default_floor_points
from railflex.mjcf.packing import AttachmentPoints, body_slots, floor_point_tables, pack_kernel
from railflex.mjcf.parts import (add_bogies, add_carbody, add_native_links, add_piezo, add_wheelsets, compile_spec,
                                 fold_implicit_damping, new_spec)
from railflex.mjcf.vehicle import (
    VehicleParams,
    bogie_positions,
    carbody_alone_elements,
    suspension_elements,
    wheelset_positions,
)

__all__ = ["BuildInputs", "BuildOptions", "FloorPoint", "Vehicle", "build_vehicle", "default_floor_points"]


@dataclass(frozen=True)
class BuildInputs:
    """What ``build_vehicle(edit_spec=...)``'s editor sees of the vehicle being built."""

    params: VehicleParams
    body: FlexibleBody | None
    options: BuildOptions


def vehicle_elements(params: VehicleParams, *, carbody_alone: bool, extra_elements: Sequence = ()) -> tuple:
    """The generated suspension (or the car body's own air springs, mode "carbody_alone")
    followed by ``extra_elements``; element names must be unique."""
    elements = list(carbody_alone_elements(params) if carbody_alone else suspension_elements(params))
    elements += list(extra_elements)
    names = [e.name for e in elements]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ModelError(f"elements: duplicate names {dup}")
    return tuple(elements)


def _rigid_bodies(mode: str, *, flexible: bool) -> set[str]:
    """Bodies whose Links may be native MuJoCo tendons (rigid, with joints, or the ground)."""
    rigid = {"world", "bogie_1", "bogie_2"}
    if not flexible:
        rigid.add("carbody")
    if mode == "free":
        rigid.update(f"wheelset_{i + 1}" for i in range(4))
    return rigid


def _native_tendons(model: mujoco.MjModel, native) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ids, stiffness N/m, damping N s/m) of the native links; their spring lengths are set
    to the lengths at the nominal pose (the preload solution then shifts them)."""
    data = mujoco.MjData(model)
    data.qpos[:] = model.qpos0
    mujoco.mj_forward(model, data)
    nl_id = np.array([model.tendon(e.name).id for e in native], dtype=np.int64)
    for tid in nl_id:
        model.tendon_lengthspring[tid] = data.ten_length[tid]
    return nl_id, np.array([e.stiffness for e in native], float), np.array([e.damping for e in native], float)


def build_vehicle(
    params: VehicleParams,
    body: FlexibleBody | None = None,
    *,
    options: BuildOptions = BuildOptions(),
    actuators: Sequence = (),
    sensors: Sequence = (),
    floor_points: tuple[FloorPoint, ...] | None = None,
    extra_elements: Sequence = (),
    force_points: tuple[Endpoint, ...] = (),
    edit_spec: Callable[[mujoco.MjSpec, BuildInputs], object] | None = None,
) -> Vehicle:
    """Assemble the vehicle (see the module docstring).

    Parameters
    ----------
    params : vehicle parameter set (:mod:`railflex.mjcf.parameters`).
    body : flexible car body; None -> rigid car body from ``params.carbody``.
    options : :class:`BuildOptions`.
    actuators, sensors : piezo elements of :mod:`railflex.actuators.piezo` (flexible only).
    floor_points : recorded car-body points; default :func:`default_floor_points`.
    extra_elements : more :mod:`railflex.mjcf.elements` (added to the generated suspension).
    force_points : endpoints where prescribed forces act (``Simulation.run(point_forces=...)``);
        default for mode "carbody_alone": the four air-spring points on the car body.
    edit_spec : optional ``f(spec, inputs) -> object``, the extension point for more MuJoCo
        bodies (e.g. passengers, :mod:`railflex.passengers.vehicle`): called with the complete
        ``MjSpec`` right before it is compiled and the :class:`BuildInputs` (``params``,
        ``body``, ``options``); its return value is kept as ``vehicle.spec_extension``. Add
        bodies as the last children of ``spec.worldbody`` so the vehicle's own joints keep
        their addresses; their forces come from ForceElements (the built-in kernel knows only
        the car body, bogies and wheelsets), and the static preloads are solved with the
        extra bodies in the model (neutral directions stay put).

    Raises
    ------
    ModelError : unknown body names, attachment nodes not kept by the body or too far away,
        negative stiffness/damping, inconsistent piezo elements.
    """
    if not isinstance(params, VehicleParams):
        raise ModelError(f"params: expected VehicleParams, got {type(params).__name__}")
    opts = options
    alone = opts.mode == "carbody_alone"
    spec = new_spec(params, opts)
    carbody = add_carbody(spec, params, body, opts)
    if (actuators or sensors) and not carbody.flexible:
        raise ModelError("piezo actuators/sensors need a flexible car body (rigid=False and a FlexibleBody)")
    if not alone:
        add_bogies(spec, params)
        add_wheelsets(spec, params, free=opts.mode == "free")
    elements = vehicle_elements(params, carbody_alone=alone, extra_elements=extra_elements)
    if alone and not force_points:
        force_points = tuple(e.b for e in elements if isinstance(e, Bushing))
    piezo = add_piezo(spec, body, carbody, actuators, sensors, opts)
    native = add_native_links(spec, elements, _rigid_bodies(opts.mode, flexible=carbody.flexible))
    extension = edit_spec(spec, BuildInputs(params, body, opts)) if edit_spec is not None else None
    folded = fold_implicit_damping(spec)
    model = compile_spec(spec, params)

    mode_qadr = np.array([model.jnt_qposadr[model.joint(n).id] for n in carbody.joint_names], dtype=np.int64)
    mode_dadr = np.array([model.jnt_dofadr[model.joint(n).id] for n in carbody.joint_names], dtype=np.int64)
    slots = body_slots(model, carbody_alone=alone)
    points = AttachmentPoints(slots.names, body, flexible=carbody.flexible, n_modes=carbody.n_modes,
                              tolerance=opts.attach_tolerance)
    pack = pack_kernel(model, elements, skip=frozenset(e.name for e in native), force_points=force_points,
                       slots=slots, points=points, mode_qadr=mode_qadr, mode_dadr=mode_dadr,
                       explicit_damping=carbody.explicit_damping)
    fps = tuple(floor_points if floor_points is not None else default_floor_points(params, body))
    fp_r, fp_phi = floor_point_tables(points, fps)
    nl_id, nl_k, nl_d = _native_tendons(model, native)
    cb_joint = model.body("carbody").jntadr[0]
    vehicle = Vehicle(
        params=params, body=body, options=opts, flexible=carbody.flexible, spec=spec, model=model,
        damping_folded=folded,
        elements=elements, output_names=pack.output_names + tuple(f"{e.name}.force" for e in native),
        native_links=tuple(e.name for e in native), nl_id=nl_id, nl_k=nl_k, nl_d=nl_d,
        n_modes=carbody.n_modes, mode_names=carbody.joint_names, mode_qadr=mode_qadr, mode_dadr=mode_dadr,
        cb_qadr=int(model.jnt_qposadr[cb_joint]), cb_dadr=int(model.jnt_dofadr[cb_joint]),
        physical_mode_mass=carbody.physical_mass, physical_mode_damping=carbody.physical_damping,
        numerical_mode_damping=carbody.numerical_damping, explicit_mode_damping=carbody.explicit_damping,
        actuators=tuple(actuators), sensors=tuple(sensors), act_G=piezo.act_G, act_fv=piezo.act_fv,
        act_k=piezo.act_k, sen_C=piezo.sen_C, piezo_kernel=piezo.kernel,
        bogie_x=bogie_positions(params), wheelset_x=wheelset_positions(params),
        prescribed_bodies=slots.prescribed, tables=pack.tables, work=pack.work, slot_names=slots.names,
        floor_points=fps, fp_r=fp_r, fp_phi=fp_phi,
        qpos0=model.qpos0.copy(), qvel0=np.zeros(model.nv), aux0=np.zeros(pack.n_series),
        settled=False, spec_extension=extension,
    )
    if opts.gravity and opts.mode != "free":
        vehicle = solve_preloads(vehicle)
    return vehicle
