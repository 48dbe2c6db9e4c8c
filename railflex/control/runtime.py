"""Discrete-time runtime controller for the simulation loop (seed 9.3.4, 10.3).

Protocol (agreed with railflex.mjcf): an object with ``dt`` (s), ``reset()`` and
``__call__(t, sensors, modal_q, modal_qd) -> voltages (n_act,)``, called once per
controller period; the caller holds the voltages constant until the next call (ZOH).

- ``sensors`` (n_s,): the sensor signals in the units of the sensors' ``unit``
  (``y = C q``, rows of :func:`railflex.actuators.piezo.output_matrix`; a stack sensor's
  signal is ``sensor.scale * tendon elongation``).
- ``modal_q``, ``modal_qd`` (n_body,): all modal coordinates of the body, in the body's
  mode order. Read only in mode "ZRoB" (state feedback without observer, seed 9.3.4:
  possible only in simulation), by ``sensor_source="reduced_c"`` and by the stroke limit
  (a physical property of the actuator, not knowledge of the controller).
- returns voltages (n_act,) V; force of actuator j = ``gain[j] * voltage[j]`` (N, or N m for
  patches), see :func:`railflex.actuators.piezo.actuator_limits`.

Signal chain per call (all matrices precomputed, no python-control at runtime):
measurement noise (seeded) -> sensor low-pass (first order, 190 Hz, matched pole) ->
current-estimator observer (ZRmB) or true modal states (ZRoB) -> high-pass (first order,
1.675 Hz) on the reconstructed states -> u = -K x -> switch-on time -> (``saturation="scale"``:
the command vector scaled down as a whole into the voltage limits) -> (output low-pass, with
the voltage limits and the stroke limit ahead of it) -> faults -> saturation (voltage limits
per actuator; no push beyond the free stroke: for a faulted actuator, or for all without the
output low-pass). The stroke limit (0 V for a stack at its free stroke whose command pushes
further) sits ahead of the output low-pass so that its cut decays with the low-pass: a cut
straight to 0 V is a one-period force step that rings the stacks' own frequency response
modes (420-476 Hz on the metro car body, near the 500 Hz Nyquist frequency of 1 kHz), whose
stroke then crosses the limit every other period -- a relay limit cycle (measured: a 600 s
carbody-alone ZRmB run diverged 40 s after the first stroke-limit hit). A faulted command
bypasses the low-pass (a step fault is a step); its stroke limit is a gate in [0, 1] that
follows the cut (0 while the stack pushes beyond its free stroke, else 1) through the same
low-pass and scales the command. A cut straight to 0 V set off that limit cycle after fault
2's 25 kN step on metro-curve at 0.5 and 0.25 ms (the floor rang at 500-1200 m/s^2 for the
rest of the run); with the gate the response dies out as without any limit. Commands that pass
no output low-pass at all (a runtime controller built without one, :class:`StateSpaceController`,
the FMU controllers) have the same gate with the corner :data:`railflex.constants.STROKE_GATE_HZ`
(:func:`stroke_gate`; with the plain cut, metro-curve's LQG controller rang at 1200 m/s^2 after
fault 2 even at the shipped 1 ms).

:class:`StateSpaceController` runs a dynamic output-feedback controller (LQG, H2,
H-infinity, :mod:`railflex.control.synthesis`) on the measured sensors instead: the continuous
controller ``x' = A x + B_y y + B_u u_applied, u = C x + D_y y`` discretised exactly for
held inputs (ZOH, :func:`zoh_discretise`) at the controller rate; per call u = C x + D_y y
from the state before the update (no algebraic loop), switch-on time, optional "scale"
saturation, voltage limits, stroke limit, faults, then the state update with the applied
voltage (the observer-form anti-windup).

Compiled form: :meth:`RuntimeController.compiled` gives the same chain as a numba C function
(:mod:`railflex.control.compiled_runtime`) that :class:`railflex.mjcf.simulate.Simulation`
calls from its compiled loop; both work on the same state arrays (the attributes ``x_bar``,
``x_hat``, ``y_lp``, ``x_prev``, ``x_hp``, ``u_prev``, ``u_cmd``, ``last_command`` and
``stuck_value`` are copies of them; assigning one copies the value in).

The discrete observer follows the continuous design: the design model is discretised
exactly for ZOH inputs (Ad, Bd); a Luenberger observer's poles p are mapped to
z = exp(p dt) and placed for the predictor (M = Ad^-1 L_pred); an LQ observer becomes the
sampled Kalman filter of the same noise model (Qd by Van Loan's integral, Rd = R / dt,
discrete Riccati, M = P C^T (C P C^T + Rd)^-1), which keeps the LQ gain structure (its
robustness) rather than only its poles. The estimate is corrected with the current sample
(x_hat = x_bar + M (y - C x_bar)), so the loop has no extra delay.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.linalg as sla

from railflex.actuators.piezo import StackActuator, actuator_limits, elongation_row
from railflex.constants import CONTROLLER_RATE_HZ, SENSOR_LOWPASS_HZ, STATE_HIGHPASS_HZ, STROKE_GATE_HZ
from railflex.control.design import Observer, StateFeedback, place_poles_robust
from railflex.errors import InputError
from railflex.flexbody.body import FlexibleBody

__all__ = [
    "Fault",
    "harmonic_fault",
    "step_fault",
    "stuck_fault",
    "dead_fault",
    "zoh_discretise",
    "sampled_observer",
    "RuntimeController",
    "runtime_controller",
    "StateSpaceController",
    "statespace_controller",
    "stroke_gate",
    "gate_factor",
    "F_MAX_SEED",
]

F_MAX_SEED = 25.0e3  # N, fault force of seed 10.3.2.2

FaultKind = Literal["harmonic", "step", "stuck", "dead"]


@dataclass(frozen=True)
class Fault:
    """A fault on the actuators from ``t_start`` to ``t_end`` (s).

    harmonic : F_j = signs[j] * force * sin(2 pi frequency_hz (t - t_start)) (fault 1)
    step     : F_j = signs[j] * force (fault 2)
    stuck    : actuators with signs[j] != 0 hold ``voltage`` (or their last command)
    dead     : actuators with signs[j] != 0 output 0 V
    ``signs`` (n_act,) in {-1, 0, 1}: 0 leaves that actuator under control.
    Forces are converted to voltages with each actuator's gain (N/V); limits still apply.
    """

    kind: FaultKind
    signs: tuple[float, ...]
    force: float = F_MAX_SEED
    frequency_hz: float = 10.0
    t_start: float = 0.0
    t_end: float = float("inf")
    voltage: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in ("harmonic", "step", "stuck", "dead"):
            raise InputError(f"Fault.kind: expected harmonic|step|stuck|dead, got '{self.kind}'")
        if not all(s in (-1, 0, 1) for s in self.signs):
            raise InputError(f"Fault.signs: expected values in {{-1, 0, 1}}, got {self.signs}")
        if not self.t_end > self.t_start:
            raise InputError(f"Fault: expected t_end > t_start, got {self.t_start}..{self.t_end}")


def harmonic_fault(signs, *, force: float = F_MAX_SEED, frequency_hz: float = 10.0, t_start: float = 0.0,
                   t_end: float = float("inf")) -> Fault:
    """Seed fault 1: +-F_max sin(2 pi f_T t) with a sign pattern (25 kN, 10 Hz)."""
    return Fault("harmonic", tuple(float(s) for s in signs), force, frequency_hz, t_start, t_end)


def step_fault(signs, *, force: float = F_MAX_SEED, t_start: float = 0.0, t_end: float = float("inf")) -> Fault:
    """Seed fault 2: a step to +-F_max at ``t_start`` with a sign pattern."""
    return Fault("step", tuple(float(s) for s in signs), force, 0.0, t_start, t_end)


def stuck_fault(signs, *, t_start: float = 0.0, voltage: float | None = None, t_end: float = float("inf")) -> Fault:
    """Actuators (signs != 0) stuck at ``voltage`` (default: their command at t_start)."""
    return Fault("stuck", tuple(float(s) for s in signs), 0.0, 0.0, t_start, t_end, voltage)


def dead_fault(signs, *, t_start: float = 0.0, t_end: float = float("inf")) -> Fault:
    """Actuators (signs != 0) dead: 0 V from ``t_start``."""
    return Fault("dead", tuple(float(s) for s in signs), 0.0, 0.0, t_start, t_end)


def zoh_discretise(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH discretisation: Ad = e^(A dt), Bd = int_0^dt e^(A s) ds B."""
    n, m = A.shape[0], B.shape[1]
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = A * dt
    aug[:n, n:] = B * dt
    ex = sla.expm(aug)
    return ex[:n, :n], ex[:n, n:]


class RuntimeController:
    """Discrete modal state-feedback controller (see module docstring).

    Parameters
    ----------
    feedback : StateFeedback (gain on the design modes).
    observer : Observer of the same modes (required for mode "ZRmB").
    gains : (n_act,) force per volt of each actuator; voltage_min, voltage_max : (n_act,).
    stroke_rows : (n_act, n_body) elongation rows g (m per unit q) and max_stroke (n_act,)
        for the stroke limit (inf disables it per actuator); None: no stroke limit.
    mode : "ZRmB" (observer) or "ZRoB" (true modal states).
    dt : controller period (s), default 1 ms (1 kHz).
    lowpass_hz, highpass_hz : sensor low-pass and state high-pass corner frequencies
        (seed 9.3.4: 190 and 1.675 Hz); None disables a filter.
    noise_std : sensor noise std (scalar or (n_s,), sensor units) or None; seed : RNG seed.
    faults : sequence of Fault; t_on : control output is zero before this time (s).
    sensor_source : "measured" (the ``sensors`` argument) or "reduced_c" (y = C_r x_true
        of the design modes only, the seed's idealisation of 9.2.4 Bild 9.13).
    saturation : "clip" (each actuator clipped to its limits, default) or "scale" (the whole
        command vector scaled by the largest factor that keeps every actuator inside its
        limits: the modal force keeps the design direction, so a saturated minimum-norm
        command still only acts on the design modes' force pattern instead of spilling
        into others).
    output_lowpass_hz : first-order low-pass (matched pole) on the saturated control
        command (before faults), or None: smooths the 1 kHz steps of a saturating command,
        which otherwise excite the car body's high-frequency modes (a convex combination
        of values inside the limits stays inside them).
    """

    def __init__(
        self,
        feedback: StateFeedback,
        observer: Observer | None = None,
        *,
        gains: np.ndarray,
        voltage_min: np.ndarray,
        voltage_max: np.ndarray,
        stroke_rows: np.ndarray | None = None,
        max_stroke: np.ndarray | None = None,
        mode: Literal["ZRmB", "ZRoB"] = "ZRmB",
        dt: float = 1.0 / CONTROLLER_RATE_HZ,
        lowpass_hz: float | None = SENSOR_LOWPASS_HZ,
        highpass_hz: float | None = STATE_HIGHPASS_HZ,
        noise_std=None,
        seed: int = 0,
        faults: Sequence[Fault] = (),
        t_on: float = 0.0,
        sensor_source: Literal["measured", "reduced_c"] = "measured",
        saturation: Literal["clip", "scale"] = "clip",
        output_lowpass_hz: float | None = None,
    ) -> None:
        if output_lowpass_hz is not None and not output_lowpass_hz > 0:
            raise InputError(f"output_lowpass_hz: expected > 0 Hz or None, got {output_lowpass_hz}")
        self.a_out = None if output_lowpass_hz is None else float(np.exp(-2 * np.pi * output_lowpass_hz * dt))
        self.a_gate = gate_factor(dt) if self.a_out is None else self.a_out  # the stroke limit's gate
        if saturation not in ("clip", "scale"):
            raise InputError(f"saturation: expected 'clip' or 'scale', got '{saturation}'")
        self.saturation = saturation
        if mode not in ("ZRmB", "ZRoB"):
            raise InputError(f"mode: expected 'ZRmB' (observer) or 'ZRoB' (true modal states), got '{mode}'")
        if mode == "ZRmB" and observer is None:
            raise InputError("observer: required for mode 'ZRmB'")
        if observer is not None and tuple(observer.modes) != tuple(feedback.modes):
            raise InputError(f"observer modes {observer.modes} differ from feedback modes {feedback.modes}")
        if not dt > 0:
            raise InputError(f"dt: expected > 0 s, got {dt}")
        if sensor_source not in ("measured", "reduced_c"):
            raise InputError(f"sensor_source: expected 'measured' or 'reduced_c', got '{sensor_source}'")
        self.dt = float(dt)
        self.mode = mode
        self.modes = np.asarray(feedback.modes, dtype=np.int64)
        self.K = np.array(feedback.K, dtype=float)
        n_act = self.K.shape[0]
        self.gains = np.broadcast_to(np.asarray(gains, dtype=float), (n_act,)).copy()
        self.voltage_min = np.broadcast_to(np.asarray(voltage_min, dtype=float), (n_act,)).copy()
        self.voltage_max = np.broadcast_to(np.asarray(voltage_max, dtype=float), (n_act,)).copy()
        if np.any(self.voltage_min >= self.voltage_max):
            raise InputError("voltage limits: expected voltage_min < voltage_max for every actuator")
        self.max_stroke = (np.full(n_act, np.inf) if max_stroke is None
                           else np.broadcast_to(np.asarray(max_stroke, dtype=float), (n_act,)).copy())
        self.n_body_modes = None if stroke_rows is None else int(np.shape(stroke_rows)[1])
        if stroke_rows is not None and np.shape(stroke_rows)[0] != n_act:
            raise InputError(f"stroke_rows: expected shape ({n_act}, n_body), got {np.shape(stroke_rows)}")
        # rows only matter where a finite stroke limit exists
        self.stroke_rows = (None if stroke_rows is None or not np.any(np.isfinite(self.max_stroke))
                            else np.asarray(stroke_rows, dtype=float))
        self.faults = tuple(faults)
        for f in self.faults:
            if len(f.signs) != n_act:
                raise InputError(f"Fault.signs: expected {n_act} entries (one per actuator), got {len(f.signs)}")
        self.t_on = float(t_on)
        self.sensor_source = sensor_source
        self.seed = int(seed)
        r = self.modes.size
        model = feedback.model
        self.C_r = np.array(model.C, dtype=float)
        self.D_r = np.array(model.D, dtype=float)
        n_s = self.C_r.shape[0]
        self.noise_std = None if noise_std is None else np.broadcast_to(np.asarray(noise_std, dtype=float), (n_s,)).copy()
        self.a_lp = None if lowpass_hz is None else float(np.exp(-2 * np.pi * lowpass_hz * self.dt))
        self.a_hp = None if highpass_hz is None else float(np.exp(-2 * np.pi * highpass_hz * self.dt))
        if observer is not None:
            self.Ad, self.Bd, self.L_pred, self.M_cur = sampled_observer(observer, self.dt)
            self.C_o = np.array(observer.C, dtype=float)
            self.D_o = np.array(observer.D, dtype=float)
        else:
            self.Ad = self.Bd = self.L_pred = self.M_cur = self.C_o = self.D_o = None
        self._n_states = 2 * r
        self.reset()

    # --- state ----------------------------------------------------------------------------
    # The state lives in fixed numpy arrays updated in place (by __call__ and by the compiled
    # implementation, railflex.control.compiled_runtime, which works on the same arrays): the
    # attributes below are snapshots (copies); assigning one copies the value in.
    def reset(self, x0: np.ndarray | None = None) -> None:
        """Reset filters, observer (estimate ``x0`` (2r,) or zero), noise RNG and faults."""
        n2, na, ns = self._n_states, self.K.shape[0], self.C_r.shape[0]
        if not hasattr(self, "_x_bar"):
            self._x_bar, self._x_hat, self._x_prev, self._x_hp = (np.zeros(n2) for _ in range(4))
            self._y_lp = np.zeros(ns)
            self._u_prev, self._u_cmd, self._last = (np.zeros(na) for _ in range(3))
            self._flags = np.zeros(3, np.int64)  # y_lp set, x_prev set, next pre-drawn noise row
            self._stuck = np.zeros((len(self.faults), na))
            self._stuck_set = np.zeros(len(self.faults), np.int64)
            self._gate = np.ones(na)  # stroke-limit gate (stroke_gate) of the commands past the output low-pass
        self._x_bar[:] = 0.0
        if x0 is not None:
            self.x_bar = x0
        self._x_hat[:] = self._x_bar
        for a in (self._y_lp, self._x_prev, self._x_hp, self._u_prev, self._u_cmd, self._last, self._stuck):
            a[...] = 0.0
        self._flags[:] = 0
        self._stuck_set[:] = 0
        self._gate[:] = 1.0
        self.rng = np.random.default_rng(self.seed)

    def _set(self, name: str, arr: np.ndarray, value) -> None:
        value = np.asarray(value, dtype=float)
        if value.shape != arr.shape:
            raise InputError(f"{name}: expected shape {arr.shape}, got {value.shape}")
        arr[...] = value

    def _state(attr: str, name: str, doc: str):  # noqa: N805 - property factory used in the class body
        """A copy of the state array ``attr`` on reading; assigning copies the value in."""
        return property(lambda self: getattr(self, attr).copy(),
                        lambda self, v: self._set(name, getattr(self, attr), v), doc=doc)

    x_bar = _state("_x_bar", "x_bar", "Observer prediction (2r,) for the next call.")
    x_hat = _state("_x_hat", "x_hat", "Observer estimate (2r,) of the last call.")
    x_hp = _state("_x_hp", "x_hp", "High-pass filter output (2r,).")
    u_prev = _state("_u_prev", "u_prev", "Voltages (n_act,) of the last call.")
    u_cmd = _state("_u_cmd", "u_cmd", "Output low-pass state (n_act,).")
    last_command = _state("_last", "last_command", "Command -K x (n_act,) of the last call, before saturation and faults.")
    del _state

    def _flagged(attr: str, flag: int, doc: str):  # noqa: N805 - property factory used in the class body
        """A state array that reads None until its first sample (``_flags[flag]``)."""

        def get(self):
            return getattr(self, attr).copy() if self._flags[flag] else None

        def put(self, value):
            if value is None:
                self._flags[flag] = 0
            else:
                self._set(attr[1:], getattr(self, attr), value)
                self._flags[flag] = 1

        return property(get, put, doc=doc)

    y_lp = _flagged("_y_lp", 0, "Sensor low-pass state (n_s,), None before the first sample.")
    x_prev = _flagged("_x_prev", 1, "Previous high-pass input (2r,), None before the first sample.")
    del _flagged

    @property
    def stuck_value(self) -> dict[int, np.ndarray]:
        """Held voltages (n_act,) of the stuck faults that have started, by fault index."""
        return {i: self._stuck[i].copy() for i in range(len(self.faults)) if self._stuck_set[i]}

    @property
    def forces(self) -> np.ndarray:
        """Actuator forces (N or N m) of the last call: gains * voltages."""
        return self.gains * self._u_prev

    def compiled(self):
        """This controller for the compiled run loop (:class:`railflex.compiled.CompiledController`,
        :mod:`railflex.control.compiled_runtime`): the same signal chain, noise and faults
        included, on the same state arrays."""
        from railflex.control.compiled_runtime import compile_runtime

        return compile_runtime(self)

    # --- one controller period ------------------------------------------------------------
    def __call__(self, t: float, sensors, modal_q, modal_qd, *, stroke=None) -> np.ndarray:
        """Voltages (n_act,) V for this period. ``stroke`` (n_act,) m: the actuators' actual
        elongations for the stroke limit (default ``stroke_rows @ modal_q``; give it when
        ``modal_q`` is a projection of another body's coordinates)."""
        modal_q = np.asarray(modal_q, dtype=float)
        modal_qd = np.asarray(modal_qd, dtype=float)
        if self.mode == "ZRoB":
            x = np.concatenate([modal_q[self.modes], modal_qd[self.modes]])
        else:
            if self.sensor_source == "reduced_c":
                y = self.C_r @ np.concatenate([modal_q[self.modes], modal_qd[self.modes]]) + self.D_r @ self._u_prev
            else:
                y = np.asarray(sensors, dtype=float)
            if self.noise_std is not None:
                y = y + self.noise_std * self.rng.standard_normal(y.shape)
            if self.a_lp is not None:
                if self._flags[0]:
                    self._y_lp[:] = self.a_lp * self._y_lp + (1.0 - self.a_lp) * y
                else:
                    self._y_lp[:] = y
                    self._flags[0] = 1
                y = self._y_lp
            innov = y - self.C_o @ self._x_bar - self.D_o @ self._u_prev
            self._x_hat[:] = self._x_bar + self.M_cur @ innov
            x = self._x_hat
        if self.a_hp is not None:
            if not self._flags[1]:
                self._x_prev[:] = x  # start from rest: static part removed from the first sample
                self._flags[1] = 1
            self._x_hp[:] = self.a_hp * (self._x_hp + x - self._x_prev)
            self._x_prev[:] = x
            xf = self._x_hp
        else:
            xf = x
        u = -self.K @ xf if t >= self.t_on else np.zeros(self.K.shape[0])
        self._last[:] = u
        if self.saturation == "scale":
            u = u * self._scale_factor(u)
        s = None
        if self.stroke_rows is not None:
            s = self.stroke_rows @ modal_q if stroke is None else np.asarray(stroke, dtype=float)
        if self.a_out is not None:
            u = np.clip(u, self.voltage_min, self.voltage_max)
            if s is not None:  # stroke limit ahead of the output low-pass: a cut decays, no voltage step
                u = _stroke_limit(u, s, self.max_stroke)
            u = self.a_out * self._u_cmd + (1.0 - self.a_out) * u
            self._u_cmd[:] = u
        faulted = self._fault_mask(t)
        u = self._apply_faults(t, u)
        u = np.clip(u, self.voltage_min, self.voltage_max)
        if s is not None:  # the commands that bypass the output low-pass (faults; all without one): gated
            u = stroke_gate(self._gate, u, s, self.max_stroke, self.a_gate,
                            where=None if self.a_out is None else faulted)
        if self.mode == "ZRmB":
            self._x_bar[:] = self.Ad @ self._x_hat + self.Bd @ u
        self._u_prev[:] = u
        return u

    def _scale_factor(self, u: np.ndarray) -> float:
        """Largest factor in (0, 1] that keeps ``factor * u`` inside the voltage limits."""
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(u > 0, self.voltage_max / u, np.where(u < 0, self.voltage_min / u, np.inf))
        return float(min(1.0, ratio.min()))

    def _fault_mask(self, t: float) -> np.ndarray:
        """(n_act,) bool: the actuators under a fault at time ``t`` (their command bypasses the output low-pass)."""
        mask = np.zeros(self.K.shape[0], bool)
        for f in self.faults:
            if f.t_start <= t < f.t_end:
                mask |= np.asarray(f.signs) != 0
        return mask

    def _apply_faults(self, t: float, u: np.ndarray) -> np.ndarray:
        for i, f in enumerate(self.faults):
            if not (f.t_start <= t < f.t_end):
                continue
            mask = np.asarray(f.signs) != 0
            signs = np.asarray(f.signs)
            if f.kind == "harmonic":
                force = signs * f.force * np.sin(2 * np.pi * f.frequency_hz * (t - f.t_start))
                u = np.where(mask, force / self.gains, u)
            elif f.kind == "step":
                u = np.where(mask, signs * f.force / self.gains, u)
            elif f.kind == "dead":
                u = np.where(mask, 0.0, u)
            else:  # stuck
                if not self._stuck_set[i]:
                    self._stuck[i] = self._u_prev if f.voltage is None else f.voltage
                    self._stuck_set[i] = 1
                u = np.where(mask, self._stuck[i], u)
        return u


def _pushes_beyond(u: np.ndarray, stroke: np.ndarray, max_stroke: np.ndarray) -> np.ndarray:
    """(n_act,) bool: the actuator is at or beyond its free stroke and its command pushes further."""
    return (np.abs(stroke) >= max_stroke) & (np.sign(u) == np.sign(stroke))


def _stroke_limit(u: np.ndarray, stroke: np.ndarray, max_stroke: np.ndarray) -> np.ndarray:
    """``u`` with 0 V for each actuator at or beyond its free stroke whose command pushes further."""
    return np.where(_pushes_beyond(u, stroke, max_stroke), 0.0, u)


def gate_factor(dt: float) -> float:
    """Per-period factor of the stroke-limit gate, exp(-2 pi STROKE_GATE_HZ dt)."""
    return float(np.exp(-2 * np.pi * STROKE_GATE_HZ * dt))


def stroke_gate(gate: np.ndarray, u: np.ndarray, stroke: np.ndarray, max_stroke: np.ndarray, a: float, *,
                where: np.ndarray | None = None) -> np.ndarray:
    """``u`` scaled by the stroke-limit gate (module docstring), which is updated in place:
    ``gate <- a gate + (1 - a) target``, target 0 while the actuator pushes beyond its free
    stroke, else 1. Actuators outside ``where`` (bool mask; None: all) pass unchanged and
    their gate returns to 1."""
    target = np.where(_pushes_beyond(u, stroke, max_stroke), 0.0, 1.0)
    new = a * gate + (1.0 - a) * target
    if where is None:
        gate[:] = new
        return gate * u
    gate[:] = np.where(where, new, 1.0)
    return np.where(where, gate * u, u)


def sampled_observer(observer: Observer, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(Ad, Bd, L_pred, M_cur): the observer's design model discretised for ZOH inputs and its
    predictor and current-estimator gains at the period ``dt`` (module docstring), copies.
    Kept in ``observer.sampled`` by ``dt`` and a digest of every array they are made of (an
    array changed in place is a new entry)."""
    if not dt > 0:
        raise InputError(f"dt: expected > 0 s, got {dt}")
    arrays = (observer.A, observer.B, observer.C, observer.poles, observer.process_covariance,
              observer.sensor_covariance)
    digest = hashlib.blake2b(digest_size=16)
    for a in arrays:
        digest.update(b"-" if a is None else np.ascontiguousarray(a).tobytes() + repr(np.shape(a)).encode())
    key = (float(dt), observer.method, digest.digest())
    hit = observer.sampled.get(key)
    if hit is None:
        Ad, Bd = zoh_discretise(observer.A, observer.B, dt)
        if observer.method == "lq" and observer.process_covariance is not None:
            # sampled Kalman filter of the same noise model: Qd ~ G Q G^T dt, Rd = R / dt
            Qd = _discrete_process_covariance(observer.A, observer.process_covariance, dt)
            Rd = observer.sensor_covariance / dt
            P = sla.solve_discrete_are(Ad.T, observer.C.T, Qd, Rd)
            S = observer.C @ P @ observer.C.T + Rd
            M_cur = np.linalg.solve(S.T, (P @ observer.C.T).T).T
            L_pred = Ad @ M_cur
        else:
            z = np.exp(np.asarray(observer.poles) * dt)
            L_pred = place_poles_robust(Ad.T, observer.C.T, z).T
            M_cur = np.linalg.solve(Ad, L_pred)
        hit = observer.sampled[key] = (Ad, Bd, L_pred, M_cur)
    return tuple(np.array(a, dtype=float) for a in hit)  # type: ignore[return-value]


def _discrete_process_covariance(A: np.ndarray, Qc: np.ndarray, dt: float) -> np.ndarray:
    """Qd = int_0^dt e^(A s) Qc e^(A^T s) ds (Van Loan 1978)."""
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -A * dt
    M[:n, n:] = Qc * dt
    M[n:, n:] = A.T * dt
    E = sla.expm(M)
    Ad = E[n:, n:].T
    Qd = Ad @ E[:n, n:]
    return 0.5 * (Qd + Qd.T)


def runtime_controller(
    body: FlexibleBody,
    feedback: StateFeedback,
    observer: Observer | None = None,
    **options,
) -> RuntimeController:
    """A :class:`RuntimeController` with gains, voltage limits and stroke rows taken from
    the feedback's actuators on ``body`` (stroke limit for stack actuators). ``options``
    are the keyword arguments of RuntimeController (mode, dt, filters, noise, faults, ...)."""
    acts = feedback.model.actuators
    lim = actuator_limits(acts)
    rows = np.zeros((len(acts), body.n_modes))
    for j, a in enumerate(acts):
        if isinstance(a, StackActuator):
            rows[j] = elongation_row(body, a.node_m, a.node_n)
    return RuntimeController(
        feedback, observer, gains=lim["gain"], voltage_min=lim["voltage_min"], voltage_max=lim["voltage_max"],
        stroke_rows=rows, max_stroke=lim["max_stroke"], **options,
    )


class StateSpaceController:
    """Discrete dynamic output feedback on the measured sensors (see module docstring).

    Parameters
    ----------
    A, B_y, B_u, C, D_y : continuous controller (n, n), (n, n_s), (n, n_act), (n_act, n),
        (n_act, n_s): volts from sensor units (:class:`railflex.control.synthesis.OutputFeedback`).
    gains, voltage_min, voltage_max, stroke_rows, max_stroke : as :class:`RuntimeController`.
    dt : controller period (s). t_on : zero output before this time (s).
    saturation : "clip" or "scale" (as :class:`RuntimeController`). faults : sequence of Fault
        (Python path only: :meth:`compiled` returns None when there are faults).
    """

    def __init__(self, A, B_y, B_u, C, D_y, *, gains, voltage_min, voltage_max, stroke_rows=None,
                 max_stroke=None, dt: float = 1.0 / CONTROLLER_RATE_HZ, t_on: float = 0.0,
                 saturation: Literal["clip", "scale"] = "scale", faults: Sequence[Fault] = ()) -> None:
        A, B_y, B_u, C, D_y = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (A, B_y, B_u, C, D_y))
        n, ns, na = A.shape[0], B_y.shape[1], C.shape[0]
        if A.shape != (n, n) or B_y.shape != (n, ns) or B_u.shape != (n, na) or C.shape != (na, n) or \
                D_y.shape != (na, ns):
            raise InputError(f"controller matrices: expected A (n, n), B_y (n, n_s), B_u (n, n_act), C (n_act, n), "
                             f"D_y (n_act, n_s), got {A.shape}, {B_y.shape}, {B_u.shape}, {C.shape}, {D_y.shape}")
        if not dt > 0:
            raise InputError(f"dt: expected > 0 s, got {dt}")
        if saturation not in ("clip", "scale"):
            raise InputError(f"saturation: expected 'clip' or 'scale', got '{saturation}'")
        self.dt = float(dt)
        self.t_on = float(t_on)
        self.saturation = saturation
        self.Ad, Bd = zoh_discretise(A, np.hstack([B_y, B_u]), self.dt)
        self.Byd, self.Bud = np.ascontiguousarray(Bd[:, :ns]), np.ascontiguousarray(Bd[:, ns:])
        self.C, self.D_y = C, D_y
        self.gains = np.broadcast_to(np.asarray(gains, dtype=float), (na,)).copy()
        self.voltage_min = np.broadcast_to(np.asarray(voltage_min, dtype=float), (na,)).copy()
        self.voltage_max = np.broadcast_to(np.asarray(voltage_max, dtype=float), (na,)).copy()
        if np.any(self.voltage_min >= self.voltage_max):
            raise InputError("voltage limits: expected voltage_min < voltage_max for every actuator")
        self.max_stroke = (np.full(na, np.inf) if max_stroke is None
                           else np.broadcast_to(np.asarray(max_stroke, dtype=float), (na,)).copy())
        if stroke_rows is not None and np.shape(stroke_rows)[0] != na:
            raise InputError(f"stroke_rows: expected shape ({na}, n_body), got {np.shape(stroke_rows)}")
        self.n_body_modes = None if stroke_rows is None else int(np.shape(stroke_rows)[1])
        self.stroke_rows = (None if stroke_rows is None or not np.any(np.isfinite(self.max_stroke))
                            else np.asarray(stroke_rows, dtype=float))
        self.faults = tuple(faults)
        for f in self.faults:
            if len(f.signs) != na:
                raise InputError(f"Fault.signs: expected {na} entries (one per actuator), got {len(f.signs)}")
        self._x = np.zeros(n)
        self._u_prev = np.zeros(na)
        self._last = np.zeros(na)
        self._stuck = np.zeros((len(self.faults), na))
        self._stuck_set = np.zeros(len(self.faults), np.int64)
        self._gate = np.ones(na)  # stroke-limit gate (stroke_gate)
        self.a_gate = gate_factor(self.dt)

    @property
    def order(self) -> int:
        return int(self.Ad.shape[0])

    def reset(self) -> None:
        """Controller state, last voltages and stuck faults to zero, the stroke-limit gate open."""
        for a in (self._x, self._u_prev, self._last, self._stuck):
            a[...] = 0.0
        self._stuck_set[:] = 0
        self._gate[:] = 1.0

    @property
    def x(self) -> np.ndarray:
        """Controller state (n,) (a copy)."""
        return self._x.copy()

    @property
    def u_prev(self) -> np.ndarray:
        """Voltages (n_act,) of the last call."""
        return self._u_prev.copy()

    @property
    def last_command(self) -> np.ndarray:
        """Command C x + D_y y (n_act,) of the last call, before saturation and faults."""
        return self._last.copy()

    @property
    def forces(self) -> np.ndarray:
        """Actuator forces of the last call: gains * voltages."""
        return self.gains * self._u_prev

    def __call__(self, t: float, sensors, modal_q, modal_qd, *, stroke=None) -> np.ndarray:
        """Voltages (n_act,) V for this period (``stroke`` as :meth:`RuntimeController.__call__`)."""
        y = np.asarray(sensors, dtype=float)
        u = self.C @ self._x + self.D_y @ y if t >= self.t_on else np.zeros(self.C.shape[0])
        self._last[:] = u
        if self.saturation == "scale":
            u = u * RuntimeController._scale_factor(self, u)  # type: ignore[arg-type]
        u = RuntimeController._apply_faults(self, t, u)  # type: ignore[arg-type]
        u = np.clip(u, self.voltage_min, self.voltage_max)
        if self.stroke_rows is not None:
            s = self.stroke_rows @ np.asarray(modal_q, dtype=float) if stroke is None else np.asarray(stroke, float)
            u = stroke_gate(self._gate, u, s, self.max_stroke, self.a_gate)
        self._x[:] = self.Ad @ self._x + self.Byd @ y + self.Bud @ u
        self._u_prev[:] = u
        return u

    def compiled(self):
        """This controller for the compiled run loop (:func:`railflex.control.compiled_runtime.compile_statespace`),
        or None with faults (then the Python path runs)."""
        from railflex.control.compiled_runtime import compile_statespace

        return compile_statespace(self)


def statespace_controller(body: FlexibleBody, actuators: Sequence, A, B_y, B_u, C, D_y, **options) -> StateSpaceController:
    """A :class:`StateSpaceController` with gains, voltage limits and stroke rows of
    ``actuators`` on ``body`` (as :func:`runtime_controller`); ``options``: dt, t_on,
    saturation, faults."""
    acts = list(actuators)
    lim = actuator_limits(acts)
    rows = np.zeros((len(acts), body.n_modes))
    for j, a in enumerate(acts):
        if isinstance(a, StackActuator):
            rows[j] = elongation_row(body, a.node_m, a.node_n)
    return StateSpaceController(A, B_y, B_u, C, D_y, gains=lim["gain"], voltage_min=lim["voltage_min"],
                                voltage_max=lim["voltage_max"], stroke_rows=rows, max_stroke=lim["max_stroke"],
                                **options)
