r"""The digital PID loop: the DCMCT's sampled controller around the continuous plant.

With ``ctrl.ts`` set, :func:`motorlib.simulate` runs the law of
:class:`motorlib.pid.DigitalPID` every ``ts`` (an integer multiple ``m`` of the time
step ``h`` of ``t``): forward-Euler integral, backward-Euler derivative filter,
anti-windup as ``ctrl.antiwindup`` says, output held until the next controller sample;
the plant is stepped exactly (zero-order hold) every ``h`` with the disturbance held.

The loop is simulated at the controller rate. Its state ``s = [x, I, D, e_d]`` (plant
state, integral, derivative term, last derivative error; and the held voltage when
the plant has a direct feedthrough) maps linearly to the next sample's, one matrix per
mode: linear, at ``u_max`` or ``u_min`` with the integrator running, or stopped by the
clamp. Modes change only at samples, so a run of samples in one mode is evaluated at
once by a prefix scan (:func:`motorlib.statespace.scan`), cut at the first sample whose
mode differs: the same numbers as the per-sample law, to rounding.

A disturbance that depends on the output, ``disturbance(k, y)`` (see :func:`run`),
cannot be scanned: it is run one sample at a time with :class:`DigitalPID`.

Examples
--------
>>> import numpy as np, motorlib as ml
>>> P = ml.first_order(17.49, 0.0815) * ml.integrator()
>>> t = ml.time_vector(10.0, 1e-3)
>>> ctrl = ml.PID(kp=5, ki=0.2, kd=0.15, tf=0.006, ts=1e-3)
>>> res = ml.simulate(P, ctrl, t, ml.square(t, 1.0, 0.4))
>>> res.saturation_reached, round(float(res.y[1249]), 4)   # end of the first half period
(True, 1.0005)
>>> cont = ml.simulate(P, ctrl.with_(ts=None), t, res.r)    # the continuous PID
>>> round(float(np.max(np.abs(res.y - cont.y))), 3)         # rad
0.044

The derivative kick of each edge (``kd / (tf + ts)`` = 21 V per rad) saturates the
output, and by the end of the first half period the angle has settled on the 1 rad
reference. The 1 kHz loop stays within 0.05 rad of the continuous PID, largest just
after the edges, where one sample of delay matters most.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .pid import PID, DigitalPID
from .statespace import LinearPlant, scan, zoh

__all__ = ["run", "samples_per_tick"]

# modes of one controller sample: the voltage's side and the clamp's stopped integrator
_LINEAR, _UPPER, _UPPER_FROZEN, _LOWER, _LOWER_FROZEN = range(5)
# samples scanned at once, as in motorlib.simulator: up to the next jump of the inputs,
# or _CHUNK if they change more often than every _CHUNK_MIN samples; at most _CHUNK_MAX,
# or _CHUNK_SATURATED at a limit (saturation lasts a fraction of a second)
_CHUNK, _CHUNK_MIN, _CHUNK_MAX, _CHUNK_SATURATED = 512, 64, 4096, 256
# an unstable mode is scanned no further than its growth e^_GROWTH (the scan's matrix
# powers stay finite, so states at rest stay exactly zero)
_GROWTH = 200.0


def samples_per_tick(ctrl: PID, h: float) -> int:
    """``m = ts / h``, the time steps per controller sample (a ValueError unless integer).

    Examples
    --------
    >>> import motorlib as ml
    >>> samples_per_tick(ml.PID(kp=1, ts=1e-2), 1e-3)
    10
    """
    ratio = ctrl.ts / h
    m = int(round(ratio))
    if m < 1 or abs(ratio - m) > 1e-6 * ratio:
        raise ValueError(f"PID.ts ({ctrl.ts:g} s) must be an integer multiple of the time step "
                         f"of t ({h:g} s)")
    return m


class _SampledLoop:
    """The loop from one controller sample to the next: ``s' = M s + G w`` in each mode.

    State ``s = [x (n), I, D, e_d]`` (+ the held voltage if the plant's D != 0) before the
    controller's sample; inputs ``w = [r, d, F (n), 1]``: the reference and the
    disturbance at the sample, and ``F``, the plant state the disturbance adds over the
    ``m`` steps to the next one. Signals are affine rows over ``[s, w]``.
    """

    def __init__(self, pl: LinearPlant, ctrl: PID, h: float, m: int):
        self.pl, self.c, self.m = pl, ctrl, m
        self.n = n = pl.A.shape[0]
        Phi, Gam = zoh(pl.A, np.column_stack([pl.B, pl.Bd]), h)
        self.Phi, self.gu, self.gd = Phi, Gam[:, 0], Gam[:, 1]
        self.Phi_m, self.gam_m = np.eye(n), np.zeros(n)    # m plant steps, the voltage held
        for _ in range(m):
            self.Phi_m, self.gam_m = Phi @ self.Phi_m, Phi @ self.gam_m + self.gu
        self.has_u = pl.D != 0            # the measurement sees the held voltage
        self.nz = nz = n + 3 + int(self.has_u)
        self.nw = n + 3
        self.systems: dict[int, tuple[np.ndarray, np.ndarray, int]] = {}
        c = ctrl
        self.r_, self.d_, self.one_ = nz, nz + 1, nz + 2 + n       # columns of w
        y = self._row()
        y[:n], y[self.d_] = pl.C, pl.Dd
        if self.has_u:
            y[n + 3] = pl.D
        self.e = self._row(self.r_) - y
        self.ed = c.bsd * self._row(self.r_) - y
        self.deriv = (c.tf * self._row(n + 1) + c.kd * (self.ed - self._row(n + 2))) / (c.tf + c.ts)
        self.v = c.kp * (c.bsp * self._row(self.r_) - y) + self._row(n) + self.deriv
        self.ve = np.column_stack([self.v, self.e])

    def _row(self, i: int | None = None) -> np.ndarray:
        row = np.zeros(self.nz + self.nw)
        if i is not None:
            row[i] = 1.0
        return row

    def system(self, mode: int) -> tuple[np.ndarray, np.ndarray, int]:
        """M, G and the most samples to scan at once in ``mode`` (built once)."""
        if mode not in self.systems:
            self.systems[mode] = self._build(mode)
        return self.systems[mode]

    def _build(self, mode: int) -> tuple[np.ndarray, np.ndarray, int]:
        c, n, nz = self.c, self.n, self.nz
        integral = self._row(n)
        if mode == _LINEAR:
            u = self.v
        else:
            u = (c.u_max if mode in (_UPPER, _UPPER_FROZEN) else c.u_min) * self._row(self.one_)
        if mode in (_UPPER_FROZEN, _LOWER_FROZEN):
            new_integral = integral
        elif mode != _LINEAR and c.antiwindup == "backcalc" and math.isfinite(c.tracking_time):
            new_integral = integral + c.ts * (c.ki * self.e + (u - self.v) / c.tracking_time)
        else:
            new_integral = integral + c.ts * c.ki * self.e
        x = np.zeros((n, nz + self.nw))
        x[:, :n] = self.Phi_m
        x[:, nz + 2:nz + 2 + n] = np.eye(n)
        x += np.outer(self.gam_m, u)
        rows = np.vstack([x, new_integral, self.deriv, self.ed] + ([u] if self.has_u else []))
        M = rows[:, :nz]
        rho = float(np.max(np.abs(np.linalg.eigvals(M))))
        cap = _CHUNK_MAX if rho <= 1 else max(1, int(_GROWTH / math.log(rho)))
        return M, rows[:, nz:], cap

    def modes(self, S: np.ndarray, W: np.ndarray) -> np.ndarray:
        """The mode of each sample (state rows S, input rows W), decided as DigitalPID does."""
        c, nz = self.c, self.nz
        v, e = (S @ self.ve[:nz] + W @ self.ve[nz:]).T
        mode = np.where(v > c.u_max, _UPPER, np.where(v < c.u_min, _LOWER, _LINEAR))
        if c.antiwindup == "clamp":
            mode += e * (v - np.minimum(np.maximum(v, c.u_min), c.u_max)) > 0
        return mode

    def states(self, W: np.ndarray) -> np.ndarray:
        """The state at every controller sample, from rest, for the input rows W."""
        S = np.zeros((W.shape[0], self.nz))
        changes = np.flatnonzero(np.any(np.diff(W, axis=0) != 0, axis=1)) + 1
        j, k = 0, _CHUNK_MAX
        mode = int(self.modes(S[:1], W[:1])[0])
        while j < W.shape[0] - 1:
            M, G, cap = self.system(mode)
            nxt = changes[np.searchsorted(changes, j + 1):][:1]
            L = int(nxt[0]) - j if nxt.size and nxt[0] - j >= _CHUNK_MIN else _CHUNK
            # after a short run of one mode (the clamp chattering at a limit), scan
            # twice that far: a scan costs its length, most of which a chatter drops
            L = min(L, _CHUNK_MAX if mode == _LINEAR else _CHUNK_SATURATED, cap, 2 * k,
                    W.shape[0] - 1 - j)
            Sc = scan(M, W[j:j + L] @ G.T, S[j])
            later = self.modes(Sc[1:], W[j + 1:j + L + 1])
            differs = later != mode
            k = int(np.argmax(differs)) + 1 if differs.any() else L
            S[j + 1:j + k + 1] = Sc[1:k + 1]
            mode = int(later[k - 1])
            j += k
        return S

    def inputs(self, r: np.ndarray, d: np.ndarray) -> np.ndarray:
        """Input rows ``[r, d, F, 1]`` of every controller sample, and one more."""
        m, n = self.m, self.n
        Nc = -(-r.size // m)
        blocks = np.zeros((Nc, m))
        blocks.ravel()[:d.size] = d
        F = np.zeros((Nc + 1, n))
        for i in range(m):
            F[:Nc] = F[:Nc] @ self.Phi.T + np.outer(blocks[:, i], self.gd)
        return np.column_stack([np.append(r[::m], r[-1]), np.append(d[::m], 0.0), F,
                                np.ones(Nc + 1)])

    def signals(self, r: np.ndarray, d: np.ndarray) -> dict[str, np.ndarray]:
        """The run's signals at every time step (array disturbance)."""
        c, m, n, N, nz = self.c, self.m, self.n, r.size, self.nz
        W = self.inputs(r, d)
        S = self.states(W)
        Nc = W.shape[0] - 1
        v = S[:Nc] @ self.v[:nz] + W[:Nc] @ self.v[nz:]
        u = np.minimum(np.maximum(v, c.u_min), c.u_max)
        integral = np.repeat(S[1:, n], m)[:N]        # between samples: after the update
        integral[::m] = S[:Nc, n]
        if m == 1:
            x = S[:N, :n]
        else:                                        # the steps between controller samples
            blocks = np.zeros((Nc, m))
            blocks.ravel()[:N] = d
            x = np.empty((Nc, m, n))
            xb = S[:Nc, :n]
            for i in range(m):
                x[:, i] = xb
                xb = xb @ self.Phi.T + np.outer(u, self.gu) + np.outer(blocks[:, i], self.gd)
            x = x.reshape(-1, n)[:N]
            u, v = np.repeat(u, m)[:N], np.repeat(v, m)[:N]
        y = x @ self.pl.C + self.pl.D * u + self.pl.Dd * d
        return {"y": y, "u": u, "v": v, "integral": integral, "d": d}

    def per_sample(self, r: np.ndarray,
                   disturbance: Callable[[int, float], float]) -> dict[str, np.ndarray]:
        """The run one sample at a time, the disturbance a function of the output."""
        pl, m, N = self.pl, self.m, r.size
        if pl.Dd != 0:
            raise ValueError("disturbance: a function of the output needs a plant whose "
                             "output does not depend directly on the disturbance (Dd = 0); "
                             "pass an array")
        pid = DigitalPID(self.c)
        Phi, gu, gd = self.Phi.tolist(), self.gu.tolist(), self.gd.tolist()
        plant = list(zip(Phi, gu, gd, strict=True))
        C, D = pl.C.tolist(), pl.D
        x = [0.0] * self.n
        u = v = 0.0
        ys, us, vs, integral, ds = ([0.0] * N for _ in range(5))
        for k, rk in enumerate(r.tolist()):
            integral[k] = pid.integral
            cx = sum(map(float.__mul__, C, x))
            if k % m == 0:
                u, v = pid.step(rk, cx + D * u)
            y = cx + D * u
            try:
                dk = float(disturbance(k, y))
            except (TypeError, ValueError) as err:    # a wrong signature or a non-number
                raise ValueError(f"disturbance({k}, y) must return a number (a function "
                                 f"disturbance(k, y) -> float), but: {err}") from None
            if not math.isfinite(dk):
                raise ValueError(f"disturbance({k}, y) returned {dk!r}, expected a finite "
                                 f"number")
            ys[k], us[k], vs[k], ds[k] = y, u, v, dk
            x = [sum(map(float.__mul__, row, x)) + a * u + b * dk for row, a, b in plant]
        return {name: np.array(values) for name, values in
                (("y", ys), ("u", us), ("v", vs), ("integral", integral), ("d", ds))}


def run(pl: LinearPlant, ctrl: PID, r: np.ndarray,
        disturbance: np.ndarray | Callable[[int, float], float], h: float
        ) -> dict[str, np.ndarray]:
    """The digital PID loop over the samples of ``r`` (time step ``h``), from rest.

    Parameters
    ----------
    pl : LinearPlant
        The plant.
    ctrl : PID
        The controller, with ``ctrl.ts`` an integer multiple of ``h``.
    r : numpy.ndarray
        Reference at every time step.
    disturbance : numpy.ndarray or callable
        The disturbance at every time step, held over the step; or a function
        ``disturbance(k, y) -> float`` called once per time step ``k = 0, 1, ...`` in
        order with the output ``y[k]`` (after the controller's sample at ``k``, if
        any): its value is held over step ``k`` (to ``t[k + 1]``), so
        ``d[k] = f(y[k])`` in one pass. The plant's output must not depend directly
        on the disturbance (``Dd = 0``).

    Returns
    -------
    dict
        ``y``, ``u``, ``v``, ``integral`` and ``d`` (the disturbance used) at every step.

    Examples
    --------
    >>> import numpy as np, motorlib as ml
    >>> from motorlib.statespace import as_plant
    >>> pl = as_plant(ml.first_order(17.49, 0.0815) * ml.integrator())
    >>> out = run(pl, ml.PID(kp=1.0, ts=1e-3), np.ones(3000), lambda k, y: -0.1 * y, 1e-3)
    >>> round(float(out["y"][-1]), 4)     # kp (1 - y) = 0.1 y
    0.9091
    """
    loop = _SampledLoop(pl, ctrl, h, samples_per_tick(ctrl, h))
    if callable(disturbance):
        return loop.per_sample(r, disturbance)
    return loop.signals(r, disturbance)
