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
