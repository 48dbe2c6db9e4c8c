"""The finite-element model type: nodes, DOF map, sparse K and M, node sets.

DOF ordering (used everywhere in railflex): node ``i`` (position in ``FEModel.node_ids``,
not its external id) owns the global DOFs ``6*i + j`` with ``j`` = 0..5 meaning
``(u_x, u_y, u_z, theta_x, theta_y, theta_z)`` in the model's global frame. Units are SI
(m, kg, s; N, rad) unless ``units`` says otherwise; builders in railflex always use SI.

Coordinate frame of car-body models: x along the car (from the bogie-1 end towards bogie 2),
y to the left, z up; origin at floor level (top of the underframe) at the car's longitudinal
centre on the centre line, unless a model documents otherwise.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import numpy as np
import scipy.sparse as sp

from railflex.errors import ModelError

__all__ = [
    "DOFS_PER_NODE",
    "DOF_NAMES",
    "SI_UNITS",
    "ElementGroup",
    "PointMass",
    "FEModel",
    "global_dofs",
    "node_positions",
]

DOFS_PER_NODE = 6
DOF_NAMES = ("ux", "uy", "uz", "rx", "ry", "rz")
SI_UNITS: Mapping[str, str] = MappingProxyType({"length": "m", "mass": "kg", "time": "s"})


def node_positions(owner, node_ids) -> tuple[np.ndarray, list[int]]:
    """(positions of ``node_ids`` among ``owner.node_ids``, the ids not found) for an immutable
    owner (FEModel, FlexibleBody): a binary search in the owner's sorted ids, kept on the owner
    after the first call (a Python dict of all nodes per call cost 0.25 ms on the metro car
    body, and building a vehicle looks up every attachment node)."""
    order = owner.__dict__.get("_node_order")
    if order is None:
        order = np.argsort(owner.node_ids, kind="stable")
        object.__setattr__(owner, "_node_order", order)
    known = owner.node_ids[order]
    ids = np.atleast_1d(np.asarray(node_ids, dtype=np.int64)).ravel()
    if known.size == 0:
        return np.zeros(0, np.int64), [int(v) for v in ids]
    at = np.minimum(np.searchsorted(known, ids), known.size - 1)
    found = known[at] == ids
    return order[at].astype(np.int64), [int(v) for v in ids[~found]]


@dataclass(frozen=True)
class ElementGroup:
    """Elements of one kind and one property set, kept for export and visualisation.

    Parameters
    ----------
    kind : "beam", "quad4", "quad4r", "tria3r", "spring", "mass"
    connectivity : (n_elements, nodes_per_element) int array of *node ids*.
    properties : kind-specific data, SI units. Beams: ``A, Iy, Iz, J, E, G, rho`` and
        optionally ``Asy, Asz`` (shear areas) and ``orientation`` (3,) vector in the element x-y plane
        (see railflex.flexbody.beam). Shells: ``thickness, E, nu, rho``. Springs: ``k`` (6,) stiffness per DOF.
    name : label (for example "side_sill", "roof_skin").
    """

    kind: str
    connectivity: np.ndarray
    properties: Mapping[str, object]
    name: str = ""


@dataclass(frozen=True)
class PointMass:
    """A lumped mass (kg) with optional rotary inertia (kg m^2, about the node) at a node id."""

    node_id: int
    mass: float
    inertia: tuple[float, float, float] = (0.0, 0.0, 0.0)
    name: str = ""


def global_dofs(node_indices: np.ndarray, dofs: tuple[int, ...] = (0, 1, 2, 3, 4, 5)) -> np.ndarray:
    """Global DOF numbers of the given node *indices* and local DOFs (shape (n*len(dofs),))."""
    node_indices = np.asarray(node_indices, dtype=np.int64)
    return (DOFS_PER_NODE * node_indices[:, None] + np.asarray(dofs, dtype=np.int64)[None, :]).ravel()


@dataclass(frozen=True)
class FEModel:
    """A linear finite-element model with 6 DOF per node.

    Parameters
    ----------
    node_ids : (n,) int, unique external node ids.
    coords : (n, 3) float, node coordinates in ``units["length"]``.
    K, M : (6n, 6n) sparse symmetric stiffness and mass matrices (CSR), DOF order of the
        module docstring. ``M`` contains everything: structural, non-structural and point
        masses (the latter are also listed in ``point_masses`` for export).
    node_sets : name -> tuple of node ids (attachment, actuator, sensor, floor points, ...).
    elements : element groups the matrices were built from (may be empty for imports).
    point_masses : lumped masses included in ``M``.
    units : must contain "length", "mass", "time".
    name, source : provenance.
    """

    node_ids: np.ndarray
    coords: np.ndarray
    K: sp.csr_matrix
    M: sp.csr_matrix
    node_sets: Mapping[str, tuple[int, ...]] = field(default_factory=dict)
    elements: tuple[ElementGroup, ...] = ()
    point_masses: tuple[PointMass, ...] = ()
    units: Mapping[str, str] = field(default_factory=lambda: dict(SI_UNITS))
    name: str = ""
    source: str = ""

    def __post_init__(self) -> None:
        node_ids = np.asarray(self.node_ids, dtype=np.int64).ravel()
        coords = np.asarray(self.coords, dtype=float)
        if coords.ndim != 2 or coords.shape[1] != 3 or coords.shape[0] != node_ids.size:
            raise ModelError(
                f"coords: expected shape ({node_ids.size}, 3) matching node_ids, got {coords.shape}"
            )
        if np.unique(node_ids).size != node_ids.size:
            raise ModelError("node_ids: expected unique ids, got duplicates")
        ndof = DOFS_PER_NODE * node_ids.size
        for label in ("K", "M"):
            mat = getattr(self, label)
            if not sp.issparse(mat):
                mat = sp.csr_matrix(np.asarray(mat, dtype=float))
            mat = sp.csr_matrix(mat, dtype=float)
            if mat.shape != (ndof, ndof):
                raise ModelError(f"{label}: expected shape ({ndof}, {ndof}) for {node_ids.size} nodes x 6 DOF, got {mat.shape}")
            asym = abs(mat - mat.T).max() if mat.nnz else 0.0
            scale = abs(mat).max() if mat.nnz else 1.0
            if asym > 1e-9 * max(scale, 1e-300):
                raise ModelError(f"{label}: expected a symmetric matrix, got max |{label} - {label}^T| = {asym:.3g} (scale {scale:.3g})")
            object.__setattr__(self, label, mat)
        for key in ("length", "mass", "time"):
            if key not in self.units:
                raise ModelError(f"units: missing '{key}' (expected e.g. {dict(SI_UNITS)}), got {dict(self.units)}")
        known = set(node_ids.tolist())
        sets = {}
        for set_name, ids in self.node_sets.items():
            ids = tuple(int(i) for i in np.atleast_1d(ids))
            unknown = [i for i in ids if i not in known]
            if unknown:
                raise ModelError(f"node_sets['{set_name}']: unknown node ids {unknown[:10]}")
            sets[set_name] = ids
        object.__setattr__(self, "node_ids", node_ids)
        object.__setattr__(self, "coords", coords)
        object.__setattr__(self, "node_sets", MappingProxyType(sets))
        object.__setattr__(self, "units", MappingProxyType(dict(self.units)))

    # --- DOF map -------------------------------------------------------------------------
    @property
    def n_nodes(self) -> int:
        return int(self.node_ids.size)

    @property
    def n_dofs(self) -> int:
        return DOFS_PER_NODE * self.n_nodes

    def node_index(self, node_ids) -> np.ndarray:
        """Positions of the given external node ids (raises ModelError for unknown ids)."""
        idx, missing = node_positions(self, node_ids)
        if missing:
            raise ModelError(f"node ids not in model '{self.name}': {missing[:10]}")
        return idx

    def dof_index(self, node_ids, dofs: tuple[int, ...] = (0, 1, 2, 3, 4, 5)) -> np.ndarray:
        """Global DOF numbers of the given node ids and local DOFs (node-major order)."""
        return global_dofs(self.node_index(node_ids), dofs)

    def nearest_node(self, point) -> int:
        """External id of the node nearest to ``point`` (3,)."""
        d = np.linalg.norm(self.coords - np.asarray(point, dtype=float)[None, :], axis=1)
        return int(self.node_ids[int(np.argmin(d))])

    # --- copy-returning variants -----------------------------------------------------------
    def with_node_sets(self, **sets) -> FEModel:
        """A copy with node sets added or replaced."""
        merged = dict(self.node_sets)
        merged.update({k: tuple(int(i) for i in np.atleast_1d(v)) for k, v in sets.items()})
        return replace(self, node_sets=merged)

    def with_point_masses(self, masses: tuple[PointMass, ...]) -> FEModel:
        """A copy with lumped masses (and rotary inertias) added to ``M``."""
        rows, vals = [], []
        idx = self.node_index([pm.node_id for pm in masses])
        for i, pm in zip(idx, masses):
            if pm.mass < 0 or min(pm.inertia) < 0:
                raise ModelError(f"point mass at node {pm.node_id}: expected non-negative mass/inertia")
            for j, v in enumerate((pm.mass, pm.mass, pm.mass, *pm.inertia)):
                rows.append(DOFS_PER_NODE * int(i) + j)
                vals.append(v)
        add = sp.csr_matrix((vals, (rows, rows)), shape=self.M.shape)
        return replace(self, M=(self.M + add).tocsr(), point_masses=self.point_masses + tuple(masses))

    def total_mass(self) -> float:
        """Translational mass (kg) from ``M``: sum over x-translation DOFs of M applied to unit x."""
        ex = np.zeros(self.n_dofs)
        ex[0::DOFS_PER_NODE] = 1.0
        return float(ex @ (self.M @ ex))
