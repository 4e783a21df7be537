"""Road excitation: ISO 8608 random profiles by the Sayers procedure (Eq 16) and the speed bump (Eq 17).

Units: distance in m, wavenumber n in cycles/m, displacement PSD G_d in
m^2/(cycles/m) = m^3, one-sided, as in ISO 8608.

ISO 8608 and Eq 16
------------------
ISO 8608 classes the displacement PSD as G_d(n) = G_d(n0) (n/n0)^-w with
n0 = 0.1 cycles/m, waviness w = 2, and G_d(n0) = 16e-6 m^3 for class A,
quadrupling per class (B 64e-6, C 256e-6, D 1024e-6 ... H 262144e-6); each
class spans a factor 2 either side of that geometric mean. Sayers' model
(Eq 16) is G(n) = S_e + S_s/(2 pi n)^2 + S_a/(2 pi n)^4: white elevation,
slope and acceleration noises, the second integrated once and the third twice.
For waviness 2 the slope term alone matches: S_s = (2 pi n0)^2 G_d(n0),
S_e = S_a = 0. A ``scale`` factor (within ISO's [0.5, 2] band) and nonzero
S_e, S_a are left to the calibration (:mod:`nss_gym.calibrate`).

Discretisation and drift
------------------------
The profile is made on a grid of spacing dx (= speed / plant rate): white
noises of variance S/(2 dx) (a one-sided PSD S), integrated by leaky
integrators y[k+1] = a y[k] + dx u[k] with a = exp(-2 pi n_c dx). The leak
keeps the random walk from drifting without bound; its corner
n_c = 0.005 cycles/m (200 m wavelength, 0.1-0.17 Hz at the paper's speeds) is
below ISO 8608's lowest band (0.011 cycles/m) and far below the car's modes,
and lowers the PSD by < 1% above 0.05 cycles/m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

N0 = 0.1  #: ISO 8608 reference wavenumber [cycles/m]
CLASSES = "ABCDEFGH"
#: ISO 8608 G_d(n0) class means [m^3].
GD_N0 = {c: 16e-6 * 4.0**i for i, c in enumerate(CLASSES)}
#: Travelling speeds of the paper's road study, §4.1 [km/h].
PAPER_SPEEDS_KMH = {"A": 120.0, "B": 100.0, "C": 90.0, "D": 70.0}
DRIFT_CUTOFF = 0.005  #: leaky-integrator corner [cycles/m]
#: Amplitude factor on G_d(n0) of the paper's four roads, FITTED to Table 2's conventional-seat rms on the
#: calibration roads (``python -m nss_gym.calibrate``, step 2; ISO 8608 allows [0.5, 2]). All below 1: the
#: paper's roads are on the smooth side of each class, and B sits on ISO's bound (the conventional seat, with
#: its guide friction, is then 12-20% rougher there than Table 2 says).
PAPER_ROAD_SCALE = {"A": 0.5539, "B": 0.5000, "C": 0.6427, "D": 0.5478}
#: Speed bump of §4.2, Eq 17.
BUMP_HEIGHT_M = 0.070
BUMP_LENGTH_M = 1.500
#: Speeds of the paper's bump study, §4.2 and Table 3 [km/h].
BUMP_SPEEDS_KMH = (30.0, 40.0, 50.0)
BUMP_FORMS = ("literal", "full-length")


def check_class(road_class: str) -> str:
    if not isinstance(road_class, str) or road_class.upper() not in CLASSES:
        raise ValueError(f"road_class must be one of {', '.join(CLASSES)} (ISO 8608), got {road_class!r}")
    return road_class.upper()


def check_speed(speed_kmh: float) -> float:
    v = float(speed_kmh)
    if not (np.isfinite(v) and 1.0 <= v <= 200.0):
        raise ValueError(f"speed_kmh must be within [1, 200] km/h, got {speed_kmh!r}")
    return v


@dataclass(frozen=True)
class SayersConstants:
    """Constants of Eq 16. S_e [m^3], S_s [m], S_a [1/m] (one-sided, per cycles/m)."""

    elevation: float = 0.0
    slope: float = 0.0
    acceleration: float = 0.0

    def __post_init__(self) -> None:
        for name in ("elevation", "slope", "acceleration"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"SayersConstants.{name} must be finite and >= 0, got {v}")


def iso8608_constants(road_class: str, scale: float = 1.0) -> SayersConstants:
    """Waviness-2 Sayers constants of an ISO 8608 class: S_s = (2 pi n0)^2 G_d(n0) * scale."""
    c = check_class(road_class)
    if not (np.isfinite(scale) and 0.5 <= scale <= 2.0):
        raise ValueError(f"scale must be within [0.5, 2] (ISO 8608's band around a class mean), got {scale}")
    return SayersConstants(slope=(2.0 * np.pi * N0) ** 2 * GD_N0[c] * scale)


def sayers_psd(n, c: SayersConstants):
    """Eq 16: one-sided displacement PSD G_d(n) [m^3] at wavenumbers ``n`` [cycles/m]."""
    w = 2.0 * np.pi * np.asarray(n, dtype=float)
    return c.elevation + c.slope / w**2 + c.acceleration / w**4


def _leak_pole(dx: float) -> float:
    """The leaky integrators' pole a = exp(-2 pi n_c dx) [-], n_c = DRIFT_CUTOFF, at sample spacing dx [m]."""
    return float(np.exp(-2.0 * np.pi * DRIFT_CUTOFF * dx))


def _leaky_integral(u: np.ndarray, dx: float) -> np.ndarray:
    """y[k+1] = a y[k] + dx u[k] along the last axis, y[0] = 0 (a: :func:`_leak_pole`)."""
    from scipy.signal import lfilter

    y = lfilter([0.0, dx], [1.0, -_leak_pole(dx)], u, axis=-1)
    return y


#: Samples per block of white noise drawn from the generator (see :func:`generate_profile`).
NOISE_BLOCK = 4096


def _white_noise(rng: np.random.Generator, n_noises: int, n_tracks: int, n_samples: int) -> np.ndarray:
    """Unit white noises (n_noises, n_tracks, n_samples), drawn in blocks of :data:`NOISE_BLOCK` samples, every
    noise and track of a block before the next block: sample k of each noise depends on the generator and k
    alone, so a longer road extends a shorter one with the same seed (its prefix)."""
    n_blocks = -(-n_samples // NOISE_BLOCK)
    u = rng.standard_normal((n_blocks, n_noises, n_tracks, NOISE_BLOCK))
    return u.transpose(1, 2, 0, 3).reshape(n_noises, n_tracks, n_blocks * NOISE_BLOCK)[..., :n_samples]


def generate_profile(n_samples: int, dx: float, c: SayersConstants, rng: np.random.Generator, n_tracks: int = 1):
    """Random elevation profile(s) [m], shape (n_tracks, n_samples), spacing ``dx`` [m] (Eq 16).

    The first k samples do not depend on ``n_samples`` (the noises are drawn in blocks, the integrators are
    causal): a 60 s road is the first minute of the 120 s road of the same seed.
    """
    if n_samples < 2 or not (np.isfinite(dx) and dx > 0):
        raise ValueError(f"need n_samples >= 2 and dx > 0, got {n_samples}, {dx}")
    used = [(name, s) for name, s in (("e", c.elevation), ("s", c.slope), ("a", c.acceleration)) if s > 0]
    z = np.zeros((n_tracks, n_samples))
    if not used:
        return z
    u = _white_noise(rng, len(used), n_tracks, n_samples)
    for (name, s), w in zip(used, u, strict=True):
        w = w * np.sqrt(s / (2 * dx))
        if name == "e":
            z += w
        elif name == "s":
            z += _leaky_integral(w, dx)
        else:
            z += _leaky_integral(_leaky_integral(w, dx), dx)
    return z


def wheel_inputs_from_tracks(tracks: np.ndarray, dx: float, n_steps: int, wheelbase_m: float) -> np.ndarray:
    """Four wheel inputs (n_steps, 4) [m], order fl, fr, rl, rr, from left/right tracks sampled at ``dx``.

    The front axle is ``wheelbase_m`` ahead: at step k the front wheels are at
    x = k dx + W and the rear at x = k dx, so the rear sees the front profile
    delayed by W / v (linear interpolation for a fractional shift).
    """
    x = np.arange(n_steps) * dx
    grid = np.arange(tracks.shape[-1]) * dx
    if grid[-1] < x[-1] + wheelbase_m:
        raise ValueError("tracks too short for n_steps plus the wheelbase")
    left, right = tracks[0], tracks[1]
    out = np.empty((n_steps, 4))
    out[:, 0] = np.interp(x + wheelbase_m, grid, left)
    out[:, 1] = np.interp(x + wheelbase_m, grid, right)
    out[:, 2:] = tracks[:, :n_steps].T  # the rear wheels sit on the grid points (what np.interp returns there)
    return out


def front_reach(wheelbase_m, dx_m):
    """Track samples the front wheels read beyond the rear's, plus the two the interpolation needs at the end:
    ceil(W / dx) + 2 (an int64, or an array of them for an array of spacings ``dx_m`` [m])."""
    return np.ceil(wheelbase_m / np.asarray(dx_m)).astype(np.int64) + 2


def random_road(
    road_class: str,
    speed_kmh: float,
    duration_s: float,
    fs_hz: float,
    wheelbase_m: float,
    rng: np.random.Generator,
    *,
    constants: SayersConstants | None = None,
    track_correlation: float = 0.0,
) -> np.ndarray:
    """Wheel inputs (n, 4) [m] at ``fs_hz`` for an ISO 8608 road driven at ``speed_kmh``.

    ``track_correlation`` in [0, 1]: 0 gives independent left and right tracks
    (the default), 1 identical ones; between, right = rho left + sqrt(1 - rho^2) other.
    """
    check_class(road_class)
    v = check_speed(speed_kmh) / 3.6
    if not (0.0 <= track_correlation <= 1.0):
        raise ValueError(f"track_correlation must be within [0, 1], got {track_correlation}")
    c = constants if constants is not None else iso8608_constants(road_class)
    dx = v / fs_hz
    n_steps = round(duration_s * fs_hz) + 1
    n_track = n_steps + int(front_reach(wheelbase_m, dx))
    tracks = generate_profile(n_track, dx, c, rng, n_tracks=2)
    rho = track_correlation
    tracks[1] = rho * tracks[0] + np.sqrt(1.0 - rho * rho) * tracks[1]
    return wheel_inputs_from_tracks(tracks, dx, n_steps, wheelbase_m)


def bump_elevation(x, height_m: float = BUMP_HEIGHT_M, length_m: float = BUMP_LENGTH_M, form: str = "literal"):
    """Eq 17 as a function of the distance x [m] past the bump's start.

    ``literal``: z_0 = H sin^2(2 pi x / L) over its first hump, 0 <= x <= L/2 (what
    Eq 17 says, with v t = x); ``full-length``: H sin^2(pi x / L) over 0 <= x <= L,
    a bump of the stated length L.
    """
    x = np.asarray(x, dtype=float)
    span = bump_span_m(length_m, form)
    k = 2.0 * np.pi / length_m if form == "literal" else np.pi / length_m
    return np.where((x >= 0) & (x <= span), height_m * np.sin(k * x) ** 2, 0.0)


def bump_span_m(length_m: float = BUMP_LENGTH_M, form: str = "literal") -> float:
    """How far the bump of :func:`bump_elevation` reaches [m]: its first hump, L/2 (``literal``), or L."""
    if form not in BUMP_FORMS:
        raise ValueError(f"form must be one of {BUMP_FORMS}, got {form!r}")
    return length_m / 2.0 if form == "literal" else length_m


def bump_road(
    speed_kmh: float, duration_s: float, fs_hz: float, wheelbase_m: float, *, lead_s: float = 0.5, form: str = "literal"
) -> np.ndarray:
    """Wheel inputs (n, 4) [m]: both front wheels meet the bump at ``lead_s``, the rear W/v later."""
    v = check_speed(speed_kmh) / 3.6
    t = np.arange(round(duration_s * fs_hz) + 1) / fs_hz
    front = bump_elevation(v * (t - lead_s), form=form)
    rear = bump_elevation(v * (t - lead_s) - wheelbase_m, form=form)
    return np.stack([front, front, rear, rear], axis=-1)


#: Samples of a track a :class:`RoadStream` regenerates at a time (a divisor of :data:`NOISE_BLOCK`).
PIECE = 512
#: Noises a :class:`RoadStream` draws at most (elevation, slope and acceleration: :func:`iso8608_constants`).
MAX_NOISES = 3


class RoadStream:
    """The wheel inputs of :func:`random_road` (plus an Eq 17 bump), produced a window at a time as a plant
    drives, equal sample for sample to the whole road of the same seed, without holding the road.

    ``take(a, b)`` returns wheel inputs [a, b) (b <= ``n_samples``), shape (b - a, 4) [m]; successive calls must
    not go back (``a`` never below the last call's). How: the profile noise is drawn in blocks of
    :data:`NOISE_BLOCK` samples per track (:func:`_white_noise`) and the integrators are causal, so when the
    stream first reaches a block it draws it once, keeping the generator's state and the integrators' state
    at the start of every :data:`PIECE` samples of each track; a piece is then regenerated from them when a
    window needs it. Memory per plant is those states (a few kB), whatever the road's length;
    ``cache_blocks`` keeps the block's tracks too (64 kB a plant), so that a window costs no regeneration.
    ``ring`` (2 x R float64, R > NOISE_BLOCK): the tracks are kept there instead, sample j at column j % R, each
    block written once when drawn (no states kept, nothing regenerated); a take may then span at most
    R - NOISE_BLOCK track samples (:meth:`track_end`), and the ring's owner can read the tracks in place
    (a batch of plants' rings, :func:`nss_gym.kernel.fill_windows`). ``state`` (ring mode): arrays the stream
    keeps its draw state in, (3 x 2 x 2 x 1) for the integrators' states (noise, stage, track) and (1,) for the
    blocks drawn, rows of its owner's, so that the owner can draw blocks into the ring itself
    (:func:`nss_gym.kernel.draw_rings`, with :meth:`noise_rows`). ``flat``: no roughness (the generator is not
    used). ``bump_at_s``: the front wheels meet the bump then (:func:`bump_road`).
    """

    def __init__(
        self,
        road_class: str,
        speed_kmh: float,
        n_samples: int,
        fs_hz: float,
        wheelbase_m: float,
        rng: np.random.Generator,
        *,
        constants: SayersConstants | None = None,
        flat: bool = False,
        bump_at_s: float | None = None,
        bump_form: str = "literal",
        cache_blocks: bool = False,
        ring: np.ndarray | None = None,
        state: tuple[np.ndarray, np.ndarray] | None = None,
    ):
        check_class(road_class)
        self.v = check_speed(speed_kmh) / 3.6
        self.fs, self.wheelbase, self.n_samples = float(fs_hz), float(wheelbase_m), int(n_samples)
        self.dx = self.v / self.fs
        c = constants if constants is not None else iso8608_constants(road_class)
        used = [] if flat else [(n, s) for n, s in (("e", c.elevation), ("s", c.slope), ("a", c.acceleration)) if s > 0]
        #: per noise: its scale sqrt(S / (2 dx)) and its integrators (0: elevation, 1: slope, 2: acceleration)
        self.noises = [(np.sqrt(s / (2 * self.dx)), {"e": 0, "s": 1, "a": 2}[n]) for n, s in used]
        self.rng = rng
        self.bump_at_s, self.bump_form = bump_at_s, bump_form
        self.cache_blocks = bool(cache_blocks)
        self.ring = ring
        if ring is not None:
            if ring.ndim != 2 or ring.shape[0] != 2 or ring.shape[1] <= NOISE_BLOCK:
                raise ValueError(f"ring must be 2 x R with R > {NOISE_BLOCK}, got {ring.shape}")
            if not self.noises:
                ring[:] = 0.0  # a flat road's tracks, for whoever reads the ring in place
        if state is not None and ring is None:
            raise ValueError("state is a ring-mode stream's: give ring too")
        zi, self._count = state if state is not None else (np.zeros((MAX_NOISES, 2, 2, 1)), np.zeros(1, np.int64))
        if zi.shape != (MAX_NOISES, 2, 2, 1) or self._count.shape != (1,):
            want = f"({MAX_NOISES} x 2 x 2 x 1, (1,))"
            raise ValueError(f"state must be {want} arrays, got {zi.shape}, {self._count.shape}")
        zi[:] = 0.0
        self._count[0] = 0
        #: the generator's state at the next block's start (none kept in ring mode: the generator's own is it, as
        #: nothing else draws from it), and the integrators' states there (next_zi: :meth:`relink`)
        self._next_state = rng.bit_generator.state if ring is None else None
        self.relink((zi, self._count))
        #: drawn blocks still needed: block -> (piece states [noise][track][piece], piece zi, tracks or None)
        self.blocks: dict[int, tuple] = {}
        self.last_a = 0

    def _filter(self, u: np.ndarray, scale: float, zi: np.ndarray) -> tuple[np.ndarray, list]:
        """One noise's contribution to both tracks (2 x n): its scaled white noise ``u`` through its integrators
        (_leaky_integral's, from states ``zi`` (stages x 2 x 1)); also each stage's output, whose sample j is the
        stage's state before sample j (b0 = 0: y[j] = z[j - 1] exactly), and the states after the last sample."""
        from scipy.signal import lfilter

        w = u * scale
        a = _leak_pole(self.dx)
        stages, zf = [], []
        for q in range(zi.shape[0]):
            w, z = lfilter([0.0, self.dx], [1.0, -a], w, axis=-1, zi=zi[q])
            stages.append(w)
            zf.append(z)
        return w, stages, zf

    def track_end(self, b: int) -> int:
        """The end (exclusive) of the track samples a take that ends at wheel input ``b`` reads: the front wheels
        read a wheelbase ahead of the rear."""
        return b + int(front_reach(self.wheelbase, self.dx))

    @property
    def next_block(self) -> int:
        """The next block to draw (the blocks drawn so far)."""
        return int(self._count[0])

    @property
    def next_state(self) -> dict:
        """The generator's state at the next block's start."""
        return self.rng.bit_generator.state if self.ring is not None else self._next_state

    @property
    def drawn(self) -> int:
        """Track samples drawn so far (whole blocks)."""
        return self.next_block * NOISE_BLOCK

    def noise_rows(self) -> tuple[np.ndarray, np.ndarray, float]:
        """Each noise's scale sqrt(S / (2 dx)) and integrators (0, 1 or 2), padded to :data:`MAX_NOISES` with
        unused rows, and the integrators' pole: what :func:`nss_gym.kernel.draw_rings` draws this stream's blocks
        with."""
        scale, stages = np.zeros(MAX_NOISES), np.zeros(MAX_NOISES, dtype=np.int64)
        for j, (sc, k) in enumerate(self.noises):
            scale[j], stages[j] = sc, k
        return scale, stages, _leak_pole(self.dx)

    def relink(self, state: tuple[np.ndarray, np.ndarray]) -> None:
        """Keep the draw state in ``state`` ((MAX_NOISES x 2 x 2 x 1) integrators' states, (1,) blocks drawn): at
        construction, and again for a ring-mode stream unpickled beside its owner's arrays, which hold it."""
        zi, self._count = state
        self.next_zi = [zi[j, :k] for j, (_, k) in enumerate(self.noises)]  # noise j: stage x track x 1

    def draw_until(self, j: int) -> None:
        """Draw blocks until track samples [0, j) are drawn (held in the ring, in ring mode)."""
        while self.noises and self.next_block * NOISE_BLOCK < j:
            self._draw_block()

    def _draw_block(self) -> None:
        """Draw the next block once, keeping the generator's state at each piece's start per track, and each
        integrator's state there (and the block's tracks, if caching; only the tracks, into the ring, in ring
        mode). :func:`nss_gym.kernel.draw_rings` draws a ring-mode block to the same bits."""
        b, rng = self.next_block, self.rng
        if self.ring is None:  # (pieces regenerated since moved the generator on; a ring's draws alone move it)
            rng.bit_generator.state = self._next_state
        n_pieces = NOISE_BLOCK // PIECE
        kept, tracks = [], np.zeros((2, NOISE_BLOCK))
        for k, (scale, _) in enumerate(self.noises):
            states = [[None] * n_pieces for _ in range(2)]
            if self.cache_blocks or self.ring is not None:  # tracks kept: no piece will be regenerated, no state needed
                u = rng.standard_normal((2, NOISE_BLOCK))  # _white_noise's order: track 0's block, then track 1's
            else:
                u = np.empty((2, NOISE_BLOCK))
                for t in range(2):
                    for p in range(n_pieces):
                        states[t][p] = rng.bit_generator.state
                        u[t, p * PIECE : (p + 1) * PIECE] = rng.standard_normal(PIECE)
            zi = self.next_zi[k]
            w, stages, zf = self._filter(u, scale, zi)
            if self.ring is None:  # the integrators' states at each piece's start (a ring keeps none)
                starts = [np.concatenate([zi[q][:, :, None], y[:, PIECE::PIECE, None]], axis=1) for q, y in
                          enumerate(stages)]  # fmt: skip
                kept.append((states, np.stack(starts) if starts else np.zeros((0, 2, n_pieces, 1))))
            if zf:  # in place: the states may be rows of the owner's arrays (``state``)
                self.next_zi[k][...] = np.stack(zf)
            tracks += w
        if self.ring is not None:  # columns (b NOISE_BLOCK + j) % R, as two slices where it wraps
            r = self.ring.shape[1]
            s0 = b * NOISE_BLOCK % r
            first = min(NOISE_BLOCK, r - s0)
            self.ring[:, s0 : s0 + first] = tracks[:, :first]
            self.ring[:, : NOISE_BLOCK - first] = tracks[:, first:]
        else:
            self.blocks[b] = (kept, tracks if self.cache_blocks else None)
            self._next_state = rng.bit_generator.state
        self._count[0] = b + 1

    def _run(self, b: int, p0: int, p1: int) -> np.ndarray:
        """Pieces p0 .. p1 of block ``b``, both tracks (2 x (p1 - p0) PIECE), regenerated from the kept states."""
        kept, tracks = self.blocks[b]
        if tracks is not None:
            return tracks[:, p0 * PIECE : p1 * PIECE]
        z = np.zeros((2, (p1 - p0) * PIECE))
        u = np.empty_like(z)
        for (scale, _), (states, starts) in zip(self.noises, kept, strict=True):
            for t in range(2):
                self.rng.bit_generator.state = states[t][p0]
                u[t] = self.rng.standard_normal(u.shape[1])
            z += self._filter(u, scale, starts[:, :, p0])[0]
        return z

    def _tracks(self, j0: int, j1: int) -> np.ndarray:
        """Track samples [j0, j1) (2, j1 - j0); blocks before j0's are let go (no later call goes back)."""
        if not self.noises:
            return np.zeros((2, j1 - j0))
        if self.ring is not None:
            r = self.ring.shape[1]
            if j1 - j0 > r - NOISE_BLOCK:
                raise ValueError(f"a take of {j1 - j0} track samples is more than this ring holds ({r - NOISE_BLOCK})")
            self.draw_until(j1)
            return self.ring[:, np.arange(j0, j1) % r]
        for b in [b for b in self.blocks if b < j0 // NOISE_BLOCK]:
            del self.blocks[b]
        while self.next_block * NOISE_BLOCK < j1:
            self._draw_block()
        per = NOISE_BLOCK // PIECE
        q0, q1 = j0 // PIECE, -(-j1 // PIECE)
        runs = []
        for b in range(q0 // per, (q1 - 1) // per + 1):  # the pieces needed, one run per block
            runs.append(self._run(b, max(q0 - b * per, 0), min(q1 - b * per, per)))
        z = np.concatenate(runs, axis=1) if len(runs) > 1 else runs[0]
        return z[:, j0 - q0 * PIECE : j1 - q0 * PIECE]

    def take(self, a: int, b: int) -> np.ndarray:
        """Wheel inputs [a, b) (b - a, 4) [m], order fl, fr, rl, rr: random_road's (plus the bump) exactly."""
        if not (self.last_a <= a < b <= self.n_samples):
            raise ValueError(f"take needs {self.last_a} <= a < b <= {self.n_samples}, got {a}, {b}")
        self.last_a = a
        if self.ring is not None and self.noises:  # a ring holds R - NOISE_BLOCK track samples: longer takes in parts
            most = self.ring.shape[1] - NOISE_BLOCK - self.track_end(0)
            if b - a > most:
                return np.concatenate([self.take(c, min(c + most, b)) for c in range(a, b, most)])
        dx = self.dx
        j1 = self.track_end(b)  # the front wheels' look-ahead
        tracks = self._tracks(a, j1)
        x = np.arange(a, b) * dx
        grid = np.arange(a, j1) * dx
        out = np.empty((b - a, 4))
        out[:, 0] = np.interp(x + self.wheelbase, grid, tracks[0])
        out[:, 1] = np.interp(x + self.wheelbase, grid, tracks[1])
        out[:, 2:] = tracks[:, : b - a].T
        if self.bump_at_s is not None:
            out = out + self.bump_part(a, b)
        return out

    def bump_part(self, a: int, b: int) -> np.ndarray:
        """The bump's wheel inputs [a, b) (b - a, 4) [m] (Eq 17 under the front wheels, a wheelbase later under
        the rear), which :meth:`take` adds."""
        t = np.arange(a, b) / self.fs
        front = bump_elevation(self.v * (t - self.bump_at_s), form=self.bump_form)
        rear = bump_elevation(self.v * (t - self.bump_at_s) - self.wheelbase, form=self.bump_form)
        return np.stack([front, front, rear, rear], axis=-1)

    def bump_reaches(self, a: int, b: int) -> bool:
        """Whether the bump is under a wheel at any of the samples [a, b) (with a sample's margin)."""
        t0 = self.bump_at_s
        t1 = t0 + (bump_span_m(form=self.bump_form) + self.wheelbase) / self.v
        return (a - 1) / self.fs <= t1 and (b + 1) / self.fs >= t0
