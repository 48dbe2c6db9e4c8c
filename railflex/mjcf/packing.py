"""Packing the vehicle's built-in elements into the flat tables of the force kernel.

:func:`pack_kernel` fills the ``tables`` of :mod:`railflex.mjcf.kernel` (field order
:data:`~railflex.mjcf.kernel.TABLE_FIELDS`): body slots (:func:`body_slots`), attachment
points (:class:`AttachmentPoints`: rigid points, or car-body points moving with a kept FE
node, ``u = (Phi - r~ Psi) q``), then one table per element kind. Each kind packs its own
rows: the element type is mapped to its table class by a single-dispatch registry keyed by
type (:func:`element_table`), and the table class owns its arrays, output names and rest
geometry (offsets at the nominal pose, from the kernel's own kinematics).

Public names: :class:`BodySlots`, :func:`body_slots`, :class:`AttachmentPoints`,
:func:`element_table`, :class:`KernelPack`, :func:`pack_kernel`, :func:`floor_point_tables`.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from railflex.errors import ModelError
from railflex.flexbody.body import FlexibleBody
from railflex.mjcf import kernel
from railflex.mjcf.elements import AntiRollBar, BumpStop, Bushing, Endpoint, Link, SeriesSpringDamper
from railflex.mjcf.options import FloorPoint
from railflex.linalg import skew

__all__ = ["BodySlots", "body_slots", "AttachmentPoints", "element_table", "KernelPack", "pack_kernel",
           "floor_point_tables"]

_SLOT_FREE, _SLOT_PRESCRIBED = 1, 2  # kernel body kinds (0: the world)



def _f64(x, shape) -> np.ndarray:
    return np.asarray(x, float).reshape(shape)


def _i64(x) -> np.ndarray:
    return np.asarray(x, np.int64).reshape(-1)


# --- bodies and points ---------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class BodySlots:
    """The kernel's body slots (slot 0 the world): names, kind (1 free joint, 2 prescribed),
    qpos/dof addresses, index into the prescribed motions, nominal position (nb, 3) m."""

    names: tuple[str, ...]
    kind: np.ndarray
    qadr: np.ndarray
    dadr: np.ndarray
    presc: np.ndarray
    nominal: np.ndarray
    prescribed: tuple[str, ...]

    def arrays(self) -> tuple[np.ndarray, ...]:
        return self.kind, self.qadr, self.dadr, self.presc, self.nominal


def body_slots(model: mujoco.MjModel, *, carbody_alone: bool) -> BodySlots:
    """Slots of the world, the car body and (unless ``carbody_alone``) bogies and wheelsets."""
    names = ["world", "carbody"]
    if not carbody_alone:
        names += ["bogie_1", "bogie_2"] + [f"wheelset_{i + 1}" for i in range(4)]
    nb = len(names)
    kind, qadr, dadr, presc = (np.zeros(nb, np.int64) for _ in range(4))
    nominal = np.zeros((nb, 3))
    prescribed = []
    for i, nm in enumerate(names):
        if nm == "world":
            continue
        bid = model.body(nm).id
        nominal[i] = model.body_pos[bid]
        if model.body_jntnum[bid] > 0:
            kind[i] = _SLOT_FREE
            j = model.body_jntadr[bid]
            qadr[i], dadr[i] = model.jnt_qposadr[j], model.jnt_dofadr[j]
        else:
            kind[i] = _SLOT_PRESCRIBED
            presc[i] = len(prescribed)
            prescribed.append(nm)
    return BodySlots(tuple(names), kind, qadr, dadr, presc, nominal, tuple(prescribed))


class AttachmentPoints:
    """Collects the kernel's attachment points: body slot, rest position r (3,) m in the body
    frame and, on the flexible car body, the shapes Phi, Psi (3, n) of the point."""

    def __init__(self, slot_names: Sequence[str], body: FlexibleBody | None, *, flexible: bool, n_modes: int,
                 tolerance: float) -> None:
        self.slot_names = tuple(slot_names)
        self._slot = {nm: i for i, nm in enumerate(self.slot_names)}
        self.body, self.flexible, self.n_modes, self.tolerance = body, flexible, n_modes, tolerance
        self._body, self._r, self._phi, self._psi = [], [], [], []

    def car_point(self, owner: str, point, node) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(r (3,), Phi (3, n), Psi (3, n)) of a car-body point (``node``: its kept FE node,
        None: the nearest; ``point`` None: the node itself)."""
        body, n = self.body, self.n_modes
        if not self.flexible:
            if point is None:
                if body is None:
                    raise ModelError(f"element '{owner}': node endpoint on a car body without FE nodes")
                point = body.coords[body.node_index([node])[0]]
            return np.asarray(point, float), np.zeros((3, n)), np.zeros((3, n))
        if node is None:
            node = body.nearest_node(point)
        try:
            idx = body.node_index([node])[0]
        except ModelError:
            raise ModelError(f"element '{owner}': attachment node {node} is not a kept node of body '{body.name}'") from None
        r_node = body.coords[idx]
        r = r_node if point is None else np.asarray(point, float)
        off = r - r_node
        if np.linalg.norm(off) > self.tolerance:
            raise ModelError(
                f"element '{owner}': no kept node of body '{body.name}' within {self.tolerance} m of "
                f"{np.round(r, 3).tolist()} (nearest {node} at {np.linalg.norm(off):.3f} m)"
            )
        phi = body.Phi[idx] - skew(off) @ body.Psi[idx]
        return r, phi, body.Psi[idx].copy()

    def add(self, owner: str, ep: Endpoint) -> int:
        """Index of a new point for endpoint ``ep`` of element ``owner``."""
        if ep.body not in self._slot:
            raise ModelError(f"element '{owner}': unknown body '{ep.body}' (expected one of {list(self.slot_names)})")
        if ep.body == "carbody":
            r, phi, psi = self.car_point(owner, ep.point, ep.node)
        else:
            if ep.node is not None:
                raise ModelError(f"element '{owner}': body '{ep.body}' is rigid; node endpoints need the car body")
            r, phi, psi = np.asarray(ep.point, float), np.zeros((3, self.n_modes)), np.zeros((3, self.n_modes))
        self._body.append(self._slot[ep.body])
        self._r.append(r)
        self._phi.append(phi)
        self._psi.append(psi)
        return len(self._body) - 1

    def arrays(self) -> tuple[np.ndarray, ...]:
        npt, n = len(self._body), self.n_modes
        return (_i64(self._body), _f64(self._r, (npt, 3)), _f64(self._phi, (npt, 3, n)),
                _f64(self._psi, (npt, 3, n)))


# --- element tables ------------------------------------------------------------------------------
class _ElementTable:
    """Rows of one element kind: ``add`` packs an element, ``arrays`` are the kind's slice of
    the kernel tables, ``set_rest`` fills the rest geometry from the nominal-pose point
    positions P (npt, 3) and frames PR (npt, 3, 3) (world)."""

    def __init__(self) -> None:
        self.rows: list = []
        self._arrays: tuple[np.ndarray, ...] | None = None

    def add(self, element, points: AttachmentPoints) -> None:
        self.rows.append((element, points.add(element.name, element.a), points.add(element.name, element.b)))

    def arrays(self) -> tuple[np.ndarray, ...]:
        if self._arrays is None:
            self._arrays = self._pack()
        return self._arrays

    def output_names(self) -> list[str]:
        return [f"{x[0].name}.force" for x in self.rows]

    def _pack(self) -> tuple[np.ndarray, ...]:
        raise NotImplementedError

    def set_rest(self, P: np.ndarray, PR: np.ndarray) -> None:
        raise NotImplementedError


@functools.singledispatch
def element_table(element) -> type[_ElementTable]:
    """The kernel table class that packs ``element`` (a registry keyed by element type)."""
    raise ModelError(f"element '{getattr(element, 'name', element)}': unsupported type {type(element).__name__} "
                     "(expected Bushing, Link, SeriesSpringDamper, BumpStop or AntiRollBar)")


def _table_for(element_type):
    def register(cls):
        element_table.register(element_type, lambda element: cls)
        return cls
    return register


@_table_for(Bushing)
class _BushingTable(_ElementTable):
    def output_names(self) -> list[str]:
        return [f"{e.name}.{c}" for e, _, _ in self.rows for c in ("fx", "fy", "fz")]

    def _pack(self):
        r, n = self.rows, len(self.rows)
        # frames are stored as E with columns = element axes: frame rows given by the user are axes
        return (_i64([x[1] for x in r]), _i64([x[2] for x in r]),
                _f64([np.asarray(x[0].frame, float).T for x in r], (n, 3, 3)),
                _f64([x[0].stiffness for x in r], (n, 3)), _f64([x[0].damping for x in r], (n, 3)),
                _f64([x[0].rot_stiffness for x in r], (n, 3)), _f64([x[0].rot_damping for x in r], (n, 3)),
                np.zeros((n, 3)), np.zeros((n, 3)))

    def set_rest(self, P, PR):
        E, rest = self.arrays()[2], self.arrays()[8]
        for i, (_, a, b) in enumerate(self.rows):
            rest[i] = (PR[a] @ E[i]).T @ (P[b] - P[a])


@_table_for(Link)
class _LinkTable(_ElementTable):
    def _pack(self):
        r, n = self.rows, len(self.rows)
        return (_i64([x[1] for x in r]), _i64([x[2] for x in r]), _f64([x[0].stiffness for x in r], (n,)),
                _f64([x[0].damping for x in r], (n,)), np.zeros(n), np.zeros(n))

    def set_rest(self, P, PR):
        L0 = self.arrays()[4]
        for i, (e, a, b) in enumerate(self.rows):
            L0[i] = np.linalg.norm(P[b] - P[a])
            if L0[i] == 0:
                raise ModelError(f"element '{e.name}': a link needs distinct end points")


@_table_for(SeriesSpringDamper)
class _SeriesTable(_ElementTable):
    def _pack(self):
        r, n = self.rows, len(self.rows)
        return (_i64([x[1] for x in r]), _i64([x[2] for x in r]), _f64([x[0].axis for x in r], (n, 3)),
                _f64([x[0].stiffness for x in r], (n,)), _f64([x[0].damping for x in r], (n,)), np.zeros(n))

    def set_rest(self, P, PR):
        axis, rest = self.arrays()[2], self.arrays()[5]
        for i, (_, a, b) in enumerate(self.rows):
            rest[i] = (PR[a] @ axis[i]) @ (P[b] - P[a])


@_table_for(BumpStop)
class _BumpStopTable(_ElementTable):
    def _pack(self):
        r, n = self.rows, len(self.rows)
        nt = max([len(x[0].penetration) for x in r], default=2)
        x_tab, f_tab = np.zeros((n, nt)), np.zeros((n, nt))
        for i, (e, _, _) in enumerate(r):
            x_tab[i, :len(e.penetration)] = e.penetration
            f_tab[i, :len(e.force)] = e.force
        return (_i64([x[1] for x in r]), _i64([x[2] for x in r]), _f64([x[0].axis for x in r], (n, 3)),
                _f64([x[0].clearance for x in r], (n,)), x_tab, f_tab, _i64([len(x[0].penetration) for x in r]),
                np.zeros(n))

    def set_rest(self, P, PR):
        axis, rest = self.arrays()[2], self.arrays()[7]
        for i, (_, a, b) in enumerate(self.rows):
            rest[i] = (PR[a] @ axis[i]) @ (P[b] - P[a])


@_table_for(AntiRollBar)
class _AntiRollBarTable(_ElementTable):
    def add(self, element, points):
        self.rows.append((element, [points.add(element.name, p)
                                    for p in (element.a_left, element.b_left, element.a_right, element.b_right)]))

    def _pack(self):
        r, n = self.rows, len(self.rows)
        return (np.asarray([x[1] for x in r], np.int64).reshape(n, 4), _f64([x[0].axis for x in r], (n, 3)),
                _f64([x[0].equivalent_stiffness for x in r], (n,)), np.zeros(n))

    def set_rest(self, P, PR):
        axis, rest = self.arrays()[1], self.arrays()[3]
        for i, (_, p4) in enumerate(self.rows):
            nrm = PR[p4[0]] @ axis[i]
            rest[i] = nrm @ (P[p4[1]] - P[p4[0]]) - nrm @ (P[p4[3]] - P[p4[2]])


_KERNEL_ORDER = (_BushingTable, _LinkTable, _SeriesTable, _BumpStopTable, _AntiRollBarTable)  # TABLE_FIELDS order


# --- assembly ------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class KernelPack:
    """The packed kernel: ``tables`` (TABLE_FIELDS, then the explicit modal damping (n,)),
    scratch ``work``, ``output_names`` of the kernel's element outputs, ``points`` (for the
    floor points)."""

    tables: tuple[np.ndarray, ...]
    work: tuple[np.ndarray, ...]
    output_names: tuple[str, ...]
    points: AttachmentPoints

    @property
    def n_series(self) -> int:
        """Series spring-dampers (internal kernel states)."""
        return int(self.tables[kernel.TABLE_FIELDS.index("se_k")].shape[0])


def pack_kernel(model: mujoco.MjModel, elements: Sequence, *, skip: frozenset[str], force_points: Sequence[Endpoint],
                slots: BodySlots, points: AttachmentPoints, mode_qadr: np.ndarray, mode_dadr: np.ndarray,
                explicit_damping: np.ndarray) -> KernelPack:
    """Pack ``elements`` (except those named in ``skip``: native tendon links) and the
    prescribed-force points into the kernel tables, with the rest geometry at the model's
    nominal pose ``model.qpos0``."""
    groups = {cls: cls() for cls in _KERNEL_ORDER}
    for e in elements:
        cls = element_table(e)
        if e.name not in skip:
            groups[cls].add(e, points)
    pf = [points.add("force_points", ep) for ep in force_points]
    tables = (slots.arrays() + (mode_qadr, mode_dadr) + points.arrays()
              + tuple(a for g in groups.values() for a in g.arrays())
              + (_i64(pf), _f64(explicit_damping, (len(mode_dadr),))))
    if len(tables) != len(kernel.TABLE_FIELDS) + 1:  # pragma: no cover - layout guard
        raise ModelError(f"kernel tables: expected {len(kernel.TABLE_FIELDS) + 1} arrays, got {len(tables)}")
    work = kernel.make_work(len(slots.names), len(points.arrays()[0]))
    # rest geometry (offsets at the nominal configuration) from the kernel's own kinematics
    n_series = len(groups[_SeriesTable].rows)
    n_out = sum(len(g.output_names()) for g in groups.values())
    kernel.compute_forces(tables, model.qpos0.copy(), np.zeros(model.nv), np.zeros(0), np.zeros(n_series),
                          np.zeros((len(slots.prescribed), 6)), np.zeros((len(pf), 3)), np.zeros(model.nv),
                          np.zeros(n_series), np.zeros(n_out), work, 0.0)
    P, PR = work[5], work[7]
    for g in groups.values():
        g.set_rest(P, PR)
    names = tuple(n for g in groups.values() for n in g.output_names())
    return KernelPack(tables=tables, work=work, output_names=names, points=points)


def floor_point_tables(points: AttachmentPoints, floor_points: Sequence[FloorPoint]) -> tuple[np.ndarray, np.ndarray]:
    """(r (nf, 3) m, Phi (nf, 3, n)) of the recorded car-body points."""
    fr, fphi = [], []
    for fp in floor_points:
        r, phi, _ = points.car_point(f"floor point '{fp.name}'", fp.point, fp.node)
        fr.append(r)
        fphi.append(phi)
    return _f64(fr, (len(floor_points), 3)), _f64(fphi, (len(floor_points), 3, points.n_modes))
