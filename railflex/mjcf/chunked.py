"""A :class:`railflex.mjcf.simulate.Simulation` run in pieces (progress, decimation), merged.

Public names: :func:`run_chunked`, :func:`interval_mean_acceleration`.
"""

from __future__ import annotations

import functools

import numpy as np
from scipy.signal import firwin, upfirdn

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


def _reach(q: int) -> int:
    """Records either side of an output that the decimation filter reads (10 q)."""
    return (_decimation_taps(q).shape[0] - 1) // 2


def _fir_outputs(window: np.ndarray, q: int, count: int) -> np.ndarray:
    """``count`` consecutive outputs of the decimation filter (:func:`_decimation_taps`, every
    ``q``-th sample) from ``window``, the records from the filter's reach (10 q) before the
    first output to its reach after the last, zeros beyond the record's ends. The one place the
    filter is applied: the whole record (:func:`fir_decimate`) and the chunks as they come
    (:class:`_Merger`)."""
    taps = _decimation_taps(q)
    shift = 2 * _reach(q) // q  # the first output of upfirdn whose taps all lie in the window
    return upfirdn(taps, window, 1, q, axis=0)[shift:shift + count]


def fir_decimate(x: np.ndarray, q: int) -> np.ndarray:
    """``scipy.signal.decimate(x, q, ftype="fir", axis=0, zero_phase=True)`` with the filter
    of :func:`_decimation_taps`: the same numbers (tests/test_mjcf_chunked.py), by
    :func:`_fir_outputs` on the record padded with the filter's reach of zeros."""
    q = int(q)
    x = np.asarray(x)
    count = -(-x.shape[0] // q)
    reach = _reach(q)
    window = np.zeros(((count - 1) * q + 2 * reach + 1,) + x.shape[1:], dtype=x.dtype)
    window[reach:reach + x.shape[0]] = x
    return _fir_outputs(window, q, count)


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


class _Merger:
    """The chunks of one run merged as they come, with the numbers of merging the whole record
    first and processing it then (tests/test_mjcf_chunked.py): the floor accelerations replaced
    by their two-interval means (:func:`interval_mean_acceleration`), the fields ``keep`` of
    :data:`FILTERED_FIELDS` FIR-decimated by ``k`` (:func:`fir_decimate`; a record shorter than 64
    samples, or a field of no width, strided), :data:`_STRIDED` strided. At the recording rate only
    the newest chunk and the filter's reach are held, besides the floor accelerations as recorded
    (``floor_acc_recorded``, for the metrics' check of what the decimation removed). Measured on
    ``carbody-alone`` (one case, 600 s at 0.1 ms, output 1 kHz): peak memory of the whole run
    5.3 GB when every chunk was kept to the end, 2.4 GB now (the outputs at 1 kHz are 1.4 GB of
    it). ``n``: the records the run makes (the outputs are allocated for them)."""

    def __init__(self, keep: tuple, k: int, n: int) -> None:
        self.keep, self.k, self.n = keep, k, n
        self.n_out = -(-n // k)
        self.fir = k > 1 and n >= 64
        self.reach = _reach(k) if self.fir else 0
        self.acc = "floor_acc" in keep
        # the records [lo, seen) of what the processing still needs (floor_acc raw beyond acc_done)
        self.held = tuple(dict.fromkeys(keep + (("floor_vel", "time") if self.acc else ())))
        self.buf: dict[str, np.ndarray] = {}
        self.lo = self.seen = self.acc_done = self.emitted = 0
        self.out: dict[str, np.ndarray] = {}

    def _put(self, name: str, rows: int, at: int, x: np.ndarray) -> None:
        if name not in self.out:
            self.out[name] = np.empty((rows,) + x.shape[1:], dtype=x.dtype)
        self.out[name][at:at + x.shape[0]] = x

    def push(self, res) -> None:
        first, k = self.seen, self.k
        m = np.asarray(res.time).shape[0]
        if first + m > self.n or first % k:
            raise RuntimeError(f"run_chunked: records {first}..{first + m} of a run of {self.n} in steps of {k}")
        for f in _STRIDED:  # chunks of whole decimation steps: striding each is striding the whole
            self._put(f, self.n_out, first // k, np.asarray(getattr(res, f))[::k])
        for f in self.held:
            x = np.asarray(getattr(res, f))
            self.buf[f] = x.copy() if f not in self.buf else np.concatenate([self.buf[f], x], axis=0)
        self.seen = first + m
        self._advance(final=self.seen == self.n)

    def _advance(self, final: bool) -> None:
        b, k, lo = self.buf, self.k, self.lo
        ready = self.seen
        if self.acc:  # the interval mean of a record is final once its next record is there
            done, upto = self.acc_done, (self.seen if final else self.seen - 1)
            w1 = min(upto + 1, self.seen)
            w0 = max(0, min(done - 1, w1 - 3))  # a window of >= 3 records, one-sided only at the run's ends
            if upto > done and (w1 - w0 >= 3 or final):
                a = interval_mean_acceleration(b["time"][w0 - lo:w1 - lo], b["floor_vel"][w0 - lo:w1 - lo],
                                               b["floor_acc"][w0 - lo:w1 - lo])
                b["floor_acc"][done - lo:upto - lo] = a[done - w0:upto - w0]
                if k > 1:
                    self._put("floor_acc_recorded", self.n, done, b["floor_acc"][done - lo:upto - lo])
                self.acc_done = upto
            ready = self.acc_done
        j0 = self.emitted
        if not self.fir:  # the records themselves (strided), as they are final
            j1 = -(-ready // k)
            for f in self.keep:
                self._put(f, self.n_out, j0, b[f][j0 * k - lo:ready - lo:k])
        else:
            h = self.reach
            j1 = self.n_out if final else max(j0, (ready - 1 - h) // k + 1)
            if j1 > j0:
                a0, a1 = j0 * k - h, (j1 - 1) * k + h + 1  # the records outputs [j0, j1) are made of
                s0, s1 = max(a0, 0), min(a1, self.n)
                for f in self.keep:
                    x = b[f]
                    if int(np.prod(x.shape[1:])) == 0:
                        self._put(f, self.n_out, j0, x[j0 * k - lo:ready - lo:k][:j1 - j0])
                        continue
                    win = np.zeros((a1 - a0,) + x.shape[1:], dtype=x.dtype)  # zeros beyond the run's ends
                    win[s0 - a0:s1 - a0] = x[s0 - lo:s1 - lo]
                    self._put(f, self.n_out, j0, _fir_outputs(win, k, j1 - j0))
        self.emitted = j1
        # drop the records no later output needs: the filter's reach before the next output, two
        # before the next interval mean
        need = [self.emitted * k - self.reach]
        if self.acc:
            need.append(self.acc_done - 2)
        keep_from = min(max(min(need), lo), self.seen)
        if keep_from > lo:
            for f in self.held:
                b[f] = b[f][keep_from - lo:]
            self.lo = keep_from

    def result(self) -> dict:
        if self.seen != self.n or self.n == 0:
            raise RuntimeError(f"run_chunked: {self.seen} records, expected {self.n} (> 0)")
        out = self.out
        if self.k > 1:
            out["decimate"] = self.k
        return out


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
    every = max(1, int(kwargs.get("record_every", 1)))
    merger = _Merger(keep, max(1, int(decimate)), sum(-(-n // every) for n in steps))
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
            merger.push(res)
            for key, val in res.extra.items():
                extra.setdefault(key, []).append(np.asarray(val))
            names = (res.element_names, res.floor_names)
            wall += float(res.wall_time)
            compile_time += float(getattr(res, "compile_time", 0.0))
            if bar is not None:
                bar.update(round(float(bounds[i + 1] - bounds[i]), 3))
            del res  # its records are merged: one chunk at the recording rate is held at a time
    except KeyboardInterrupt as exc:
        # between two chunks (or in a chunk's set-up) the interrupt still came during the time
        # simulation: its simulated time is the state's
        if getattr(exc, "sim_time_s", None) is None:
            exc.sim_time_s = float(sim.data.time)
        raise
    if bar is not None:
        bar.close()
    out = merger.result()
    out["element_names"], out["floor_names"] = names
    out["wall_time"] = wall
    out["compile_time"] = compile_time
    k = max(1, int(decimate))
    out["extra"] = {key: np.concatenate(v, axis=0)[::k] for key, v in extra.items()}  # force-element outputs, strided
    return out
