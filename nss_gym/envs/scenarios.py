"""What each plant rides: its scenario (road class, speed, passenger, bump, valve, ensemble member), drawn from its
own generator at reset, and its road, whole or a window moved on as it drives (:class:`nss_gym.road.RoadStream`)."""

from __future__ import annotations

import copy

import numpy as np

from .. import kernel, members, road
from .config import CACHE_BLOCKS_UP_TO, CLASS_SPEEDS_KMH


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
        return {
            "plant_index": member,
            "valve_time_constant_s": float(tau),
            "road_class": c,
            "speed_kmh": float(v),
            "mass_kg": float(m),
            "bump": bool(bump),
            "road_seed": road_seed,
            "bump_at_s": bump_at,
            "flat_road": bool(options.get("flat_road", False)),
        }

    def road_stream(self, sc: dict, ring: np.ndarray | None = None) -> road.RoadStream:
        """Scenario ``sc``'s road as a stream: the ISO 8608 profile of its seed (or flat), plus its bump; its tracks
        kept in ``ring`` if given (a row of the core's rings)."""
        cfg, p = self.cfg, self.cfg.plant
        c = sc["road_class"]
        consts = road.iso8608_constants(c, {**road.PAPER_ROAD_SCALE, **(cfg.road_scale or {})}.get(c, 1.0))
        return road.RoadStream(
            c, sc["speed_kmh"], self.n_samples, p.fs_hz, p.car.wheelbase_m, np.random.default_rng(sc["road_seed"]),
            constants=consts, flat=sc["flat_road"], bump_at_s=sc["bump_at_s"] if sc["bump"] else None,
            cache_blocks=self.n <= CACHE_BLOCKS_UP_TO, ring=ring,
        )  # fmt: skip

    def ring_length(self) -> int:
        """Track samples each plant's ring keeps (0: whole roads, no rings): a block of noise and the longest take
        a window's move asks for at the slowest speed the config draws (slower plants, which a reset option can
        ask for, keep no ring and move their windows one at a time)."""
        if self.road_len >= self.n_samples:
            return 0
        cfg, p = self.cfg, self.cfg.plant
        v = min(CLASS_SPEEDS_KMH[c] for c in cfg.road_classes) * (1 - cfg.speed_jitter) / 3.6
        return road.NOISE_BLOCK + self.road_len + int(np.ceil(p.car.wheelbase_m / (v / p.fs_hz))) + 2

    def _ring_for(self, i: int, sc: dict) -> np.ndarray | None:
        """Plant ``i``'s ring for scenario ``sc``, if it fits it (see :meth:`ring_length`)."""
        if self._rings is None:
            return None
        p = self.cfg.plant
        dx = sc["speed_kmh"] / 3.6 / p.fs_hz
        need = self.road_len + int(np.ceil(p.car.wheelbase_m / dx)) + 2
        return self._rings[i] if need <= self._rings.shape[2] - road.NOISE_BLOCK else None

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
        """The windows of plants ``due`` (with rings) moved on at once: the blocks of noise they lack drawn (a
        plant's generator at a time), the wheel inputs made in the compiled fill_windows, then any bump added."""
        old = self.road_base[due].astype(np.int64)
        wheelbase = self.cfg.plant.car.wheelbase_m
        need = end + np.ceil(wheelbase / self._dx[due]).astype(np.int64) + 2  # RoadStream.track_end
        for i, j in zip(due[self._drawn[due] < need], need[self._drawn[due] < need], strict=True):
            self.streams[i].draw_until(int(j))
            self._drawn[i] = self.streams[i].drawn
        kernel.call(kernel.compiled().fill_windows, self.roads, due, old, new, end, self._rings, self._dx, wheelbase)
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
