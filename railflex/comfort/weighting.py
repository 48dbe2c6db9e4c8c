"""Frequency weightings of ISO 2631-1, ISO 2631-4 and EN 12299, analog and sampled.

Every weighting is the product of four analog factors (ISO 2631-1:1997 Annex A, eqs. A.1-A.4),
with s = j 2 pi f and Q1 = 1/sqrt(2) (two-pole Butterworth band limits)::

    high-pass   H_h = s^2 / (s^2 + s w1/Q1 + w1^2)
    low-pass    H_l = w2^2 / (s^2 + s w2/Q1 + w2^2)
    a-v trans.  H_t = (1 + s/w3) / (1 + s/(Q4 w4) + s^2/w4^2)
    upward step H_s = K (s^2 + s w5/Q5 + w5^2) / (s^2 + s w6/Q6 + w6^2)

(an infinite corner frequency drops that part of the factor). The step is written in this monic
form, so its gain is K (w5/w6)^2 at low and K at high frequency; K = 1 except for Wb (K = 1.024,
ISO 2631-4:2001 / ISO 8041), which makes Wb about 0.4 below 2 Hz and about 1.0 at 4-12 Hz.

Two versions of Wb are provided because sources differ:

- ``"Wb"``: ISO 2631-4:2001 (the same values as BS 6841:1987 and ISO 8041:2005): f3 = f4 =
  16 Hz, Q4 = 0.55, f5 = 2.5 Hz, Q5 = 0.90, f6 = 4 Hz, Q6 = 0.95, K = 1.024.
- ``"Wb-EN12299"``: the parameters of ENV 12299:1999: the same corner frequencies with
  Q4 = 0.63, Q5 = Q6 = 0.80, K = 0.4 in its DC-normalised step (= 1.024 here). EN 12299:2009 is
  taken to carry these over (its text was not at hand; switch if your edition differs).
  Both are 0.40 below 2 Hz; the EN 12299 curve is up to 1.1 dB (13 %) higher at 12-25 Hz and
  up to 7 % lower near 4 Hz. The EN 12299 functions use ``"Wb-EN12299"`` by default
  (``vertical_weighting`` switches to the ISO 2631-4 curve).

Sampled signals (any rate) are weighted in the frequency domain (``method="fft"``, the default):
the record, mean removed and zero-padded by the filter's settling time (time for the slowest
analog pole to decay to 1e-7), is transformed with a real FFT, multiplied bin by bin by the exact
analog response H(j 2 pi f_k) and transformed back. For a signal band-limited below fs/2 (any
properly sampled signal) this gives the analog filter's output at the sample instants, starting
from rest at the first sample, at every frequency up to the Nyquist frequency. Errors: the
truncated impulse-response tail (< 1e-7 relative by construction) and, because the record's
abrupt start and end are not band-limited, a small non-causal (sinc) precursor near them
(measured: < 5e-4 of a step response within 25 ms before the step, < 1e-5 seconds away).
Measured against the analog response, steady-state phasors 0.5-80 Hz agree to 1e-5 relative at
fs = 200 Hz and 512 Hz (tests).

A causal recursive filter (``method="iir"``, :func:`weighting_sos`) is offered for streaming use: each
second-order factor is mapped with the bilinear transform pre-warped at its own natural frequency;
its magnitude error grows as (f/fs)^2 (measured, 0.5-80 Hz: 5.8 % at 500 Hz, 1.4 % at 1 kHz,
0.35 % at 2 kHz, 0.09 % at 4 kHz; use :func:`iir_magnitude_error` to check a rate).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from scipy import fft as sfft

from railflex.comfort._checks import as_rate, as_signal
from railflex.errors import InputError

__all__ = [
    "Weighting",
    "WEIGHTINGS",
    "weighting_names",
    "get_weighting",
    "weighting_response",
    "analog_sections",
    "settling_time",
    "apply_weighting",
    "weighting_sos",
    "iir_magnitude_error",
]

_Q1 = 1.0 / math.sqrt(2.0)
_INF = math.inf


@dataclass(frozen=True)
class Weighting:
    """Parameters of one frequency weighting (ISO 2631-1:1997 Table A.2 layout).

    Frequencies in Hz (``inf`` drops a factor), quality factors dimensionless, ``gain`` = K of
    the upward step. ``band`` is the frequency range (Hz) the standard evaluates with this
    weighting; a sampled signal must resolve its upper end (fs > 2 * band[1]).
    """

    name: str
    f1: float
    f2: float
    f3: float
    f4: float
    q4: float
    f5: float
    q5: float
    f6: float
    q6: float
    gain: float
    band: tuple[float, float]
    source: str
    use: str


def _w(name, f1, f2, f3, f4, q4, f5, q5, f6, q6, gain, band, source, use) -> Weighting:
    return Weighting(name, f1, f2, f3, f4, q4, f5, q5, f6, q6, gain, band, source, use)


# Ref: ISO 2631-1:1997 Table A.2; ISO 2631-4:2001 (Wb); ENV 12299:1999 (Wb-EN12299).
WEIGHTINGS = MappingProxyType({
    "Wk": _w("Wk", 0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91, 1.0, (0.5, 80.0),
             "ISO 2631-1:1997", "vertical (z) seat/feet/standing"),
    "Wd": _w("Wd", 0.4, 100.0, 2.0, 2.0, 0.63, _INF, 1.0, _INF, 1.0, 1.0, (0.5, 80.0),
             "ISO 2631-1:1997", "horizontal (x, y); EN 12299 x, y"),
    "Wf": _w("Wf", 0.08, 0.63, _INF, 0.25, 0.86, 0.0625, 0.80, 0.1, 0.80, 1.0, (0.1, 0.5),
             "ISO 2631-1:1997", "motion sickness (z)"),
    "Wc": _w("Wc", 0.4, 100.0, 8.0, 8.0, 0.63, _INF, 1.0, _INF, 1.0, 1.0, (0.5, 80.0),
             "ISO 2631-1:1997", "seat back (x); EN 12299 N_VA backrest"),
    "We": _w("We", 0.4, 100.0, 1.0, 1.0, 0.63, _INF, 1.0, _INF, 1.0, 1.0, (0.5, 80.0),
             "ISO 2631-1:1997", "rotational (roll, pitch, yaw)"),
    "Wj": _w("Wj", 0.4, 100.0, _INF, _INF, 1.0, 3.75, 0.91, 5.32, 0.91, 1.0, (0.5, 80.0),
             "ISO 2631-1:1997", "recumbent, under the head (x)"),
    "Wb": _w("Wb", 0.4, 100.0, 16.0, 16.0, 0.55, 2.5, 0.90, 4.0, 0.95, 1.024, (0.5, 80.0),
             "ISO 2631-4:2001", "vertical (z) in rail vehicles"),
    "Wb-EN12299": _w("Wb-EN12299", 0.4, 100.0, 16.0, 16.0, 0.63, 2.5, 0.80, 4.0, 0.80, 1.024,
                     (0.5, 80.0), "ENV 12299:1999 (EN 12299)", "vertical (z), EN 12299 comfort"),
})


def weighting_names() -> list[str]:
    """Names accepted by :func:`weighting_response` and friends."""
    return list(WEIGHTINGS)


def get_weighting(name: str | Weighting) -> Weighting:
    """Return the :class:`Weighting` for a name (or pass a Weighting through)."""
    if isinstance(name, Weighting):
        return name
    try:
        return WEIGHTINGS[name]
    except (KeyError, TypeError):
        raise InputError(f"weighting: expected one of {weighting_names()}, got {name!r}") from None


def analog_sections(name: str | Weighting) -> tuple[list[tuple[np.ndarray, np.ndarray]], float]:
    """Second-order analog factors of a weighting.

    Returns
    -------
    sections : list of (num, den)
        Polynomial coefficients in s (rad/s), highest power first, each of length 3.
    gain : float
        Overall gain K.
    """
    w = get_weighting(name)
    two_pi = 2.0 * math.pi
    w1, w2 = two_pi * w.f1, two_pi * w.f2
    sections = [
        (np.array([1.0, 0.0, 0.0]), np.array([1.0, w1 / _Q1, w1 * w1])),
        (np.array([0.0, 0.0, w2 * w2]), np.array([1.0, w2 / _Q1, w2 * w2])),
    ]
    if math.isfinite(w.f4):
        w4 = two_pi * w.f4
        if math.isfinite(w.f3):
            w3 = two_pi * w.f3
            num = np.array([0.0, w4 * w4 / w3, w4 * w4])
        else:
            num = np.array([0.0, 0.0, w4 * w4])
        sections.append((num, np.array([1.0, w4 / w.q4, w4 * w4])))
    if math.isfinite(w.f5) and math.isfinite(w.f6):
        w5, w6 = two_pi * w.f5, two_pi * w.f6
        sections.append((np.array([1.0, w5 / w.q5, w5 * w5]), np.array([1.0, w6 / w.q6, w6 * w6])))
    return sections, float(w.gain)


def weighting_response(name: str | Weighting, frequencies_hz) -> np.ndarray:
    """Complex analog frequency response H(j 2 pi f) of a weighting (ISO 2631-1 Annex A).

    Parameters
    ----------
    name : str
        One of ``"Wk", "Wd", "Wc", "We", "Wj", "Wf", "Wb"`` (ISO 2631-4) or ``"Wb-EN12299"``.
    frequencies_hz : array_like, any shape
        Frequencies in Hz (>= 0).

    Returns
    -------
    numpy.ndarray, complex, same shape as ``frequencies_hz``
        Dimensionless response (|H| is the weighting factor of ISO 2631-1 Tables 3 and 4).
    """
    f = np.asarray(frequencies_hz, dtype=float)
    if not np.all(np.isfinite(f)) or np.any(f < 0):
        raise InputError("frequencies_hz: expected finite frequencies >= 0 Hz")
    sections, gain = analog_sections(name)
    s = 2j * math.pi * f
    h = np.full(f.shape, gain, dtype=complex)
    for num, den in sections:
        h *= np.polyval(num, s) / np.polyval(den, s)
    return h


def settling_time(name: str | Weighting, *, tolerance: float = 1e-7) -> float:
    """Time (s) for the slowest pole of the analog weighting to decay to ``tolerance``."""
    return _settling_time(get_weighting(name), float(tolerance))


@functools.lru_cache(maxsize=64)
def _settling_time(w: Weighting, tolerance: float) -> float:  # the poles' roots once per weighting
    sections, _ = analog_sections(w)
    sigma = min(float(np.min(-np.roots(den).real)) for _, den in sections)
    return math.log(1.0 / tolerance) / sigma


def _min_rate(w: Weighting) -> float:
    return 2.0 * w.band[1]


def apply_weighting(signal, fs: float, weighting: str | Weighting, *, method: str = "fft",
                    remove_mean: bool = True) -> np.ndarray:
    """Frequency-weighted time series of a sampled signal.

    Parameters
    ----------
    signal : array_like, shape (n,)
        Samples (e.g. acceleration in m/s^2), uniformly spaced.
    fs : float
        Sample rate in Hz; must exceed twice the upper end of the weighting's band (160 Hz for
        the comfort weightings, whose band reaches 80 Hz; 1 Hz for Wf).
    weighting : str
        Weighting name (see :func:`weighting_response`).
    method : {"fft", "iir"}
        ``"fft"``: exact analog response applied on the DFT grid with zero padding (default, see
        module docstring); ``"iir"``: causal recursive filter (:func:`weighting_sos`).
    remove_mean : bool
        Subtract the mean first. Every weighting blocks DC, so this changes only the start-up
        transient (a constant offset such as gravity would otherwise excite it).

    Returns
    -------
    numpy.ndarray, shape (n,)
        Weighted signal, same unit as ``signal``; the filter starts from rest at sample 0.
    """
    w = get_weighting(weighting)
    fs = as_rate(fs, min_hz=_min_rate(w),
                 why=f"{w.name} is evaluated up to {w.band[1]:g} Hz, the Nyquist frequency must exceed it")
    x = as_signal(signal)
    if remove_mean:
        x = x - x.mean()
    if method == "fft":
        n = x.size
        tail = int(math.ceil(settling_time(w) * fs))
        m = sfft.next_fast_len(n + tail, real=True)
        spectrum = sfft.rfft(x, m)
        spectrum *= weighting_response(w, sfft.rfftfreq(m, 1.0 / fs))
        return sfft.irfft(spectrum, m)[:n]
    if method == "iir":
        from scipy.signal import sosfilt

        return sosfilt(weighting_sos(w, fs), x)
    raise InputError(f"method: expected 'fft' or 'iir', got {method!r}")


def _bilinear_section(num: np.ndarray, den: np.ndarray, fs: float) -> np.ndarray:
    """Bilinear transform of one analog biquad, pre-warped at the denominator's natural frequency."""
    w0 = math.sqrt(den[2])
    half = w0 / (2.0 * fs)
    if half >= 0.49 * math.pi:
        raise InputError(
            f"fs: the recursive filter needs fs > {w0 / math.pi / 0.98:.4g} Hz for a corner at "
            f"{w0 / (2 * math.pi):.4g} Hz, got {fs:g} Hz (use method='fft')"
        )
    c = w0 / math.tan(half)
    # s = c (1 - z^-1)/(1 + z^-1); coefficients of 1, z^-1, z^-2 after multiplying by (1 + z^-1)^2
    basis = (np.array([1.0, -2.0, 1.0]) * c * c, np.array([1.0, 0.0, -1.0]) * c, np.array([1.0, 2.0, 1.0]))

    def mapped(poly):
        return poly[0] * basis[0] + poly[1] * basis[1] + poly[2] * basis[2]

    b, a = mapped(num), mapped(den)
    return np.concatenate([b / a[0], a / a[0]])


def weighting_sos(weighting: str | Weighting, fs: float) -> np.ndarray:
    """Causal digital filter of a weighting as second-order sections (``scipy.signal.sosfilt``).

    Each analog biquad is mapped by the bilinear transform pre-warped at its own natural
    frequency (so each corner is exact); the overall gain K is folded into the first section.

    Returns
    -------
    numpy.ndarray, shape (n_sections, 6)
    """
    fs = as_rate(fs)
    sections, gain = analog_sections(weighting)
    sos = np.array([_bilinear_section(num, den, fs) for num, den in sections])
    sos[0, :3] *= gain
    return sos


def iir_magnitude_error(weighting: str | Weighting, fs: float, f_max: float, *,
                        f_min: float = 0.5, n: int = 400) -> float:
    """Largest relative magnitude error of :func:`weighting_sos` against the analog response.

    Evaluated on ``n`` log-spaced frequencies between ``f_min`` and ``f_max`` (Hz).
    """
    from scipy.signal import sosfreqz

    fs = as_rate(fs)
    if not 0 < f_min < f_max < fs / 2:
        raise InputError(f"f_max: expected f_min < f_max < fs/2 = {fs / 2:g} Hz, got {f_max!r}")
    f = np.geomspace(f_min, f_max, n)
    _, hd = sosfreqz(weighting_sos(weighting, fs), worN=f, fs=fs)
    ha = weighting_response(weighting, f)
    return float(np.max(np.abs(np.abs(hd) / np.abs(ha) - 1.0)))
