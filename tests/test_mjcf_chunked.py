"""railflex.mjcf.chunked's FIR decimation: the filter designed once per factor gives exactly
scipy.signal.decimate's zero-phase FIR result."""

import numpy as np
import pytest
from scipy.signal import decimate

from railflex.mjcf.chunked import fir_decimate


@pytest.mark.parametrize("q", [2, 3, 5])
def test_fir_decimate_is_scipys_decimate(q):
    rng = np.random.default_rng(q)
    x = rng.normal(size=(2001, 4, 3))
    want = decimate(x, q, ftype="fir", axis=0, zero_phase=True)
    np.testing.assert_array_equal(fir_decimate(x, q), want)
    np.testing.assert_array_equal(fir_decimate(x[:, 0, 0], q), want[:, 0, 0])


def test_vibration_above_the_output_band_is_measured_and_warned():
    """What the decimation removes (railflex.scenarios.vehicle_series.above_output_rms): a
    400 Hz vibration recorded at 1 kHz and decimated to 500 Hz has its RMS A/sqrt(2) removed,
    a 20 Hz one passes; beyond the limit and the kept RMS a RuntimeWarning says so."""
    import warnings

    from railflex.mjcf.chunked import fir_decimate
    from railflex.scenarios.vehicle_series import HIDDEN_ACC_LIMIT_M_S2, above_output_rms, hidden_vibration

    t = np.arange(20000) * 1e-3
    low = 0.3 * np.sin(2 * np.pi * 20.0 * t)
    for amp in (0.0, 50.0):
        rec = np.zeros((t.size, 2, 3))
        rec[:, 0, 2] = low + amp * np.sin(2 * np.pi * 400.0 * t)
        rec[:, 1, 2] = low
        arrays = {"floor_acc_recorded": rec, "decimate": 2, "floor_acc": fir_decimate(rec, 2)}
        hidden = above_output_rms(arrays, 1000)
        assert hidden == pytest.approx(amp / np.sqrt(2), rel=2e-3, abs=2e-3)
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            metric = hidden_vibration(arrays, 1000, {"p0": 0.3 / np.sqrt(2), "p1": 0.3 / np.sqrt(2)})
        assert metric == {"floor_acc_above_output_rms_m_s2": hidden}
        warned = [x for x in w if issubclass(x.category, RuntimeWarning)]
        assert len(warned) == (1 if hidden > HIDDEN_ACC_LIMIT_M_S2 else 0)
    assert above_output_rms({"floor_acc": rec[::2]}, 0) == 0.0  # not decimated: nothing removed
    from railflex.scenarios.vehicle_series import hidden_vibration_note

    metrics = {"cases": {"c": {"variants": {"v": {"rms": {"p0": 0.2}, "floor_acc_above_output_rms_m_s2": hidden},
                                            "w": {"rms": {"p0": 0.2}, "floor_acc_above_output_rms_m_s2": 0.05}}}}}
    note = hidden_vibration_note(metrics)
    assert "c/v" in note and "c/w" not in note  # the report names the suspicious run only
    assert hidden_vibration_note({"cases": {}}) == ""


class _Recorded:
    """A stand-in for a Simulation: each run() returns the next piece of one fixed random record
    (floor arrays (n, 2, 3), the rest (n, 4)), so two chunked runs see the same data."""

    def __init__(self, seed=3, empty=()):
        from types import SimpleNamespace

        self.empty = empty  # fields of no width (a vehicle without modes, sensors)
        self.model = SimpleNamespace(opt=SimpleNamespace(timestep=1e-3))
        self.data = SimpleNamespace(time=0.0)
        self.seed = seed

    def reset(self):
        self.data.time = 0.0
        self.rng = np.random.default_rng(self.seed)

    def run(self, duration, reset=False, record_every=1, **kwargs):
        from types import SimpleNamespace

        from railflex.mjcf.chunked import _STRIDED, FILTERED_FIELDS

        n = -(-int(round(duration / 1e-3)) // record_every)  # every record_every-th step, from the chunk's first
        t0 = self.data.time
        res = {f: self.rng.normal(size=(n, 2, 3) if f.startswith("floor") else (n, 0 if f in self.empty else 4))
               for f in FILTERED_FIELDS + _STRIDED}
        res["time"] = t0 + np.arange(n) * 1e-3 * record_every
        self.data.time = t0 + duration
        return SimpleNamespace(**res, extra={}, element_names=["e"], floor_names=["p0", "p1"], wall_time=0.0)


def test_a_run_keeps_only_the_filtered_fields_it_is_asked_for():
    """The tuning evaluator's lean run (filtered=METRIC_FIELDS): its floor accelerations (interval
    means of the recorded velocities, then the FIR) are those of the full run to the bit; the
    other low-passed fields are absent, not strided in their place."""
    from railflex.errors import InputError
    from railflex.mjcf.chunked import FILTERED_FIELDS, run_chunked
    from railflex.scenarios.vehicle_series import METRIC_FIELDS

    full = run_chunked(_Recorded(), 1.0, chunk_s=0.3, decimate=2)
    lean = run_chunked(_Recorded(), 1.0, chunk_s=0.3, decimate=2, filtered=METRIC_FIELDS)
    assert set(FILTERED_FIELDS) <= set(full)
    assert not (set(FILTERED_FIELDS) - set(METRIC_FIELDS)) & set(lean)
    for f in ("floor_acc", "floor_acc_recorded", "time", "actuator_force", "actuator_stroke", "qpos"):
        np.testing.assert_array_equal(lean[f], full[f])
    assert lean["floor_acc"].shape == (500, 2, 3)
    for bad in (["floor_acc", "modal"], "floor_acc"):
        with pytest.raises(InputError, match="filtered"):
            run_chunked(_Recorded(), 0.1, filtered=bad)


def _whole_record(sim, duration, chunk_s, decimate, record_every=1):
    """The merging before it streamed: every chunk kept, then the interval means, the striding
    and the FIR decimation of the whole record."""
    from railflex.mjcf.chunked import _STRIDED, FILTERED_FIELDS, interval_mean_acceleration

    sim.reset()
    dt, unit = 1e-3, record_every * decimate
    total = int(round(duration / dt))
    per = max(unit, int(round(chunk_s / dt / unit)) * unit)
    steps = [per] * (total // per) + ([total % per] if total % per else [])
    parts = {f: [] for f in FILTERED_FIELDS + _STRIDED}
    for n in steps:
        res = sim.run(n * dt, record_every=record_every)
        for f in parts:
            parts[f].append(getattr(res, f))
    out = {f: np.concatenate(v, axis=0) for f, v in parts.items()}
    out["floor_acc"] = interval_mean_acceleration(out["time"], out["floor_vel"], out["floor_acc"])
    k = decimate
    if k > 1:
        out["floor_acc_recorded"] = out["floor_acc"]
        for f in _STRIDED:
            out[f] = out[f][::k]
        n = out["time"].shape[0]
        for f in FILTERED_FIELDS:
            x = out[f]
            out[f] = x[::k] if x.size == 0 or x.shape[0] < 64 else fir_decimate(x, k)[:n]
    return out


@pytest.mark.parametrize("duration, chunk_s, decimate, every", [
    (1.0, 0.3, 2, 1), (1.0, 0.05, 3, 1), (1.0, 0.007, 2, 1), (0.999, 0.1, 5, 1), (1.0, 0.3, 1, 1),
    (2.0, 0.1, 2, 3), (0.05, 0.02, 2, 1), (0.002, 0.001, 1, 1), (0.1, 1.0, 4, 1)])
def test_chunks_merged_as_they_come_equal_the_whole_record(duration, chunk_s, decimate, every):
    """run_chunked processes each chunk as it comes (interval means, FIR with the filter's reach
    of overlap, striding) and holds only the newest chunk at the recording rate: the numbers are
    those of keeping every chunk and processing the whole record, to the bit, for chunks shorter
    and longer than the filter, records shorter than 64 samples (strided) and no decimation."""
    from railflex.mjcf.chunked import run_chunked

    empty = ("modal_q", "sensors") if every == 3 else ()
    want = _whole_record(_Recorded(empty=empty), duration, chunk_s, decimate, every)
    got = run_chunked(_Recorded(empty=empty), duration, chunk_s=chunk_s, decimate=decimate, record_every=every)
    assert set(want) <= set(got)
    for f, x in want.items():
        assert got[f].shape == x.shape, f
        np.testing.assert_array_equal(got[f], x, err_msg=f)
