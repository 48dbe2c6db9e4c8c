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
