"""The road look-ahead sensor (``preview_s``): what a camera or lidar reading the road in front of the wheels gives
the observation, and the road such a sensor has seen, which the preview MPC plans on (``agents.mpc``). Both read
the plants' own road windows, so the env's look-ahead and the planner's are the same road data."""

from __future__ import annotations

import math

import numpy as np

from .checks import real
from .config import look_ahead_samples
from .noise import NoiseBlocks


class LookAhead:
    """The look-ahead half of :class:`nss_gym.envs.core.SeatCore` (a mixin: its state is the core's).

    With ``preview_s`` P > 0 the observation ends with ``preview_points`` K road elevations [mm] on the
    front-left wheel's track (the driver's side: the seat sits 0.37 m left of the centreline), then, with
    ``preview_tracks=2``, K more on the front-right's, at the plant samples ``cfg.preview_offsets`` ahead of the
    one under the wheel now (K points spread evenly over P seconds of travel at the episode's speed, the last at
    P), each relative to the road under that wheel now, with the sensor's Gaussian noise of ``preview_noise_m``.
    Past the episode's end the road's last sample is held.
    """

    def _init_look_ahead(self) -> None:
        cfg = self.cfg
        self._ahead_offsets = cfg.preview_offsets  # (kept: read every step)
        #: plant samples beyond the front wheels' that the observation reads: a road window must reach them
        self.look_ahead_reach = cfg.preview_reach
        self._ahead_now = np.zeros((self.n, cfg.preview_dim), dtype=np.float32)  # each plant's last reading [mm]
        noisy = cfg.preview_dim > 0 and cfg.preview_noise_m > 0  # (no generator drawn without a look-ahead)
        self._look_ahead_noise = NoiseBlocks(self.n, cfg.preview_dim, cfg.preview_noise_m, noisy)

    def _look(self, rows: np.ndarray) -> None:
        """The look-ahead of the plants ``rows`` (bool) read now, at their current sample, into ``_ahead_now``."""
        if not self._ahead_offsets.size:
            return
        i = np.flatnonzero(rows)
        m = self.cfg.samples_per_step
        under = self.steps[i] * m - self.road_base[i].astype(np.int64)  # the front wheels' sample, in the windows
        at = np.minimum(under[:, None] + self._ahead_offsets[None, :], self.road_len - 1)
        tracks = [
            self.roads[i[:, None], at, c] - self.roads[i, under, c][:, None] for c in range(self.cfg.preview_tracks)
        ]
        self._ahead_now[i] = 1e3 * (np.concatenate(tracks, axis=1) + self._look_ahead_noise.draw(i))  # fl (, fr) [mm]

    def road_seen(self, i: int, preview_s: float, n: int) -> np.ndarray:
        """Plant ``i``'s road (n x 4: fl, fr, rl, rr) [m] from its current sample on, as a look-ahead of
        ``preview_s`` [s] has seen it: the road's samples (its last held past the episode's end), and beyond what
        the sensor has seen each wheel's last seen elevation held: the front wheels' ``look_ahead_samples``, the
        rear wheels' a wheelbase later at the episode's speed (they follow the front tracks). The env's
        look-ahead reads the same samples of the front-left track (``tests/test_look_ahead.py``)."""
        if not (isinstance(i, int | np.integer) and 0 <= i < self.n):
            raise ValueError(f"i must be a plant index within [0, {self.n - 1}], got {i!r}")
        real("preview_s", preview_s, 0.0, math.inf, unit="s")
        if not (isinstance(n, int | np.integer) and n >= 1):
            raise ValueError(f"n must be a whole number of road samples >= 1, got {n!r}")
        ahead = self.road_ahead(i, int(self.steps[i]) * self.cfg.samples_per_step, int(n))
        out = np.empty((int(n), 4))
        out[: ahead.shape[0]] = ahead
        out[ahead.shape[0] :] = ahead[-1]
        fs = self.cfg.plant.fs_hz
        delay = self.cfg.plant.car.wheelbase_m / (self.scenario[i]["speed_kmh"] / 3.6) * fs  # rear behind [samples]
        for cols, last in (((0, 1), look_ahead_samples(preview_s, fs)), ((2, 3), int(preview_s * fs + delay))):
            if last + 1 < n:
                out[last + 1 :, cols] = out[last : last + 1, cols]
        return out
