"""The built vehicle as immutable data: :class:`Vehicle`.

:func:`railflex.mjcf.build.build_vehicle` composes it from its parts (MjSpec parts of
:mod:`railflex.mjcf.parts`, kernel tables of :mod:`railflex.mjcf.packing`); nothing assigns
its fields afterwards. Variants are copies: :meth:`Vehicle.settled_with` (static preloads
solved with external force elements), :meth:`Vehicle.with_initial_state` (another start
state, e.g. rolling at speed) or ``dataclasses.replace``. Its arrays are read-only (the
numba kernels read them as read-only inputs); ``work`` is the kernel's scratch space and the
MuJoCo ``model`` is MuJoCo's own mutable struct, which railflex does not change after
building (the linearisation and the preload solution work on copies).

Public name: :class:`Vehicle` (re-exported by :mod:`railflex.mjcf.build`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from railflex.errors import ModelError
from railflex.flexbody.body import FlexibleBody
from railflex.mjcf import kernel
from railflex.mjcf.equilibrium import solve_preloads
from railflex.mjcf.options import BuildOptions, FloorPoint
from railflex.mjcf.parts import add_piezo_tendon
from railflex.mjcf.vehicle import VehicleParams

__all__ = ["Vehicle"]


def _read_only(value):
    """Mark numpy arrays (also inside tuples) read-only in place; return ``value``."""
    if isinstance(value, np.ndarray):
        value.flags.writeable = False
    elif isinstance(value, tuple):
        for v in value:
            _read_only(v)
    return value


@dataclass(frozen=True, kw_only=True, eq=False)
class Vehicle:
    """A built vehicle: MuJoCo model + kernel tables + initial (equilibrium) state.

    Attributes
    ----------
    params, body, options : inputs of :func:`~railflex.mjcf.build.build_vehicle` (``body``
        None for a rigid parameter-only car body); flexible : the car body has modal DOFs.
    spec, model : ``mujoco.MjSpec`` and compiled ``mujoco.MjModel``.
    elements : tuple of all built-in elements; ``output_names`` : names of the recorded
        element signals (``<element>.fx/.fy/.fz`` for bushings -- force on endpoint b in the
        element frame, N --, ``<element>.force`` otherwise: link tension, series/bump-stop
        force along the axis, anti-roll-bar link force).
    native_links : names of Links realised as MuJoCo spatial tendons (both ends rigid);
        their tensions are the last entries of ``output_names``; nl_id, nl_k, nl_d : their
        tendon ids, stiffness N/m and damping N s/m.
    n_modes : modal DOFs in MuJoCo (0 for rigid); mode_names, mode_qadr, mode_dadr (n,):
        their joints and addresses; cb_qadr, cb_dadr : the car body's free-joint addresses.
    physical_mode_mass, physical_mode_damping, numerical_mode_damping : (n,) physical M_kk,
        D_kk and the numerical stiff-mode damping; explicit_mode_damping : (n,) the share of
        the step-matched D_kk applied by the kernel (see :mod:`railflex.mjcf.build`; the
        model's joint armature and damping carry the step-matched values).
    actuators, sensors : piezo elements (railflex.actuators.piezo); sen_C (n_s, n) sensor
        rows, act_G (n_act, n) actuator kinematic rows, act_fv (n_act,) N/V, act_k (n_act,)
        N/m stack stiffness; piezo_kernel : the actuators act through the force kernel
        (``BuildOptions.piezo``), not through MuJoCo tendons/motors.
    bogie_x (2,), wheelset_x (4,) : m, x of the bogies and wheelsets (kinematic inputs);
        prescribed_bodies : names of the bodies driven by the track input.
    tables : the force kernel's flat tables (:data:`railflex.mjcf.kernel.TABLE_FIELDS`, then
        the explicit modal damping); work : its scratch arrays; slot_names : body slots.
    floor_points : tuple of FloorPoint; fp_r (nf, 3) m, fp_phi (nf, 3, n) their kinematics.
    qpos0 (nq,), qvel0 (nv,), aux0 (n_series,) : initial state (static equilibrium when
        gravity is on); aux = forces of the series spring-dampers.
    settled : preloads solved (by the build; in mode "free" only by :meth:`settled_with`
        with the contact, which :class:`~railflex.mjcf.simulate.Simulation` calls when needed).
    spec_extension : return value of ``build_vehicle(edit_spec=...)`` (None without).
    damping_folded : the joints' implicit damping is in their armature
        (:func:`railflex.mjcf.parts.fold_implicit_damping`).
    """

    params: VehicleParams
    body: FlexibleBody | None
    options: BuildOptions
    flexible: bool
    spec: mujoco.MjSpec
    model: mujoco.MjModel
    elements: tuple
    output_names: tuple[str, ...]
    native_links: tuple[str, ...]
    nl_id: np.ndarray
    nl_k: np.ndarray
    nl_d: np.ndarray
    n_modes: int
    mode_names: tuple[str, ...]
    mode_qadr: np.ndarray
    mode_dadr: np.ndarray
    cb_qadr: int
    cb_dadr: int
    physical_mode_mass: np.ndarray
    physical_mode_damping: np.ndarray
    numerical_mode_damping: np.ndarray
    explicit_mode_damping: np.ndarray
    actuators: tuple
    sensors: tuple
    act_G: np.ndarray
    act_fv: np.ndarray
    act_k: np.ndarray
    sen_C: np.ndarray
    piezo_kernel: bool
    bogie_x: np.ndarray
    wheelset_x: np.ndarray
    prescribed_bodies: tuple[str, ...]
    tables: tuple[np.ndarray, ...]
    work: tuple[np.ndarray, ...]
    slot_names: tuple[str, ...]
    floor_points: tuple[FloorPoint, ...]
    fp_r: np.ndarray
    fp_phi: np.ndarray
    qpos0: np.ndarray
    qvel0: np.ndarray
    aux0: np.ndarray
    settled: bool = False
    spec_extension: object = None
    damping_folded: bool = False

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if f.name not in ("work", "spec_extension"):  # the kernel's scratch space stays writeable
                _read_only(getattr(self, f.name))

    # --- sizes ---------------------------------------------------------------------------------
    @property
    def n_prescribed(self) -> int:
        """Bodies driven by the track input (the wheelsets in mode "kinematic")."""
        return len(self.prescribed_bodies)

    @property
    def n_series(self) -> int:
        """Series spring-dampers (internal states ``aux``)."""
        return int(self.tables[kernel.TABLE_FIELDS.index("se_k")].shape[0])

    @property
    def n_points(self) -> int:
        """Attachment points of the kernel."""
        return int(self.tables[kernel.TABLE_FIELDS.index("pt_body")].shape[0])

    @property
    def n_point_forces(self) -> int:
        """Points where prescribed forces act (``Simulation.run(point_forces=...)``)."""
        return int(self.tables[kernel.TABLE_FIELDS.index("pf_pt")].shape[0])

    @property
    def n_kernel_outputs(self) -> int:
        """Element outputs computed by the kernel (the first entries of ``output_names``)."""
        return len(self.output_names) - len(self.native_links)

    @property
    def static_modal_q(self) -> np.ndarray:
        """(n,) modal coordinates of the initial state (the static elastic deflection)."""
        return self.qpos0[self.mode_qadr].copy()

    # --- variants ------------------------------------------------------------------------------
    def settled_with(self, force_elements: Sequence = ()) -> Vehicle:
        """This vehicle with the static preloads solved with external force elements (already
        bound), e.g. the wheel-rail contact in mode "free" where the build cannot (no support
        without it). Returns a new :class:`Vehicle` (own kernel tables and model copy)."""
        return solve_preloads(self, externals=tuple(force_elements))

    def with_initial_state(self, *, qpos: np.ndarray | None = None, qvel: np.ndarray | None = None) -> Vehicle:
        """This vehicle starting from ``qpos`` (nq,) and/or ``qvel`` (nv,) (None: unchanged),
        e.g. rolling at speed from the settled pose (:func:`railflex.track.rig.rolling_qvel`)."""
        changes = {}
        for name, value, n in (("qpos", qpos, self.model.nq), ("qvel", qvel, self.model.nv)):
            if value is not None:
                arr = np.array(value, dtype=float).reshape(-1)
                if arr.shape != (n,):
                    raise ModelError(f"Vehicle.with_initial_state: {name}: expected ({n},), got {np.shape(value)}")
                changes[f"{name}0"] = arr
        return dataclasses.replace(self, **changes)

    # --- name lookups --------------------------------------------------------------------------
    def check_timestep(self) -> None:
        """ModelError unless ``model.opt.timestep`` is the step the vehicle was built for: the
        model belongs to its step (step-matched modal mass and damping, the implicit damping
        folded into the armature, :mod:`railflex.mjcf.build`), so a changed step would run
        slightly wrong dynamics that look right."""
        if self.model.opt.timestep != self.options.timestep:
            raise ModelError(f"vehicle '{self.params.name}': model.opt.timestep is {self.model.opt.timestep:g} s but "
                             f"the vehicle was built for {self.options.timestep:g} s; build it with "
                             "BuildOptions(timestep=...) instead of changing the model's step")

    def body_id(self, name: str) -> int:
        bid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, name)
        if bid < 0:
            raise ModelError(f"vehicle '{self.params.name}': unknown body '{name}' (have {self.body_names})")
        return int(bid)

    @property
    def body_names(self) -> list[str]:
        return [self.model.body(i).name for i in range(self.model.nbody)]

    def _free_joint(self, name: str) -> int:
        bid = self.body_id(name)
        if self.model.body_jntnum[bid] < 1:
            raise ModelError(f"vehicle '{self.params.name}': body '{name}' has no joint (prescribed or fixed)")
        return int(self.model.body_jntadr[bid])

    def qpos_address(self, name: str) -> int:
        """First qpos index of body ``name``'s free joint."""
        return int(self.model.jnt_qposadr[self._free_joint(name)])

    def dof_address(self, name: str) -> int:
        """First dof (qvel) index of body ``name``'s free joint."""
        return int(self.model.jnt_dofadr[self._free_joint(name)])

    def to_xml(self, path=None) -> str:
        """MJCF text of the model (written to ``path`` if given). With the piezo actuators in
        the kernel (``piezo_kernel``) the file still has them as fixed tendons + motors
        (``BuildOptions(piezo="tendon")``'s model: the same forces, ctrl in V) for viewing."""
        spec = self.spec
        if self.piezo_kernel:
            spec = self.spec.copy()
            for a, row, fv, k in zip(self.actuators, self.act_G, self.act_fv, self.act_k):
                add_piezo_tendon(spec, a.name, row, self.mode_names, float(fv), float(k))
        xml = spec.to_xml()
        if path is not None:
            with open(path, "w", encoding="utf-8") as fh:
                fh.write(xml)
        return xml

    # --- state and forces ----------------------------------------------------------------------
    def native_link_forces(self, data) -> np.ndarray:
        """Tensions (N) of the native (tendon) links at ``data``'s current tendon state."""
        tid = self.nl_id
        if tid.size == 0:
            return np.zeros(0)
        Ls = self.model.tendon_lengthspring[tid, 0]
        return self.nl_k * (data.ten_length[tid] - Ls) + self.nl_d * data.ten_velocity[tid]

    def new_data(self) -> mujoco.MjData:
        """MjData at the initial (equilibrium) state."""
        data = mujoco.MjData(self.model)
        data.qpos[:] = self.qpos0
        data.qvel[:] = self.qvel0
        mujoco.mj_forward(self.model, data)
        return data

    def kernel_forces(self, qpos, qvel, aux, presc=None, pforce=None, ctrl=None):
        """Built-in generalised forces (nv,), series rates (n_series,), element outputs
        (n_kernel_outputs,) at the state ``qpos`` (nq,), ``qvel`` (nv,), ``aux`` (n_series,);
        ``presc`` (n_prescribed, 6) prescribed motions, ``pforce`` (n_point_forces, 3) N.

        With ``options.piezo == "kernel"`` the piezo actuator forces at voltages ``ctrl``
        (n_act,) V (None: 0 V, stack stiffness only) are included."""
        qfrc = np.zeros(self.model.nv)
        rate = np.zeros(self.n_series)
        out = np.zeros(self.n_kernel_outputs)
        presc = np.zeros((self.n_prescribed, 6)) if presc is None else np.asarray(presc, float)
        pforce = np.zeros((self.n_point_forces, 3)) if pforce is None else np.asarray(pforce, float)
        kernel.compute_forces(self.tables, np.asarray(qpos, float), np.asarray(qvel, float), np.zeros(0),
                              np.asarray(aux, float), presc, pforce, qfrc, rate, out, self.work, 0.0)
        if self.piezo_kernel:
            u = np.zeros(len(self.actuators)) if ctrl is None else np.asarray(ctrl, float).reshape(len(self.actuators))
            kernel.piezo_forces(np.asarray(qpos, float), self.mode_qadr, self.mode_dadr, u, self.act_G, self.act_fv,
                                self.act_k, qfrc)
        return qfrc, rate, out
