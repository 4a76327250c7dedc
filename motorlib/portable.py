"""A zero-order-hold discretisation that gives the same bits on every machine.

:func:`motorlib.statespace.zoh` calls scipy's ``expm``, whose matrix products go through
BLAS; BLAS kernels differ between CPUs (AVX2 or AVX-512, fused multiply-adds or not), and
so do the last bits of the result. The virtual rig's recordings are committed files that
a regeneration must reproduce byte for byte (``tests/test_virtual_lab.py``), on any
machine: their coefficients come from :func:`zoh` here, the same exponential summed in
plain Python floats, in a fixed order (each operation IEEE-rounded, none fused).

Examples
--------
>>> import math
>>> Phi, Gam = zoh([[-2.0]], [[2.0]], 0.1)         # x' = 2 (u - x)
>>> abs(Phi[0][0] - math.exp(-0.2)) < 1e-16, abs(Gam[0][0] - (1 - math.exp(-0.2))) < 1e-16
(True, True)
"""

from __future__ import annotations

import math
from collections.abc import Sequence

__all__ = ["zoh"]

Matrix = list[list[float]]

#: Terms of the Taylor series after scaling (``||M|| <= 1/2``): the remainder is below
#: 2^-20 / 20! of the norm, far under a unit in the last place.
_TERMS = 20


def _product(a: Matrix, b: Matrix) -> Matrix:
    n, m = len(b), len(b[0])
    return [[math.fsum(row[k] * b[k][j] for k in range(n)) for j in range(m)] for row in a]


def zoh(A: Sequence[Sequence[float]], B: Sequence[Sequence[float]],
        h: float) -> tuple[Matrix, Matrix]:
    """``Phi, Gam`` of ``x[k+1] = Phi x[k] + Gam u[k]`` for ``x' = A x + B u``, ``u`` held
    over ``h`` s: the exponential of ``[[A, B], [0, 0]] h``, by scaling and squaring of its
    Taylor series, in Python floats (lists of rows). For the small systems of the virtual
    rig; it agrees with :func:`motorlib.statespace.zoh` to rounding."""
    n, m = len(A), len(B[0])
    size = n + m
    M = [[float(x) * h for x in list(A[i]) + list(B[i])] for i in range(n)]
    M += [[0.0] * size for _ in range(m)]
    norm = max(sum(abs(x) for x in row) for row in M)
    squarings = max(0, math.ceil(math.log2(norm / 0.5))) if norm > 0.5 else 0
    scale = 2.0 ** -squarings                      # exact: a power of two
    M = [[x * scale for x in row] for row in M]
    E = [[float(i == j) for j in range(size)] for i in range(size)]
    term = [row[:] for row in E]
    for k in range(1, _TERMS + 1):
        term = [[x / k for x in row] for row in _product(term, M)]
        E = [[e + t for e, t in zip(erow, trow, strict=True)] for erow, trow in
             zip(E, term, strict=True)]
    for _ in range(squarings):
        E = _product(E, E)
    return [row[:n] for row in E[:n]], [row[n:] for row in E[:n]]
