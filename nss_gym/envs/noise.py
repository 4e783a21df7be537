"""Sensor noise for a batch of plants: each plant's episode has a generator of its own (seeded by one draw of the
plant's generator at its reset), drawn a block of readings at a time. The sensors' noise and the road
look-ahead's share it."""

from __future__ import annotations

import copy

import numpy as np

#: Readings of noise drawn at a time per plant (chosen: 1 s at 50 Hz, 2.8 kB a plant for 7 sensors; a draw per
#: plant per step cost a third of the compiled step's time).
NOISE_CHUNK = 50


class NoiseBlocks:
    """Gaussian noise of standard deviation ``std`` (a scalar, or one per reading) on ``dim`` readings of each of
    ``n`` plants; ``on=False``: none (no generator is drawn, :meth:`draw` gives zeros)."""

    def __init__(self, n: int, dim: int, std, on: bool):
        self.std = std
        self.dim = int(dim)
        self.rngs: list[np.random.Generator | None] = [None] * n
        self.block = np.zeros((n, NOISE_CHUNK, self.dim) if on else (n, 0, 0))
        self.next = np.full(n, NOISE_CHUNK)  # each plant's next row of its block

    @property
    def on(self) -> bool:
        return self.block.shape[1] > 0

    def start(self, i: int, rng: np.random.Generator) -> None:
        """Plant ``i``'s episode starts: its noise generator, one draw of ``rng`` (only when on, so that a run
        without noise keeps its generator's sequence)."""
        if self.on:
            self.rngs[i] = np.random.default_rng(int(rng.integers(2**63)))
            self.next[i] = NOISE_CHUNK

    def draw(self, i: np.ndarray) -> np.ndarray:
        """The next reading's noise (len(i) x dim) of the plants ``i`` (indices), each the next row of its block
        (drawn anew every NOISE_CHUNK readings); zeros when off."""
        if not self.on:
            return np.zeros((i.size, self.dim))
        for j in i[self.next[i] >= NOISE_CHUNK]:
            self.block[j] = self.rngs[j].normal(0.0, self.std, self.block.shape[1:])
            self.next[j] = 0
        noise = self.block[i, self.next[i]]
        self.next[i] += 1
        return noise

    def copy_row(self, src: NoiseBlocks, i: int, r: int) -> None:
        """Plant ``r`` gets plant ``i`` of ``src``'s noise still to come (its generator and block), if both are on."""
        if self.on and src.on:
            self.rngs[r] = copy.deepcopy(src.rngs[i])
            self.block[r], self.next[r] = src.block[i], src.next[i]
