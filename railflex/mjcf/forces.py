"""Force-element interface: how external force laws (wheel-rail contact, ...) plug in.

The vehicle built by :func:`railflex.mjcf.build.build_vehicle` already contains every
suspension element, the flexible-body coupling and the piezo elements; those are computed
by one compiled (numba) kernel. Anything else that acts on the vehicle -- the wheel-rail
contact of :mod:`railflex.track`, test forces, ... -- is a :class:`ForceElement`.

Protocol
--------
``bind(vehicle)``
    Called once when a :class:`~railflex.mjcf.simulate.Simulation` is created. Resolve
    body/joint/site ids here (``vehicle.body_id("wheelset_1")``, ``vehicle.model``,
    ``vehicle.dof_address("wheelset_1")``) and allocate work arrays. Raise
    :class:`~railflex.errors.ModelError` naming the element for unknown names.
``apply(vehicle, data, t)``
    Called before **every** ``mj_step`` (and by the linearisation, at perturbed states).
    Add the element's generalised forces to ``data.qfrc_applied`` (never overwrite it: the
    built-in elements have written their share already) for the current state
    ``data.qpos``, ``data.qvel`` at time ``t`` (s). Position-dependent quantities of
    ``data`` (``xpos``, ``xmat``, ``xquat``, ``site_xpos``, ``cdof``, ``subtree_com``) are
    current: the loop calls ``mj_kinematics`` and ``mj_comPos`` before ``apply``, so
    ``mujoco.mj_applyFT`` and ``mj_jac*`` may be used directly (see :func:`add_point_force`).
    Velocities must be taken from ``data.qvel`` (e.g. ``mj_objectVelocity`` is not updated).
``outputs()``
    Signals to record after ``apply``: a mapping name -> 1-D float array of fixed length
    (for example ``{"wheel_forces": (n_wheels * 3,)}``). Recorded at every record step into
    ``Result.extra[name]`` with shape ``(n_samples, length)``.

Static equilibrium with external elements
-----------------------------------------
In mode "free" (wheelsets with free joints) the vehicle has no support without the contact,
so :func:`~railflex.mjcf.build.build_vehicle` leaves the preloads at zero. Create the
elements, ``el.bind(vehicle)``, then ``settled = vehicle.settled_with([el, ...])`` (a copy with
the preloads and the equilibrium solved with them), then ``Simulation(settled,
force_elements=[...])`` (binds again; ``bind`` must be idempotent). ``Simulation`` does the
settling itself when a free vehicle with gravity has not been settled yet
(``vehicle.settled``); its ``vehicle`` is then the settled copy.

Where forces enter MuJoCo (decision)
------------------------------------
All forces -- built-in and external -- go through ``data.qfrc_applied``, written before
each ``mj_step`` from the state at the start of the step. With MuJoCo's (semi-implicit)
``Euler`` integrator this is exactly what a passive-force callback would do (passive forces
are also evaluated once, at the start of the step), but without ``mjcb_passive``'s
process-global state: several vehicles, worker threads and test processes cannot disturb
each other. ``mjd_transitionFD`` does not see ``qfrc_applied`` perturbations, so the
linearisation (:mod:`railflex.mjcf.linearize`) does not use it: it differentiates the
complete right-hand side (built-in kernel + every ForceElement's ``apply`` + MuJoCo's
``mj_forward``) by central differences in continuous time, which gives eigenvalues
directly and includes every force element.

Performance: a Python ``apply`` costs its own time per step (a few tens of microseconds for
numpy code on small arrays) and makes the run step in Python. An element that also offers
``compiled(vehicle)`` (:mod:`railflex.compiled`: a C-callable numba kernel plus its state
arrays) runs inside the compiled loop instead; the wheel-rail contact and the passengers'
floor attachment do (measured: metro vehicle with contact 23 us per step instead of 47 us,
metro with 45 passengers 42 us instead of 174 us).

Optional hooks: ``reset(data)`` (called by ``Simulation.reset``: states that follow the
pose), ``seat(vehicle, qpos)`` and ``static_context()`` (used by the static preloads, see
:func:`railflex.mjcf.equilibrium.solve_preloads`), ``continuous_context()`` (active while
:func:`railflex.mjcf.equilibrium.accelerations` evaluates the continuous-time right-hand
side, for the linearisation and the static solution: an element whose ``apply`` is a time
step's discrete force, as the sub-stepped wheel-rail contact's, gives its continuous force
there). Attribute ``needs_other_forces`` (true: the
element reads the other elements' forces from ``qfrc_applied``, as the sub-stepped wheel-rail
contact does): such elements are applied after all others
(:func:`railflex.compiled.in_apply_order`, used by every loop that applies elements).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["ForceElement", "PointForce", "add_point_force"]


@runtime_checkable
class ForceElement(Protocol):
    """An external force law acting on the vehicle (see the module docstring)."""

    name: str

    def bind(self, vehicle) -> None:
        """Resolve ids once; ``vehicle`` is a :class:`~railflex.mjcf.build.Vehicle`."""

    def apply(self, vehicle, data, t: float) -> None:
        """Add generalised forces to ``data.qfrc_applied`` for the current state."""

    def outputs(self) -> Mapping[str, np.ndarray]:
        """Signals to record now: name -> 1-D float array of fixed length."""


def add_point_force(vehicle, data, body: str | int, point, force, torque=(0.0, 0.0, 0.0)) -> None:
    """Add a force (3,) N and torque (3,) N m, world frame, acting at world ``point`` (3,) m
    on rigid body ``body`` (name, or the id from ``vehicle.body_id`` -- resolve it in
    ``bind``: a name lookup per call costs microseconds) to ``data.qfrc_applied`` (wraps
    ``mujoco.mj_applyFT``; needs current kinematics, which the run loop guarantees inside
    ``apply``)."""
    import mujoco

    bid = body if isinstance(body, (int, np.integer)) else vehicle.body_id(body)
    mujoco.mj_applyFT(
        vehicle.model, data,
        np.asarray(force, dtype=float), np.asarray(torque, dtype=float),
        np.asarray(point, dtype=float), bid, data.qfrc_applied,
    )


class PointForce:
    """A prescribed force ``f(t)`` (3,) N in world axes at a body-fixed point of a rigid body.

    A minimal :class:`ForceElement`, useful for tests and as a template.

    Parameters
    ----------
    name : element name.
    body : MuJoCo body name (rigid body of the vehicle).
    local_point : (3,) m, point in the body frame.
    force : callable ``t -> (3,)`` force in N, world axes.
    """

    def __init__(self, name: str, body: str, local_point, force) -> None:
        self.name = name
        self.body = body
        self.local_point = np.asarray(local_point, dtype=float)
        self.force = force
        self._last = np.zeros(3)
        self._bid = -1

    def bind(self, vehicle) -> None:
        self._bid = vehicle.body_id(self.body)

    def apply(self, vehicle, data, t: float) -> None:
        import mujoco

        f = np.asarray(self.force(t), dtype=float)
        R = data.xmat[self._bid].reshape(3, 3)
        p = data.xpos[self._bid] + R @ self.local_point
        mujoco.mj_applyFT(vehicle.model, data, f, np.zeros(3), p, self._bid, data.qfrc_applied)
        self._last = f

    def outputs(self) -> Mapping[str, np.ndarray]:
        return {f"{self.name}.force": self._last.copy()}
