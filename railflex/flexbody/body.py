"""FlexibleBody: a reduced flexible body with every term a multibody simulation needs.

Notation and equations follow the seed, ch. 2 (the "SID" terms of Wallrapp 1994). With
``n`` modal coordinates ``q`` (eigenmodes first, then frequency response modes):

- displacement of kept node ``i``: ``u_i = Phi[i] @ q``  (2.5), rotation ``theta_i = Psi[i] @ q``
- modal mass/stiffness/damping: ``M_ee`` (n, n) = I for mass-normalised bases (2.54),
  ``K_ee`` (n, n) diagonal = diag(omega^2) (2.56), ``D_ee = diag(2 zeta omega)`` (2.32)
- rigid-body inertia: ``mass`` m, ``com`` c (3,) in the body frame, ``inertia`` J0 (3, 3)
  about the body-frame origin, and its q-dependent part ``inertia_q`` J1 (3, 3, n) with
  ``J(q) = J0 + sum_k J1[:, :, k] q_k`` (2.20, first order)
- coupling: ``C_t`` (n, 3) = Phi^T M Phi_t (2.57-2.58), ``C_r0`` (n, 3) = Phi^T M R_bar
  (2.59-2.60), ``C_r1`` (n, 3, n) with ``C_r(q) = C_r0 + sum_k C_r1[:, :, k] q_k`` (2.61-2.62)
- gyroscopic: ``G_e`` (n, 3, n): generalised modal (Coriolis) force on the right-hand side of
  (2.18) ``-sum_{a,k} G_e[:, a, k] omega_a qdot_k`` (2.63); ``G_r`` (3, 3, n): rotational
  moment ``-sum_{a,k} G_r[:, a, k] omega_a qdot_k`` (2.64)
- centrifugal: ``O_e0`` (n, 6) and ``O_e1`` (n, 6, n) acting on
  ``omega_q = (wx^2, wy^2, wz^2, wx wy, wy wz, wx wz)`` (2.19), modal force
  ``-(O_e0 + sum_k O_e1[:, :, k] q_k) @ omega_q`` (2.65-2.70)
- prestress: ``k_e0`` (n,) and ``K_e0`` (n, n) (2.71-2.72), zero when no prestress is given.

Sign conventions of the gyroscopic/centrifugal terms are documented with the functions that
compute them in ``railflex.flexbody.sid``; this type only stores and checks shapes.

Kept nodes are the master nodes of the reduction (every node when unreduced).
``has_rotation[i]`` is False for 3-DOF masters; their ``Psi[i]`` holds the rotations the
expanded (full FE) mode shapes give where known, else zeros.
"""

from __future__ import annotations

import json
import os
import uuid
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from types import MappingProxyType

import numpy as np

from railflex.errors import ModelError
from railflex.files import file_error, printable, read_npz
from railflex.flexbody.model import node_positions

__all__ = ["FlexibleBody", "FORMAT_VERSION", "MODE_KINDS", "MODE_LABELS"]

FORMAT_VERSION = 1
MODE_KINDS = ("eigen", "frm")
MODE_LABELS = (
    "vertical bending",
    "lateral bending",
    "torsion",
    "axial",
    "diagonal distortion",
    "local",
    "frm",
    "unclassified",
)

# name -> (shape spec with 'n' = n_modes, 'p' = n_nodes); None-able fields marked in _OPTIONAL
_ARRAY_FIELDS: dict[str, tuple] = {
    "node_ids": ("p",),
    "coords": ("p", 3),
    "has_rotation": ("p",),
    "Phi": ("p", 3, "n"),
    "Psi": ("p", 3, "n"),
    "frequencies_hz": ("n",),
    "damping_ratios": ("n",),
    "M_ee": ("n", "n"),
    "K_ee": ("n", "n"),
    "D_ee": ("n", "n"),
    "com": (3,),
    "inertia": (3, 3),
    "inertia_q": (3, 3, "n"),
    "C_t": ("n", 3),
    "C_r0": ("n", 3),
    "C_r1": ("n", 3, "n"),
    "G_e": ("n", 3, "n"),
    "G_r": (3, 3, "n"),
    "O_e0": ("n", 6),
    "O_e1": ("n", 6, "n"),
    "k_e0": ("n",),
    "K_e0": ("n", "n"),
    "surface": (None, 3),
}
_OPTIONAL = {"surface"}
_KIND = "body file"
_SI_UNITS = {"length": "m", "mass": "kg", "time": "s"}
# header key -> accepted JSON types (checked by ``load``; ``save`` writes them all)
_HEADER_KEYS: dict[str, type | tuple[type, ...]] = {
    "name": str, "source": str, "mass": (int, float), "kinds": list, "labels": list,
    "node_sets": dict, "units": dict, "meta": dict,
}


def _names(arrays) -> str:
    names = sorted(arrays)
    return ", ".join(printable(n, limit=30) for n in names[:5]) + (", ..." if len(names) > 5 else "")


@dataclass(frozen=True)
class FlexibleBody:
    """Reduced flexible body (immutable). Shapes: n = modes, p = kept nodes. SI units.

    Attributes
    ----------
    name, source : identification and provenance (model name, builder and its parameters).
    mass : total mass m (kg).
    node_ids, coords, has_rotation : kept nodes (p,), their rest positions (p, 3) m in the
        body frame, and whether they carry rotational DOFs in the reduced model.
    Phi, Psi : (p, 3, n) translational (m per unit q) and rotational (rad per unit q) mode shapes.
    frequencies_hz, damping_ratios : (n,) per mode; FRMs get the frequency of their
        diagonal K_ee entry after re-orthogonalisation.
    kinds : (n,) "eigen" | "frm"; labels : (n,) one of MODE_LABELS.
    M_ee, K_ee, D_ee, com, inertia, inertia_q, C_t, C_r0, C_r1, G_e, G_r, O_e0, O_e1,
    k_e0, K_e0 : the terms of the module docstring.
    node_sets : name -> node ids (all in node_ids).
    surface : optional (t, 3) int triangles over kept-node *indices* for visualisation.
    units : {"length": "m", "mass": "kg", "time": "s"}.
    meta : free-form JSON-serialisable provenance (reduction settings, dropped FRMs, ...).
    """

    name: str
    source: str
    mass: float
    node_ids: np.ndarray
    coords: np.ndarray
    has_rotation: np.ndarray
    Phi: np.ndarray
    Psi: np.ndarray
    frequencies_hz: np.ndarray
    damping_ratios: np.ndarray
    kinds: tuple[str, ...]
    labels: tuple[str, ...]
    M_ee: np.ndarray
    K_ee: np.ndarray
    D_ee: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    inertia_q: np.ndarray
    C_t: np.ndarray
    C_r0: np.ndarray
    C_r1: np.ndarray
    G_e: np.ndarray
    G_r: np.ndarray
    O_e0: np.ndarray
    O_e1: np.ndarray
    k_e0: np.ndarray
    K_e0: np.ndarray
    node_sets: Mapping[str, tuple[int, ...]] = field(default_factory=dict)
    surface: np.ndarray | None = None
    units: Mapping[str, str] = field(default_factory=lambda: {"length": "m", "mass": "kg", "time": "s"})
    meta: Mapping[str, object] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = int(np.asarray(self.frequencies_hz).size)
        p = int(np.asarray(self.node_ids).size)
        dims = {"n": n, "p": p}
        for name, spec in _ARRAY_FIELDS.items():
            value = getattr(self, name)
            if value is None:
                if name in _OPTIONAL:
                    continue
                raise ModelError(f"FlexibleBody.{name}: required, got None")
            dtype = bool if name == "has_rotation" else (np.int64 if name in ("node_ids", "surface") else float)
            arr = np.array(value, dtype=dtype)
            expected = tuple(dims.get(s, s) if isinstance(s, str) else s for s in spec)
            if arr.ndim != len(expected) or any(e is not None and e != a for e, a in zip(expected, arr.shape)):
                raise ModelError(f"FlexibleBody.{name}: expected shape {expected}, got {arr.shape}")
            if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
                raise ModelError(f"FlexibleBody.{name}: contains NaN or inf")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if len(self.kinds) != n or any(k not in MODE_KINDS for k in self.kinds):
            raise ModelError(f"FlexibleBody.kinds: expected {n} entries from {MODE_KINDS}, got {self.kinds!r}")
        if len(self.labels) != n or any(lab not in MODE_LABELS for lab in self.labels):
            raise ModelError(f"FlexibleBody.labels: expected {n} entries from {MODE_LABELS}, got {self.labels!r}")
        if not self.mass > 0:
            raise ModelError(f"FlexibleBody.mass: expected > 0 kg, got {self.mass}")
        for key in ("length", "mass", "time"):
            if key not in self.units:
                raise ModelError(f"FlexibleBody.units: missing '{key}'")
        known = set(int(i) for i in self.node_ids)
        sets = {}
        for set_name, ids in self.node_sets.items():
            ids = tuple(int(i) for i in np.atleast_1d(ids))
            unknown = [i for i in ids if i not in known]
            if unknown:
                raise ModelError(f"FlexibleBody.node_sets['{set_name}']: node ids not among kept nodes: {unknown[:10]}")
            sets[set_name] = ids
        object.__setattr__(self, "kinds", tuple(self.kinds))
        object.__setattr__(self, "labels", tuple(self.labels))
        object.__setattr__(self, "mass", float(self.mass))
        object.__setattr__(self, "node_sets", MappingProxyType(sets))
        object.__setattr__(self, "units", MappingProxyType(dict(self.units)))
        object.__setattr__(self, "meta", MappingProxyType(dict(self.meta)))

    # --- queries ---------------------------------------------------------------------------
    @property
    def n_modes(self) -> int:
        return int(self.frequencies_hz.size)

    @property
    def omega(self) -> np.ndarray:
        """Circular frequencies (rad/s), (n,)."""
        return 2.0 * np.pi * self.frequencies_hz

    def node_index(self, node_ids) -> np.ndarray:
        """Positions of the given node ids among the kept nodes (ModelError if not kept)."""
        idx, missing = node_positions(self, node_ids)
        if missing:
            raise ModelError(f"body '{self.name}': node ids not among kept nodes: {missing[:10]}")
        return idx

    def nearest_node(self, point) -> int:
        """Id of the kept node nearest to ``point`` (3,) m."""
        d = np.linalg.norm(self.coords - np.asarray(point, dtype=float)[None, :], axis=1)
        return int(self.node_ids[int(np.argmin(d))])

    def node_set(self, name: str) -> tuple[int, ...]:
        try:
            return self.node_sets[name]
        except KeyError:
            raise ModelError(f"body '{self.name}': no node set '{name}' (have {sorted(self.node_sets)})") from None

    # --- variants --------------------------------------------------------------------------
    def with_damping(self, zeta) -> FlexibleBody:
        """A copy with modal damping ratio(s) ``zeta`` (scalar or (n,)), D_ee = diag(2 zeta omega) (2.32)."""
        z = np.broadcast_to(np.asarray(zeta, dtype=float), (self.n_modes,)).copy()
        if np.any(z < 0):
            raise ModelError("damping ratio: expected >= 0")
        k = np.diag(self.K_ee)
        m = np.diag(self.M_ee)
        return replace(self, damping_ratios=z, D_ee=np.diag(2.0 * z * np.sqrt(np.maximum(k, 0.0) * m)))

    def with_modes(self, indices) -> FlexibleBody:
        """A copy keeping only the modal coordinates ``indices`` (in the given order)."""
        idx = np.asarray(indices, dtype=np.int64)
        if idx.size == 0 or idx.min() < 0 or idx.max() >= self.n_modes:
            raise ModelError(f"mode indices: expected values in [0, {self.n_modes}), got {idx.tolist()}")
        sq = np.ix_(idx, idx)
        return replace(
            self,
            Phi=self.Phi[:, :, idx], Psi=self.Psi[:, :, idx],
            frequencies_hz=self.frequencies_hz[idx], damping_ratios=self.damping_ratios[idx],
            kinds=tuple(self.kinds[i] for i in idx), labels=tuple(self.labels[i] for i in idx),
            M_ee=self.M_ee[sq], K_ee=self.K_ee[sq], D_ee=self.D_ee[sq],
            inertia_q=self.inertia_q[:, :, idx], C_t=self.C_t[idx], C_r0=self.C_r0[idx],
            C_r1=self.C_r1[idx][:, :, idx], G_e=self.G_e[idx][:, :, idx], G_r=self.G_r[:, :, idx],
            O_e0=self.O_e0[idx], O_e1=self.O_e1[idx][:, :, idx], k_e0=self.k_e0[idx],
            K_e0=self.K_e0[sq],
        )

    # --- persistence -----------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write to a versioned ``.npz`` file (arrays + JSON header). Returns the path."""
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(".npz")
        header = {
            "format": "railflex.FlexibleBody",
            "version": FORMAT_VERSION,
            "name": self.name,
            "source": self.source,
            "mass": self.mass,
            "kinds": list(self.kinds),
            "labels": list(self.labels),
            "node_sets": {k: list(v) for k, v in self.node_sets.items()},
            "units": dict(self.units),
            "meta": dict(self.meta),
        }
        arrays = {name: getattr(self, name) for name in _ARRAY_FIELDS if getattr(self, name) is not None}
        path.parent.mkdir(parents=True, exist_ok=True)
        # unique temporary name: concurrent writers (pytest-xdist workers building the same
        # cached body) must never interleave in one file; os.replace is atomic.
        tmp = path.with_name(f"{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.part")
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, __header__=np.array(json.dumps(header)), **arrays)
        os.replace(tmp, path)
        return path

    @classmethod
    def load(cls, path: str | Path) -> FlexibleBody:
        """Read a file written by :meth:`save`.

        FileFormatError (one line naming the file) for a missing, empty, damaged or other kind
        of file, another format version, a header without its keys, units other than SI, or
        arrays whose shapes or values do not make a body.
        """
        path = Path(path)
        expected = f"a railflex FlexibleBody file (.npz, format version {FORMAT_VERSION})"
        arrays = read_npz(path, kind=_KIND, expected=expected)
        if "__header__" not in arrays:
            raise file_error(_KIND, path, expected, f"an .npz without a body header (arrays {_names(arrays)})")
        try:
            header = json.loads(str(arrays.pop("__header__")))
        except ValueError:
            header = None
        if not isinstance(header, dict):
            raise file_error(_KIND, path, expected, "an unreadable header")
        if header.get("format") != "railflex.FlexibleBody":
            raise file_error(_KIND, path, expected, f"format {printable(repr(header.get('format')))}")
        if header.get("version") != FORMAT_VERSION:
            raise file_error(_KIND, path, expected, f"version {printable(repr(header.get('version')))}")
        for key, types in _HEADER_KEYS.items():
            if not isinstance(header.get(key), types) or isinstance(header.get(key), bool):
                raise file_error(_KIND, path, f"{expected} whose header has '{key}'",
                                 "a header without it" if key not in header else f"{printable(repr(header[key]))}")
        units = header["units"]
        if any(units.get(k) != v for k, v in _SI_UNITS.items()):
            got = ", ".join(f"{k} {printable(str(units.get(k)))}" for k in _SI_UNITS)
            raise file_error(_KIND, path, "SI units (length m, mass kg, time s)", got)
        missing = [f.name for f in fields(cls) if f.name in _ARRAY_FIELDS and f.name not in arrays and f.name not in _OPTIONAL]
        if missing:
            raise file_error(_KIND, path, expected, f"a file without the arrays {missing}")
        unknown = sorted(set(arrays) - set(_ARRAY_FIELDS))
        if unknown:
            raise file_error(_KIND, path, expected, f"unknown arrays {unknown[:5]}")
        try:
            node_sets = {str(k): tuple(int(i) for i in v) for k, v in header["node_sets"].items()}
            return cls(
                name=header["name"], source=header["source"], mass=float(header["mass"]),
                kinds=tuple(header["kinds"]), labels=tuple(header["labels"]),
                node_sets=node_sets, units=units, meta=header["meta"], **arrays,
            )
        except (ModelError, TypeError, ValueError) as exc:
            raise file_error(_KIND, path, expected, f"an inconsistent body ({printable(str(exc), limit=160)})") from None
