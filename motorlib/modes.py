"""The closed loop's modes (linear, or at a limit with the integrator running, stopped or
sliding) and its dynamics in one mode, as :mod:`motorlib.simulator` steps them.

Examples
--------
>>> from motorlib.modes import Mode
>>> Mode.at(1, "slide"), Mode.UPPER_SLIDE.side, Mode.UPPER_SLIDE.sliding
(<Mode.UPPER_SLIDE: 5>, 1, True)
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np
import scipy.linalg

from .statespace import zoh

__all__ = ["Mode", "Row", "NW", "ModeSystem"]

#: Inputs w = [r, d, u_sat, 1], constant over one sample step (zero-order hold).
NW = 4
#: Terms of the Taylor series :meth:`ModeSystem.flow` sums where ``||A|| tau <= 1`` in
#: balanced coordinates: the remainder is then below ``e / 19!`` (2.2e-17) of the state
_TERMS = 19


class Mode(IntEnum):
    """Where the loop is: linear, or at a limit with the integrator running, stopped
    (clamp) or sliding along the limit (clamp on the boundary)."""

    LINEAR = 0
    UPPER = 1
    LOWER = 2
    UPPER_FROZEN = 3
    LOWER_FROZEN = 4
    UPPER_SLIDE = 5
    LOWER_SLIDE = 6

    @property
    def side(self) -> int:
        """0 linear, +1 at u_max, -1 at u_min."""
        return _SIDE[self]

    @property
    def frozen(self) -> bool:
        return self in (Mode.UPPER_FROZEN, Mode.LOWER_FROZEN)

    @property
    def sliding(self) -> bool:
        return self in (Mode.UPPER_SLIDE, Mode.LOWER_SLIDE)

    @staticmethod
    def at(side: int, integrator: str = "run") -> Mode:
        """The mode at a side (0, +1, -1) with the integrator "run", "frozen" or "slide"."""
        return Mode.LINEAR if side == 0 else _AT[side, integrator]


_SIDE = {mode: 0 if mode == Mode.LINEAR else 1 if mode.name.startswith("UPPER") else -1
         for mode in Mode}
_AT = {(side, integrator): Mode[name + suffix]
       for side, name in ((1, "UPPER"), (-1, "LOWER"))
       for integrator, suffix in (("run", ""), ("frozen", "_FROZEN"), ("slide", "_SLIDE"))}


class Row(IntEnum):
    """The loop's signals, as affine rows over ``[z, w]``."""

    Y = 0     # plant output
    U = 1     # plant voltage (after the saturation)
    V = 2     # unsaturated controller output
    E = 3     # error r - y



@dataclass
class ModeSystem:
    """The loop's dynamics in one mode: z' = A z + B w; every guard >= 0 while it holds."""

    mode: Mode
    A: np.ndarray             # (nz, nz)
    B: np.ndarray             # (nz, 4)
    rows: np.ndarray          # (4, nz + 4): Row.Y, U, V, E
    guards: np.ndarray        # (ng, nz + 4)
    targets: list[Mode]       # mode entered when guard j crosses zero
    usat: float
    Phi: np.ndarray | None = None   # one sample step (ZOH), computed when first stepped
    Gam: np.ndarray | None = None
    fast: bool | None = None         # a time constant shorter than h
    inner: np.ndarray | None = None  # [z, w] at a sample -> guards inside the step
    _rates: tuple | None = None
    _series: tuple | None = None

    def rates(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The guards' rates, over z and over w, and their third derivative over z'."""
        if self._rates is None:
            gz = self.guards[:, :self.A.shape[0]]
            self._rates = (gz @ self.A, gz @ self.B, gz @ np.linalg.matrix_power(self.A, 3))
        return self._rates

    def inputs(self, r: float, d: float) -> np.ndarray:
        return np.array([r, d, self.usat, 1.0])

    def value(self, row: Row, z: np.ndarray, w: np.ndarray) -> float:
        nz = z.size
        return float(self.rows[row, :nz] @ z + self.rows[row, nz:] @ w)

    def guard_values(self, z: np.ndarray, w: np.ndarray) -> np.ndarray:
        nz = z.size
        return self.guards[:, :nz] @ z + self.guards[:, nz:] @ w

    def taylor(self) -> tuple[float, np.ndarray, np.ndarray]:
        """The flow's Taylor series in balanced coordinates ``y = z / scale``.

        ``scipy.linalg.matrix_balance`` scales the states by powers of two (exactly):
        ``Ab = S^-1 A S`` and ``Bb = S^-1 B`` with ``S = diag(scale)`` have norms near the
        eigenvalues (the loop's raw ``||A||`` is 36/h for eigenvalues below 0.2/h, its
        balanced one 0.2/h to 0.6/h). Returns ``||Ab||`` (inf-norm), ``scale`` and the
        terms ``Q[k] = [Ab^k, Ab^(k-1) Bb] / k!`` over ``[y, w]``.
        """
        if self._series is None:
            nz = self.A.shape[0]
            Ab, (scale, _) = scipy.linalg.matrix_balance(self.A, permute=False, separate=True)
            Bb = self.B / scale[:, None]
            Q = np.zeros((_TERMS, nz, nz + NW))
            Q[0, :, :nz] = np.eye(nz)
            Q[1] = np.hstack([Ab, Bb])
            for k in range(2, _TERMS):
                Q[k] = Ab @ Q[k - 1] / k
            self._series = (float(np.abs(Ab).sum(axis=1).max()), scale, Q)
        return self._series

    def step(self, h: float) -> tuple[np.ndarray, np.ndarray]:
        """``Phi, Gam`` of one step of ``h`` s with the inputs held (zero-order hold):
        the Taylor series of :meth:`taylor` where ``||Ab|| h <= 1``, otherwise
        :func:`motorlib.statespace.zoh` (scipy's ``cont2discrete``)."""
        norm, scale, Q = self.taylor()
        if norm * h > 1.0:
            return zoh(self.A, self.B, h)
        nz = self.A.shape[0]
        step = (h ** np.arange(_TERMS)) @ Q.reshape(_TERMS, -1)
        step = step.reshape(nz, nz + NW) * scale[:, None]    # back from balanced: S [..] S^-1
        step[:, :nz] /= scale
        return step[:, :nz], step[:, nz:]

    def flow(self, z: np.ndarray, w: np.ndarray, tau: float) -> np.ndarray:
        """The state after ``tau`` s in this mode with the inputs held (exact).

        Where ``||Ab|| tau <= 1`` (:meth:`taylor`) the Taylor series, summed to 19 terms:
        exact to rounding, and with no matrix exponential to compute; otherwise
        (a fast mode over a long step) ``scipy.linalg.expm``.

        Examples
        --------
        >>> import numpy as np
        >>> s = ModeSystem(Mode.LINEAR, np.array([[-2.0]]), np.array([[2.0, 0, 0, 0]]),
        ...                np.zeros((4, 5)), np.zeros((0, 5)), [], 0.0)
        >>> w = np.array([1.0, 0, 0, 0])          # z' = 2 (1 - z): z(t) = 1 - exp(-2 t)
        >>> bool(abs(s.flow(np.zeros(1), w, 0.1)[0] - (1 - np.exp(-0.2))) < 1e-16)
        True
        >>> bool(abs(s.flow(np.zeros(1), w, 5.0)[0] - (1 - np.exp(-10.0))) < 1e-15)   # expm
        True
        """
        norm, scale, Q = self.taylor()
        if norm * tau <= 1.0:
            y = (tau ** np.arange(_TERMS)) @ (Q @ np.concatenate([z / scale, w]))
            return y * scale
        # z and the constant forcing B w as one autonomous system [z, 1]' = M [z, 1]
        nz = z.size
        M = np.zeros((nz + 1, nz + 1))
        M[:nz, :nz], M[:nz, nz] = self.A * tau, (self.B @ w) * tau
        E = scipy.linalg.expm(M)
        return E[:nz, :nz] @ z + E[:nz, nz]
