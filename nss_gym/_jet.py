"""Truncated Taylor arithmetic ("jets") for exact derivatives of the force laws.

A :class:`Jet` holds the Taylor coefficients ``c[k] = f^(k)(z) / k!`` of a
quantity, ``k = 0 .. order``, each an array over the plant axis. The force
functions of :mod:`nss_gym.pneumatics` are written with arithmetic operators
and ``** p`` only, so the same code evaluates a force on floats/arrays *or*
on a jet seeded with ``z`` -- which yields the force and its first ``order``
derivatives with respect to ``z`` exactly (forward-mode automatic
differentiation). That keeps one model definition: the stiffness of Eqs 12-13
and the optimum of Eq 14 are derivatives of the very force the simulator uses,
not a second hand transcription.

Only what the elastic force laws need is implemented: +, -, *, / and real
powers of a positive base.
"""

from __future__ import annotations

import numpy as np


class Jet:
    """Truncated Taylor series in one variable, coefficients ``c[0..order]``."""

    __slots__ = ("c",)
    __array_priority__ = 1000  # make ndarray <op> Jet defer to Jet's reflected ops

    def __init__(self, coeffs):
        self.c = [np.asarray(ck, dtype=float) for ck in coeffs]

    @classmethod
    def variable(cls, x, order: int) -> Jet:
        """The independent variable at ``x``: x + 1*h."""
        if order < 1:
            raise ValueError(f"order must be >= 1, got {order}")
        x = np.asarray(x, dtype=float)
        zero = np.zeros_like(x)
        return cls([x, np.ones_like(x)] + [zero] * (order - 1))

    @property
    def order(self) -> int:
        return len(self.c) - 1

    def derivative(self, k: int) -> np.ndarray:
        """The k-th derivative f^(k) (not the Taylor coefficient)."""
        return self.c[k] * float(np.prod(np.arange(1, k + 1)))

    # --- arithmetic -------------------------------------------------------
    def _lift(self, other) -> Jet:
        if isinstance(other, Jet):
            return other
        other = np.asarray(other, dtype=float)
        zero = np.zeros_like(other)
        return Jet([other] + [zero] * self.order)

    def __add__(self, other):
        o = self._lift(other)
        return Jet([a + b for a, b in zip(self.c, o.c, strict=True)])

    __radd__ = __add__

    def __neg__(self):
        return Jet([-a for a in self.c])

    def __sub__(self, other):
        return self + (-self._lift(other))

    def __rsub__(self, other):
        return self._lift(other) + (-self)

    def __mul__(self, other):
        if not isinstance(other, Jet):
            s = np.asarray(other, dtype=float)
            return Jet([a * s for a in self.c])
        n = self.order
        return Jet([sum(self.c[j] * other.c[k - j] for j in range(k + 1)) for k in range(n + 1)])

    __rmul__ = __mul__

    def __truediv__(self, other):
        if not isinstance(other, Jet):
            s = np.asarray(other, dtype=float)
            return Jet([a / s for a in self.c])
        # q = f / g  <=>  q g = f:  q_k = (f_k - sum_{j=1..k} g_j q_{k-j}) / g_0
        q: list[np.ndarray] = []
        for k in range(self.order + 1):
            acc = self.c[k] - sum(other.c[j] * q[k - j] for j in range(1, k + 1))
            q.append(acc / other.c[0])
        return Jet(q)

    def __rtruediv__(self, other):
        return self._lift(other) / self

    def __pow__(self, p):
        """Real power of a jet with a positive value (the only case the physics meets)."""
        if isinstance(p, Jet):
            raise TypeError("Jet ** Jet is not supported")
        p = float(p)
        f = self.c
        if np.any(f[0] <= 0.0):
            raise ValueError("Jet ** p needs a positive base value")
        # h = f^p:  k f_0 h_k = sum_{j=1..k} ((p + 1) j - k) f_j h_{k-j}
        h = [f[0] ** p]
        for k in range(1, self.order + 1):
            acc = sum(((p + 1.0) * j - k) * f[j] * h[k - j] for j in range(1, k + 1))
            h.append(acc / (k * f[0]))
        return Jet(h)

    def __repr__(self) -> str:  # pragma: no cover - debugging aid
        return f"Jet({self.c!r})"
