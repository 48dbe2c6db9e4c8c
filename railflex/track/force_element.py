"""``WheelRailContact``: the wheel-rail contact as a :mod:`railflex.mjcf.forces` ForceElement.

Acts on wheelsets that are MuJoCo bodies with a free joint (full rigid-body freedom; body
y axis along the axle -- either sense --, z up at rest). All work per step is one call
of the compiled kernel of :mod:`railflex.track.contact`, which adds to ``data.qfrc_applied``.
The same kernel also runs inside the compiled run loop of :mod:`railflex.mjcf.simulate`
(:meth:`WheelRailContact.compiled`, protocol of :mod:`railflex.compiled`): no Python per
step; flags are counted per step in the kernel and warned about after each compiled chunk.

Outputs (recorded by the run loop): ``<name>.wheels`` -- per wheel (left, right of wheelset 1,
then wheelset 2, ...) the columns of :data:`railflex.track.contact.WHEEL_OUTPUTS`, flattened
row by row (length 2 n_wheelsets x len(WHEEL_OUTPUTS)). :func:`railflex.track.safety.safety_outputs`
turns a recorded series into Q, Y, Y/Q, Nadal limit, dQ/Q0, sum Y and the Prud'homme limit.
"""

from __future__ import annotations

import contextlib
import dataclasses
import warnings
from collections.abc import Mapping

import numpy as np

from railflex.compiled import CompiledKernel, pack_arrays
from railflex.errors import ModelError
from railflex.track.contact import WHEEL_OUTPUTS, ContactOptions, table_parameters, track_arrays
from railflex.track.contact_kernel import (
    HIDDEN_COLUMNS,
    N_FLAGS,
    SETT_CREEP_THETA,
    SETT_RAIL_MOVING,
    _contact_cfunc,
    _contact_kernel,
    scratch_size,
)
from railflex.track.strip_contact import creep_coefficients, strip_data
from railflex.track.contact_geometry import ContactTable, build_contact_table

__all__ = ["FADE_MARGIN_M", "WheelRailContact", "default_contact_table"]

FADE_MARGIN_M = 1.0
"""m: with ``fade_in_m``, the ramp starts this far ahead of the leading wheelset's contact."""

_FLAG_TEXT = ("lateral position outside the contact table (clamped)",
              "roll outside the contact table (clamped)",
              "penetration above the Hertz range",
              "wheelset beyond the track ends (straight extension)",
              "flexible track: the rails' force balance did not converge within the step (the rail state is "
              "the last iterate)")
assert len(_FLAG_TEXT) == N_FLAGS


def default_contact_table(*, rail_inclination: str = "1:40", gauge_m: float = 1.435) -> ContactTable:
    """S1002 on UIC60 (inclined), wheel radius 0.46 m, back-to-back 1360 mm."""
    from railflex.track.profiles import s1002, uic60

    return build_contact_table(s1002(), uic60(), rail_inclination=rail_inclination, gauge_m=gauge_m)


class WheelRailContact:
    """Wheel-rail contact forces on free wheelsets running on ``geometry``.

    Parameters
    ----------
    name : element name (output prefix)
    wheelsets : body names of the wheelsets, e.g. ("wheelset_1", ..., "wheelset_4")
    geometry : :class:`~railflex.track.geometry.TrackGeometry`
    irregularities : optional :class:`~railflex.track.irregularities.Irregularities` (uniform s)
    table : contact table (default: S1002/UIC60 1:40, :func:`default_contact_table`)
    settings : :class:`~railflex.track.contact.ContactOptions`
    origin_s_m : arc length of the track point placed at the world origin, tangent along +x
        (0: the track starts at the origin; see :func:`railflex.track.contact.track_arrays`)
    travel_direction : "+x" (s increases along world +x at the origin) or "-x" (the railflex
        vehicle frame, :mod:`railflex.mjcf.vehicle`: the vehicle travels towards -x); use
        ``origin_s_m=30, travel_direction="-x"`` to put a railflex vehicle on :func:`seed_curve`
    warn : emit one RuntimeWarning per flag kind when a wheel leaves the table range
    fade_in_m : with ``irregularities``, fade them in over this length (m; linear ramp 0 -> 1)
        starting :data:`FADE_MARGIN_M` ahead of the leading wheelset (the largest arc length at
        :meth:`bind`: the vehicle is taken to travel towards increasing s), so that every wheel
        starts on perfect rails -- the rails of the static equilibrium (:meth:`static_context`)
        -- and the run starts without the impact of the irregularity's step under each wheel.
        None (default): the irregularities as given.

    Why the fade matters (measured on ``metro-curve``, ERRI B176 "high" with the 3-150 m
    wavelengths it then used, regular, uncontrolled; with 1-150 m, 0.25 vs 0.5 ms agree within 0.7 %):
    without it the rails under the wheels step by up to 5 mm vertically and 2.6 mm laterally at
    t = 0; Q is 33 MN in the first step, the wheels leave the contact table (flags 1, 2, 4 in
    the first 0.7 s: lateral and roll clamping, penetration above 0.5 mm; Q peaks after 0.1 s
    4.3 / 4.9 / 5.6 MN at 0.125 / 0.25 / 0.5 ms: the impact is not resolved by the explicit
    contact) and the impact rings the car body's first vertical bending (8.6 Hz, about 2.6 %
    damping; its 7-15 Hz band is still 10-40x its steady level at 2-4 s): the
    mid-car weighted RMS after ``settle`` = 2 s was 0.135 / 0.159 / 0.283 m/s^2 at 0.125 / 0.25 /
    0.5 ms and 1 ms diverged. Faded in over 20 m, no flag is set in the first 6 s, and the
    weighted RMS over 2-14 s is 0.0668 / 0.0676 / 0.0666 m/s^2 at 0.125 / 0.25 / 0.5 ms (over
    2-6 s: 0.0796 / 0.0796 / 0.0796 / 0.0798 up to 1 ms); on perfect rails the runs agree
    too: the contact itself is converged (what is left, flange chatter at the arc's end:
    :mod:`railflex.track.contact`, "Time step").
    """

    def __init__(self, name: str, wheelsets, geometry, *, irregularities=None,
                 table: ContactTable | None = None, settings: ContactOptions = ContactOptions(),
                 origin_s_m: float = 0.0, travel_direction: str = "+x", warn: bool = True,
                 fade_in_m: float | None = None) -> None:
        if fade_in_m is not None and not fade_in_m > 0:
            raise ModelError(f"WheelRailContact '{name}': fade_in_m: expected > 0 m or None, got {fade_in_m}")
        self.name = name
        self._default_table = table is None
        self.wheelsets = tuple(wheelsets)
        if not self.wheelsets:
            raise ModelError(f"WheelRailContact '{name}': expected at least one wheelset body name")
        self.geometry = geometry
        self.table = table if table is not None else default_contact_table(
            rail_inclination=geometry.rail_inclination, gauge_m=geometry.gauge_m)
        self.settings = settings
        self.irregularities = irregularities
        self.fade_in_m = None if fade_in_m is None else float(fade_in_m)
        self.fade_start_m: float | None = None  # set by bind() when fading
        self.track = track_arrays(geometry, irregularities, origin_s_m=origin_s_m,
                                  travel_direction=travel_direction)
        self.origin_s_m = float(origin_s_m)
        self.travel_direction = travel_direction
        self._tab = np.ascontiguousarray(self.table.data)
        self._strips = strip_data(self.table)
        self._ccoef = creep_coefficients(self.table.poisson)
        self._tpar = table_parameters(self.table)
        self._sett = settings.vector()
        nw = len(self.wheelsets)
        self._wmass = np.zeros((nw, 19))
        self._hidden = np.zeros((nw, HIDDEN_COLUMNS))
        self.out = np.zeros((2 * nw, len(WHEEL_OUTPUTS)))
        self.s_state = np.zeros(nw)
        self._bids = np.zeros(nw, dtype=np.int64)
        self._dofs = np.zeros(nw, dtype=np.int64)
        self._warned: set[int] = set()
        self.warn = warn
        self.flag_counts = np.zeros(N_FLAGS, dtype=np.int64)

    def _use_table(self, table: ContactTable) -> None:
        self.table = table
        self._tab = np.ascontiguousarray(table.data)
        self._strips = strip_data(table)
        self._ccoef = creep_coefficients(table.poisson)
        self._tpar = table_parameters(table)

    def bind(self, vehicle) -> None:
        """Resolve the wheelsets' ids and the arc-length state. With the default table, a
        vehicle whose wheel radius (``vehicle.params.wheel_radius``) differs from the table's
        gets the default table rebuilt for its radius (S1002/UIC60, same inclination)."""
        model = vehicle.model
        r_vehicle = getattr(getattr(vehicle, "params", None), "wheel_radius", None)
        if (self._default_table and r_vehicle is not None
                and abs(self.table.dims.nominal_radius_m - float(r_vehicle)) > 1e-6):
            from railflex.track.contact_geometry import WheelsetDimensions
            from railflex.track.profiles import s1002, uic60

            self._use_table(build_contact_table(
                s1002(), uic60(), rail_inclination=self.geometry.rail_inclination, gauge_m=self.geometry.gauge_m,
                dims=WheelsetDimensions(nominal_radius_m=float(r_vehicle))))
        for k, ws in enumerate(self.wheelsets):
            bid = vehicle.body_id(ws)
            self._bids[k] = bid
            self._dofs[k] = vehicle.dof_address(ws)
        self._bind_inertia(model)
        import mujoco

        data = mujoco.MjData(model)
        if hasattr(vehicle, "qpos0"):
            data.qpos[:] = vehicle.qpos0
        mujoco.mj_kinematics(model, data)
        self.reset(data)
        if self.fade_in_m is not None and self.irregularities is not None:
            self.fade_start_m = float(np.max(self.s_state)) + FADE_MARGIN_M
            self.track = track_arrays(self.geometry,
                                      self.irregularities.faded(start_m=self.fade_start_m, length_m=self.fade_in_m),
                                      origin_s_m=self.origin_s_m, travel_direction=self.travel_direction)

    def _bind_inertia(self, model) -> None:
        """The step, gravity and each wheelset's inertia for the sub-stepped contact
        (``ContactOptions.normal``) and the trapezoidal creep step (``ContactOptions.creep_step``,
        the default): a wheelset must be a free body without children, its
        centre of mass at its origin and no damping on its joint (its block of MuJoCo's mass
        matrix is then diag(m, m, m) and the body-frame inertia, and its bias force gravity and
        omega x I omega)."""
        import mujoco

        if self.settings.normal == "substep" or self.settings.implicit_creep:
            what = ("the sub-stepped contact (ContactOptions(normal='substep'))" if self.settings.normal == "substep"
                    else "the trapezoidal creep step (ContactOptions(creep_step='trapezoidal'))")
            other = "normal='explicit'" if self.settings.normal == "substep" else "creep_step='explicit'"
            for k, ws in enumerate(self.wheelsets):
                b = int(self._bids[k])
                j = int(model.body_jntadr[b])
                dof = int(self._dofs[k])
                if (model.body_jntnum[b] != 1 or model.jnt_type[j] != mujoco.mjtJoint.mjJNT_FREE
                        or np.any(model.body_parentid[1:] == b) or np.linalg.norm(model.body_ipos[b]) > 1e-12
                        or np.any(model.dof_damping[dof:dof + 6] != 0.0)):
                    raise ModelError(f"WheelRailContact '{self.name}': wheelset '{ws}': {what} needs a free "
                                     f"body without children, its centre of mass at the body origin and no joint "
                                     f"damping; use {other}")
                rq = np.empty(9)
                mujoco.mju_quat2Mat(rq, model.body_iquat[b])
                rq = rq.reshape(3, 3)
                inertia = rq @ np.diag(model.body_inertia[b]) @ rq.T + np.diag(model.dof_armature[dof + 3:dof + 6])
                self._wmass[k, 0] = model.body_mass[b] + model.dof_armature[dof]
                self._wmass[k, 1:10] = inertia.ravel()
                self._wmass[k, 10:] = np.linalg.inv(inertia).ravel()
                if np.any(model.dof_armature[dof:dof + 3] != model.dof_armature[dof]):
                    raise ModelError(f"WheelRailContact '{self.name}': wheelset '{ws}': expected equal armature "
                                     f"on the translational dofs")
        self._sett[:] = self.settings.vector(timestep=float(model.opt.timestep), gravity=model.opt.gravity)

    needs_other_forces = True
    """The sub-stepped contact and the trapezoidal creep step take the wheelsets' other
    generalised forces from ``qfrc_applied``: applied after the other elements
    (:func:`railflex.compiled.in_apply_order`)."""

    def _track_xy(self, world_xy) -> np.ndarray:
        """World plan point -> plan point in the geometry's own frame (undo origin_s_m)."""
        if self.origin_s_m == 0.0 and self.travel_direction == "+x":
            return np.asarray(world_xy, dtype=float)
        f = self.geometry.frame(self.origin_s_m)
        h0 = f.heading_rad[0] - (np.pi if self.travel_direction == "-x" else 0.0)
        c, s = np.cos(h0), np.sin(h0)
        x, y = float(world_xy[0]), float(world_xy[1])
        return f.position[0, :2] + np.array([c * x - s * y, s * x + c * y])

    def reset(self, data) -> None:
        """Re-initialise the arc-length state from the wheelset positions in ``data`` (and
        the sub-stepping's velocity state: the next step starts from MuJoCo's velocities)."""
        self._hidden[:] = 0.0
        for k in range(len(self.wheelsets)):
            self.s_state[k], _ = self.geometry.project(self._track_xy(data.xpos[self._bids[k], :2]))

    def apply(self, vehicle, data, t: float) -> None:
        _contact_kernel(self._tab, self._strips, self._ccoef, self._tpar, self.track.track, self.track.ds,
                        self.track.irr, self.track.irr_s0, self.track.irr_ds, self._sett, data.xpos,
                        data.xmat, data.qvel, self._bids, self._dofs, self.s_state,
                        data.qfrc_applied, self.out, self._wmass, self._hidden, float(t))
        flags = self.out[:, 11]
        if np.any(flags):
            self._note_flags(flags, t)

    def _note_flags(self, flags, t) -> None:
        bits = np.bitwise_or.reduce(flags.astype(np.int64))
        for k in range(N_FLAGS):
            if bits & (1 << k):
                self._count_flag(k, 1, t)

    def _count_flag(self, k, count, t) -> None:
        self.flag_counts[k] += count
        if self.warn and k not in self._warned:
            self._warned.add(k)
            warnings.warn(f"WheelRailContact '{self.name}' at t = {t:.4f} s: {_FLAG_TEXT[k]}",
                          RuntimeWarning, stacklevel=4)

    def compiled(self, vehicle):
        """The compiled kernel for the run loop (:mod:`railflex.compiled`): the same
        forces and outputs as :meth:`apply`, state (arc lengths, outputs) in this element."""
        fn = _contact_cfunc()
        self._scal = np.array([self.track.ds, self.track.irr_s0, self.track.irr_ds])
        self._fcount = np.zeros(N_FLAGS, np.int64)
        self._ftime = np.zeros(N_FLAGS)
        scratch = np.zeros(int(scratch_size(self._tab, self._strips, self.out.shape[1])))
        arrays = (self._tab, self._tpar, self.track.track, self._scal, self.track.irr, self._sett, self._bids,
                  self._dofs, self.s_state, self.out, self._fcount, self._ftime, self._strips, self._ccoef,
                  self._wmass, self._hidden, scratch)
        flat = self.out.reshape(-1)
        if not np.shares_memory(flat, self.out):  # pragma: no cover - out is allocated contiguous
            raise ModelError(f"WheelRailContact '{self.name}': output buffer is not contiguous")

        def after_chunk(t):
            for k in range(N_FLAGS):
                if self._fcount[k]:
                    self._count_flag(k, int(self._fcount[k]), float(self._ftime[k]))
                    self._fcount[k] = 0

        return CompiledKernel(address=int(fn.address), context=pack_arrays(*arrays),
                              outputs=((f"{self.name}.wheels", flat),), needs_kinematics=True,
                              after_chunk=after_chunk, keep=(fn, arrays, flat))

    def outputs(self) -> Mapping[str, np.ndarray]:
        return {f"{self.name}.wheels": self.out.ravel().copy()}

    def wheel_table(self) -> np.ndarray:
        """Current per-wheel outputs (2 n_wheelsets, len(WHEEL_OUTPUTS)), columns WHEEL_OUTPUTS."""
        return self.out.copy()

    def seat(self, vehicle, qpos) -> np.ndarray:
        """``qpos`` with every wheelset centred on the track and at the height of its static
        wheel load (the vehicle's weight shared equally by the wheels): the start of the
        static-equilibrium solution in mode "free" (:func:`railflex.mjcf.equilibrium.solve_preloads`
        calls it), where a wheelset just touching the rails would give the Newton iteration
        no contact stiffness. Only the position is changed (along the track normal and
        lateral at the wheelset's arc length), not the orientation."""
        import mujoco

        model = vehicle.model
        qpos = np.array(qpos, float)
        data = mujoco.MjData(model)
        data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
        g = float(np.linalg.norm(model.opt.gravity))
        load = float(np.sum(model.body_mass)) * g / (2 * len(self.wheelsets))
        height, _ = self.static_state(load)
        o, t, lat, nrm = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
        from railflex.track.contact_kernel import _frame

        for k, ws in enumerate(self.wheelsets):
            s, _ = self.geometry.project(self._track_xy(data.xpos[self._bids[k], :2]))
            _frame(self.track.track, self.track.ds, float(s), o, t, lat, nrm)
            a = vehicle.qpos_address(ws)
            x = qpos[a:a + 3] - o
            x -= (x @ lat) * lat
            x += (height - x @ nrm) * nrm
            qpos[a:a + 3] = o + x
        return qpos

    @contextlib.contextmanager
    def static_context(self):
        """Within the context the rails are perfect (irregularities off): the static
        equilibrium of :func:`railflex.mjcf.equilibrium.solve_preloads` is the one on perfect
        track. On irregular rails at the start the run then begins with the load change of the
        irregularity under each wheel: fade the irregularities in ahead of the vehicle
        (``Irregularities.faded``) for a start without transient."""
        saved = self.track
        self.track = dataclasses.replace(saved, irr=np.zeros((2, 4)), irr_s0=0.0,
                                         irr_ds=max(saved.length, 1.0))
        try:
            with self.continuous_context():  # static forces: explicit
                yield self
        finally:
            self.track = saved

    @contextlib.contextmanager
    def continuous_context(self):
        """Within the context :meth:`apply` gives the continuous contact force (the explicit
        law) also when the contact is sub-stepped, whose force is the one that lands a time
        step on the sub-stepped pose: for the continuous-time evaluations
        (:func:`railflex.mjcf.equilibrium.accelerations`: linearisation, static equilibrium).
        The sub-stepping's velocity state is left alone."""
        saved = self._sett[[9, SETT_RAIL_MOVING, SETT_CREEP_THETA]]
        self._sett[9] = 0.0
        self._sett[SETT_RAIL_MOVING] = 0.0  # flexible track: rails deflected quasi-statically
        self._sett[SETT_CREEP_THETA] = 0.0  # the forces at the state's velocity
        try:
            yield self
        finally:
            self._sett[[9, SETT_RAIL_MOVING, SETT_CREEP_THETA]] = saved

    def static_state(self, wheel_load_n: float) -> tuple[float, float]:
        """Height of the axle above the rail-top plane (m) and rolling radius (m) of a
        centred wheelset carrying ``wheel_load_n`` (N) per wheel: the start state for a run."""
        v = self.table.interpolate(self.table.p_nominal, 0.0)[0, 0]
        from railflex.track.contact_geometry import FIELDS

        f = dict(zip(FIELDS, v))
        dn = (wheel_load_n / (f["CH"] * np.cos(f["GAM"]))) ** (2.0 / 3.0)
        dv = dn / np.cos(f["GAM"])
        h = -(f["G0"] + dv)
        return float(h + self.table.dims.nominal_radius_m), float(f["RAD"])
