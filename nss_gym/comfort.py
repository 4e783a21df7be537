"""ISO 2631-1 frequency weighting and comfort metrics.

The weightings are the standard's analog filters (ISO 2631-1:1997 Annex A,
the definitions of ISO 8041): a band limit (2nd-order Butterworth high-pass at
f1 and low-pass at f2), an acceleration-velocity transition and, for Wk, an
upward step::

    H_h = s^2 / (s^2 + w1 s / Q1 + w1^2)            f1 = 0.4 Hz, Q1 = 1/sqrt(2)
    H_l = w2^2 / (s^2 + w2 s / Q2 + w2^2)           f2 = 100 Hz, Q2 = 1/sqrt(2)
    H_t = (1 + s / w3) / (1 + s / (Q4 w4) + s^2 / w4^2)      Wk: f3 = f4 = 12.5 Hz, Q4 = 0.63
    H_s = (s^2 + w5 s / Q5 + w5^2) / (s^2 + w6 s / Q6 + w6^2)
                                                    Wk: f5 = 2.37 Hz, Q5 = 0.91, f6 = 3.35 Hz, Q6 = 0.91

The upward step is written with unit gain at high frequency and (f5/f6)^2 at
DC, which is what the standard's Wk table shows (0.48 at 1 Hz, 1.04 at 6 Hz);
``tests/test_comfort.py`` checks the analog and digital magnitudes against
that table (shipped as ``nss_gym/data/iso2631-1_wk_table.csv``).

Discretisation: each section is mapped by the bilinear transform with every
corner frequency prewarped, 2 fs tan(w / (2 fs)), so each corner lands exactly
and no gain is lost near it. The 100 Hz band limit needs fs > 200 Hz; we ask
fs >= 250 Hz. One definition (:func:`weighting_sos`) serves both forms: the
batch :func:`weight` (scipy ``sosfilt``) and the streaming :class:`StreamingFilter`.
"""

from __future__ import annotations

import math

import numpy as np

Q_BUTTER = 1.0 / math.sqrt(2.0)

#: Analog parameters (ISO 2631-1 Table A.1). f5/f6 None: no upward step.
WEIGHTINGS = {
    "Wk": {"f1": 0.4, "f2": 100.0, "f3": 12.5, "f4": 12.5, "q4": 0.63, "f5": 2.37, "q5": 0.91, "f6": 3.35, "q6": 0.91},
    "Wd": {"f1": 0.4, "f2": 100.0, "f3": 2.0, "f4": 2.0, "q4": 0.63, "f5": None, "q5": None, "f6": None, "q6": None},
}
MIN_FS_HZ = 250.0


def _check(weighting: str, fs: float) -> dict:
    if weighting not in WEIGHTINGS:
        raise ValueError(f"weighting must be one of {sorted(WEIGHTINGS)}, got {weighting!r}")
    if not (math.isfinite(fs) and fs >= MIN_FS_HZ):
        raise ValueError(f"fs must be >= {MIN_FS_HZ:g} Hz (the 100 Hz band limit must be below Nyquist), got {fs!r}")
    return WEIGHTINGS[weighting]


def _sections(p: dict) -> list[tuple[list[float], list[float]]]:
    """Analog biquads [(b, a)] (s-polynomials, highest power first) from corner parameters ``p``."""
    w1, w2, w3, w4 = (2 * math.pi * p[k] for k in ("f1", "f2", "f3", "f4"))
    secs = [
        ([1.0, 0.0, 0.0], [1.0, w1 / Q_BUTTER, w1 * w1]),  # high-pass band limit
        ([0.0, 0.0, w2 * w2], [1.0, w2 / Q_BUTTER, w2 * w2]),  # low-pass band limit
        ([0.0, w4 * w4 / w3, w4 * w4], [1.0, w4 / p["q4"], w4 * w4]),  # a-v transition
    ]
    if p["f5"] is not None:
        w5, w6 = 2 * math.pi * p["f5"], 2 * math.pi * p["f6"]
        secs.append(([1.0, w5 / p["q5"], w5 * w5], [1.0, w6 / p["q6"], w6 * w6]))  # upward step
    return secs


def analog_response(f_hz, weighting: str = "Wk") -> np.ndarray:
    """|H(j 2 pi f)| of the analog weighting at frequencies ``f_hz`` [Hz]."""
    _check(weighting, MIN_FS_HZ)
    s = 2j * np.pi * np.asarray(f_hz, dtype=float)
    h = np.ones_like(s)
    for b, a in _sections(WEIGHTINGS[weighting]):
        h = h * np.polyval(b, s) / np.polyval(a, s)
    return np.abs(h)


def _bilinear_section(b, a, fs: float) -> np.ndarray:
    """Bilinear map s = 2 fs (1 - z^-1)/(1 + z^-1) of one biquad -> sos row [b0 b1 b2 1 a1 a2]."""
    k = 2.0 * fs

    def z_poly(c):
        c2, c1, c0 = c
        return np.array([c2 * k * k + c1 * k + c0, 2.0 * (c0 - c2 * k * k), c2 * k * k - c1 * k + c0])

    bz, az = z_poly(b), z_poly(a)
    return np.concatenate([bz / az[0], az / az[0]])


def weighting_sos(weighting: str = "Wk", fs: float = 1000.0) -> np.ndarray:
    """Digital second-order sections (n_sections x 6) of the weighting at ``fs`` [Hz], corners prewarped."""
    p = _check(weighting, fs)
    warped = dict(p)
    for k in ("f1", "f2", "f3", "f4", "f5", "f6"):
        if p[k] is not None:
            warped[k] = fs / math.pi * math.tan(math.pi * p[k] / fs)  # 2 fs tan(w / 2 fs), in Hz
    return np.array([_bilinear_section(b, a, fs) for b, a in _sections(warped)])


def digital_response(f_hz, weighting: str = "Wk", fs: float = 1000.0) -> np.ndarray:
    """|H(e^{j 2 pi f / fs})| of the discretised weighting."""
    from scipy.signal import sosfreqz

    _, h = sosfreqz(weighting_sos(weighting, fs), worN=np.asarray(f_hz, dtype=float), fs=fs)
    return np.abs(h)


def weight(accel, fs: float, weighting: str = "Wk") -> np.ndarray:
    """Weighted acceleration [m/s^2], same shape as ``accel`` (time on the last axis), zero initial state."""
    from scipy.signal import sosfilt

    x = np.asarray(accel, dtype=float)
    if not np.all(np.isfinite(x)):
        raise ValueError("accel must be finite")
    return sosfilt(weighting_sos(weighting, fs), x, axis=-1)


class StreamingFilter:
    """The same weighting as :func:`weight`, one sample at a time for a batch of ``n`` signals.

    Transposed direct form II per section; ``step(x)`` takes an array (n,) and
    returns the weighted sample (n,). ``reset(mask)`` zeroes the state of the
    selected signals.
    """

    def __init__(self, n: int, fs: float, weighting: str = "Wk"):
        self.sos = weighting_sos(weighting, fs)
        self.state = np.zeros((self.sos.shape[0], 2, int(n)))

    def reset(self, mask=None) -> None:
        if mask is None:
            self.state[...] = 0.0
        else:
            self.state[:, :, np.asarray(mask)] = 0.0

    def step(self, x) -> np.ndarray:
        y = np.asarray(x, dtype=float).copy()
        for i, (b0, b1, b2, _, a1, a2) in enumerate(self.sos):
            s = self.state[i]
            out = b0 * y + s[0]
            s[0] = b1 * y - a1 * out + s[1]
            s[1] = b2 * y - a2 * out
            y = out
        return y


# --- metrics ---------------------------------------------------------------------------
#: ISO 2631-1 Annex C: comfort reactions to a_w [m/s^2] in public transport (the bands overlap).
COMFORT_CLASSES = (
    (0.0, 0.315, "not uncomfortable"),
    (0.315, 0.63, "a little uncomfortable"),
    (0.5, 1.0, "fairly uncomfortable"),
    (0.8, 1.6, "uncomfortable"),
    (1.25, 2.5, "very uncomfortable"),
    (2.0, math.inf, "extremely uncomfortable"),
)


def comfort_reaction(a_w_rms: float) -> str:
    """Annex C reaction(s) for an overall weighted rms [m/s^2]; overlapping bands joined by ' / '."""
    return " / ".join(name for lo, hi, name in COMFORT_CLASSES if lo <= a_w_rms < hi)


def running_rms(a_w, fs: float, tau_s: float = 1.0) -> np.ndarray:
    """ISO 2631-1 6.3.1 running rms with a rectangular window of ``tau_s`` [s] ending at each sample."""
    x2 = np.asarray(a_w, dtype=float) ** 2
    n = max(1, round(tau_s * fs))
    c = np.concatenate([np.zeros((*x2.shape[:-1], 1)), np.cumsum(x2, axis=-1)], axis=-1)
    idx = np.arange(1, x2.shape[-1] + 1)
    lo = np.maximum(idx - n, 0)
    return np.sqrt((c[..., idx] - c[..., lo]) / n)


def summary(accel, fs: float, weighting: str = "Wk", discard_s: float = 0.0) -> dict:
    """Metrics of the weighted acceleration of one signal ``accel`` [m/s^2] sampled at ``fs`` [Hz].

    The filter runs over the whole signal; the metrics skip its first
    ``discard_s`` [s] (the filter's start-up transient, or a run-in).
    Keys: ``rms`` [m/s^2], ``peak`` [m/s^2], ``crest_factor`` [-], ``vdv`` [m/s^1.75],
    ``mtvv`` [m/s^2] (maximum 1 s running rms), ``comfort`` (Annex C).
    """
    a = weight(accel, fs, weighting)
    k0 = round(discard_s * fs) if math.isfinite(discard_s) and discard_s >= 0 else -1
    if a.ndim != 1 or not (0 <= k0 <= a.size - 2):
        raise ValueError(
            f"summary takes one 1-D signal and 0 <= discard_s < its duration ({a.shape[-1] / fs:g} s), "
            f"got shape {a.shape}, discard_s={discard_s!r}"
        )
    a = a[k0:]
    rms = float(np.sqrt(np.mean(a * a)))
    peak = float(np.max(np.abs(a)))
    return {
        "rms": rms,
        "peak": peak,
        "crest_factor": peak / rms if rms > 0 else float("nan"),
        "vdv": float(np.sum(a**4) / fs) ** 0.25,
        "mtvv": float(np.max(running_rms(a, fs))),
        "comfort": comfort_reaction(rms),
    }
