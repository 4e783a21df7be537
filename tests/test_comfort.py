from importlib import resources

import numpy as np
import pytest

from nss_gym import comfort


def wk_table():
    with resources.files("nss_gym").joinpath("data/iso2631-1_wk_table.csv").open() as fh:
        t = np.loadtxt(fh, delimiter=",", comments="#")
    return t[:, 0], t[:, 1]


def test_analog_wk_matches_the_standards_table():
    f, w = wk_table()
    assert f[0] == 0.5 and f[-1] == 80.0
    # the table is rounded to 3 digits (<= 0.4% at its smallest entry)
    np.testing.assert_allclose(comfort.analog_response(f), w, rtol=0.005)


def test_digital_wk_at_1khz_keeps_the_gain_to_80hz():
    f, w = wk_table()
    np.testing.assert_allclose(comfort.digital_response(f, fs=1000.0), w, rtol=0.02)


def test_weighted_sine_has_the_table_gain():
    fs, f0 = 1000.0, 4.0
    t = np.arange(0, 20, 1 / fs)
    aw = comfort.weight(np.sin(2 * np.pi * f0 * t), fs)
    steady = aw[t > 10]
    assert np.sqrt(np.mean(steady**2)) == pytest.approx(0.967 / np.sqrt(2), rel=0.01)


def test_streaming_equals_batch():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(3, 2000))
    batch = comfort.weight(x, 1000.0)
    sf = comfort.StreamingFilter(3, 1000.0)
    stream = np.stack([sf.step(x[:, k]) for k in range(x.shape[1])], axis=1)
    np.testing.assert_allclose(stream, batch, rtol=1e-10, atol=1e-12)
    sf.reset(np.array([True, False, False]))
    assert np.all(sf.state[:, :, 0] == 0) and np.any(sf.state[:, :, 1] != 0)


def test_wd_is_available_and_differs():
    f = np.array([1.0, 8.0])
    wd = comfort.analog_response(f, "Wd")
    assert wd[0] == pytest.approx(1.0, abs=0.05) and wd[1] < 0.3  # Wd: flat to 2 Hz, falling after


def test_summary_metrics_of_a_sine():
    fs, f0, dur = 1000.0, 6.3, 30.0
    t = np.arange(0, dur, 1 / fs)
    s = comfort.summary(np.sin(2 * np.pi * f0 * t), fs, discard_s=5.0)
    a = 1.054  # Wk at 6.3 Hz
    assert s["rms"] == pytest.approx(a / np.sqrt(2), rel=0.01)
    assert s["peak"] == pytest.approx(a, rel=0.02)
    assert s["crest_factor"] == pytest.approx(np.sqrt(2), rel=0.02)
    assert s["vdv"] == pytest.approx((3 / 8 * a**4 * (dur - 5.0)) ** 0.25, rel=0.01)  # mean of sin^4 = 3/8
    assert s["mtvv"] == pytest.approx(a / np.sqrt(2), rel=0.02)
    assert s["comfort"] == "fairly uncomfortable"  # 0.745 m/s^2: in 0.5-1, below 0.8


def test_comfort_classes():
    assert comfort.comfort_reaction(0.2) == "not uncomfortable"
    assert comfort.comfort_reaction(0.55) == "a little uncomfortable / fairly uncomfortable"
    assert comfort.comfort_reaction(0.9) == "fairly uncomfortable / uncomfortable"
    assert comfort.comfort_reaction(3.0) == "extremely uncomfortable"


def test_bad_input_raises():
    with pytest.raises(ValueError, match="250"):
        comfort.weight(np.zeros(10), 100.0)
    with pytest.raises(ValueError, match="Wd"):
        comfort.weight(np.zeros(10), 1000.0, weighting="Wb")
    with pytest.raises(ValueError, match="finite"):
        comfort.weight(np.array([0.0, np.nan]), 1000.0)
    with pytest.raises(ValueError, match="discard_s"):
        comfort.summary(np.zeros(1000), 1000.0, discard_s=2.0)
