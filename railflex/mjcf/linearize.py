"""Linearisation of the vehicle about its static equilibrium; labelled vehicle modes.

:func:`linearize` returns ``A`` of ``x' = A x`` (x = tangent positions, velocities, series
damper states) by central differences of the full right-hand side (MuJoCo + kernel +
external force elements, see :mod:`railflex.mjcf.equilibrium`), with the physical modal
damping (the numerical stiff-mode damping of the build removed). :func:`vehicle_modes`
gives frequency, damping ratio and a label per oscillatory mode; the label is the DOF group
with the largest share of kinetic energy in the mode: car body bounce/pitch/roll/yaw/
lateral/longitudinal, ``bogie k ...``, or a car-body elastic mode by its FlexibleBody label
(``car body vertical bending (mode 0)``).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from railflex.mjcf.equilibrium import physical_vehicle, state_jacobian

__all__ = ["VehicleMode", "linearize", "vehicle_modes", "modes_to_json"]

_RIGID = ("longitudinal", "lateral", "bounce", "roll", "pitch", "yaw")


@dataclass(frozen=True)
class VehicleMode:
    frequency_hz: float
    damping_ratio: float
    label: str


def linearize(vehicle, *, externals=()) -> np.ndarray:
    """A (2 nv + n_series, 2 nv + n_series) at the initial (equilibrium) state."""
    return state_jacobian(vehicle, vehicle.qpos0, vehicle.qvel0, vehicle.aux0, externals=externals)


def _dof_labels(vehicle) -> list[str]:
    m = vehicle.model
    labels = [""] * m.nv
    for name in ("carbody", "bogie_1", "bogie_2", "wheelset_1", "wheelset_2", "wheelset_3", "wheelset_4"):
        try:
            d = vehicle.dof_address(name)
        except Exception:
            continue
        pretty = "car body" if name == "carbody" else name.replace("_", " ")
        for i, r in enumerate(_RIGID):
            labels[d + i] = f"{pretty} {r}"
    if vehicle.n_modes:
        for k, dadr in enumerate(vehicle.mode_dadr):
            lab = vehicle.body.labels[k]
            labels[dadr] = f"car body {lab} (mode {k})"
    return labels


def vehicle_modes(vehicle, A: np.ndarray | None = None, *, min_frequency_hz: float = 0.05) -> list[VehicleMode]:
    """Oscillatory modes sorted by frequency (complex pairs with f >= min_frequency_hz)."""
    if A is None:
        A = linearize(vehicle)
    m = physical_vehicle(vehicle).model  # the mass matrix of A
    nv = m.nv
    data = mujoco.MjData(m)
    data.qpos[:] = vehicle.qpos0
    mujoco.mj_forward(m, data)
    M = np.zeros((nv, nv))
    mujoco.mj_fullM(m, data, M)
    lam, vec = np.linalg.eig(A)
    labels = _dof_labels(vehicle)
    out = []
    for i in np.argsort(np.abs(lam)):
        lv = lam[i]
        if lv.imag <= 0:
            continue
        f = abs(lv) / (2 * np.pi)
        if f < min_frequency_hz:
            continue
        vel = vec[nv:2 * nv, i]
        energy = np.real(np.conj(vel) * (M @ vel))
        energy = np.maximum(energy, 0.0)
        j = int(np.argmax(energy))
        out.append(VehicleMode(frequency_hz=float(f), damping_ratio=float(-lv.real / abs(lv)), label=labels[j] or f"dof {j}"))
    return sorted(out, key=lambda mo: mo.frequency_hz)


def modes_to_json(name: str, modes: list[VehicleMode]) -> dict:
    """``{"model": name, "modes": [{"frequency_hz", "damping_ratio", "label"}, ...]}``."""
    return {"model": name, "modes": [
        {"frequency_hz": mo.frequency_hz, "damping_ratio": mo.damping_ratio, "label": mo.label} for mo in modes
    ]}
