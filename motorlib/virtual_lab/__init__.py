r"""A virtual DCMCT rig: the simulated recordings bundled in ``data/``.

The rig is more faithful than Model 1. Its states are the armature current
:math:`i`, the shaft speed :math:`\omega` and the angle :math:`\theta`:

.. math::

    L \frac{di}{dt} = V - R i - K \omega, \qquad
    J \frac{d\omega}{dt} = K i - b \omega - T_c \operatorname{sgn}\omega
        - g \sum_k m_k r_k \sin(\theta + \phi_k), \qquad
    \frac{d\theta}{dt} = \omega,

with the amplifier limits :math:`|V| \le 15` V and :math:`|i| \le 1.5` A,
Coulomb friction :math:`T_c` (the shaft sticks while the driving torque is
smaller), a 4096 counts/rev encoder, velocity measured with noise, and a
digital PID in the DCMCT form at 1 kHz, logged at 100 Hz like QETii.

The electrical pole :math:`R/L \approx 12\,900` rad/s is stiff, so the linear
part is integrated exactly (matrix exponential, zero-order hold) over
0.1 ms sub-steps of each 1 ms control tick. Gravity is held over a sub-step
at the predicted mid-step angle, Coulomb friction is implicit (it opposes the
end-of-step velocity and holds the shaft when it can stop it within the
step), and the current limit switches the sub-step to current-held dynamics.
Every random part is seeded: the same call returns the same arrays, bit for
bit. The parameters and their sources are listed in ``data/README.md``.

Examples
--------
>>> import motorlib as ml
>>> t, y, r, extra = ml.run_experiment("no_weights", seed=1)
>>> t.shape, float(t[1] - t[0])
((1200,), 0.01)
>>> float(r[120]), round(float(y[120]), 3)     # settled at 1.2 s, within friction's dead band
(1.0, 1.006)
"""

from __future__ import annotations

import argparse
import math
import numbers
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..matfile import write_mat_raw_names
from ..params import DCMCT, G, MotorParams, weight_inertia
from ..pid import PID, DigitalPID
from ..portable import zoh
from ..signals import sine, square
from ..statespace import LinearPlant
from ..validation import number

__all__ = [
    "BRASS",
    "ALUMINIUM",
    "SIDE_A",
    "SIDE_B",
    "Weight",
    "Rig",
    "ExperimentSettings",
    "experiment_pid",
    "experiment_settings",
    "EXPERIMENTS",
    "RAW_FILES",
    "provided_model",
    "run_experiment",
    "velocity_test",
    "generate_dataset",
]

#: Mass of the brass weight, kg (lab handout).
BRASS = 0.020
#: Mass of the aluminium weight, kg (lab handout).
ALUMINIUM = 0.0065
#: Distance of a weight's centre from the shaft, m (assumed; the load disk's
#: radius is 0.0248 m).
WEIGHT_RADIUS = 0.020
#: Where a weight sits on the disk, as its angle from the bottom of the
#: (vertical) disk at theta = 0, rad: side A is a quarter turn one way ...
SIDE_A = math.pi / 2
#: ... and side B the opposite point.
SIDE_B = -math.pi / 2

#: Base seed of the bundled data set; the k-th entry of EXPERIMENTS uses
#: DATASET_SEED + k, the open-loop velocity test DATASET_SEED - 1.
DATASET_SEED = 2026


@dataclass(frozen=True)
class Weight:
    """A point weight fixed on the vertical load disk.

    Parameters
    ----------
    mass : float
        kg, >= 0 (:data:`BRASS` or :data:`ALUMINIUM` in the lab).
    angle : float
        Its angle from the bottom of the disk when theta = 0, rad
        (:data:`SIDE_A` or :data:`SIDE_B`). It adds the gravity torque
        ``-m g r sin(theta + angle)`` (pulling it towards the bottom).
    radius : float
        Distance from the shaft, m (default :data:`WEIGHT_RADIUS`).

    Examples
    --------
    >>> w = Weight(BRASS, SIDE_A)
    >>> round(w.inertia, 12)      # m r^2, kg m^2
    8e-06
    >>> Weight(-0.02, SIDE_A)
    Traceback (most recent call last):
    ...
    ValueError: Weight: mass must be a finite number >= 0 kg, got -0.02
    """

    mass: float
    angle: float
    radius: float = WEIGHT_RADIUS

    def __post_init__(self) -> None:
        for name, unit in (("mass", "kg"), ("radius", "m")):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real) or not (
                math.isfinite(value) and value >= 0
            ):
                raise ValueError(f"Weight: {name} must be a finite number >= 0 {unit}, "
                                 f"got {value!r}")
            object.__setattr__(self, name, float(value))
        object.__setattr__(self, "angle", number("Weight: angle (rad)", self.angle))

    @property
    def inertia(self) -> float:
        """m r^2, kg m^2."""
        return weight_inertia(self.mass, self.radius)


@dataclass(frozen=True)
class Rig:
    """The virtual rig's parameters besides the motor's.

    Parameters
    ----------
    motor : MotorParams
        Motor, load disk and amplifier limits (``V_max``, ``I_max``);
        default the datasheet's :data:`motorlib.DCMCT`.
    coulomb : float
        Coulomb friction torque, N m (assumed, see data/README.md).
    encoder_counts : int
        Encoder counts per revolution (quadrature-decoded).
    velocity_noise : float
        Standard deviation of the measured velocity's white noise, rad/s.
    voltage_noise : float
        Standard deviation of the amplifier's output noise, V, drawn anew at
        every control tick.
    control_rate, log_rate : float
        Control-loop and logging rates, Hz; ``control_rate / log_rate`` must
        be a whole number.
    substeps : int
        Integration sub-steps per control tick.

    Examples
    --------
    >>> RIG.encoder_counts, RIG.control_rate, RIG.log_rate
    (4096, 1000.0, 100.0)
    >>> Rig(coulomb=-1.0)
    Traceback (most recent call last):
    ...
    ValueError: Rig: coulomb must be a finite number >= 0, got -1.0
    """

    motor: MotorParams = DCMCT
    coulomb: float = 2.0e-4
    encoder_counts: int = 4096
    velocity_noise: float = 0.1
    voltage_noise: float = 0.01
    control_rate: float = 1000.0
    log_rate: float = 100.0
    substeps: int = 10

    def __post_init__(self) -> None:
        if not isinstance(self.motor, MotorParams):
            raise ValueError(f"Rig: motor must be a MotorParams, got {type(self.motor).__name__}")
        for name in ("coulomb", "velocity_noise", "voltage_noise"):
            object.__setattr__(self, name, number(f"Rig: {name}", getattr(self, name), 0))
        for name in ("control_rate", "log_rate"):
            object.__setattr__(self, name,
                               number(f"Rig: {name}", getattr(self, name), 0, strict=True))
        for name in ("encoder_counts", "substeps"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
                raise ValueError(f"Rig: {name} must be a whole number >= 1, got {value!r}")
            object.__setattr__(self, name, int(value))
        ratio = self.control_rate / self.log_rate
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ValueError(f"Rig: control_rate / log_rate must be a whole number >= 1, got "
                             f"{self.control_rate:g} / {self.log_rate:g}")

    @property
    def count(self) -> float:
        """One encoder count, rad."""
        return 2 * math.pi / self.encoder_counts


#: The rig that made the bundled data set.
RIG = Rig()


@dataclass(frozen=True)
class ExperimentSettings:
    """One position-control run: reference, PID gains, weights, record length.

    The PID is the DCMCT form
    ``U = kp (bsp R - Y) + kd s / (tf s + 1) (bsd R - Y) + ki / s (R - Y)``.

    Parameters
    ----------
    name : str
        File stem; the QETii variable is ``<name>_Value``.
    description : str
        What was changed, in words.
    waveform : {"square", "sine"}
        Reference generator; starts at t = 0 (a square wave starts high).
    amplitude : float
        rad, > 0.
    frequency : float
        Hz, > 0.
    duration : float
        Record length, s; at least one period of the reference.
    kp, ki, kd, bsp, bsd, tf : float
        PID gains (V/rad, V/(rad s), V s/rad), set-point weights and the
        derivative filter's time constant (s); all >= 0.
    weights : tuple of Weight
        Weights on the disk.

    Examples
    --------
    >>> s = EXPERIMENTS["no_weights_F004"]
    >>> s.frequency, s.duration
    (0.04, 52.0)
    >>> ExperimentSettings("short", frequency=0.04, duration=12.0)
    Traceback (most recent call last):
    ...
    ValueError: ExperimentSettings 'short': duration 12 s is shorter than one period of the \
reference (1/frequency = 25 s); record at least 25 s
    """

    name: str
    description: str = ""
    waveform: str = "square"
    amplitude: float = 1.0
    frequency: float = 0.4
    duration: float = 12.0
    kp: float = 5.0
    ki: float = 0.2
    kd: float = 0.15
    bsp: float = 1.0
    bsd: float = 1.0
    tf: float = 0.006
    weights: tuple[Weight, ...] = field(default=())

    def __post_init__(self) -> None:
        who = f"ExperimentSettings {self.name!r}"
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"ExperimentSettings: name must be a non-empty str, got {self.name!r}")
        if self.waveform not in _WAVEFORMS:
            raise ValueError(f"{who}: waveform must be one of {sorted(_WAVEFORMS)}, "
                             f"got {self.waveform!r}")
        for name in ("amplitude", "frequency", "duration"):
            object.__setattr__(self, name,
                               number(f"{who}: {name}", getattr(self, name), 0, strict=True))
        for name in ("kp", "ki", "kd", "bsp", "bsd", "tf"):
            object.__setattr__(self, name, number(f"{who}: {name}", getattr(self, name), 0))
        if isinstance(self.weights, Weight) or not isinstance(self.weights, (tuple, list)):
            raise ValueError(f"{who}: weights must be a tuple of Weight objects (one weight: "
                             f"(w,)), got {self.weights!r}")
        weights = tuple(self.weights)
        for w in weights:
            if not isinstance(w, Weight):
                raise ValueError(f"{who}: weights must be Weight objects, got {w!r}")
        object.__setattr__(self, "weights", weights)
        period = 1.0 / self.frequency
        if self.duration < period * (1 - 1e-12):
            raise ValueError(f"{who}: duration {self.duration:g} s is shorter than one period "
                             f"of the reference (1/frequency = {period:g} s); "
                             f"record at least {period:g} s")

    def reference(self, t: np.ndarray) -> np.ndarray:
        """The reference (rad) at times ``t`` (s).

        Examples
        --------
        >>> EXPERIMENTS["no_weights"].reference(np.array([0.0, 1.25]))
        array([ 1., -1.])
        """
        return _WAVEFORMS[self.waveform](t, amplitude=self.amplitude, frequency=self.frequency)


_WAVEFORMS: dict[str, Callable[..., np.ndarray]] = {"square": square, "sine": sine}


def _experiments() -> dict[str, ExperimentSettings]:
    al_a, al_b = Weight(ALUMINIUM, SIDE_A), Weight(ALUMINIUM, SIDE_B)
    br_a, br_b = Weight(BRASS, SIDE_A), Weight(BRASS, SIDE_B)
    runs = [
        ExperimentSettings("no_weights", "no weights (control run)"),
        ExperimentSettings("weights_1a", "1 aluminium weight on side A", weights=(al_a,)),
        ExperimentSettings("weights_1b", "1 brass weight on side A", weights=(br_a,)),
        ExperimentSettings("weights_2a", "2 aluminium weights, sides A and B",
                           weights=(al_a, al_b)),
        ExperimentSettings("weights_2b", "2 brass weights, sides A and B", weights=(br_a, br_b)),
        ExperimentSettings("no_weights_A01", "amplitude 0.1 rad", amplitude=0.1),
        ExperimentSettings("no_weights_A10", "amplitude 10 rad", amplitude=10.0),
        ExperimentSettings("no_weights_F4", "frequency 4 Hz", frequency=4.0),
        ExperimentSettings("no_weights_F004", "frequency 0.04 Hz (two periods + 2 s)",
                           frequency=0.04, duration=52.0),
        ExperimentSettings("weights_2a_A01", "2 aluminium weights, amplitude 0.1 rad",
                           amplitude=0.1, weights=(al_a, al_b)),
        ExperimentSettings("weights_2a_A10", "2 aluminium weights, amplitude 10 rad",
                           amplitude=10.0, weights=(al_a, al_b)),
        ExperimentSettings("no_weights_bsd0", "derivative set-point weight bsd = 0", bsd=0.0),
        ExperimentSettings("no_weights_sine", "sine reference, 1 rad at 0.4 Hz",
                           waveform="sine"),
        # the lab brief: "compare bsd = 0 and bsd = 1 with step and sine tests"; appended
        # last so that every earlier run keeps its seed (and its bytes)
        ExperimentSettings("no_weights_sine_bsd0", "sine reference, bsd = 0",
                           waveform="sine", bsd=0.0),
    ]
    return {run.name: run for run in runs}


#: The bundled position-control runs, file stem -> settings (kp = 5, ki = 0.2,
#: kd = 0.15, bsp = bsd = 1, tf = 0.006, square wave 1 rad at 0.4 Hz unless changed).
EXPERIMENTS: dict[str, ExperimentSettings] = _experiments()

#: data/raw/: file stem as the rig writes it (variable ``<stem>_Value``) ->
#: the experiment it holds. MATLAB refuses these variable names.
RAW_FILES: dict[str, str] = {
    "1a weights": "weights_1a",
    "_1b_weights": "weights_1b",
    "_2b_weights": "weights_2b",
    "2a weights A01": "weights_2a_A01",
    "2a weights A10": "weights_2a_A10",
    "no weights F4 #2": "no_weights_F4",
}


# ---------------------------------------------------------------------------
# The plant: exact discretisation and the integrator
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class _SubStep:
    """One rig's sub-step coefficients with one load (Model 1's ZOH, :mod:`motorlib.portable`:
    the same bits on every machine), as plain floats."""

    full: tuple[float, ...]      # [i, w, th] <- [i, w] and [V, T]: 3 x 4 row-major
    limited: tuple[float, ...]   # [w, th] <- w and torque F, with i held at the limit
    stuck: tuple[float, float]   # i <- i, V with the shaft at rest
    K: float
    coulomb: float
    i_max: float
    v_max: float
    gravity: float               # g * |sum m r e^{j phi}|, N m
    gravity_phase: float         # rad

    @classmethod
    def build(cls, rig: Rig, weights: Sequence[Weight]) -> _SubStep:
        m = rig.motor.with_(J_added=rig.motor.J_added + sum(w.inertia for w in weights))
        h = 1.0 / (rig.control_rate * rig.substeps)
        plant = LinearPlant.of_motor(m)       # states [i, w, th], inputs V and torque
        ad, bd = map(np.array, zoh(plant.A, np.column_stack([plant.B, plant.Bd]), h))
        full = np.hstack([ad[:, :2], bd]).ravel()
        # the mechanical part alone (i held): [w, th] driven by the torque
        ad_m, bd_m = map(np.array, zoh(plant.A[1:, 1:], plant.Bd[1:, None], h))
        limited = (ad_m[0, 0], bd_m[0, 0], ad_m[1, 0], bd_m[1, 0])
        stuck = (math.exp(-m.R * h / m.L), -math.expm1(-m.R * h / m.L) / m.R)
        s = sum(w.mass * w.radius * math.cos(w.angle) for w in weights)
        c = sum(w.mass * w.radius * math.sin(w.angle) for w in weights)
        return cls(tuple(float(x) for x in full), tuple(float(x) for x in limited), stuck, m.K,
                   rig.coulomb, m.I_max, m.V_max, G * math.hypot(s, c), math.atan2(c, s))


def _simulate(rig: Rig, plant: _SubStep, n_ticks: int,
              controller: Callable[[int, float], float],
              voltage_noise: Sequence[float]) -> dict[str, np.ndarray]:
    """Run the rig for ``n_ticks`` control ticks; log every control/log-th tick.

    ``controller(k, encoder_angle)`` returns the commanded voltage for tick k.
    Logged: angle (true), encoder, velocity, current, command, applied voltage,
    each sampled at the start of the logged tick.
    """
    a11, a12, b11, b12, a21, a22, b21, b22, a31, a32, b31, b32 = plant.full
    am, bm, cm, dm = plant.limited
    ae, be = plant.stuck
    K, tc, i_max, v_max = plant.K, plant.coulomb, plant.i_max, plant.v_max
    g_amp, g_phase = plant.gravity, plant.gravity_phase
    stick = b22 * tc          # |end-of-step speed| that friction can cancel, rad/s
    half = 0.5 / (rig.control_rate * rig.substeps)   # gravity at the predicted mid-step angle
    q = rig.count
    substeps = rig.substeps
    every = round(rig.control_rate / rig.log_rate)
    names = ("angle", "encoder", "velocity", "current", "command", "voltage")
    log: dict[str, list[float]] = {name: [] for name in names}
    i = w = th = 0.0
    sin = math.sin
    for k in range(n_ticks):
        y = round(th / q) * q
        u = controller(k, y)
        v = min(max(u + voltage_noise[k], -v_max), v_max)
        if k % every == 0:
            for name, value in zip(names, (th, y, w, i, u, v), strict=True):
                log[name].append(value)
        for _ in range(substeps):
            t_grav = -g_amp * sin(th + half * w + g_phase) if g_amp else 0.0
            # friction is implicit (Moreau): it acts against the end-of-step velocity,
            # and holds the shaft when it can stop it within the step
            w_free = a21 * i + a22 * w + b21 * v + b22 * t_grav
            if -stick <= w_free <= stick:
                w = 0.0
                i = min(max(ae * i + be * v, -i_max), i_max)
                continue
            t_fric = -tc if w_free > 0 else tc
            torque = t_grav + t_fric
            i1 = a11 * i + a12 * w + b11 * v + b12 * torque
            if -i_max <= i1 <= i_max:
                th += a31 * i + a32 * w + b31 * v + b32 * torque
                w = w_free + b22 * t_fric
                i = i1
            else:                              # the amplifier limits the current
                i = i_max if i1 > 0 else -i_max
                force = K * i + t_grav
                w_free = am * w + bm * force
                t_fric = -tc if w_free > 0 else tc
                th += cm * w + dm * (force + t_fric)
                w1 = w_free + bm * t_fric
                w = w1 if w1 * w_free > 0 else 0.0
    return {name: np.array(values) for name, values in log.items()}


def experiment_pid(settings: ExperimentSettings, params: MotorParams = DCMCT,
                   ts: float | None = 1e-3) -> PID:
    """The DCMCT PID of a lab run (its gains and weights, +/- V_max, digital at ``ts``).

    Examples
    --------
    >>> import motorlib as ml
    >>> c = ml.virtual_lab.experiment_pid(ml.EXPERIMENTS["no_weights_bsd0"])
    >>> c.kp, c.ki, c.kd, c.bsd, c.tf
    (5.0, 0.2, 0.15, 0.0, 0.006)
    """
    return PID(kp=settings.kp, ki=settings.ki, kd=settings.kd, bsp=settings.bsp,
               bsd=settings.bsd, tf=settings.tf, u_min=-params.V_max, u_max=params.V_max,
               ts=ts)


def experiment_settings(experiment: str | ExperimentSettings) -> ExperimentSettings:
    """The settings of a bundled run by name (a key of :data:`EXPERIMENTS`), or ``experiment``
    itself if it is already an :class:`ExperimentSettings`.

    Examples
    --------
    >>> experiment_settings("no_weights_A10").amplitude
    10.0
    """
    if isinstance(experiment, ExperimentSettings):
        return experiment
    if isinstance(experiment, str) and experiment in EXPERIMENTS:
        return EXPERIMENTS[experiment]
    raise ValueError(f"unknown experiment {experiment!r}: expected an ExperimentSettings or "
                     f"one of {', '.join(EXPERIMENTS)}")


def run_experiment(
    experiment: str | ExperimentSettings, seed: int = 0, rig: Rig = RIG,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
    """Run one position-control experiment on the virtual rig.

    The rig starts at rest at theta = 0 with the reference starting at t = 0.

    Parameters
    ----------
    experiment : str or ExperimentSettings
        A key of :data:`EXPERIMENTS` or your own settings.
    seed : int
        Seed of the amplifier noise; the same seed gives the same arrays.
    rig : Rig
        The rig (default :data:`RIG`, the one of the bundled data).

    Returns
    -------
    t : numpy.ndarray
        Times from 0 at ``rig.log_rate`` (100 Hz), s.
    position : numpy.ndarray
        Encoder angle, rad (what QETii records).
    reference : numpy.ndarray
        Reference, rad.
    extra : dict
        ``angle`` (true angle, rad), ``velocity`` (rad/s), ``current`` (A),
        ``command`` (PID output, V), ``voltage`` (applied by the amplifier,
        V), all at the times ``t``, and ``settings``.

    Raises
    ------
    ValueError
        Unknown experiment name (the message lists the known ones); a seed that is not
        a whole number >= 0; a rig that is not a :class:`Rig`.

    Examples
    --------
    >>> t, y, r, extra = run_experiment("no_weights_A10")
    >>> float(abs(extra["voltage"]).max())       # the amplifier saturates
    15.0
    >>> run_experiment("no weights")
    Traceback (most recent call last):
    ...
    ValueError: unknown experiment 'no weights': expected an ExperimentSettings or one of \
no_weights, weights_1a, ...
    """
    s = experiment_settings(experiment)
    _check_seed_and_rig("run_experiment", seed, rig)
    every = round(rig.control_rate / rig.log_rate)
    n_log = int(round(s.duration * rig.log_rate))
    n_ticks = n_log * every
    ticks = np.arange(n_ticks) / rig.control_rate
    reference = s.reference(ticks)
    noise = np.random.default_rng(seed).normal(0.0, rig.voltage_noise, n_ticks).tolist()
    plant = _SubStep.build(rig, s.weights)
    pid = DigitalPID(experiment_pid(s, rig.motor, ts=1.0 / rig.control_rate))
    ref = reference.tolist()
    log = _simulate(rig, plant, n_ticks, lambda k, y: pid.step(ref[k], y)[0], noise)
    t = np.arange(n_log) / rig.log_rate
    extra = {name: log[name] for name in ("angle", "velocity", "current", "command", "voltage")}
    extra["settings"] = s
    return t, log["encoder"], reference[::every], extra


def provided_model(rig: Rig = RIG, voltage: float = 2.0) -> tuple[float, float]:
    r"""K (rad/s per V) and tau (s) of the "provided" first-order model in LabData.mat.

    The L -> 0 reduction of the rig, :math:`\tau = J R / (bR + K^2)`, with the
    Coulomb friction's share at ``voltage`` taken off the gain:
    :math:`K_m = (K V - R T_c) / (V (bR + K^2))`.

    Examples
    --------
    >>> K, tau = provided_model()
    >>> round(K, 2), round(tau, 4)
    (17.12, 0.0815)
    """
    m = rig.motor
    den = m.b * m.R + m.K**2
    return (m.K * voltage - m.R * rig.coulomb) / (voltage * den), m.J_total * m.R / den


def _check_seed_and_rig(who: str, seed: object, rig: object) -> None:
    """ValueError naming ``who`` unless ``seed`` is a whole number >= 0 and ``rig`` a Rig."""
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise ValueError(f"{who}: seed must be a whole number >= 0, got {seed!r}")
    if not isinstance(rig, Rig):
        raise ValueError(f"{who}: rig must be a Rig (ml.virtual_lab.RIG), got {rig!r:.40}")


def velocity_test(seed: int = 0, rig: Rig = RIG, voltage: float = 2.0, frequency: float = 0.4,
                  duration: float = 10.0, start: float = 0.14) -> dict[str, np.ndarray]:
    """The open-loop velocity test of LabData.mat.

    A square wave of ``voltage`` V at ``frequency`` Hz is applied from t = 0
    with the rig at rest; the export keeps ``duration`` s at the log rate from
    ``start`` s on, as the original export did.

    Returns
    -------
    dict
        ``Time`` (s), ``Motor`` (measured velocity, rad/s), ``Model`` (the
        velocity of :func:`provided_model`, rad/s) and ``Voltage`` (the
        commanded voltage, V), N x 1 columns.

    Examples
    --------
    >>> lab = velocity_test()
    >>> float(lab["Time"][0, 0]), lab["Motor"].shape
    (0.14, (1000, 1))
    """
    _check_seed_and_rig("velocity_test", seed, rig)
    voltage = number("velocity_test: voltage (V)", voltage, 0, strict=True)
    frequency = number("velocity_test: frequency (Hz)", frequency, 0, strict=True)
    duration = number("velocity_test: duration (s)", duration, 0, strict=True)
    start = number("velocity_test: start (s)", start, 0)
    if frequency > rig.control_rate / 4:     # fewer than two commands per level: aliased
        raise ValueError(f"velocity_test: frequency must be at most {rig.control_rate / 4:g} Hz "
                         f"(two controller samples per half period), got {frequency:g}")
    if duration * rig.log_rate < 2:
        raise ValueError(f"velocity_test: duration must hold at least two logged samples "
                         f"({2 / rig.log_rate:g} s), got {duration:g}")
    every = round(rig.control_rate / rig.log_rate)
    n_skip = int(round(start * rig.log_rate))
    n_log = n_skip + int(round(duration * rig.log_rate))
    n_ticks = n_log * every
    command = square(np.arange(n_ticks) / rig.control_rate, voltage, frequency)
    rng = np.random.default_rng(seed)
    noise = rng.normal(0.0, rig.voltage_noise, n_ticks).tolist()
    commands = command.tolist()
    log = _simulate(rig, _SubStep.build(rig, ()), n_ticks, lambda k, y: commands[k], noise)
    motor = log["velocity"] + rng.normal(0.0, rig.velocity_noise, n_log)
    # the provided model, exact for the piecewise-constant command (edges on the log grid)
    K, tau = provided_model(rig, voltage)
    decay = math.exp(-1.0 / (rig.log_rate * tau))
    u = command[::every]
    model = np.empty(n_log)
    value = 0.0
    for k in range(n_log):
        model[k] = value
        value = decay * value + K * (1 - decay) * u[k]
    t = (n_skip + np.arange(n_log - n_skip)) / rig.log_rate
    keep = slice(n_skip, None)
    return {"Time": t[:, None], "Motor": motor[keep, None], "Model": model[keep, None],
            "Voltage": u[keep, None]}


# ---------------------------------------------------------------------------
# Writing the files
# ---------------------------------------------------------------------------

#: Text of every file's MAT header: says where the file came from (no date,
#: so a regeneration is byte-identical).
_HEADER_TEXT = "MATLAB 5.0 MAT-file, simulated DCMCT recording written by motorlib.virtual_lab"


def _write_mat(path: Path, variables: dict[str, np.ndarray]) -> Path:
    """Write ``variables`` to ``path`` via a temporary file and os.replace.

    An existing file is replaced only if this module wrote it (its header
    says so); anything else there is treated as user data and kept.
    """
    if path.exists():
        with path.open("rb") as f:
            if not f.read(len(_HEADER_TEXT)) == _HEADER_TEXT.encode("ascii"):
                raise FileExistsError(
                    f"{path} exists and was not written by motorlib.virtual_lab; not "
                    "overwriting it (move it away or generate into another folder)")
    # names MATLAB rejects (the raw files) are kept exactly; verified, atomic write
    arrays = {name: np.asarray(value, dtype=np.float64) for name, value in variables.items()}
    return write_mat_raw_names(path, arrays, overwrite=True, header=_HEADER_TEXT)


def generate_dataset(folder: str | os.PathLike, seed: int = DATASET_SEED) -> list[Path]:
    """Write the whole data set into ``folder``: LabData.mat, lab/*.mat, raw/*.mat.

    Experiment k of :data:`EXPERIMENTS` is run with seed ``seed + k``, the
    velocity test with ``seed - 1``. Files this module wrote earlier are
    replaced; other files are never overwritten (FileExistsError).

    Returns
    -------
    list of pathlib.Path
        The files written.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     files = generate_dataset(d)
    ...     names = [f.relative_to(d).as_posix() for f in files]
    >>> len(names), names[:2], names[-1]
    (21, ['LabData.mat', 'lab/no_weights.mat'], 'raw/no weights F4 #2.mat')
    """
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"generate_dataset: folder {folder} exists and is not a folder")
    for sub in ("lab", "raw"):
        (folder / sub).mkdir(parents=True, exist_ok=True)
    written = [_write_mat(folder / "LabData.mat", velocity_test(seed=seed - 1))]
    recordings = {}
    for k, name in enumerate(EXPERIMENTS):
        _, position, reference, _ = run_experiment(name, seed=seed + k)
        recordings[name] = np.column_stack([position, reference])
        written.append(_write_mat(folder / "lab" / f"{name}.mat",
                                  {f"{name}_Value": recordings[name]}))
    for stem, name in RAW_FILES.items():
        written.append(_write_mat(folder / "raw" / f"{stem}.mat",
                                  {f"{stem}_Value": recordings[name]}))
    return written


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: ``python -m motorlib.virtual_lab data/``."""
    parser = argparse.ArgumentParser(
        prog="python -m motorlib.virtual_lab",
        description="Regenerate the simulated DCMCT data set (LabData.mat, lab/, raw/).")
    parser.add_argument("folder", help="where to write (the workbook's data/ folder)")
    parser.add_argument("--seed", type=int, default=DATASET_SEED,
                        help=f"base seed (default {DATASET_SEED})")
    args = parser.parse_args(argv)
    for path in generate_dataset(args.folder, seed=args.seed):
        print(path)
    return 0

