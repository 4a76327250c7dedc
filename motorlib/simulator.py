r"""The PID loop with saturation, simulated exactly between samples.

:func:`simulate` runs the continuous-time loop (plant + integrator + derivative
filter as one augmented state) with the disturbance held between samples
(zero-order hold) and the reference held or, ``r_between="linear"``, ramping from
sample to sample (then it is one state more, driven by its slope). Between switches
of the saturation the loop is linear and time-invariant: every sample step is the
exact zero-order-hold discretisation of the active :class:`Mode`
(:meth:`motorlib.modes.ModeSystem.step`: its Taylor series in a slow mode, else scipy's
``cont2discrete``), computed once per mode; long runs of
steps in one mode are evaluated at once by a prefix scan, and a step inside which
the mode changes is split at the switching instant, found by
``scipy.optimize.brentq`` on the exact solution (:meth:`motorlib.modes.ModeSystem.flow`:
its Taylor series in balanced coordinates, or scipy's ``expm`` in a fast mode). A limit
can also be crossed and left again between two samples:

* in a mode with a time constant shorter than the step, by a kick: there the limits
  are also checked at 15 instants inside the steps that start a run or an input
  jump, and from each switch to the end of its step;
* in any mode, at the bottom of a slow dip: where a guard falls at the start of a
  step and rises at its end, and the cubic through its end values and rates comes
  within its error bound of zero, the bottom is found exactly (brentq on the guard's
  rate) in a slow mode, or the 15 inner instants are checked in a fast one.

So an excursion is missed only if it lasts less than h/16 in a fast mode. The result
is a :class:`SimResult` (:mod:`motorlib.simresult`); the modes are in
:mod:`motorlib.modes`.

The clamp (conditional integration) has one mode more than the saturation: on
the boundary :math:`v = u_{max}` the running and the stopped integrator can both
push :math:`v` back onto the limit. The exact (Filippov) solution then slides
along the boundary, the integrator moving just enough to keep :math:`v` there;
without that mode a simulator chatters, one switch per sample.

A digital PID (``ctrl.ts`` set) is simulated by :mod:`motorlib.digital`.

Examples
--------
>>> import numpy as np, motorlib as ml
>>> plant = ml.first_order(17.49, 0.0815) * ml.integrator()
>>> ctrl = ml.PID(kp=5, ki=0.2, kd=0.15, tf=0.006)
>>> t = ml.time_vector(10.0, 1e-3)
>>> res = ml.simulate(plant, ctrl, t, ml.square(t, 1.0, 0.4))
>>> res.saturation_reached, round(float(np.max(np.abs(res.u))), 6)
(True, 15.0)
"""

from __future__ import annotations

import math

import control
import numpy as np
import scipy.linalg
import scipy.optimize

from . import digital
from .modes import NW as _NW
from .modes import Mode, Row
from .modes import ModeSystem as _System
from .params import MotorParams
from .pid import PID
from .simresult import SimResult
from .statespace import LinearPlant, as_plant, one_blas_thread, scan, zoh_inside
from .validation import finite_array, floats, sample_time

__all__ = ["SimResult", "simulate", "Mode", "Row"]


# --------------------------------------------------------------------------- the loop

_MAX_EVENTS_PER_STEP = 8
# steps scanned at once: up to the next jump of r or d (where a mode usually ends),
# or _CHUNK if the inputs change more often than every _CHUNK_MIN samples; at most
# _CHUNK_MAX, or _CHUNK_SATURATED at a limit (saturation lasts a fraction of a second:
# scanning to the next jump would compute ten times the steps it keeps)
_CHUNK, _CHUNK_MIN, _CHUNK_MAX, _CHUNK_SATURATED = 512, 64, 4096, 256
# in a mode with a time constant shorter than a step (|eigenvalue| h > 1), a transient
# may cross a limit and come back before the next sample: there the guards are also
# checked at _INNER - 1 instants inside the first step of each run in the mode, each
# step that starts at a jump of the inputs and the one after it (a ramped reference's
# slope jumps at every sample), and from each switch to the end of its step
_INNER = 16
# a slow guard's cubic (Hermite) through its end values and rates, evaluated here
_HERMITE_AT = np.linspace(0.0, 1.0, 33)




class _Loop:
    """One plant in closed loop with one continuous PID: the modes and the stepper.

    Augmented state ``z = [x_plant, I (integral term, V), x_f (derivative filter)]``,
    and with ``linear_r`` the reference itself last: it then ramps between samples, and
    the first input is its slope instead of its value.
    """

    def __init__(self, pl: LinearPlant, ctrl: PID, h: float, linear_r: bool = False):
        self.pl, self.ctrl, self.h = pl, ctrl, h
        self.n = n = pl.A.shape[0]
        self.has_filter = ctrl.kd != 0 and ctrl.tf > 0
        self.pure_derivative = ctrl.kd != 0 and ctrl.tf == 0
        self.linear_r = linear_r
        self.nz = n + 1 + int(self.has_filter) + int(linear_r)
        if self.pure_derivative and (pl.D != 0 or pl.Dd != 0 or pl.C @ pl.B != 0
                                     or pl.C @ pl.Bd != 0):
            raise ValueError("PID: kd != 0 with tf = 0 (ideal derivative) needs a plant of "
                             "relative degree >= 2; set tf > 0")
        self.ky = ctrl.kp + (ctrl.kd / ctrl.tf if self.has_filter else 0.0)
        if 1 + self.ky * pl.D == 0:
            raise ValueError("the loop is ill-posed: 1 + (kp + kd/tf) D = 0 for the plant's D")
        scale = max([1.0] + [abs(x) for x in (ctrl.u_min, ctrl.u_max) if math.isfinite(x)])
        self.tol = 1e-7 * scale          # V (or rad for the error's sign)
        self.systems: dict[Mode, _System] = {}
        self._shared: dict[bool, tuple] = {}
        self.n_events = 0

    def _unit(self, i: int) -> np.ndarray:
        row = np.zeros(self.nz + _NW)
        row[i] = 1.0
        return row

    def _signals(self, saturated: bool) -> tuple:
        """The loop's signals as rows over ``[z, w]``, the same in every mode on the linear
        side or at a limit (where u is the held input u_sat): r, the integral, u, y, v, e,
        the plant's and the filter's rates, and the rate of v - I (computed once each)."""
        if saturated in self._shared:
            return self._shared[saturated]
        pl, c, n, nz = self.pl, self.ctrl, self.n, self.nz
        X = np.zeros((n, nz + _NW))
        X[:, :n] = np.eye(n)
        w0, d, us, _ = (self._unit(nz + i) for i in range(_NW))
        # held: r is the first input; linear: r is the last state and w0 its slope
        r, slope = (self._unit(nz - 1), w0) if self.linear_r else (w0, None)
        integral = self._unit(n)
        cx = np.zeros(nz + _NW)
        cx[:n] = pl.C
        a = c.kp * c.bsp * r + integral          # v = a - ky y
        if self.has_filter:
            kdf = c.kd / c.tf
            xf = self._unit(n + 1)
            a = a + kdf * c.bsd * r - kdf * xf
        if self.pure_derivative:
            cax = np.zeros(nz + _NW)
            cax[:n] = pl.C @ pl.A
            a = a - c.kd * cax
            if self.linear_r:                     # the ramp's derivative; a held r has none
                a = a + c.kd * c.bsd * slope
        u = us if saturated else (a - self.ky * (cx + pl.Dd * d)) / (1 + self.ky * pl.D)
        y = cx + pl.D * u + pl.Dd * d
        v = a - self.ky * y
        e = r - y
        dx = pl.A @ X + np.outer(pl.B, u) + np.outer(pl.Bd, d)
        dxf = (c.bsd * r - y - xf) / c.tf if self.has_filter else None
        # the rate of v - I (which does not depend on I): v' = I' + slide_rate
        slide_rate = (v - integral)[:n] @ dx
        if self.has_filter:
            slide_rate = slide_rate + v[n + 1] * dxf
        if self.linear_r:
            slide_rate = slide_rate + v[nz - 1] * slope
        self._shared[saturated] = (slope, u, y, v, e, dx, dxf, slide_rate)
        return self._shared[saturated]

    def _build(self, mode: Mode) -> _System:
        c, nz, side = self.ctrl, self.nz, mode.side
        slope, u, y, v, e, dx, dxf, slide_rate = self._signals(side != 0)
        one = self._unit(nz + _NW - 1)
        if mode.frozen:
            dI = np.zeros(nz + _NW)
        elif mode.sliding:
            dI = -slide_rate
        elif side != 0 and c.antiwindup == "backcalc" and math.isfinite(c.tracking_time):
            dI = c.ki * e + (u - v) / c.tracking_time
        else:
            dI = c.ki * e
        dz = np.vstack([dx, dI] + ([dxf] if self.has_filter else [])
                       + ([slope] if self.linear_r else []))
        guards, targets = [], []
        usat = 0.0 if side == 0 else c.u_max if side > 0 else c.u_min
        if side == 0:
            if math.isfinite(c.u_max):
                guards.append(c.u_max * one - v)
                targets.append(Mode.UPPER)
            if math.isfinite(c.u_min):
                guards.append(v - c.u_min * one)
                targets.append(Mode.LOWER)
        elif mode.sliding:
            guards.append(side * dI)                     # frozen flow points inwards
            targets.append(Mode.at(side, "frozen"))
            guards.append(side * (c.ki * e - dI))        # running flow points inwards
            targets.append(Mode.LINEAR)
        else:
            guards.append(side * (v - usat * one))
            targets.append(Mode.LINEAR)
            if c.antiwindup == "clamp":
                guards.append((side if mode.frozen else -side) * e)
                targets.append(Mode.at(side, "run" if mode.frozen else "frozen"))
        return _System(mode, dz[:, :nz], dz[:, nz:], np.vstack([y, u, v, e]),
                       np.array(guards).reshape(len(guards), nz + _NW), targets, usat)

    def system(self, mode: Mode) -> _System:
        if mode not in self.systems:
            self.systems[mode] = self._build(mode)
        return self.systems[mode]

    def stepper(self, mode: Mode) -> _System:
        """The mode with its one-step discretisation (computed once per mode)."""
        s = self.system(mode)
        if s.Phi is None:
            s.Phi, s.Gam = s.step(self.h)
        return self._with_inner(s)

    def _with_inner(self, s: _System) -> _System:
        if s.fast is None:          # |eigenvalue| <= ||Ab||: a small norm needs no eigvals
            s.fast = bool(s.taylor()[0] * self.h > 1
                          and np.abs(np.linalg.eigvals(s.A)).max() * self.h > 1)
        if s.fast and s.inner is None:              # the guards at the inner instants
            inner = s.guards[:, :self.nz] @ zoh_inside(s.A, s.B, self.h, _INNER)
            inner[:, :, self.nz:] += s.guards[:, self.nz:]
            s.inner = inner.reshape(-1, self.nz + _NW).T
        return s

    def _inside(self, s: _System, z: np.ndarray, w: np.ndarray, elapsed: float,
                z_end: np.ndarray, dip: bool = True) -> float | None:
        """The first instant after ``elapsed`` (s into the step; ``z_end`` at its end) at
        which a guard of the mode is violated, as time from ``elapsed``, or None: in a fast
        mode the first inner instant, then (``dip``) the bottom of a dip (:meth:`_dip`)."""
        dt, ng, inner = self.h / _INNER, s.guards.shape[0], self._with_inner(s).inner
        first = int(elapsed // dt) + 1
        if not ng:
            return None
        if s.fast and first < _INNER:
            if elapsed == 0:                    # at a sample: the inner instants at once
                g = (np.concatenate([z, w]) @ inner).reshape(-1, ng)
            else:                               # the next one, and the rest from there
                zj = s.flow(z, w, first * dt - elapsed)
                later = np.concatenate([zj, w]) @ inner[:, :ng * (_INNER - 1 - first)]
                g = np.concatenate([s.guard_values(zj, w), later]).reshape(-1, ng)
            bad = np.flatnonzero(~(g >= -self.tol).all(axis=1))
            return (first + bad[0]) * dt - elapsed if bad.size else None
        return None if s.fast or not dip else self._dip(s, z, w, self.h - elapsed, z_end)

    def _dip_suspects(self, s: _System, Z0: np.ndarray, Z1: np.ndarray, W: np.ndarray,
                      T: float) -> np.ndarray:
        """Which guards (columns) may dip below zero and come back inside steps of T s from
        the states ``Z0`` to ``Z1`` (rows) under the inputs ``W``: those that fall at the
        start, rise at the end, and whose cubic through the end values and rates (Hermite)
        comes within its error bound of zero, ``T^4/384`` times the guard's fourth
        derivative (its largest at the ends, times e: no time constant is shorter than T).
        In a fast mode, every guard that falls and rises."""
        nz = self.nz
        rate_z, rate_w, rate4 = s.rates()
        gw = W @ s.guards[:, nz:].T
        d0, d1 = Z0 @ rate_z.T + W @ rate_w.T, Z1 @ rate_z.T + W @ rate_w.T
        falls_rises = (d0 < 0) & (d1 > 0)
        rows = np.flatnonzero(falls_rises.any(axis=1))
        if not rows.size or s.fast:         # a fast mode's are looked at inner instants
            return falls_rises
        Z0, Z1, W, d0, d1 = Z0[rows], Z1[rows], W[rows], d0[rows], d1[rows]
        g0, g1 = Z0 @ s.guards[:, :nz].T + gw[rows], Z1 @ s.guards[:, :nz].T + gw[rows]
        fourth = np.maximum(np.abs((Z0 @ s.A.T + W @ s.B.T) @ rate4.T),
                            np.abs((Z1 @ s.A.T + W @ s.B.T) @ rate4.T))
        x = _HERMITE_AT[:, None, None]
        cubic = ((2 * x**3 - 3 * x**2 + 1) * g0 + (x**3 - 2 * x**2 + x) * T * d0
                 + (3 * x**2 - 2 * x**3) * g1 + (x**3 - x**2) * T * d1)
        close = cubic.min(axis=0) < math.e * T**4 / 384 * fourth + self.tol
        falls_rises[rows] &= close
        return falls_rises

    def _dip(self, s: _System, z: np.ndarray, w: np.ndarray, T: float,
             z_end: np.ndarray) -> float | None:
        """The bottom of a dip below zero of a guard that holds at both ends of [0, T]
        (from ``z`` to ``z_end``), as time from ``z``; None if there is none. Each guard
        that may dip (:meth:`_dip_suspects`) is followed exactly: brentq on its rate along
        the exact solution, and its value there."""
        rate_z, rate_w, _ = s.rates()
        if not ((rate_z @ z + rate_w @ w < 0) & (rate_z @ z_end + rate_w @ w > 0)).any():
            return None                         # no guard falls, then rises
        bottom = None
        suspects = self._dip_suspects(s, z[None], z_end[None], w[None], T)[0]
        ends = {0.0: z, T: z_end}               # brentq starts at the ends: their states
        for j in np.flatnonzero(suspects):
            def rate(tau: float, j: int = j) -> float:
                zt = ends[tau] if tau in ends else s.flow(z, w, tau)
                return float(rate_z[j] @ zt + rate_w[j] @ w)

            if not rate(0.0) < 0 < rate(T):     # rounding: no sign change after all
                continue
            tau = scipy.optimize.brentq(rate, 0.0, T, xtol=1e-9 * self.h)
            if s.guard_values(s.flow(z, w, tau), w)[j] < -self.tol:
                bottom = tau if bottom is None else min(bottom, tau)
        return bottom

    def _dips(self, s: _System, Zc: np.ndarray, rd: np.ndarray, G: np.ndarray,
              gw: np.ndarray, upto: int, checked: np.ndarray
              ) -> tuple[int, float | None] | None:
        """The first step before ``upto`` of a scanned run (states ``Zc``, inputs ``rd``,
        guards ``G + gw`` at the samples) not ``checked`` at inner instants already, inside
        which a guard dips below zero and comes back, and the bottom of the dip
        (:meth:`_dip`; None in a fast mode, where an inner instant shows it); None if
        there is none."""
        rate_z, rate_w, _ = s.rates()
        # first (cheap, every step): the guard falls, then rises, and is within its rates
        # times h of zero (a parabola with those end rates dips at most half that deep)
        Dz = Zc[:upto + 1] @ rate_z.T
        Dw = rd[:upto] @ rate_w[:, :2].T + rate_w[:, 2:] @ [s.usat, 1.0]
        d0, d1 = Dz[:-1] + Dw, Dz[1:] + Dw
        low = np.minimum(G[:upto], G[1:upto + 1]) + gw[:upto]
        maybe = (d0 < 0) & (d1 > 0) & (low < self.h * np.maximum(-d0, d1) + self.tol)
        rows = np.flatnonzero(maybe.any(axis=1) & ~checked[:upto])
        if not rows.size:
            return None
        W = np.column_stack([rd[rows], np.broadcast_to([s.usat, 1.0], (rows.size, 2))])
        suspect = self._dip_suspects(s, Zc[rows], Zc[rows + 1], W, self.h)
        rows, W = rows[suspect.any(axis=1)], W[suspect.any(axis=1)]
        if s.fast and rows.size:        # at the inner instants; _inside finds which
            g = np.column_stack([Zc[rows], W]) @ s.inner
            bad = rows[~(g.min(axis=1) >= -self.tol)]
            return (int(bad[0]), None) if bad.size else None
        for i, w in zip(rows, W, strict=True):
            bottom = self._dip(s, Zc[i], w, self.h, Zc[i + 1])
            if bottom is not None:
                return int(i), bottom
        return None

    def _slides(self, side: int, z: np.ndarray, r: float, d: float,
                v: float | None = None) -> bool:
        """Clamp: is the state on the boundary v = limit with both flows pointing into it?"""
        limit = self.ctrl.u_max if side > 0 else self.ctrl.u_min
        if self.ctrl.antiwindup != "clamp" or not math.isfinite(limit):
            return False
        if v is None:
            lin = self.system(Mode.LINEAR)
            v = lin.value(Row.V, z, lin.inputs(r, d))
        if abs(v - limit) > 10 * self.tol:
            return False
        s = self.system(Mode.at(side, "slide"))
        return bool(np.all(s.guard_values(z, s.inputs(r, d)) >= -self.tol))

    def _entered(self, side: int, z: np.ndarray, r: float, d: float) -> Mode:
        """Entering saturation at ``side``: the clamp stops the integrator if the error
        points further out."""
        mode = Mode.at(side)
        if self.ctrl.antiwindup == "clamp":
            s = self.system(mode)
            if side * s.value(Row.E, z, s.inputs(r, d)) > 0:
                return Mode.at(side, "frozen")
        return mode

    def classify(self, z: np.ndarray, r: float, d: float) -> Mode:
        """The mode the loop is in at state z with inputs r, d."""
        c = self.ctrl
        lin = self.system(Mode.LINEAR)
        v = lin.value(Row.V, z, lin.inputs(r, d))
        for side in (1, -1):
            if self._slides(side, z, r, d, v):
                return Mode.at(side, "slide")
        side = 1 if v > c.u_max else -1 if v < c.u_min else 0
        return Mode.LINEAR if side == 0 else self._entered(side, z, r, d)

    def _crossing(self, s: _System, z: np.ndarray, w: np.ndarray, T: float,
                  z_end: np.ndarray) -> tuple[float, int, np.ndarray]:
        """Earliest instant in [0, T] at which a guard of the mode crosses zero (brentq)."""
        g_start = s.guard_values(z, w)
        if np.any(g_start < -self.tol):          # already outside: switch at once
            return 0.0, int(np.argmin(g_start)), z
        for _ in range(s.guards.shape[0]):
            g_end = s.guard_values(z_end, w)
            bad = np.flatnonzero(~(g_end >= -self.tol))
            found = [(0.0, z) if g_start[j] <= 0 else         # on the guard and leaving
                     self._root(s, j, z, w, T, g_start[j], z_end, g_end[j]) for j in bad]
            i = min(range(len(found)), key=lambda i: found[i][0])
            (T, z_end), j = found[i], int(bad[i])
            others = np.delete(s.guard_values(z_end, w), j)
            if np.all(others >= -self.tol):
                break
        return T, j, z_end

    def _root(self, s: _System, j: int, z: np.ndarray, w: np.ndarray, T: float, g0: float,
              z_end: np.ndarray, g_end: float) -> tuple[float, np.ndarray]:
        """brentq on guard j of the exact solution over [0, T]: the instant and the state.

        The ends are known, and each state brentq visits is kept for the one it returns:
        about five exact flows (:meth:`motorlib.modes.ModeSystem.flow`) per instant;
        scipy's Newton and toms748 cost more (``benchmarks/bench_pid.py`` shows brentq's
        share of the run).
        """
        nz = self.nz
        gz, gw = s.guards[j, :nz], s.guards[j, nz:] @ w
        states = {0.0: (z, g0), T: (z_end, g_end)}

        def g(tau: float) -> float:
            if tau not in states:
                zt = s.flow(z, w, tau)
                states[tau] = (zt, float(gz @ zt + gw))
            return states[tau][1]

        # 1e-9 steps: the guard there is far inside the tolerance the modes are told
        # apart by (rates of at most ~1e4 V/s), so the next mode starts inside its guards
        xtol = 1e-9 * self.h
        tau = scipy.optimize.brentq(g, 0.0, T, xtol=xtol)
        # past the crossing, not on the mode's side of it: the next mode then starts
        # inside its own guard, and is not taken for one that is left at once
        if g(tau) > 0:
            tau = min(T, tau + 2 * xtol)
            if g(tau) > 0:
                tau = T
        return tau, states[tau][0]

    def event_step(self, z: np.ndarray, mode: Mode, r: float, d: float,
                   z_end: np.ndarray, inside: float | None = None) -> np.ndarray:
        """One sample step inside which the mode changes: split at each switching instant.

        ``inside``: an instant in the step at which a guard is already violated (the
        step may end back inside the mode).
        """
        s = self.system(mode)
        remaining = self.h
        for _ in range(_MAX_EVENTS_PER_STEP):
            w = s.inputs(r, d)
            if inside is None and remaining < self.h:
                inside = self._inside(s, z, w, self.h - remaining, z_end)
            if inside is not None:
                tau, j, z = self._crossing(s, z, w, inside, s.flow(z, w, inside))
                inside = None
            elif np.all(s.guard_values(z_end, w) >= -self.tol):
                return z_end
            else:
                tau, j, z = self._crossing(s, z, w, remaining, z_end)
            self.n_events += 1
            target = s.targets[j]
            side = target.side or s.mode.side
            if not s.mode.sliding and target.side != s.mode.side and \
                    self._slides(side, z, r, d):
                target = Mode.at(side, "slide")      # crossing v = limit into sliding
            elif s.mode == Mode.LINEAR:
                target = self._entered(target.side, z, r, d)
            s = self.system(target)
            remaining -= tau
            if remaining <= 0:
                return z
            z_end = s.flow(z, s.inputs(r, d), remaining)
        return z_end

    def run(self, r: np.ndarray, d: np.ndarray, z0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """States at every sample (from ``z0``) and the mode of every step.

        ``r`` is the first input: the reference, or with ``linear_r`` its slope.

        A run of steps in one mode is scanned up to the next jump of the inputs (at most
        :data:`_CHUNK_MAX` steps; :data:`_CHUNK` if they change almost every sample) and
        cut at the first sample whose mode differs or the first step inside which it changes.
        """
        N, nz = r.size, self.nz
        Z = np.zeros((N, nz))
        Z[0] = z0
        rd = np.column_stack([r, d])
        mode_at = np.zeros(N, dtype=int)
        changes = np.flatnonzero(np.any(np.diff(rd, axis=0) != 0, axis=1)) + 1
        k = 0
        while k < N - 1:
            mode = self.classify(Z[k], r[k], d[k])
            s = self.stepper(mode)
            nxt = changes[np.searchsorted(changes, k + 1):][:1]
            L = int(nxt[0]) - k if nxt.size and nxt[0] - k >= _CHUNK_MIN else _CHUNK
            L = min(L, _CHUNK_MAX if mode == Mode.LINEAR else _CHUNK_SATURATED, N - 1 - k)
            const = np.array([s.usat, 1.0])
            Zc = scan(s.Phi, rd[k:k + L] @ s.Gam[:, :2].T + s.Gam[:, 2:] @ const, Z[k])
            j, at_sample = L, False
            if s.guards.size:
                G = Zc @ s.guards[:, :nz].T
                gw = rd[k:k + L] @ s.guards[:, nz:nz + 2].T + s.guards[:, nz + 2:] @ const
                # NaN or inf (an unstable mode run too far) count as violations
                bad_end = ~((G[1:] + gw).min(axis=1) >= -self.tol)
                checked = np.zeros(L, dtype=bool)
                if s.fast:      # steps a transient may cross and leave: the inner instants
                    at = changes[np.searchsorted(changes, k):np.searchsorted(changes, k + L)] - k
                    near = np.concatenate([[0], at, at[at < L - 1] + 1])
                    inner = (Zc[near] @ s.inner[:nz] + rd[k + near] @ s.inner[nz:nz + 2]
                             + const @ s.inner[nz + 2:])
                    bad_end[near] |= ~(inner.min(axis=1) >= -self.tol)
                    checked[near] = True
                j_end = int(np.argmax(bad_end)) if bad_end.any() else L
                dip = self._dips(s, Zc, rd[k:k + L], G, gw, j_end, checked)
                j_end = j_end if dip is None else dip[0]
                # at a sample the guards change only where r or d jumps
                jumps = changes[np.searchsorted(changes, k + 1):
                                np.searchsorted(changes, k + min(j_end, L - 1) + 1)] - k
                bad_start = ~((G[jumps] + gw[jumps]).min(axis=1) >= -self.tol)
                if mode.sliding:      # a jump moves v off the limit: classify again there
                    bad_start |= True
                j_start = int(jumps[np.argmax(bad_start)]) if bad_start.any() else L
                j, at_sample = min(j_start, j_end), j_start <= j_end and j_start < L
            Z[k + 1:k + j + 1] = Zc[1:j + 1]
            mode_at[k:k + j] = mode
            if j == L or at_sample:
                k += j
                continue
            mode_at[k + j] = mode
            inside = dip[1] if dip is not None and dip[0] == j and dip[1] is not None else \
                self._inside(s, Zc[j], s.inputs(r[k + j], d[k + j]), 0.0, Zc[j + 1], dip=False)
            Z[k + j + 1] = self.event_step(Zc[j], mode, r[k + j], d[k + j], Zc[j + 1], inside)
            k += j + 1
        mode_at[N - 1] = self.classify(Z[N - 1], r[N - 1], d[N - 1])
        return Z, mode_at

    def signals(self, Z: np.ndarray, mode_at: np.ndarray, r: np.ndarray,
                d: np.ndarray) -> np.ndarray:
        """y, u, v, e (rows, in :class:`Row` order) at every sample."""
        nz = self.nz
        rd = np.vstack([r, d])
        lin = self.system(Mode.LINEAR)
        sig = lin.rows[:, :nz] @ Z.T + lin.rows[:, nz:nz + 2] @ rd + lin.rows[:, -1:]
        for mode, s in self.systems.items():
            sel = np.flatnonzero(mode_at == mode) if mode != Mode.LINEAR else []
            if len(sel):
                sig[:, sel] = (s.rows[:, :nz] @ Z[sel].T + s.rows[:, nz:nz + 2] @ rd[:, sel]
                               + (s.rows[:, nz + 2:] @ [s.usat, 1.0])[:, None])
        return sig


# --------------------------------------------------------------------------- simulate


def _check_signals(t: object, r: object, disturbance: object, digital_pid: bool) -> tuple:
    h = sample_time(t)
    t, r = floats(t, "t"), floats(r, "r")
    if r.shape != t.shape:
        raise ValueError(f"r must have the same length as t ({t.size}), got shape {r.shape}")
    finite_array(r, "r")
    if disturbance is None:
        return t, r, np.zeros_like(t), h
    if callable(disturbance):
        if not digital_pid:
            raise ValueError("disturbance: a function of the output needs a digital PID "
                             "(ctrl.ts set); the continuous loop takes an array")
        return t, r, disturbance, h
    d = floats(disturbance, "disturbance")
    if d.shape != t.shape:
        raise ValueError(f"disturbance must have the same length as t ({t.size}), "
                         f"got shape {d.shape}")
    return t, r, finite_array(d, "disturbance"), h


def simulate(plant: control.LTI | MotorParams, ctrl: PID, t: object, r: object,
             disturbance: object = None, *, output: str = "position",
             disturbance_input: str = "voltage", r_between: str = "hold") -> SimResult:
    r"""Simulate the PID loop with saturation, exactly between samples.

    Parameters
    ----------
    plant : control.LTI or MotorParams
        Proper continuous-time SISO model from voltage to the controlled output:
        position (``ml.first_order(K, tau) * ml.integrator()``, ``ml.position_tf(p)``)
        or, for velocity control, velocity (``ml.first_order(K, tau)``). A
        :class:`MotorParams` is Model 1 in its physical states (current, velocity,
        angle), the same dynamics as :func:`motorlib.position_tf`.
    ctrl : PID
        The controller. With ``ctrl.ts`` set the PID is digital (sampled every
        ``ts``, output held); otherwise it is continuous.
    t : array_like
        Uniform, increasing sample times (s), starting from rest.
    r : array_like
        Reference at the times t (same length), held constant between samples or,
        with ``r_between="linear"``, joined by straight lines.
    disturbance : array_like or callable, optional
        Input disturbance at the times t, held between samples: a voltage added to
        the plant input, or (``disturbance_input="torque"``, plant as MotorParams) a
        load torque in N m acting on the shaft. With a digital PID it may be a
        function of the output, ``disturbance(k, y) -> float``, called at every
        sample ``k`` in order with ``y[k]``; its value is held to ``t[k + 1]``
        (:func:`motorlib.digital.run`), e.g. gravity as a function of the angle.
    output : {"position", "velocity"}
        Which output of a MotorParams plant is controlled (and what ``res.plot``
        labels).
    disturbance_input : {"voltage", "torque"}
        Where the disturbance enters.
    r_between : {"hold", "linear"}
        How the reference goes from one sample to the next. "hold": a staircase, as
        the DCMCT's software generates it, and exact for a square wave. "linear": a
        ramp, the continuous signal of a function generator (a sine sampled every
        1 ms differs from its chords by at most ``A (2 pi f h)^2 / 8``, 0.05 % of the
        amplitude at 10 Hz). A staircase kicks the derivative at every sample: with
        a short ``tf`` each kick hits the limit, which a ramp does not. The digital PID
        reads r only at its samples, so its result is the same either way.

    Returns
    -------
    SimResult
        t, r, y, u (and v, e, integral, saturated, ...) at the sample times;
        ``res.plot()`` draws them.

    Raises
    ------
    ValueError
        Bad t (not 1-D, not increasing, not uniform), r or disturbance of another
        length, a callable disturbance with a continuous PID, an improper or MIMO
        plant, or an ideal derivative (tf = 0) on a plant of relative degree one.

    Notes
    -----
    Without saturation the result is the linear closed loop ``P C_r / (1 + P C_y)``
    driven by the reference, to rounding. An ideal derivative (``tf = 0``)
    differentiates the held reference as zero (its impulses at the sample instants
    are left out) and the linear one as its slope; use ``tf > 0`` to model the DCMCT.
    With unstable gains and finite limits the signals stay finite (the saturation
    bounds u); without limits they may grow without bound.

    Examples
    --------
    >>> import numpy as np, motorlib as ml
    >>> P = ml.first_order(17.49, 0.0815) * ml.integrator()
    >>> t = ml.time_vector(3.0, 1e-3)
    >>> res = ml.simulate(P, ml.PID(kp=1.0), t, ml.step(t))
    >>> round(float(res.y[-1]), 4), res.saturation_reached
    (1.0, False)
    >>> digital = ml.PID(kp=1.0, ts=1e-3)            # sampled at 1 kHz, output held
    >>> leak = ml.simulate(P, digital, t, ml.step(t), disturbance=lambda k, y: -0.1 * y)
    >>> round(float(leak.y[-1]), 4)                   # kp (1 - y) = 0.1 y
    0.9091
    >>> sharp = ml.PID(kp=10, ki=0.2, kd=2, tf=1e-4, u_min=-15, u_max=15)
    >>> r = ml.sine(t, 1.0, 10.0)
    >>> stairs, ramps = (ml.simulate(P, sharp, t, r, r_between=b) for b in ("hold", "linear"))
    >>> t.size - 1, stairs.n_switches, ramps.n_switches < stairs.n_switches / 2   # steps
    (3000, 2999, True)
    >>> ml.simulate(P, ml.PID(kp=1.0), t, np.ones(5))
    Traceback (most recent call last):
    ...
    ValueError: r must have the same length as t (3001), got shape (5,)
    """
    if not isinstance(ctrl, PID):
        raise ValueError(f"ctrl must be a motorlib.PID, got {type(ctrl).__name__}")
    if r_between not in ("hold", "linear"):
        raise ValueError(f"r_between must be 'hold' or 'linear', got {r_between!r}")
    t, r, d, h = _check_signals(t, r, disturbance, ctrl.ts is not None)
    pl = as_plant(plant, output, disturbance_input)
    with one_blas_thread(), np.errstate(over="ignore", invalid="ignore"):
        if ctrl.ts is not None:
            out = digital.run(pl, ctrl, r, d, h)
            return SimResult(t, r, out["y"], out["u"], out["v"], r - out["y"],
                             out["integral"], out["u"] != out["v"], out["d"], ctrl, 0, output)
        loop = _Loop(pl, ctrl, h, linear_r=r_between == "linear")
        z0 = np.zeros(loop.nz)
        if loop.linear_r:         # the first input is the slope (the last sample's: the one
            first = np.diff(r, append=r[-1:]) / h      # arriving) and r starts as a state
            first[-1] = first[-2] if r.size > 1 else 0.0
            z0[-1] = r[0]
        else:
            first = r
        Z, mode_at = loop.run(first, d, z0)
        y, u, v, e = loop.signals(Z, mode_at, first, d)
    return SimResult(t, r, y, u, v, e, Z[:, loop.n].copy(), mode_at != Mode.LINEAR, d, ctrl,
                     loop.n_events, output)
