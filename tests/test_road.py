import itertools

import numpy as np
import pytest
from scipy.signal import welch

from nss_gym import road


@pytest.mark.parametrize("road_class", ["A", "D"])
def test_welch_psd_matches_the_iso_class_within_10pct(road_class):
    c = road.iso8608_constants(road_class)
    dx = 0.025
    z = road.generate_profile(200_000, dx, c, np.random.default_rng(7), n_tracks=8)
    f, p = welch(z, fs=1 / dx, nperseg=2**13, axis=-1)
    p = p.mean(axis=0)
    edges = np.geomspace(0.05, 2.0, 11)  # ten bands over ISO 8608's range that matters here
    for lo, hi in itertools.pairwise(edges):
        band = (f >= lo) & (f < hi)
        ratio = p[band].mean() / road.sayers_psd(f[band], c).mean()
        assert abs(ratio - 1) < 0.10, (lo, hi, ratio)


def test_class_constants_follow_iso8608():
    assert road.GD_N0["A"] == pytest.approx(16e-6) and road.GD_N0["D"] == pytest.approx(1024e-6)
    c = road.iso8608_constants("C")
    assert c.slope == pytest.approx((2 * np.pi * 0.1) ** 2 * 256e-6)
    assert road.sayers_psd(0.1, c) == pytest.approx(256e-6)
    assert road.sayers_psd(0.2, c) == pytest.approx(256e-6 / 4)  # waviness 2


def test_rear_wheels_see_the_front_profile_delayed():
    fs, v_kmh, w = 1000.0, 72.0, 2.5  # 20 m/s: the delay is 125 samples exactly
    z = road.random_road("B", v_kmh, 2.0, fs, w, np.random.default_rng(3))
    lag = round(w / (v_kmh / 3.6) * fs)
    np.testing.assert_allclose(z[lag:, 2], z[:-lag, 0], atol=1e-12)
    np.testing.assert_allclose(z[lag:, 3], z[:-lag, 1], atol=1e-12)
    assert np.corrcoef(z[:, 0], z[:, 1])[0, 1] < 0.9  # independent tracks by default


def test_correlated_tracks_option():
    z = road.random_road("B", 72.0, 2.0, 1000.0, 2.5, np.random.default_rng(3), track_correlation=1.0)
    np.testing.assert_allclose(z[:, 0], z[:, 1])


def test_bump_forms():
    h, length = road.BUMP_HEIGHT_M, road.BUMP_LENGTH_M
    assert road.bump_elevation(length / 4) == pytest.approx(h)  # literal Eq 17: a hump of length L/2
    assert road.bump_elevation(length * 0.6) == 0.0
    assert road.bump_elevation(length / 2, form="full-length") == pytest.approx(h)
    assert road.bump_elevation(length * 0.6, form="full-length") > 0
    assert road.bump_elevation(-0.1) == 0.0
    z = road.bump_road(36.0, 2.0, 1000.0, 2.5)
    first = np.argmax(z[:, 0] > 0)
    first_rear = np.argmax(z[:, 2] > 0)
    assert (first_rear - first) == pytest.approx(250, abs=1)  # W / v = 2.5 m / 10 m/s


@pytest.mark.parametrize("bad", ["I", "a1", 3, None])
def test_bad_class_raises(bad):
    with pytest.raises(ValueError, match="A, B, C, D, E, F, G, H"):
        road.iso8608_constants(bad)


def test_bad_speed_and_scale_raise():
    with pytest.raises(ValueError, match=r"\[1, 200\] km/h"):
        road.random_road("A", 0.0, 1.0, 1000.0, 2.5, np.random.default_rng(0))
    with pytest.raises(ValueError, match=r"\[0.5, 2\]"):
        road.iso8608_constants("A", scale=3.0)
    with pytest.raises(ValueError, match="form"):
        road.bump_elevation(0.1, form="square")


@pytest.mark.parametrize("road_class, speed_kmh", [("A", 120.0), ("D", 70.0)])
def test_a_shorter_road_is_the_prefix_of_a_longer_one_with_the_same_seed(road_class, speed_kmh):
    """eval.py's 60 s cells are the first minute of its 120 s cells: the same road, not another realisation."""
    short = road.random_road(road_class, speed_kmh, 60.0, 1000.0, 2.559, np.random.default_rng((2020, 3, 0)))
    long = road.random_road(road_class, speed_kmh, 120.0, 1000.0, 2.559, np.random.default_rng((2020, 3, 0)))
    np.testing.assert_array_equal(short, long[: short.shape[0]])
    other = road.random_road(road_class, speed_kmh, 60.0, 1000.0, 2.559, np.random.default_rng((2020, 3, 1)))
    assert not np.allclose(other, short)


def taken_in_pieces(stream: road.RoadStream, n: int, seed: int) -> np.ndarray:
    """Wheel inputs [0, n) of ``stream``, taken in windows of random sizes (1-2999 samples)."""
    sizes = np.random.default_rng(seed)
    parts, a = [], 0
    while a < n:
        b = min(n, a + int(sizes.integers(1, 3000)))
        parts.append(stream.take(a, b))
        a = b
    return np.concatenate(parts)


@pytest.mark.parametrize(("road_class", "speed_kmh", "bump_at_s"), [("A", 120.0, None), ("D", 60.0, 3.3),
                                                                     ("H", 20.0, None), ("C", 200.0, 0.5)])  # fmt: skip
def test_a_road_stream_is_the_whole_road_taken_in_pieces(road_class, speed_kmh, bump_at_s):
    """RoadStream, taken in windows of random sizes, gives random_road (plus the bump) bit for bit."""
    n = 20001
    full = road.random_road(road_class, speed_kmh, 20.0, 1000.0, 2.6, np.random.default_rng(7))
    if bump_at_s is not None:
        full = full + road.bump_road(speed_kmh, 20.0, 1000.0, 2.6, lead_s=bump_at_s)
    stream = road.RoadStream(road_class, speed_kmh, n, 1000.0, 2.6, np.random.default_rng(7), bump_at_s=bump_at_s)
    np.testing.assert_array_equal(taken_in_pieces(stream, n, seed=1), full[:n])
    with pytest.raises(ValueError, match="take needs"):
        stream.take(0, 10)  # a stream does not go back


@pytest.mark.parametrize("ring_len", [4096 + 300, 4096 + 2500])
def test_a_road_stream_with_a_ring_is_the_whole_road_taken_in_pieces(ring_len):
    """In ring mode (its tracks kept in a 2 x R array, as a windowed core's plants keep them) a stream gives
    random_road bit for bit, takes longer than the ring holds included (made in parts); the ring holds the tracks
    drawn last, which the compiled window move reads in place."""
    n = 20001
    full = road.random_road("D", 60.0, 20.0, 1000.0, 2.6, np.random.default_rng(7))
    ring = np.full((2, ring_len), np.nan)
    stream = road.RoadStream("D", 60.0, n, 1000.0, 2.6, np.random.default_rng(7), ring=ring)
    np.testing.assert_array_equal(taken_in_pieces(stream, n, seed=2), full[:n])
    tracks = road.generate_profile(stream.drawn, stream.dx, road.iso8608_constants("D"), np.random.default_rng(7), 2)
    last = np.arange(stream.drawn - ring_len, stream.drawn)
    np.testing.assert_array_equal(ring[:, last % ring_len], tracks[:, last])
    with pytest.raises(ValueError, match="ring must be 2 x R"):
        road.RoadStream("D", 60.0, n, 1000.0, 2.6, np.random.default_rng(7), ring=np.zeros((2, 4096)))


@pytest.mark.parametrize(
    "constants",
    [road.iso8608_constants("D"), road.SayersConstants(elevation=1e-7, slope=2e-6, acceleration=5e-7)],
    ids=["class D (the slope noise alone)", "all three noises (0, 1 and 2 integrators)"],
)
def test_rings_drawn_by_the_compiled_kernel_are_the_rings_drawn_by_numpy_and_scipy(constants):
    """kernel.draw_rings, which a windowed env core draws its plants' blocks of noise with (a batch of plants, over
    the threads), gives each plant the tracks, the integrators' states and the generator's state of numpy's
    normals through scipy's lfilter, bit for bit, as its stream would draw them; the stream, whose draw state
    the kernel moved on (RoadStream's ``state``), goes on from there as the other does."""
    from nss_gym import kernel

    if not kernel.HAVE_NUMBA:
        pytest.skip("numba not installed")
    k = kernel.compiled()
    n, r = 3, 4096 + 700
    zi, blocks, rings = np.zeros((n, road.MAX_NOISES, 2, 2, 1)), np.zeros(n, dtype=np.int64), np.full((n, 2, r), np.nan)
    speeds = (45.0, 60.0, 50.0)
    batch = [road.RoadStream("D", v, 10**6, 1000.0, 2.6, np.random.default_rng(11 + i), constants=constants,
                             ring=rings[i], state=(zi[i], blocks[i : i + 1]))
             for i, v in enumerate(speeds)]  # fmt: skip
    alone = [road.RoadStream("D", v, 10**6, 1000.0, 2.6, np.random.default_rng(11 + i), constants=constants,
                             ring=np.full((2, r), np.nan)) for i, v in enumerate(speeds)]  # fmt: skip
    scale, stages, pole = (np.stack(x) for x in zip(*(s.noise_rows() for s in batch), strict=True))
    n_noises = np.array([len(s.noises) for s in batch])
    dx = np.array([s.dx for s in batch])
    gens = kernel.call(k.generator_list, np.random.default_rng(0), n)
    for i, s in enumerate(batch):
        kernel.call(k.set_generator, gens, i, s.rng)
    space = np.empty((2, 2, road.NOISE_BLOCK))  # two threads' rows, whatever numba runs
    for rows, blocks_more in (([0, 2], [1, 2]), ([1, 2], [3, 1])):  # plant 2 draws two blocks, then one
        rows = np.array(rows)
        need = np.array(
            [batch[i].drawn + (m - 1) * road.NOISE_BLOCK + 1 for i, m in zip(rows, blocks_more, strict=True)]
        )
        kernel.call(k.draw_rings, gens, rows, need, blocks, n_noises, scale, stages, zi, pole, dx, rings, space)
        for i, j in zip(rows, need, strict=True):
            alone[i].draw_until(int(j))
        for i in range(n):
            np.testing.assert_array_equal(rings[i], alone[i].ring)
            assert batch[i].drawn == alone[i].drawn and batch[i].next_state == alone[i].next_state
            for z1, z0 in zip(batch[i].next_zi, alone[i].next_zi, strict=True):
                np.testing.assert_array_equal(z1, z0)
    assert [s.drawn // road.NOISE_BLOCK for s in batch] == [1, 3, 3] and not np.isnan(rings[1:]).any()
    for s in (*batch, *alone):  # on in Python from where the kernel left them
        s.draw_until(s.drawn + 1)
    for i in range(n):
        np.testing.assert_array_equal(rings[i], alone[i].ring)
    assert sorted(k for _, k in alone[0].noises) == ([1] if constants.elevation == 0 else [0, 1, 2])
