"""Linear frequency-domain ride analysis: floor-acceleration PSDs of a vehicle on random track.

The time-domain scenarios integrate the MuJoCo model over a synthetic track; this module
answers the same question for the linearised vehicle in the frequency domain -- milliseconds
per evaluation once the vehicle is linearised (a few seconds) instead of a minute -- so that
a parameter study (suspension, track band, controller) can be swept and the time-domain
results have an independent check.

Model. The vehicle must be built with kinematic track input (``BuildOptions(mode="kinematic")``,
the default). About its static equilibrium (:func:`railflex.mjcf.linearize.linearize`):

    x' = A x + B_w w + B_u u,        a_floor = J (A_v x + B_wv w + B_uv u)

x = (tangent positions, velocities, series-damper states); w = (y, z, roll, y', z', roll') of
each prescribed wheelset (the columns of :meth:`KinematicTrack.wheelset_motion`); u = actuator
voltages; ``A_v`` etc. are the velocity rows (the generalised accelerations); J maps
generalised accelerations to the vertical acceleration of the floor points at rest (the
linear part of :func:`railflex.mjcf.kernel.floor_kinematics`). B_w and B_u are central
differences of the same right-hand side the simulation integrates
(:func:`railflex.mjcf.equilibrium.accelerations`).

Track. Channel c (``vertical`` -> z, ``alignment`` -> y, ``cross-level`` -> roll = c / 1.5 m,
as :func:`railflex.mjcf.track_excitation.track_input`) reaches wheelset k at body x_k
delayed by ``tau_k = (x_k - x_lead) / V`` (bogie 1 leads, smallest x; see
:mod:`railflex.mjcf.track_input`), so its input vector at angular frequency omega is
``w_k = e^{-i omega tau_k} (1, i omega)`` in the (position, rate) columns of the channel. With
the one-sided spatial PSD S_c(Omega) (m^2/(rad/m), :func:`railflex.track.irregularities.irregularity_psd`)
the one-sided temporal PSD is ``S_c(2 pi f / V) 2 pi / V`` (m^2/Hz), kept only where the
wavelength ``V / f`` lies in [wavelength_min_m, wavelength_max_m] (the band the synthesis
uses). The channels are independent realisations (as in the synthesis), so

    S_a(f) = sum_c |H_c(f)|^2 S_c(2 pi f / V) 2 pi / V.

Optional linear state feedback (:func:`with_state_feedback`) closes ``u = -K [q_d; q_d']`` on
the modal coordinates of the design modes: the ideal ZRoB without filters, sampling or
voltage limits, i.e. what the design asks of the actuators (:attr:`RidePSD.force_psd`).
:func:`with_runtime_controller` closes the runtime controller's chain instead (sensor
low-pass, LQ observer on reduced-C signals, state high-pass, command low-pass) as continuous
states: where the stacks do not saturate it matches the sampled 1 kHz loop of the
time-domain run (weighted RMS within 2.5 %, force RMS within 5 % ZRoB / 10 % ZRmB, measured on
ERRI "low" at 11.11 m/s).

Measured (metro-straight nominal, ERRI B176 "high", 22.22 m/s, 1-150 m, uncontrolled): the
weighted RMS is within 2 % of the 36 s MuJoCo run at the centre points and within 4 % for the
mean of each left/right pair (tests/test_mjcf_ride.py), band by band within about 10-20 %
(one realisation's few low-frequency harmonics scatter); beam-vehicle (50 s, 35 m/s, "low"),
flexible and rigid car body: within 0.7 % at the three beam points.

Public names: :class:`TrackStateSpace`, :func:`track_state_space`, :func:`with_state_feedback`,
:func:`with_runtime_controller`, :class:`RidePSD`, :func:`ride_psd`, :data:`TRACK_CHANNELS`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Sequence

import mujoco
import numpy as np

from railflex.comfort.weighting import weighting_response
from railflex.constants import TRACK_WAVELENGTH_MAX_M, TRACK_WAVELENGTH_MIN_M
from railflex.control.synthesis import close_loop
from railflex.errors import InputError
from railflex.mjcf import kernel
from railflex.mjcf.equilibrium import accelerations, physical_vehicle
from railflex.mjcf.linearize import linearize
from railflex.track.irregularities import irregularity_psd

__all__ = ["TrackStateSpace", "track_state_space", "with_state_feedback", "with_runtime_controller",
           "with_output_feedback", "RidePSD",
           "ride_psd", "TRACK_CHANNELS"]

#: irregularity channel -> (column of the wheelset input (y, z, roll), factor to the input)
TRACK_CHANNELS: dict[str, tuple[int, float]] = {"alignment": (0, 1.0), "vertical": (1, 1.0), "cross-level": (2, 1.0 / 1.5)}


@dataclass(frozen=True)
class TrackStateSpace:
    """Linearised vehicle with track and actuator inputs (see the module docstring).

    A (n, n); B_track (n, 6 n_ws); B_ctrl (n, n_act) or an empty (n, 0); J_floor (nf, nv);
    nv generalised velocities; wheelset_x (n_ws,) body x of the wheelsets; floor_names (nf,);
    act_force (n_act, n) and act_force_u (n_act,): actuator force ``F = act_force x + act_force_u * u``
    (N); gain (n_act, n) of the closed state feedback, zero when open; act_stroke (n_act, n):
    actuator elongation ``G q`` (m) over the state.
    """

    A: np.ndarray
    B_track: np.ndarray
    B_ctrl: np.ndarray
    J_floor: np.ndarray
    nv: int
    wheelset_x: np.ndarray
    floor_names: tuple[str, ...]
    act_force: np.ndarray
    act_force_u: np.ndarray
    gain: np.ndarray
    act_stroke: np.ndarray

    def frequency_response(self, frequencies_hz, channel: str, speed: float, *, method: str = "modal",
                           stroke: bool = False) -> tuple[np.ndarray, ...]:
        """(H_floor (nf, nfreq), H_force (n_act, nfreq)) complex: floor a_z (m/s^2) and actuator
        force (N) per metre (per metre of cross-level height) of ``channel`` at ``speed``.

        ``stroke``: also H_stroke (n_act, nfreq), actuator elongation (m) per metre.
        ``method``: "modal" -- one eigendecomposition of the closed-loop A, then every frequency
        in O(n) per input (falls back to "solve" when the eigenvectors are ill-conditioned,
        cond > 1e10); "solve" -- one dense complex solve per frequency (the reference)."""
        if channel not in TRACK_CHANNELS:
            raise InputError(f"channel: expected one of {list(TRACK_CHANNELS)}, got {channel!r}")
        if not speed > 0:
            raise InputError(f"speed: expected > 0 m/s, got {speed}")
        if method not in ("modal", "solve"):
            raise InputError(f"method: expected 'modal' or 'solve', got {method!r}")
        f = np.asarray(frequencies_hz, float).reshape(-1)
        if np.any(~np.isfinite(f)) or np.any(f <= 0):
            raise InputError("frequencies_hz: expected finite positive values")
        col, scale = TRACK_CHANNELS[channel]
        nv, n = self.nv, self.A.shape[0]
        tau = (self.wheelset_x - self.wheelset_x.min()) / speed
        w = 2.0 * np.pi * f
        E = scale * np.exp(-1j * np.outer(tau, w))  # (n_ws, nfreq) delayed channel input
        Bp, Br = self.B_track[:, col::6], self.B_track[:, col + 3::6]
        F = self.act_force - self.act_force_u[:, None] * self.gain  # force rows over the state
        eig = self._eigen() if method == "modal" else None
        if eig is not None:
            lam, V, W = eig
            Wu = (W @ Bp) @ E + 1j * w * ((W @ Br) @ E)  # modal input (n, nfreq)
            X = V @ (Wu / (1j * w[None, :] - lam[:, None]))
        else:
            A = self.A - self.B_ctrl @ self.gain
            X = np.empty((n, f.size), complex)
            eye = np.eye(n)
            for i, wi in enumerate(w):
                X[:, i] = np.linalg.solve(1j * wi * eye - A, Bp @ E[:, i] + 1j * wi * (Br @ E[:, i]))
        Hf = self.J_floor @ (1j * w * X[nv:2 * nv])  # xdot = i w x = A x + B w
        Hu = F @ X
        if stroke:
            return Hf, Hu, self.act_stroke @ X
        return Hf, Hu

    def _eigen(self):
        """(eigenvalues, V, V^-1) of the closed-loop A, cached; None when V is ill-conditioned."""
        cache = self.__dict__.setdefault("_eig_cache", {})
        if "v" not in cache:
            lam, V = np.linalg.eig(self.A - self.B_ctrl @ self.gain)
            cache["v"] = (lam, V, np.linalg.inv(V)) if np.linalg.cond(V) < 1e10 else None
        return cache["v"]


def _floor_jacobian(vehicle) -> np.ndarray:
    nv = vehicle.model.nv
    nf = len(vehicle.floor_points)
    if nf == 0:
        raise InputError("vehicle: expected floor points (build it with floor_points=...)")
    J = np.zeros((nf, nv))
    pos, vel, acc = np.zeros((nf, 3)), np.zeros((nf, 3)), np.zeros((nf, 3))
    qvel = np.zeros(nv)
    if vehicle.n_modes:
        args = (vehicle.mode_qadr, vehicle.mode_dadr, vehicle.fp_r, vehicle.fp_phi)
    else:
        args = (np.zeros(0, np.int64), np.zeros(0, np.int64), vehicle.fp_r, np.zeros((nf, 3, 0)))
    for k in range(nv):
        qacc = np.zeros(nv)
        qacc[k] = 1.0
        kernel.floor_kinematics(vehicle.qpos0, qvel, qacc, vehicle.cb_qadr, vehicle.cb_dadr, *args, pos, vel, acc,
                                np.empty((3, 3)), np.empty((8, 3)))
        J[:, k] = acc[:, 2]
    return J


def track_state_space(vehicle, *, externals=(), eps: float = 1e-6) -> TrackStateSpace:
    """Linearise ``vehicle`` (kinematic track input) with its track and actuator inputs."""
    n_ws = getattr(vehicle, "n_prescribed", 0)
    if not n_ws:
        raise InputError("vehicle: expected kinematic track input (BuildOptions(mode='kinematic'))")
    A = linearize(vehicle, externals=externals)
    nv = vehicle.model.nv
    n = A.shape[0]
    phys = physical_vehicle(vehicle)  # the input columns on the same physical model as A
    data = mujoco.MjData(phys.model)
    n_act = len(getattr(vehicle, "actuators", ()) or ())

    def column(presc=None, ctrl=None):
        acc, rate = accelerations(phys, data, vehicle.qpos0, vehicle.qvel0, vehicle.aux0, presc=presc,
                                  ctrl=ctrl, externals=externals)
        out = np.zeros(n)
        out[nv:2 * nv] = acc
        out[2 * nv:] = rate
        return out

    B_track = np.zeros((n, 6 * n_ws))
    for j in range(6 * n_ws):
        p = np.zeros((n_ws, 6))
        p.flat[j] = eps
        B_track[:, j] = (column(presc=p) - column(presc=-p)) / (2 * eps)
    B_ctrl = np.zeros((n, n_act))
    act_force = np.zeros((n_act, n))
    act_force_u = np.zeros(n_act)
    act_stroke = np.zeros((n_act, n))
    if n_act:
        h = 1.0  # V: the forces are linear in the voltage
        for j in range(n_act):
            u = np.zeros(n_act)
            u[j] = h
            B_ctrl[:, j] = (column(ctrl=u) - column(ctrl=-u)) / (2 * h)
        # F = f_v U - k G q, stroke G q (railflex.mjcf.build: act_fv, act_k, act_G over the modal coordinates)
        dadr = np.asarray(vehicle.mode_dadr)
        act_force[:, dadr] = -vehicle.act_k[:, None] * vehicle.act_G
        act_force_u = np.asarray(vehicle.act_fv, float).copy()
        act_stroke[:, dadr] = vehicle.act_G
    return TrackStateSpace(A=A, B_track=B_track, B_ctrl=B_ctrl, J_floor=_floor_jacobian(vehicle), nv=nv,
                           wheelset_x=np.asarray(vehicle.wheelset_x, float), floor_names=tuple(fp.name for fp in vehicle.floor_points),
                           act_force=act_force, act_force_u=act_force_u, gain=np.zeros((n_act, n)),
                           act_stroke=act_stroke)


def _design_selector(ss: TrackStateSpace, vehicle, modes: Sequence[int], basis) -> np.ndarray:
    """(2r, n) rows giving the design states (q_d, q_d') from the plant state."""
    nm = vehicle.n_modes
    P = np.eye(nm) if basis is None else np.asarray(basis, float)
    if P.shape[1] != nm:
        raise InputError(f"basis: expected {nm} columns (plant modes), got {P.shape}")
    S = P[list(modes)]
    r = len(modes)
    sel = np.zeros((2 * r, ss.A.shape[0]))
    dadr = np.asarray(vehicle.mode_dadr)
    sel[:r, dadr] = S
    sel[r:, ss.nv + dadr] = S
    return sel


def with_state_feedback(ss: TrackStateSpace, vehicle, K: np.ndarray, modes: Sequence[int], *, basis=None) -> TrackStateSpace:
    """Close ``u = -K [q_d; q_d']`` (volts) on the design modes ``modes`` (body mode indices;
    ``basis`` (n_design_body_modes, n_plant_modes) maps the plant's modal coordinates into
    the design basis, None for the design body itself): the ideal, unfiltered ZRoB."""
    K = np.asarray(K, float)
    n_act = ss.B_ctrl.shape[1]
    r = len(modes)
    if K.shape != (n_act, 2 * r):
        raise InputError(f"K: expected shape ({n_act}, {2 * r}), got {K.shape}")
    return replace(ss, gain=K @ _design_selector(ss, vehicle, modes, basis))


def with_runtime_controller(ss: TrackStateSpace, vehicle, feedback, *, observer=None, basis=None,
                            sensor_lowpass_hz: float | None = None, highpass_hz: float | None = None,
                            output_lowpass_hz: float | None) -> TrackStateSpace:
    """The runtime controller's signal chain (:mod:`railflex.control.runtime`) as continuous
    linear states closed around the vehicle, without sampling and voltage limits.

    ZRoB (``observer=None``): the true design states; ZRmB: the observer
    ``x_hat' = A_o x_hat + B_o u + L (y_f - C_o x_hat - D_o u)`` fed with the reduced-C signals
    ``y = C_r [q_d; q_d'] + D_r u`` (``feedback.model``'s C and D, the runtime's
    ``sensor_source="reduced_c"``) through the first-order sensor low-pass. Then the first-order
    high-pass on the states (``z' = -w_h z + x'``), ``v = -K z`` and the first-order command
    low-pass ``u' = w_o (v - u)`` whose output u is the voltage (required: it is what makes u a
    state). The continuous observer gain L stands in for the runtime's sampled Kalman gain.
    Returns a TrackStateSpace on the augmented state (plant first) whose actuator force rows
    read the voltage states.
    """
    if not (output_lowpass_hz and output_lowpass_hz > 0):
        raise InputError(f"output_lowpass_hz: expected > 0 Hz (the command low-pass), got {output_lowpass_hz}")
    K = np.asarray(feedback.K, float)
    modes = tuple(feedback.modes)
    n, na, r2 = ss.A.shape[0], ss.B_ctrl.shape[1], 2 * len(modes)
    if K.shape != (na, r2):
        raise InputError(f"feedback.K: expected shape ({na}, {r2}), got {K.shape}")
    sel = _design_selector(ss, vehicle, modes, basis)
    A, Bw, Bu = ss.A, ss.B_track, ss.B_ctrl
    blocks = ["x"]
    size = {"x": n}
    if observer is not None:
        C_r, D_r = np.asarray(feedback.model.C, float), np.asarray(feedback.model.D, float)
        ns = C_r.shape[0]
        if sensor_lowpass_hz:
            blocks.append("yf")
            size["yf"] = ns
        blocks.append("xh")
        size["xh"] = r2
    if highpass_hz:
        blocks.append("z")
        size["z"] = r2
    blocks.append("u")
    size["u"] = na
    off, o = {}, 0
    for b in blocks:
        off[b] = o
        o += size[b]
    N = o
    Aa = np.zeros((N, N))
    Ba = np.zeros((N, Bw.shape[1]))

    def sl(b):
        return slice(off[b], off[b] + size[b])

    X, U = sl("x"), sl("u")
    Aa[X, X] = A
    Aa[X, U] = Bu
    Ba[X] = Bw
    # the state estimate s and its rate s' as rows over the augmented state (+ track input rows)
    if observer is None:
        s_rows = np.zeros((r2, N))
        s_rows[:, X] = sel
        sd_rows = np.zeros((r2, N))
        sd_rows[:, X] = sel @ A
        sd_rows[:, U] = sel @ Bu
        sd_w = sel @ Bw
    else:
        y_rows = np.zeros((ns, N))
        y_rows[:, X] = C_r @ sel
        y_rows[:, U] = D_r
        if "yf" in off:
            w_lp = 2 * np.pi * sensor_lowpass_hz
            Aa[sl("yf")] = w_lp * y_rows
            Aa[sl("yf"), sl("yf")] -= w_lp * np.eye(ns)
            yin = np.zeros((ns, N))
            yin[:, sl("yf")] = np.eye(ns)
        else:
            yin = y_rows
        Ao, Bo, Co, Do, L = (np.asarray(getattr(observer, k), float) for k in ("A", "B", "C", "D", "L"))
        XH = sl("xh")
        rows = L @ yin
        rows[:, XH] += Ao - L @ Co
        rows[:, U] += Bo - L @ Do
        Aa[XH] = rows
        s_rows = np.zeros((r2, N))
        s_rows[:, XH] = np.eye(r2)
        sd_rows = rows
        sd_w = np.zeros((r2, Bw.shape[1]))
    if "z" in off:
        w_h = 2 * np.pi * highpass_hz
        Z = sl("z")
        Aa[Z] = sd_rows
        Aa[Z, Z] -= w_h * np.eye(r2)
        Ba[Z] = sd_w
        f_rows = np.zeros((r2, N))
        f_rows[:, Z] = np.eye(r2)
    else:
        f_rows = s_rows
    w_o = 2 * np.pi * output_lowpass_hz
    Aa[U] = -w_o * (K @ f_rows)
    Aa[U, U] -= w_o * np.eye(na)
    act_force = np.zeros((na, N))
    act_force[:, X] = ss.act_force
    act_force[:, U] = np.diag(ss.act_force_u)
    act_stroke = np.zeros((na, N))
    act_stroke[:, X] = ss.act_stroke
    return TrackStateSpace(A=Aa, B_track=Ba, B_ctrl=np.zeros((N, na)), J_floor=ss.J_floor, nv=ss.nv,
                           wheelset_x=ss.wheelset_x, floor_names=ss.floor_names, act_force=act_force,
                           act_force_u=np.zeros(na), gain=np.zeros((na, N)), act_stroke=act_stroke)


def with_output_feedback(ss: TrackStateSpace, vehicle, K) -> TrackStateSpace:
    """A continuous dynamic output-feedback controller ``K``
    (:class:`railflex.control.synthesis.OutputFeedback`, volts from the sensor signals
    ``y = sen_C q`` of the vehicle's strain sensors relative to rest) closed around the
    vehicle, without sampling and voltage limits; the augmented state is (plant, controller)
    and the actuator force rows read the controller's voltage."""

    n, na = ss.A.shape[0], ss.B_ctrl.shape[1]
    Cy = np.zeros((vehicle.sen_C.shape[0], n))
    Cy[:, np.asarray(vehicle.mode_dadr)] = vehicle.sen_C
    Acl, Bcl, U, _ = close_loop(ss.A, ss.B_track, ss.B_ctrl, Cy, np.zeros((Cy.shape[0], na)), K)
    N = Acl.shape[0]
    act_force = np.zeros((na, N))
    act_force[:, :n] = ss.act_force
    act_force += ss.act_force_u[:, None] * U
    act_stroke = np.zeros((na, N))
    act_stroke[:, :n] = ss.act_stroke
    return TrackStateSpace(A=Acl, B_track=Bcl, B_ctrl=np.zeros((N, na)), J_floor=ss.J_floor, nv=ss.nv,
                           wheelset_x=ss.wheelset_x, floor_names=ss.floor_names, act_force=act_force,
                           act_force_u=np.zeros(na), gain=np.zeros((na, N)), act_stroke=act_stroke)


@dataclass(frozen=True)
class RidePSD:
    """One-sided PSDs on ``frequency`` (Hz): ``floor`` (nf, nfreq) of a_z in (m/s^2)^2/Hz,
    ``by_channel`` {channel: (nf, nfreq)}, ``force_psd`` (n_act, nfreq) in N^2/Hz (with the
    loop open, the passive stacks' elastic force ``-k_st G q``), ``stroke_psd`` (n_act, nfreq)
    of the actuator elongation in m^2/Hz."""

    frequency: np.ndarray
    floor_names: tuple[str, ...]
    floor: np.ndarray
    by_channel: dict
    force_psd: np.ndarray
    stroke_psd: np.ndarray

    def weighted_psd(self, weighting: str = "Wk") -> np.ndarray:
        """Floor PSDs times |W(f)|^2 of an ISO 2631 / EN 12299 weighting."""
        return self._psd(weighting, None)

    def _psd(self, weighting: str | None, channel: str | None) -> np.ndarray:
        if channel is not None and channel not in self.by_channel:
            raise InputError(f"channel: expected one of {list(self.by_channel)}, got {channel!r}")
        P = self.floor if channel is None else self.by_channel[channel]
        if weighting is None:
            return P

        return P * np.abs(weighting_response(weighting, self.frequency)) ** 2

    def band_power(self, lo: float, hi: float, *, weighting: str | None = "Wk",
                   channel: str | None = None) -> dict[str, float]:
        """{point: integral of the (weighted) PSD over [lo, hi) Hz} (of one track ``channel``)."""
        P = self._psd(weighting, channel)
        m = (self.frequency >= lo) & (self.frequency < hi)
        return {p: float(np.trapezoid(P[i, m], self.frequency[m])) if m.sum() > 1 else 0.0
                for i, p in enumerate(self.floor_names)}

    def rms(self, *, weighting: str | None = "Wk", channel: str | None = None) -> dict[str, float]:
        """{point: (weighted) RMS of a_z over the computed frequency range} (of one ``channel``)."""
        P = self._psd(weighting, channel)
        return {p: float(np.sqrt(np.trapezoid(P[i], self.frequency))) for i, p in enumerate(self.floor_names)}

    def force_rms(self) -> np.ndarray:
        """(n_act,) RMS actuator force (N) over the computed frequency range."""
        return np.sqrt(np.trapezoid(self.force_psd, self.frequency, axis=1)) if self.force_psd.size else np.zeros(0)

    def stroke_rms(self) -> np.ndarray:
        """(n_act,) RMS actuator elongation (m) over the computed frequency range."""
        return np.sqrt(np.trapezoid(self.stroke_psd, self.frequency, axis=1)) if self.stroke_psd.size else np.zeros(0)

    def expected_peak(self, which: str, duration_s: float) -> np.ndarray:
        """(n_act,) expected largest |value| of a stationary Gaussian response over
        ``duration_s`` (Davenport 1964): ``sigma (c + 0.5772 / c)``, ``c = sqrt(2 ln(nu0 T))``,
        nu0 = sqrt(m2 / m0) the mean zero up-crossing rate of the one-sided PSD's moments;
        ``which``: "force" (N) or "stroke" (m). A linear-model estimate: a saturating loop
        has no Gaussian peaks."""
        if which not in ("force", "stroke"):
            raise InputError(f"which: expected 'force' or 'stroke', got {which!r}")
        if not duration_s > 0:
            raise InputError(f"duration_s: expected > 0 s, got {duration_s}")
        P = self.force_psd if which == "force" else self.stroke_psd
        if not P.size:
            return np.zeros(0)
        f = self.frequency
        m0 = np.trapezoid(P, f, axis=1)
        m2 = np.trapezoid(P * f**2, f, axis=1)
        nu = np.sqrt(np.divide(m2, m0, out=np.zeros_like(m0), where=m0 > 0))
        c = np.sqrt(2.0 * np.log(np.maximum(nu * duration_s, np.e)))  # nu T >= e keeps c >= sqrt(2)
        return np.sqrt(m0) * (c + 0.5772 / c)


def ride_psd(ss: TrackStateSpace, *, spectrum: str, speed: float, channels: Sequence[str] = ("vertical",),
             wavelength_min_m: float = TRACK_WAVELENGTH_MIN_M,
             wavelength_max_m: float = TRACK_WAVELENGTH_MAX_M, frequencies_hz=None) -> RidePSD:
    """Floor (and actuator force) PSDs of the linear vehicle on the ERRI B176 / FRA track
    ``spectrum`` at ``speed`` (m/s), summed over the independent ``channels``.

    ``frequencies_hz``: evaluation grid (default 0.05-40 Hz in 1/32 Hz steps); the track
    band is [wavelength_min_m, wavelength_max_m] as in the synthesis.
    """
    if not channels or len(set(channels)) != len(channels):
        raise InputError(f"channels: expected distinct names from {list(TRACK_CHANNELS)}, got {list(channels)}")
    if not (0 < wavelength_min_m < wavelength_max_m):
        raise InputError("wavelength band: expected 0 < wavelength_min_m < wavelength_max_m")
    if not speed > 0:
        raise InputError(f"speed: expected > 0 m/s, got {speed}")
    f = np.arange(0.05, 40.0 + 1e-9, 1.0 / 32.0) if frequencies_hz is None else np.asarray(frequencies_hz, float)
    omega = 2.0 * np.pi * f / speed
    inband = (omega >= 2 * np.pi / wavelength_max_m) & (omega <= 2 * np.pi / wavelength_min_m)
    floor = np.zeros((len(ss.floor_names), f.size))
    force = np.zeros((ss.act_force.shape[0], f.size))
    stroke = np.zeros((ss.act_stroke.shape[0], f.size))
    by = {}
    for ch in channels:
        Hf, Hu, Hs = ss.frequency_response(f, ch, speed, stroke=True)
        s = irregularity_psd(spectrum, ch, omega) * (2 * np.pi / speed) * inband
        by[ch] = np.abs(Hf) ** 2 * s
        floor += by[ch]
        force += np.abs(Hu) ** 2 * s
        stroke += np.abs(Hs) ** 2 * s
    return RidePSD(frequency=f, floor_names=ss.floor_names, floor=floor, by_channel=by, force_psd=force,
                   stroke_psd=stroke)
