"""Occupancy study: vehicle frequencies and damping of the car-body modes versus load (seed 7.4).

For each load case the occupied vehicle (:func:`~railflex.passengers.vehicle.build_occupied_vehicle`:
metro car body with bogies, passengers on the 45 standing positions) is linearised about its
equilibrium (:func:`railflex.mjcf.linearize.linearize`, all force elements included) and the
first vertical bending, diagonal distortion and torsion modes are found by **shape tracking**:

- reference shapes: in the empty vehicle, the eigenvector whose car-body modal coordinates
  correlate best with the body's first eigenmode of that label (modal assurance criterion,
  MAC, on the modal coordinates), weighted by its car-body share (below);
- loaded vehicle: for every oscillatory eigenvector, ``MAC(q_ref, T q)`` with its car-body
  modal coordinates ``q`` mapped back to the empty car's modal basis (``T``, identity unless
  masses were lumped) and the car-body share ``s`` = kinetic energy in the car-body modal
  coordinates / total kinetic energy. The mode is the one with the largest ``MAC * s``. The
  share separates the car-body mode from the passenger (absorber) modes that inherit its
  shape at ~5-6 Hz: both correlate, only one is a car-body mode.

Cases: ``load_percent`` 0-100 % in 10 % steps uniformly (seed Tab 7.3), 40 % mid-car
(Tab 7.4) and 40 % at the car ends (Tab 7.5); each with the human-body models and again with
the passengers as rigid added mass (the seed's argument: lumping lowers the frequencies much
more and adds no damping).

Public names: :class:`ModeEstimate`, :class:`StudyRow`, :class:`OccupancyStudy`,
:data:`SEED_TAB_7_3`, :data:`SEED_TAB_7_4`, :data:`SEED_TAB_7_5`, :data:`TRACKED`,
:func:`reference_shapes`, :func:`track_modes`, :func:`analyse_case`, :func:`occupancy_study`,
:func:`study_curves`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from railflex.errors import InputError, ModelError
from railflex.flexbody.body import FlexibleBody
from railflex.flexbody.library import load_body
from railflex.mjcf.build import BuildOptions
from railflex.mjcf.equilibrium import physical_vehicle
from railflex.mjcf.linearize import linearize
from railflex.mjcf.parameters import metro_params
from railflex.passengers.occupancy import Occupancy, placements
from railflex.passengers.vehicle import OccupiedVehicle, build_occupied_vehicle

__all__ = [
    "ModeEstimate", "StudyRow", "OccupancyStudy", "SEED_TAB_7_3", "SEED_TAB_7_4", "SEED_TAB_7_5", "TRACKED",
    "reference_shapes", "track_modes", "analyse_case", "occupancy_study", "study_curves",
]

#: tracked modes: key -> FlexibleBody label of the first eigenmode of that kind
TRACKED = {"bending": "vertical bending", "distortion": "diagonal distortion", "torsion": "torsion"}

# Ref: seed Tab 7.3 (load %, bending f Hz, zeta %, distortion f, zeta, torsion f, zeta)
SEED_TAB_7_3 = (
    (0, 8.68, 3.2, 9.44, 2.7, 10.00, 5.0), (10, 8.45, 6.5, 9.34, 3.1, 9.83, 5.3),
    (20, 8.26, 9.6, 9.25, 3.5, 9.76, 5.7), (30, 8.09, 12.8, 9.17, 3.9, 9.69, 6.0),
    (40, 7.93, 16.0, 9.10, 4.3, 9.63, 6.4), (50, 7.79, 19.1, 9.03, 4.7, 9.57, 6.7),
    (60, 7.67, 22.0, 8.96, 5.1, 9.52, 7.0), (70, 7.58, 24.6, 8.90, 5.5, 9.47, 7.3),
    (80, 7.52, 26.8, 8.84, 5.9, 9.42, 7.7), (90, 7.46, 28.7, 8.78, 6.3, 9.38, 8.0),
    (100, 7.41, 30.4, 8.72, 6.7, 9.33, 8.3),
)
SEED_TAB_7_4 = (40, 7.55, 23.0, 8.88, 5.9, 9.81, 5.6)  # Ref: seed Tab 7.4, 40 % mid-car
SEED_TAB_7_5 = (40, 7.74, 13.89, 9.27, 3.41, 9.42, 6.95)  # Ref: seed Tab 7.5, 40 % at the car ends


@dataclass(frozen=True)
class ModeEstimate:
    """A tracked vehicle mode: frequency Hz, damping ratio (1), MAC and car-body share (1)."""

    frequency_hz: float
    damping_ratio: float
    mac: float
    share: float


@dataclass(frozen=True)
class StudyRow:
    """One load case: ``modes`` maps "bending"/"distortion"/"torsion" to a ModeEstimate."""

    load_percent: float
    distribution: str
    passengers: str
    load_kg: float
    modes: dict

    def as_json(self) -> dict:
        out = {"load_percent": float(self.load_percent), "distribution": self.distribution,
               "passengers": self.passengers, "load_kg": float(self.load_kg)}
        for key in TRACKED:
            mo = self.modes[key]
            out[f"{key}_hz"] = mo.frequency_hz
            out[f"{key}_damping"] = mo.damping_ratio
            out[f"{key}_mac"] = mo.mac
        return out


@dataclass(frozen=True)
class OccupancyStudy:
    """Rows of the study: ``rows`` (human-body models, uniform 0-100 %), ``distribution_rows``
    (models, the concentrated cases), ``rigid_rows`` and ``rigid_distribution_rows`` (rigid
    added mass); ``meta`` (vehicle, body, timings)."""

    rows: tuple[StudyRow, ...]
    distribution_rows: tuple[StudyRow, ...] = ()
    rigid_rows: tuple[StudyRow, ...] = ()
    rigid_distribution_rows: tuple[StudyRow, ...] = ()
    meta: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        """``{"rows": [{"load_percent", "bending_hz", "bending_damping", ...}], ...}``;
        damping as ratios (0.3 = 30 %)."""
        return {
            "rows": [r.as_json() for r in self.rows],
            "distribution_rows": [r.as_json() for r in self.distribution_rows],
            "rigid_rows": [r.as_json() for r in self.rigid_rows],
            "rigid_distribution_rows": [r.as_json() for r in self.rigid_distribution_rows],
            "meta": dict(self.meta),
        }

    def to_markdown(self) -> str:
        """Tables in the shape of seed Tab 7.3-7.5 (frequency Hz / damping %), seed values beside."""
        head = ("| load % | distribution | passengers | bending f Hz | zeta % | distortion f Hz | zeta % | "
                "torsion f Hz | zeta % |\n|---|---|---|---|---|---|---|---|---|")
        lines = ["Car-body modes of the occupied vehicle (linearised, modes tracked by MAC):", "", head]
        for r in (*self.rows, *self.distribution_rows, *self.rigid_rows, *self.rigid_distribution_rows):
            cells = [f"{r.load_percent:g}", r.distribution, r.passengers]
            for key in TRACKED:
                mo = r.modes[key]
                cells += [f"{mo.frequency_hz:.2f}", f"{100 * mo.damping_ratio:.1f}"]
            lines.append("| " + " | ".join(cells) + " |")
        lines += ["", "Seed (Tab 7.3 uniform, 7.4 mid-car, 7.5 car ends):", "", head]
        seed = [(*row, "uniform") for row in SEED_TAB_7_3] + [(*SEED_TAB_7_4, "mid"), (*SEED_TAB_7_5, "ends")]
        for row in seed:
            lines.append(f"| {row[0]:g} | {row[7]} | models | " + " | ".join(f"{v:g}" for v in row[1:7]) + " |")
        return "\n".join(lines) + "\n"


def _eig_data(ov: OccupiedVehicle, A: np.ndarray, f_range: tuple[float, float]):
    v = ov.vehicle
    m = physical_vehicle(v).model  # the mass matrix of A
    nv = m.nv
    data = mujoco.MjData(m)
    data.qpos[:] = v.qpos0
    mujoco.mj_forward(m, data)
    M = np.zeros((nv, nv))
    mujoco.mj_fullM(m, data, M)
    lam, vec = np.linalg.eig(A)
    out = []
    dadr = np.asarray(v.mode_dadr, np.int64)
    Mm = M[np.ix_(dadr, dadr)]
    for i in range(lam.size):
        lv = lam[i]
        f = abs(lv) / (2 * np.pi)
        if lv.imag <= 0 or not f_range[0] <= f <= f_range[1]:
            continue
        vel = vec[nv:2 * nv, i]
        e_tot = float(np.real(np.conj(vel) @ M @ vel))
        qd = vel[dadr]
        e_car = float(np.real(np.conj(qd) @ Mm @ qd))
        q_empty = ov.modal_map @ vec[dadr, i]
        out.append((float(f), float(-lv.real / abs(lv)), q_empty, e_car / e_tot if e_tot > 0 else 0.0))
    return out


def _mac(a: np.ndarray, b: np.ndarray) -> float:
    den = float(np.real(np.vdot(a, a)) * np.real(np.vdot(b, b)))
    return float(abs(np.vdot(a, b)) ** 2 / den) if den > 0 else 0.0


def _pick(cands, ref) -> tuple[ModeEstimate, np.ndarray]:
    best, score = None, -1.0
    for f, z, q, s in cands:
        mac = _mac(ref, q)
        if mac * s > score:
            best, score = (f, z, q, s, mac), mac * s
    if best is None:
        raise ModelError("mode tracking: no oscillatory vehicle mode in the frequency window")
    f, z, q, s, mac = best
    return ModeEstimate(frequency_hz=f, damping_ratio=z, mac=mac, share=s), q


def reference_shapes(ov_empty: OccupiedVehicle, A: np.ndarray | None = None, *,
                     f_range: tuple[float, float] = (2.0, 30.0)) -> dict:
    """Modal-coordinate shapes (n,) complex of the empty vehicle's tracked modes."""
    body = ov_empty.vehicle.body
    if A is None:
        A = linearize(ov_empty.vehicle, externals=ov_empty.externals)
    cands = _eig_data(ov_empty, A, f_range)
    refs = {}
    for key, label in TRACKED.items():
        ks = [k for k in range(body.n_modes) if body.labels[k] == label and body.kinds[k] == "eigen"]
        if not ks:
            raise ModelError(f"body '{body.name}': no eigenmode labelled '{label}' to track")
        e = np.zeros(body.n_modes)
        e[ks[0]] = 1.0
        _, q = _pick(cands, e)
        refs[key] = q
    return refs


def track_modes(ov: OccupiedVehicle, refs: dict, A: np.ndarray | None = None, *,
                f_range: tuple[float, float] = (2.0, 30.0)) -> dict:
    """Tracked modes of a (loaded) vehicle: key -> :class:`ModeEstimate`."""
    if A is None:
        A = linearize(ov.vehicle, externals=ov.externals)
    cands = _eig_data(ov, A, f_range)
    return {key: _pick(cands, ref)[0] for key, ref in refs.items()}


def analyse_case(params, body: FlexibleBody, occ: Occupancy, refs: dict, *, passengers: str = "models",
                 options: BuildOptions = BuildOptions(gravity=False)) -> StudyRow:
    """Build, linearise and track one load case."""
    ov = build_occupied_vehicle(params, body, placements(body, occ), passengers=passengers, options=options)
    modes = track_modes(ov, refs)
    return StudyRow(load_percent=occ.load_percent, distribution=occ.distribution, passengers=passengers,
                    load_kg=occ.load_mass, modes=modes)


def occupancy_study(params=None, body: FlexibleBody | None = None, *,
                    loads: Sequence[float] = tuple(range(0, 101, 10)),
                    concentrated: Sequence[tuple[float, str]] = ((40.0, "mid"), (40.0, "ends")),
                    rigid: bool = True, standing_model: str = "standing-2dof",
                    options: BuildOptions = BuildOptions(gravity=False),
                    progress: Callable[[str], None] | None = None) -> OccupancyStudy:
    """The study of the module docstring (default: metro vehicle, ``metro-carbody``).

    Parameters
    ----------
    params, body : vehicle parameters and car body (defaults: ``metro_params()``,
        ``load_body("metro-carbody")``).
    loads : load percentages of the uniform rows.
    concentrated : (load %, distribution) of the extra rows.
    rigid : also compute every case with the passengers as rigid added mass.
    standing_model : human-body model of the standing passengers.
    options : vehicle build options. Default without gravity: the linearisation is then about
        the nominal pose without preloads, about 5x faster; measured on the metro vehicle at
        100 % load the tracked frequencies differ from the gravity-preloaded equilibrium by
        < 0.01 Hz and the damping ratios by < 0.001.
    progress : called with a short text per case.
    """
    import time

    if params is None:
        params = metro_params()
    if body is None:
        body = load_body("metro-carbody")
    loads = tuple(float(x) for x in loads)
    if not loads:
        raise InputError("loads: expected at least one load percentage")
    t0 = time.perf_counter()
    empty = build_occupied_vehicle(params, body, (), options=options)
    refs = reference_shapes(empty)
    kinds = ("models", "rigid") if rigid else ("models",)
    out: dict[str, list] = {k: [] for k in ("models", "rigid", "models_c", "rigid_c")}
    for kind in kinds:
        for load in loads:
            occ = Occupancy(load, "uniform", standing_model=standing_model)
            if progress:
                progress(f"{kind} {load:g} % uniform")
            out[kind].append(analyse_case(params, body, occ, refs, passengers=kind, options=options))
        for load, dist in concentrated:
            occ = Occupancy(float(load), dist, standing_model=standing_model)
            if progress:
                progress(f"{kind} {load:g} % {dist}")
            out[kind + "_c"].append(analyse_case(params, body, occ, refs, passengers=kind, options=options))
    meta = {"vehicle": params.name, "body": body.name, "n_standing_positions": len(body.node_sets.get("standing_positions", ())),
            "standing_model": standing_model, "wall_time_s": time.perf_counter() - t0,
            "damping_unit": "ratio (1)", "tracking": "MAC on car-body modal coordinates x car-body energy share"}
    return OccupancyStudy(rows=tuple(out["models"]), distribution_rows=tuple(out["models_c"]),
                          rigid_rows=tuple(out["rigid"]), rigid_distribution_rows=tuple(out["rigid_c"]), meta=meta)


def study_curves(study: OccupancyStudy, *, seed: bool = True) -> tuple[dict, dict | None]:
    """The data of the figure like seed Bild 7.6 (drawn by
    :func:`railflex.scenarios.occupancy.plot_study`).

    Returns ``(curves, seed_rows)``: mode name -> model name ("human-body models", "rigid
    mass") -> (load %, frequency Hz, damping %); and mode name -> the seed's Tab 7.3 columns
    (load %, frequency Hz, damping %), or None without ``seed``.
    """
    names = {"bending": "vertical bending", "distortion": "diagonal distortion", "torsion": "torsion"}
    curves, seed_rows = {}, {}
    tab = np.array(SEED_TAB_7_3, float)
    for j, key in enumerate(TRACKED):
        models = {}
        for rows, model in ((study.rows, "human-body models"), (study.rigid_rows, "rigid mass")):
            if rows:
                models[model] = ([r.load_percent for r in rows], [r.modes[key].frequency_hz for r in rows],
                                 [100 * r.modes[key].damping_ratio for r in rows])
        curves[names[key]] = models
        seed_rows[names[key]] = (tab[:, 0], tab[:, 1 + 2 * j], tab[:, 2 + 2 * j])
    return curves, (seed_rows if seed else None)
