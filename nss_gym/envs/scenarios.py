"""What each plant rides: its scenario (road class, speed, passenger, bump, valve, ensemble member), drawn from its
own generator at reset, and its road, whole or a window moved on as it drives (:class:`nss_gym.road.RoadStream`)."""

from __future__ import annotations

import copy

import numpy as np

from .. import kernel, members, road
from .checks import check_memory
from .config import CACHE_BLOCKS_UP_TO, CLASS_SPEEDS_KMH, ROAD_BUDGET_BYTES, ROAD_WINDOW

#: Table 3's scenario as eval.py runs it (:func:`nss_gym.rollout.run_bump_study`) and ``flat_bump_probability``'s
#: episodes draw it: a flat road named class A (whose a_ref rewards it) and the bump met 0.5 s after reset [s]
#: (chosen: the PLAs filled from vented by then, ten valve lags)
TABLE3_ROAD_CLASS = "A"
TABLE3_BUMP_AT_S = 0.5
#: when ``flat_bump_probability``'s episodes meet the bump [s] (chosen: from Table 3's 0.5 s to 2 s, where the
#: road episodes' bumps begin)
FLAT_BUMP_AT_S = (TABLE3_BUMP_AT_S, 2.0)
#: reset options that set what a Table 3 episode would draw: given any, the episode is the options'
FLAT_BUMP_KEYS = frozenset({"road_class", "speed_kmh", "bump", "bump_at_s", "flat_road", "road_seed"})


class Scenarios:
    """The scenario and road-window half of :class:`nss_gym.envs.core.SeatCore` (a mixin: its state is the core's)."""

    def draw_scenario(self, rng: np.random.Generator, options: dict) -> dict:
        cfg = self.cfg
        c = options.get("road_class") or cfg.road_classes[int(rng.integers(len(cfg.road_classes)))]
        v = options.get("speed_kmh")
        if v is None:
            v = CLASS_SPEEDS_KMH[c] * float(rng.uniform(1 - cfg.speed_jitter, 1 + cfg.speed_jitter))
        m = options.get("mass_kg")
        if m is None:
            m = float(rng.uniform(*cfg.mass_range_kg))
        bump = options.get("bump")
        if bump is None:
            bump = bool(rng.random() < cfg.bump_probability)
        road_seed = options.get("road_seed")
        if road_seed is None:
            road_seed = int(rng.integers(2**63 - 1))
        bump_at = options.get("bump_at_s")
        if bump and bump_at is None:
            bump_at = float(rng.uniform(2.0, cfg.episode_s - 3.0))
        member = options.get("plant_index")
        if cfg.plant_set == "ensemble" and member is None:
            member = int(rng.integers(members.size()))
        tau = options.get("valve_time_constant_s")
        if tau is None:  # drawn only with a spread, so that runs without one keep their generator's sequence
            j = cfg.valve_jitter
            tau = cfg.valve_time_constant_s * (float(rng.uniform(1 - j, 1 + j)) if j > 0 else 1.0)
        flat = bool(options.get("flat_road", False))
        # Table 3's scenario instead, drawn last and only when asked for (runs without it keep their sequence), and
        # never against a road, speed or bump the options set
        if (
            cfg.flat_bump_probability > 0
            and rng.random() < cfg.flat_bump_probability
            and not FLAT_BUMP_KEYS & set(k for k, x in options.items() if x is not None)
        ):
            c, flat, bump = TABLE3_ROAD_CLASS, True, True  # (the road seed drawn above goes unused)
            v = float(rng.uniform(min(road.BUMP_SPEEDS_KMH), max(road.BUMP_SPEEDS_KMH)))
            bump_at = float(rng.uniform(*FLAT_BUMP_AT_S))
        return {
            "plant_index": member,
            "valve_time_constant_s": float(tau),
            "road_class": c,
            "speed_kmh": float(v),
            "mass_kg": float(m),
            "bump": bool(bump),
            "road_seed": road_seed,
            "bump_at_s": bump_at,
            "flat_road": flat,
        }

    def _init_roads(self, road_window, roads) -> None:
        """The core's roads (at construction): how much of each plant's road it holds, checked against the
        memory the machine has before anything is allocated, the windows, the streams and their rings.
        ``roads``: the windows of the core this one rides on (a passive twin's), else None."""
        cfg = self.cfg
        self.n_samples = n_samples = cfg.max_episode_steps * cfg.samples_per_step + 1
        if road_window == "auto":  # whole roads while they fit the budget, windows beyond
            road_window = None if self.n * n_samples * 4 * 8 <= ROAD_BUDGET_BYTES else ROAD_WINDOW
        #: samples of road each plant holds: the episode's, or a window of it moved on as the plant drives (long
        #: enough for a step's samples and the look-ahead beyond them)
        least = max(64, cfg.preview_reach + cfg.samples_per_step + 2)
        self.road_len = n_samples if road_window is None else min(n_samples, max(int(road_window), least))
        ring_len = self.ring_length() if roads is None else 0  # (a twin rides on its core's windows)
        check_memory(self.n, self.road_len, twin=cfg.reward_baseline == "passive", ring_len=ring_len)
        #: each plant's road window (N x road_len x 4) [m]: samples road_base .. road_base + road_len of its episode
        self.roads = np.zeros((self.n, self.road_len, 4)) if roads is None else roads
        self.streams: list[road.RoadStream | None] = [None] * self.n
        #: with road windows, each plant's ring of road tracks (N x 2 x ring_length), which its stream fills and
        #: the compiled window move reads; per plant, whether its stream uses it and its road's sample spacing [m]
        self._rings = np.zeros((self.n, 2, ring_len)) if ring_len else None
        self._in_ring = np.zeros(self.n, dtype=bool)
        self._dx = np.ones(self.n)
        #: what the compiled draw (kernel.draw_rings) draws a ring's blocks of noise with, per plant: its stream's
        #: draw state (the integrators' states and the blocks drawn: the stream keeps them here, RoadStream's
        #: ``state``), its noises (how many, their scales and integrators) and its integrators' pole; and the
        #: streams' generators in a typed List (made when first needed: _generators)
        m = road.MAX_NOISES if ring_len else 0
        self._ring_zi, self._ring_blocks = np.zeros((self.n, m, 2, 2, 1)), np.zeros(self.n, dtype=np.int64)
        self._n_noises, self._pole = np.zeros(self.n, dtype=np.int64), np.zeros(self.n)
        self._noise_scale, self._noise_stages = np.zeros((self.n, m)), np.zeros((self.n, m), dtype=np.int64)
        self._gens = None
        self._draw_space = None  # the compiled draw's working space, a block of both tracks a thread
        #: the control step at which each plant's window must move on (never, for a core holding whole roads)
        self._refill_at = np.full(self.n, np.iinfo(np.int64).max)
        self._calm = 0  # calls of _move_windows left before it must look (each moves a plant one step at most)

    def road_stream(self, sc: dict, ring: np.ndarray | None = None, state=None) -> road.RoadStream:
        """Scenario ``sc``'s road as a stream: the ISO 8608 profile of its seed (or flat), plus its bump; its tracks
        kept in ``ring`` if given (a row of the core's rings), its draw state in ``state`` (rows of the core's:
        :meth:`_ring_for`)."""
        cfg, p = self.cfg, self.cfg.plant
        c = sc["road_class"]
        consts = road.iso8608_constants(c, {**road.PAPER_ROAD_SCALE, **(cfg.road_scale or {})}.get(c, 1.0))
        return road.RoadStream(
            c, sc["speed_kmh"], self.n_samples, p.fs_hz, p.car.wheelbase_m, np.random.default_rng(sc["road_seed"]),
            constants=consts, flat=sc["flat_road"], bump_at_s=sc["bump_at_s"] if sc["bump"] else None,
            cache_blocks=self.n <= CACHE_BLOCKS_UP_TO, ring=ring, state=state,
        )  # fmt: skip

    def ring_length(self) -> int:
        """Track samples each plant's ring keeps (0: whole roads, no rings): a block of noise and the longest take
        a window's move asks for at the slowest speed the config draws (slower plants, which a reset option can
        ask for, keep no ring and move their windows one at a time)."""
        if self.road_len >= self.n_samples:
            return 0
        cfg, p = self.cfg, self.cfg.plant
        v = min(CLASS_SPEEDS_KMH[c] for c in cfg.road_classes) * (1 - cfg.speed_jitter) / 3.6
        if cfg.flat_bump_probability > 0:  # Table 3's episodes, slower
            v = min(v, min(road.BUMP_SPEEDS_KMH) / 3.6)
        return road.NOISE_BLOCK + self.road_len + int(road.front_reach(p.car.wheelbase_m, v / p.fs_hz))

    def _ring_for(self, i: int, sc: dict) -> tuple:
        """Plant ``i``'s ring for scenario ``sc`` and its stream's draw state (its rows of the core's arrays), if
        the ring fits it (see :meth:`ring_length`); else (None, None)."""
        if self._rings is None:
            return None, None
        p = self.cfg.plant
        need = self.road_len + int(road.front_reach(p.car.wheelbase_m, sc["speed_kmh"] / 3.6 / p.fs_hz))
        if need > self._rings.shape[2] - road.NOISE_BLOCK:
            return None, None
        return self._rings[i], self._ring_state(i)

    def _ring_state(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Plant ``i``'s rows of the draw state its ring-mode stream keeps in the core (RoadStream's ``state``)."""
        return self._ring_zi[i], self._ring_blocks[i : i + 1]

    def _ring_started(self, i: int, stream: road.RoadStream) -> None:
        """Plant ``i``'s row of what the compiled draw needs, for its new ring-mode ``stream``."""
        self._n_noises[i] = len(stream.noises)
        self._noise_scale[i], self._noise_stages[i], self._pole[i] = stream.noise_rows()
        if self._gens is not None and stream.noises:
            kernel.call(kernel.compiled().set_generator, self._gens, i, stream.rng)

    def _generators(self):
        """The typed List of the plants' generators (their ring-mode streams'), made on first need (after a
        pickle too: a typed List does not pickle)."""
        if self._gens is None:
            k = kernel.compiled()
            gens = kernel.call(k.generator_list, np.random.default_rng(0), self.n)  # a placeholder in every slot
            for i in np.flatnonzero(self._in_ring):
                if self.streams[i].noises:
                    kernel.call(k.set_generator, gens, int(i), self.streams[i].rng)
            self._gens = gens
        return self._gens

    def make_road(self, sc: dict) -> np.ndarray:
        """Scenario ``sc``'s whole road (n_samples x 4) [m] at once (what the plants' windows hold, piece by piece)."""
        return self.road_stream(sc).take(0, self.n_samples)

    def _refill_step(self, base: int) -> int:
        """The first control step whose samples (k0 .. k0 + samples_per_step, and the look-ahead's reach beyond the
        step's end, which its observation reads) a window at ``base`` lacks."""
        m = self.cfg.samples_per_step
        return (base + self.road_len - 1 - m - self.look_ahead_reach) // m + 1

    def _move_windows(self) -> None:
        """Move on the road windows of the plants about to leave them (idle ones too: the numpy reference steps
        every row and restores the idle), so that the window starts a sample before the step's first (the
        sensors read the one behind); the rest is generated by the plant's stream: for the plants with rings, all
        at once in the compiled :func:`nss_gym.kernel.fill_windows`, else one at a time (:meth:`_move_window`)."""
        if self._calm > 0:  # no plant can reach its window's end within this many more steps (one a call at most)
            self._calm -= 1
            return
        due = np.flatnonzero((self.steps >= self._refill_at) & (self.steps < self.cfg.max_episode_steps))
        if due.size:
            m, L = self.cfg.samples_per_step, self.road_len
            new = self.steps[due] * m - 1
            end = np.minimum(new + L, self.n_samples)
            batched = self._in_ring[due] & kernel.jit_enabled()
            for k in np.flatnonzero(~batched):
                self._move_window(int(due[k]), int(new[k]), int(end[k]))
            if batched.any():
                self._move_in_rings(due[batched], new[batched], end[batched])
            self.road_base[due] = new
            if self.twin is not None:
                self.twin.road_base[due] = new
            never = np.iinfo(np.int64).max
            self._refill_at[due] = np.where(end < self.n_samples, self._refill_step(new), never)
        self._calm = int(np.min(self._refill_at - self.steps)) - 1 if self.road_len < self.n_samples else 2**62

    def _move_window(self, i: int, new: int, end: int) -> None:
        """Plant i's window moved on to start at road sample ``new``, by its stream's take (the reference)."""
        old, L = int(self.road_base[i]), self.road_len
        keep = L - (new - old)
        self.roads[i, :keep] = self.roads[i, new - old :]
        self.roads[i, keep : end - new] = self.streams[i].take(old + L, end)
        self.roads[i, end - new :] = self.roads[i, end - new - 1]  # past the episode's end: never read

    def _move_in_rings(self, due: np.ndarray, new: np.ndarray, end: np.ndarray) -> None:
        """The windows of plants ``due`` (with rings) moved on at once: the blocks of noise they lack drawn in one
        compiled call (kernel.draw_rings: the tracks their streams would draw, bit for bit), the wheel inputs made
        in the compiled fill_windows, then any bump added."""
        old = self.road_base[due].astype(np.int64)
        wheelbase = self.cfg.plant.car.wheelbase_m
        reach = road.front_reach(wheelbase, self._dx[due])
        need = end + reach  # RoadStream.track_end
        lack = (self._n_noises[due] > 0) & (self._ring_blocks[due] * road.NOISE_BLOCK < need)
        compiled = kernel.compiled()
        if lack.any():
            if self._draw_space is None or self._draw_space.shape[0] != kernel.threads():
                self._draw_space = np.empty((kernel.threads(), 2, road.NOISE_BLOCK))
            kernel.call(compiled.draw_rings, self._generators(), due[lack], need[lack], self._ring_blocks,
                        self._n_noises, self._noise_scale, self._noise_stages, self._ring_zi, self._pole, self._dx,
                        self._rings, self._draw_space)  # fmt: skip
        fill = compiled.fill_windows
        kernel.call(fill, self.roads, due, old, new, end, self._rings, self._dx, wheelbase, reach)
        L = self.road_len
        for k, i in enumerate(due):  # a bump: added where it reaches the new samples (it is 0 elsewhere)
            stream = self.streams[i]
            if stream.bump_at_s is not None and stream.bump_reaches(int(old[k]) + L, int(end[k])):
                keep = L - int(new[k] - old[k])
                self.roads[i, keep : end[k] - new[k]] += stream.bump_part(int(old[k]) + L, int(end[k]))
                self.roads[i, end[k] - new[k] :] = self.roads[i, end[k] - new[k] - 1]

    def road_ahead(self, i: int, k0: int, n: int) -> np.ndarray:
        """Plant ``i``'s road samples k0 .. k0 + n of its episode (fewer past its end): from its window, and past
        the window from a copy of its stream (left as it was). ValueError for samples the window has left behind."""
        base, end = int(self.road_base[i]), min(k0 + n, self.n_samples)
        if k0 < base:
            raise ValueError(f"sample {k0} is behind plant {i}'s road window [{base}, {base + self.road_len})")
        inside = self.roads[i, k0 - base : max(min(end, base + self.road_len) - base, 0)]
        if end <= base + self.road_len:
            return inside
        rest = copy.deepcopy(self.streams[i]).take(max(k0, base + self.road_len), end)
        return np.concatenate([inside, rest]) if inside.size else rest
