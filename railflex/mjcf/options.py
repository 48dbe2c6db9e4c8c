"""How a vehicle is built (:class:`BuildOptions`) and which car-body points it records
(:class:`FloorPoint`, :func:`default_floor_points`).

Public names: :class:`BuildOptions`, :class:`FloorPoint`, :func:`default_floor_points`
(re-exported by :mod:`railflex.mjcf.build`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

from railflex.errors import ModelError
from railflex.mjcf.vehicle import VehicleParams

if TYPE_CHECKING:  # annotation only
    from railflex.flexbody.body import FlexibleBody

__all__ = ["BuildOptions", "FloorPoint", "default_floor_points", "CHAIN_MASS"]

CHAIN_MASS = 1e-9  # kg, mass of each modal-chain body (negligible by design)


@dataclass(frozen=True)
class BuildOptions:
    """How to build the vehicle.

    timestep : s (default 1 ms, see :mod:`railflex.mjcf.build` and the step study in the tests).
    integrator : "Euler" (semi-implicit, implicit joint damping) or "implicitfast". Forces
        of the kernel are held over a step, so multi-stage integrators (RK4) are not offered.
    mode : "kinematic" -- wheelsets follow the track input (no wheelset DOFs);
        "free" -- wheelsets with free joints, forces from external ForceElements (contact);
        "carbody_alone" -- car body on its air springs fixed to the ground (seed 10.3.1).
    rigid : rigid car body of the same mass and inertia (no modal DOFs).
    modal_stiffness_scale : factor on K_ee (the rigid-limit check uses 1e4).
    gravity : include gravity (and solve the static preloads).
    stiff_mode_limit : omega*dt above which a mode's stiffness is made implicit (default 1.5:
        the semi-implicit Euler limit is 2; at 1 ms modes up to 239 Hz stay explicit).
    attach_tolerance : m, largest distance from a car-body attachment point to its node.
    chain_mass : kg, mass of each modal-chain body (negligible by design).
    piezo : where the piezo actuators act (railflex.actuators.piezo; both give the same forces,
        tests/test_mjcf_piezo_kernel.py): "kernel" (default; metro vehicle with 12 stacks,
        passive, 1 ms: 40 us per step instead of 68 us) -- the generalised modal force
        ``g (f_v U - k_st g q)`` (2.45, 4.9) is added by the compiled force kernel (no
        tendons, ``nu = 0``; voltages are ``ctrl`` of :meth:`Vehicle.kernel_forces` / the
        Simulation's own array; the MJCF export then has the piezo tendons added for viewing),
        or "tendon" -- MuJoCo fixed tendons over the modal joints with motors (``data.ctrl``
        in volts, ``nu = n_act``) and the stack stiffness as tendon stiffness. Sensors are
        ``C q`` in both cases.
    implicit_damping_share : share (0..1) of the low modes' physical damping that is MuJoCo
        joint damping (implicit); the rest is applied explicitly by the kernel.
    step_matched_modes : on the modes with split damping (``omega dt <= 0.3``) scale the modal
        mass and damping given to MuJoCo so that the semi-implicit Euler step of each modal
        oscillator has its exact natural frequency and resonance amplitude, the statics
        unchanged (:func:`railflex.mjcf.parts.step_matched_factors`, :mod:`railflex.mjcf.build`).
        The factors belong to ``timestep``: an exported MJCF stepped at another step loses them.
    """

    timestep: float = 1e-3
    integrator: Literal["Euler", "implicitfast"] = "Euler"
    mode: Literal["kinematic", "free", "carbody_alone"] = "kinematic"
    rigid: bool = False
    modal_stiffness_scale: float = 1.0
    gravity: bool = True
    stiff_mode_limit: float = 1.5
    attach_tolerance: float = 1.5
    chain_mass: float = CHAIN_MASS
    piezo: Literal["tendon", "kernel"] = "kernel"
    implicit_damping_share: float = 0.5
    step_matched_modes: bool = True

    def __post_init__(self) -> None:
        if not 0.0 <= self.implicit_damping_share <= 1.0:
            raise ModelError(f"BuildOptions.implicit_damping_share: expected 0..1, got {self.implicit_damping_share}")
        if self.piezo not in ("tendon", "kernel"):
            raise ModelError(f"BuildOptions.piezo: expected 'tendon' or 'kernel', got {self.piezo!r}")
        if not self.timestep > 0:
            raise ModelError(f"BuildOptions.timestep: expected > 0 s, got {self.timestep}")
        if self.integrator not in ("Euler", "implicitfast"):
            raise ModelError(f"BuildOptions.integrator: expected 'Euler' or 'implicitfast', got {self.integrator!r}")
        if self.mode not in ("kinematic", "free", "carbody_alone"):
            raise ModelError(f"BuildOptions.mode: expected kinematic, free or carbody_alone, got {self.mode!r}")
        if not self.modal_stiffness_scale > 0:
            raise ModelError(f"BuildOptions.modal_stiffness_scale: expected > 0, got {self.modal_stiffness_scale}")


@dataclass(frozen=True)
class FloorPoint:
    """A named car-body point (body frame, m) whose motion is recorded; ``node``: the kept FE
    node it moves with (None: the nearest kept node)."""

    name: str
    point: tuple[float, float, float]
    node: int | None = None


def default_floor_points(params: VehicleParams, body: FlexibleBody | None, *,
                         lateral: float = 1.0) -> tuple[FloorPoint, ...]:
    """The seed's nine floor points (10.3.1): over bogie 1, mid-car, over bogie 2, each
    left (+y), centre, right (-y), at floor level (z = 0 of the car-body frame), ``lateral``
    m off the centre line. For a beam car body with nodes only on its axis, lateral points
    sit on rigid arms."""
    pts = []
    for where, x in (("bogie1", -params.bogie_semi_spacing), ("mid", 0.0), ("bogie2", params.bogie_semi_spacing)):
        for side, y in (("left", lateral), ("centre", 0.0), ("right", -lateral)):
            pts.append(FloorPoint(f"{where}_{side}", (x, y, 0.0)))
    return tuple(pts)
