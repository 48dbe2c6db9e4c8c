"""A controller FMU as a railflex runtime controller (``control.kind = "fmu"``; vehicle FMUs: :mod:`railflex.fmi`).

Interface of a controller FMU (FMI 2.0 co-simulation; checked by :func:`check_controller_fmu`
before a run starts; the names are those of the vehicle FMUs, so the two connect by name):

- outputs ``voltage.<a>`` (V), one per actuator of the design (``a1`` .. ``a12`` on the metro
  car body): the command for the controller period starting at t;
- inputs, each optional, every input of the FMU must be one of them:
  ``sensor.<s>`` the strain sensor signals zeroed at the static equilibrium;
  ``modal.q<k>`` / ``modal.qd<k>`` the modal coordinates and velocities of the design body
  (mode order of the design body, a plant variant's deformation expressed in that basis,
  zeroed) -- only where the variant gives true modal states ("full_state", ZRoB);
  ``voltage_applied.<a>`` the voltages applied over the previous period (after saturation
  and faults), for an observer that must see what the actuators really got.

Timing: every controller period (``control.rate_hz``) railflex sets the inputs sampled at t,
calls ``doStep(t, dt)`` and reads the outputs, which it applies over [t, t + dt) (the timing of
the built-in controllers: no extra period of delay). The commands then go through the same
chain after the control law as the built-in :class:`railflex.control.runtime.RuntimeController`:
``saturation = "scale"`` (the vector scaled into the limits as a whole), the faults
(:class:`railflex.control.runtime.Fault`), the voltage limits per actuator and the stroke
limit; :class:`railflex.control.zeroed.ZeroedController` does the zeroing and the basis map
around it, as for the built-in controllers. :meth:`FmuController.history` returns the FMU's
raw outputs of every period.

Cost: one Python call per controller period with three FMI calls through FMPy's ctypes
binding (see the README's FMI section for the measured figure).

Public names: :class:`FmuController`, :class:`ControllerInterface`, :func:`check_controller_fmu`,
:func:`fmu_controller`.
"""

from __future__ import annotations

import re
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from railflex.actuators.piezo import StackActuator, actuator_limits, elongation_row
from railflex.control.runtime import Fault, RuntimeController, gate_factor, stroke_gate
from railflex.errors import InputError

__all__ = ["FmuController", "ControllerInterface", "check_controller_fmu", "fmu_controller"]

_INPUT = re.compile(r"^(sensor\.(?P<s>[^.]+)|modal\.q(?P<q>\d+)|modal\.qd(?P<qd>\d+)|voltage_applied\.(?P<a>[^.]+))$")


@dataclass(frozen=True)
class ControllerInterface:
    """The variables of a controller FMU by value reference: ``outputs`` (one per actuator,
    in actuator order) and the inputs it has (name -> value reference)."""

    path: str
    model_identifier: str
    outputs: tuple[int, ...]
    inputs: dict[str, int]
    guid: str


def _fail(path, what: str) -> InputError:
    return InputError(f"control.fmu '{path}': {what}")


def check_controller_fmu(path, *, actuators: Sequence[str] | None = None, sensors: Sequence[str] | None = None,
                         n_modes: int | None = None, full_state: bool = True) -> ControllerInterface:
    """Read a controller FMU's model description and check its interface (module docstring):
    an FMI 2.0 co-simulation FMU whose outputs include ``voltage.<a>`` for every actuator
    name and whose inputs are all known names. Without ``actuators``/``sensors``/``n_modes``
    only the names' forms are checked. Raises InputError naming the file and what was expected."""
    p = Path(path)
    if not p.is_file():
        raise _fail(path, "expected an existing .fmu file, none found")
    if not zipfile.is_zipfile(p):
        raise _fail(path, "expected an FMU (a zip archive with modelDescription.xml), got a file that is not a zip")
    try:
        from fmpy import read_model_description
    except ImportError:
        raise _fail(path, "reading FMUs needs FMPy; install railflex with the 'fmi' extra") from None
    try:
        md = read_model_description(str(p), validate=False)
    except Exception as exc:
        raise _fail(path, f"expected an FMU with a readable modelDescription.xml, got: {exc}") from None
    if md.fmiVersion != "2.0" or md.coSimulation is None:
        raise _fail(path, f"expected an FMI 2.0 co-simulation FMU, got FMI {md.fmiVersion} "
                          f"{'co-simulation' if md.coSimulation else 'model exchange only'}")
    outs = {v.name: v for v in md.modelVariables if v.causality == "output"}
    ins = {v.name: v for v in md.modelVariables if v.causality == "input"}
    bad_type = [v.name for v in (*outs.values(), *ins.values()) if v.type != "Real"]
    if bad_type:
        raise _fail(path, f"expected Real inputs and outputs, got non-Real {bad_type[:4]}")
    volt = [n for n in outs if n.startswith("voltage.")]
    if not volt:
        raise _fail(path, f"expected outputs 'voltage.<actuator>', got outputs {sorted(outs)[:6]}")
    if actuators is not None:
        missing = [a for a in actuators if f"voltage.{a}" not in outs]
        if missing:
            raise _fail(path, f"expected outputs voltage.{{{','.join(actuators)}}} (one per actuator), "
                              f"missing {['voltage.' + a for a in missing][:6]}")
    known_s = None if sensors is None else set(sensors)
    known_a = None if actuators is None else set(actuators)
    for name in ins:
        m = _INPUT.match(name)
        if m is None:
            raise _fail(path, f"expected inputs sensor.<s>, modal.q<k>, modal.qd<k> or voltage_applied.<a>, "
                              f"got input '{name}'")
        if m["s"] is not None and known_s is not None and m["s"] not in known_s:
            raise _fail(path, f"input '{name}': expected a sensor of {sorted(known_s)}")
        if m["a"] is not None and known_a is not None and m["a"] not in known_a:
            raise _fail(path, f"input '{name}': expected an actuator of {sorted(known_a)}")
        k = m["q"] if m["q"] is not None else m["qd"]
        if k is not None:
            if not full_state:
                raise _fail(path, f"input '{name}': the variant gives no modal states (observer, ZRmB: sensor "
                                  "signals only); expected inputs sensor.<s> / voltage_applied.<a>")
            if n_modes is not None and int(k) >= n_modes:
                raise _fail(path, f"input '{name}': expected modes 0..{n_modes - 1} of the design body")
    order = list(actuators) if actuators is not None else [n[len("voltage."):] for n in volt]
    return ControllerInterface(path=str(p), model_identifier=md.coSimulation.modelIdentifier,
                               outputs=tuple(outs[f"voltage.{a}"].valueReference for a in order),
                               inputs={n: v.valueReference for n, v in ins.items()}, guid=md.guid)


class FmuController:
    """A controller FMU with the runtime-controller protocol (``dt``, ``reset()``,
    ``__call__(t, sensors, modal_q, modal_qd, *, stroke=None) -> voltages``); see the module
    docstring for the interface and the chain after the FMU.

    Parameters
    ----------
    path : the .fmu file. actuators, sensors : names (n_act,), (n_s,).
    gains : (n_act,) N/V; voltage_min, voltage_max : (n_act,) V.
    stroke_rows : (n_act, n_body) elongation rows for the stroke limit, max_stroke (n_act,) m.
    dt : controller period (s). faults : Fault sequence. saturation : "clip" | "scale".
    full_state : the modal inputs are given (ZRoB variant).
    """

    def __init__(self, path, *, actuators: Sequence[str], sensors: Sequence[str], gains, voltage_min, voltage_max,
                 stroke_rows=None, max_stroke=None, dt: float, faults: Sequence[Fault] = (),
                 saturation: Literal["clip", "scale"] = "clip", full_state: bool = True) -> None:
        if not dt > 0:
            raise InputError(f"dt: expected > 0 s, got {dt}")
        if saturation not in ("clip", "scale"):
            raise InputError(f"saturation: expected 'clip' or 'scale', got '{saturation}'")
        n_act = len(actuators)
        n_body = None if stroke_rows is None else int(np.shape(stroke_rows)[1])
        self.interface = check_controller_fmu(path, actuators=actuators, sensors=sensors, n_modes=n_body,
                                              full_state=full_state)
        self.path = str(path)
        self.dt = float(dt)
        self.saturation = saturation
        self.gains = np.broadcast_to(np.asarray(gains, float), (n_act,)).copy()
        self.voltage_min = np.broadcast_to(np.asarray(voltage_min, float), (n_act,)).copy()
        self.voltage_max = np.broadcast_to(np.asarray(voltage_max, float), (n_act,)).copy()
        self.max_stroke = (np.full(n_act, np.inf) if max_stroke is None
                           else np.broadcast_to(np.asarray(max_stroke, float), (n_act,)).copy())
        self.stroke_rows = None if stroke_rows is None else np.asarray(stroke_rows, float)
        self.faults = tuple(faults)
        for f in self.faults:
            if len(f.signs) != n_act:
                raise InputError(f"Fault.signs: expected {n_act} entries (one per actuator), got {len(f.signs)}")
        ins = self.interface.inputs
        s_index = {s: i for i, s in enumerate(sensors)}
        a_index = {a: i for i, a in enumerate(actuators)}
        # (value references, source array, index into it) per input group
        self._groups: list[tuple[list[int], str, np.ndarray]] = []
        for source, prefix, index in (("y", "sensor.", s_index), ("applied", "voltage_applied.", a_index)):
            names = [n for n in ins if n.startswith(prefix)]
            if names:
                self._groups.append(([ins[n] for n in names], source,
                                     np.array([index[n[len(prefix):]] for n in names], np.int64)))
        for source, prefix in (("q", "modal.q"), ("qd", "modal.qd")):
            names = [n for n in ins if re.fullmatch(re.escape(prefix) + r"\d+", n)]
            if names:
                self._groups.append(([ins[n] for n in names], source,
                                     np.array([int(n[len(prefix):]) for n in names], np.int64)))
        self._out_vr = list(self.interface.outputs)
        self._fmu = None
        self._unzipdir: str | None = None
        self._u_prev = np.zeros(n_act)
        self._stuck = np.zeros((len(self.faults), n_act))
        self._stuck_set = np.zeros(len(self.faults), np.int64)
        self._gate = np.ones(n_act)  # stroke-limit gate (railflex.control.runtime.stroke_gate)
        self._times: list[float] = []
        self._commands: list[np.ndarray] = []

    # --- FMU life cycle --------------------------------------------------------------------
    def _instantiate(self):
        from fmpy import extract
        from fmpy.fmi2 import FMU2Slave

        if self._unzipdir is None:
            self._unzipdir = extract(self.path)
        fmu = FMU2Slave(guid=self.interface.guid, unzipDirectory=self._unzipdir,
                        modelIdentifier=self.interface.model_identifier, instanceName="railflex_controller")
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        return fmu

    def _release(self) -> None:
        if self._fmu is not None:
            try:
                self._fmu.terminate()
            finally:
                self._fmu.freeInstance()
            self._fmu = None

    def reset(self) -> None:
        """A fresh FMU instance at t = 0; fault state, applied voltages and history cleared."""
        self._release()
        self._fmu = self._instantiate()
        self._u_prev[:] = 0.0
        self._stuck[:] = 0.0
        self._stuck_set[:] = 0
        self._gate[:] = 1.0
        self._times.clear()
        self._commands.clear()

    def close(self) -> None:
        """Free the FMU instance."""
        self._release()

    def __del__(self) -> None:
        try:
            self._release()
        except Exception:
            pass

    # --- one controller period -------------------------------------------------------------
    def __call__(self, t: float, sensors, modal_q, modal_qd, *, stroke=None) -> np.ndarray:
        """Voltages (n_act,) V for the period [t, t + dt)."""
        if self._fmu is None:
            self.reset()
        fmu = self._fmu
        src = {"y": sensors, "q": modal_q, "qd": modal_qd, "applied": self._u_prev}
        for vrs, name, index in self._groups:
            fmu.setReal(vrs, np.asarray(src[name], float)[index].tolist())
        fmu.doStep(currentCommunicationPoint=float(t), communicationStepSize=self.dt)
        u = np.array(fmu.getReal(self._out_vr), dtype=float)
        self._times.append(float(t))
        self._commands.append(u.copy())
        if self.saturation == "scale":
            # the built-in chain's own steps (same attributes: limits, faults, stuck state, u_prev)
            u = u * RuntimeController._scale_factor(self, u)  # type: ignore[arg-type]
        u = RuntimeController._apply_faults(self, t, u)  # type: ignore[arg-type]
        u = np.clip(u, self.voltage_min, self.voltage_max)
        if self.stroke_rows is not None and np.any(np.isfinite(self.max_stroke)):
            s = self.stroke_rows @ np.asarray(modal_q, float) if stroke is None else np.asarray(stroke, float)
            u = stroke_gate(self._gate, u, s, self.max_stroke, gate_factor(self.dt))
        self._u_prev[:] = u
        return u

    @property
    def u_prev(self) -> np.ndarray:
        """Voltages (n_act,) applied over the last period."""
        return self._u_prev.copy()

    def history(self) -> tuple[np.ndarray, np.ndarray]:
        """(times (N,) s, the FMU's raw outputs (N, n_act) V) of every period since reset."""
        n = len(self._u_prev)
        return np.asarray(self._times), (np.vstack(self._commands) if self._commands else np.zeros((0, n)))


def fmu_controller(path, body, actuators: Sequence[StackActuator], sensors: Sequence, *, dt: float,
                   faults: Sequence[Fault] = (), saturation: Literal["clip", "scale"] = "clip",
                   full_state: bool = True) -> FmuController:
    """An :class:`FmuController` with gains, voltage limits and stroke rows of the stack
    ``actuators`` on the design ``body`` (as :func:`railflex.control.runtime.runtime_controller`)."""
    lim = actuator_limits(list(actuators))
    rows = np.zeros((len(actuators), body.n_modes))
    for j, a in enumerate(actuators):
        if isinstance(a, StackActuator):
            rows[j] = elongation_row(body, a.node_m, a.node_n)
    return FmuController(path, actuators=[a.name for a in actuators], sensors=[s.name for s in sensors],
                         gains=lim["gain"], voltage_min=lim["voltage_min"], voltage_max=lim["voltage_max"],
                         stroke_rows=rows, max_stroke=lim["max_stroke"], dt=dt, faults=faults,
                         saturation=saturation, full_state=full_state)
