"""A :class:`railflex.mjcf.simulate.Simulation` run in pieces (progress, decimation), merged.

Public names: :func:`run_chunked`, :func:`interval_mean_acceleration`.
"""

from __future__ import annotations

import functools

import numpy as np
from scipy.signal import firwin, resample_poly

from railflex.errors import InputError

__all__ = ["run_chunked", "interval_mean_acceleration", "FILTERED_FIELDS"]

#: the run arrays that the decimation low-passes (the others it strides)
FILTERED_FIELDS = ("floor_acc", "floor_vel", "modal_q", "modal_qd", "element_forces", "sensors")
_STRIDED = ("time", "floor_pos", "qpos", "voltage", "actuator_force", "actuator_stroke")  # peaks stay exact


@functools.lru_cache(maxsize=8)
def _decimation_taps(q: int) -> np.ndarray:
    """The anti-aliasing FIR of ``scipy.signal.decimate(x, q, ftype="fir")``: a Hamming-window
    design of order 20 q with the cut-off at 1/q of Nyquist (scipy's documented choice), made
    once per factor (designing it per field and chunk was 5 % of a metro evaluation)."""
    taps = firwin(20 * q + 1, 1.0 / q, window="hamming")
    taps.flags.writeable = False
    return taps


def fir_decimate(x: np.ndarray, q: int) -> np.ndarray:
    """``scipy.signal.decimate(x, q, ftype="fir", axis=0, zero_phase=True)`` with the filter
    of :func:`_decimation_taps` (the same polyphase resampling, so the same numbers)."""
    return resample_poly(x, 1, q, axis=0, window=_decimation_taps(int(q)))


def interval_mean_acceleration(time: np.ndarray, vel: np.ndarray, acc: np.ndarray) -> np.ndarray:
    """Floor accelerations as the mean over the two sampling intervals around each sample,
    ``a_k = (v_{k+1} - v_{k-1}) / (t_{k+1} - t_{k-1})`` from the recorded point velocities
    (one-sided at the ends); ``acc`` (the instantaneous values) is returned unchanged when
    fewer than 3 samples are given.

    Why: the instantaneous acceleration of a controlled run carries the car body's response
    to the zero-order-hold actuator steps at every multiple of the controller rate (the
    frequency response modes pass force steps straight to the floor), and point sampling
    folds the multiples of the sampling rate into the comfort band. The two-interval mean is
    a boxcar of width 2 T (T the recording interval): zero gain at every multiple of 1/(2 T),
    so recording at (or at twice) the controller rate removes all its harmonics before the FIR
    decimation. Its gain sin(x)/x, x = 2 pi f T, is the price: at the shipped 1 kHz recording
    (1 ms step) -0.05 % at 8.6 Hz, -0.26 % at 20 Hz, -4.2 % at 80 Hz (the top of the Wk band,
    where the weighting is small); at 2 kHz a quarter of that.
    Measured on ``beam-vehicle`` (observer, 10 s, 0.25 ms step, output 500 Hz = recording at
    the 1 kHz controller rate): centre weighted RMS 0.404 m/s^2 from point samples, 0.05
    from interval means, as at 0.5 and 1 ms steps."""
    t = np.asarray(time, dtype=float)
    v = np.asarray(vel, dtype=float)
    if t.shape[0] < 3:
        return acc
    if not np.all(np.diff(t) > 0):
        raise InputError("time axis: expected strictly increasing sample times for the interval means")
    shape = (-1,) + (1,) * (v.ndim - 1)
    a = np.empty_like(v)
    a[1:-1] = (v[2:] - v[:-2]) / (t[2:] - t[:-2]).reshape(shape)
    a[0] = (v[1] - v[0]) / (t[1] - t[0])
    a[-1] = (v[-1] - v[-2]) / (t[-1] - t[-2])
    return a


def run_chunked(sim, duration: float, *, chunk_s: float = 2.0, progress: bool = False, desc: str = "",
                decimate: int = 1, filtered=None, **kwargs):
    """``sim.run(duration, **kwargs)`` in pieces of ``chunk_s`` (a progress bar on stderr when
    ``progress``), merged into one dict of arrays (fields of the mjcf Result) plus
    ``"element_names"``, ``"floor_names"``, ``"wall_time"`` (s, the simulation's own: loading or
    compiling the compiled loop is ``"compile_time"``, apart).

    ``decimate``: the recorded samples are reduced by this factor with an anti-aliasing FIR
    low-pass (``scipy.signal.decimate``, zero phase) for the accelerations, modal coordinates,
    element forces and sensors, and by plain striding for time, positions, the held voltages
    and the actuator force and stroke (whose peaks are metrics: a filter would overshoot).
    Record at least twice the output rate: the car body's frequency response modes (up to
    ~1 kHz on the seed beam) ring under the 1 kHz zero-order-hold actuator steps, and point
    sampling folds that into the comfort band, so the floor accelerations are replaced by
    their two-interval means (:func:`interval_mean_acceleration`) before the FIR decimation. The controller must tolerate repeated ``reset()``
    calls (wrap it in :class:`railflex.control.zeroed.ZeroedController`).

    ``filtered``: the names of :data:`FILTERED_FIELDS` the caller uses (default: all). The others
    are left out of the result, neither merged nor filtered (a caller that needs only the metrics
    saves the FIR work; a strided copy in their place would alias). The floor velocities are
    recorded in any case: the floor accelerations' interval means are made from them.
    """
    keep = FILTERED_FIELDS if filtered is None else tuple(filtered)
    bad = [f for f in keep if f not in FILTERED_FIELDS]
    if bad or isinstance(filtered, str):
        raise InputError(f"filtered: expected names from {list(FILTERED_FIELDS)}, got {filtered!r}")
    # chunks of whole recording x decimation x controller periods: a chunk boundary elsewhere
    # would shorten one recording interval (an uneven time axis) and one controller period
    dt = float(sim.model.opt.timestep)
    unit = max(1, int(kwargs.get("record_every", 1))) * max(1, int(decimate))
    ctl = kwargs.get("controller")
    if ctl is not None:
        unit *= max(1, int(round(float(ctl.dt) / dt)))
    total = int(round(duration / dt))
    per_chunk = max(unit, int(round(chunk_s / dt / unit)) * unit)
    steps = [per_chunk] * (total // per_chunk) + ([total % per_chunk] if total % per_chunk else [])
    bounds = np.concatenate([[0.0], np.cumsum(steps) * dt])
    n_chunks = len(steps)
    merged = tuple(dict.fromkeys(keep + ("floor_vel",))) + _STRIDED  # the interval means need floor_vel
    parts: dict[str, list] = {f: [] for f in merged}
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=round(duration, 3), desc=desc, unit="s sim", leave=False, dynamic_ncols=True)
    sim.reset()
    wall = compile_time = 0.0
    names = None
    extra: dict[str, list] = {}
    try:
        for i in range(n_chunks):
            res = sim.run(steps[i] * dt, reset=False, **kwargs)
            for f in parts:
                parts[f].append(getattr(res, f))
            for key, val in res.extra.items():
                extra.setdefault(key, []).append(np.asarray(val))
            names = (res.element_names, res.floor_names)
            wall += float(res.wall_time)
            compile_time += float(getattr(res, "compile_time", 0.0))
            if bar is not None:
                bar.update(round(float(bounds[i + 1] - bounds[i]), 3))
    except KeyboardInterrupt as exc:
        # between two chunks (or in a chunk's set-up) the interrupt still came during the time
        # simulation: its simulated time is the state's
        if getattr(exc, "sim_time_s", None) is None:
            exc.sim_time_s = float(sim.data.time)
        raise
    if bar is not None:
        bar.close()
    out = {f: np.concatenate(v, axis=0) for f, v in parts.items()}
    if "floor_acc" in out:
        out["floor_acc"] = interval_mean_acceleration(out["time"], out["floor_vel"], out["floor_acc"])
    if "floor_vel" not in keep:
        del out["floor_vel"]
    k = int(decimate)
    if k > 1:
        # what the decimation removes is checked by the metrics (above_output_rms): keep the recorded ones
        if "floor_acc" in out:
            out["floor_acc_recorded"] = out["floor_acc"]
        out["decimate"] = k
        for f in _STRIDED:
            out[f] = out[f][::k]
        n = out["time"].shape[0]
        for f in keep:
            x = out[f]
            if x.size == 0 or x.shape[0] < 64:
                out[f] = x[::k]
            else:
                out[f] = fir_decimate(x, k)[:n]
    out["element_names"], out["floor_names"] = names
    out["wall_time"] = wall
    out["compile_time"] = compile_time
    k = max(1, int(decimate))
    out["extra"] = {key: np.concatenate(v, axis=0)[::k] for key, v in extra.items()}  # force-element outputs, strided
    return out
