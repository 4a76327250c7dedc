"""Motor parameters: the DCMCT datasheet, the QUBE-Servo 2 and 3, SI values, consistency checks.

The datasheet tables are the one place in the package where units are parsed
(with :mod:`pint`, loaded on the first parse: it takes longer to load than the rest
of the package); everything after them is a plain SI float. The three profiles
(``DCMCT``, ``QUBE_SERVO_2``, ``QUBE_SERVO_3``) hold their table's values written out
in SI, so that ``import motorlib`` needs no unit parser; the tests check that parsing
each printed table gives exactly its profile.

Examples
--------
>>> import motorlib as ml
>>> round(ml.DCMCT.J_total, 9)   # rotor + load disk, kg m^2
2.2071e-05
>>> round(ml.DCMCT.L, 6)         # 0.82 mH, in henry
0.00082
>>> round(ml.QUBE_SERVO_2.J_total, 9), ml.QUBE_SERVO_3.R   # motor + hub + disc; ohm
(2.0952e-05, 7.5)
"""

from __future__ import annotations

import math
import numbers
import re
import warnings
from dataclasses import dataclass, fields, replace
from functools import cache
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import pint

__all__ = [
    "MotorParams",
    "DATASHEET",
    "DCMCT",
    "DCMCT_RATINGS",
    "QUBE_SERVO_2",
    "QUBE_SERVO_3",
    "G",
    "parse_quantity",
    "params_from_datasheet",
    "consistency_report",
    "weight_inertia",
]

#: Standard gravity, m/s^2.
G = 9.80665

#: The DCMCT datasheet as printed: name -> (value with unit, what it is).
#: Viscous damping b is not on the datasheet; the value here is the lab
#: report's estimate, and notebook 02 fits it to data.
DATASHEET: dict[str, tuple[str, str]] = {
    "J_rotor": ("1.16e-6 kg m^2", "rotor moment of inertia J_m"),
    "K": ("0.0502 N m/A", "torque constant K_t = back-emf constant K_b"),
    "R": ("10.6 ohm", "armature resistance R_m"),
    "L": ("0.82 mH", "armature inductance L_m"),
    "disk_mass": ("0.068 kg", "inertial load disk mass M_1"),
    "disk_radius": ("0.0248 m", "inertial load disk radius r_1"),
    "V_max": ("15 V", "linear amplifier maximum output voltage"),
    "I_max": ("1.5 A", "linear amplifier maximum output current"),
    "b": ("3.3e-5 N m s", "viscous damping (estimate, not on the datasheet)"),
    "torque_max": ("0.035 N m", "maximum continuous torque"),
    "power_rating": ("18 W", "motor power rating"),
    "amp_power": ("22 W", "linear amplifier maximum output power"),
    "amp_gain": ("3 V/V", "linear amplifier gain"),
    "tau_m": ("5 ms", "mechanical time constant (lab report's table)"),
}

# The SI unit each parameter must reduce to; pint checks the dimension.
_SI_UNITS: dict[str, str] = {
    "J_rotor": "kg m^2",
    "K": "N m / A",
    "R": "ohm",
    "L": "H",
    "disk_mass": "kg",
    "disk_radius": "m",
    "V_max": "V",
    "I_max": "A",
    "b": "N m s",
    "torque_max": "N m",
    "power_rating": "W",
    "amp_power": "W",
    "amp_gain": "V/V",
    "tau_m": "s",
    "mass": "kg",
    "radius": "m",
    "hub_mass": "kg",
    "hub_radius": "m",
    "hub_inertia": "kg m^2",
    "V_nom": "V",
    "I_nom": "A",
    "torque_nom": "N m",
    "speed_nom": "rad/s",
}


#: the number that opens a quantity's text, and a unit's exponent (``m^2``, ``s**-1``)
_NUMBER = re.compile(r"\s*[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")
_EXPONENT = re.compile(r"(?:\^|\*\*)\s*[+-]?\d+")


@cache
def _ureg() -> pint.UnitRegistry:
    """pint's registry, from pint's cache of its parsed unit definitions when it can.

    The cache (pint's own, in the user's cache folder) loads in 0.03 s where parsing the
    definitions takes 0.24 s (CPU, on the workbook's 2-core test machine). Without a
    writable cache folder, or with a cache pint cannot read, the definitions are parsed
    afresh: a cache never stops a parse.
    """
    import pint

    try:
        return pint.UnitRegistry(cache_folder=":auto:")
    except Exception:                     # no cache folder, a cache from another pint, ...
        return pint.UnitRegistry()


def parse_quantity(name: str, text: str, si_unit: str | None = None) -> float:
    """Parse ``text`` (a number with a unit) and return its value in SI units.

    Parameters
    ----------
    name : str
        Parameter name, used in error messages and to look up the expected
        unit when ``si_unit`` is not given.
    text : str
        For example ``"0.82 mH"`` or ``"1.16e-6 kg m^2"``.
    si_unit : str, optional
        The SI unit to convert to; its dimension is the one expected.

    Raises
    ------
    ValueError
        Unknown unit, unparsable text (anything but one number, with a decimal point,
        followed by its unit: pint would read "0,82 mH" as 0 and "2 2 ohm" as 4 ohm),
        or a unit of the wrong dimension.

    Examples
    --------
    >>> parse_quantity("L", "0.82 mH")
    0.00082
    >>> parse_quantity("L", "0,82 mH")
    Traceback (most recent call last):
    ...
    ValueError: parameter 'L': '0,82 mH' is not a number and its unit (use '.' for decimals)
    >>> parse_quantity("R", "10.6 kg")
    Traceback (most recent call last):
    ...
    ValueError: parameter 'R': '10.6 kg' has dimension [mass], expected a quantity in ohm (...)
    """
    if si_unit is None:
        if name not in _SI_UNITS:
            raise ValueError(f"parameter {name!r}: no expected unit known; pass si_unit")
        si_unit = _SI_UNITS[name]
    number = _NUMBER.match(text) if isinstance(text, str) else None
    if (number is None or "," in text
            or re.search(r"\d", _EXPONENT.sub("", text[number.end():]))):
        comma = " (use '.' for decimals)" if isinstance(text, str) and "," in text else ""
        raise ValueError(f"parameter {name!r}: {text!r} is not a number and its unit{comma}")
    import pint

    ureg = _ureg()
    target = ureg.Quantity(1.0, si_unit)
    try:
        q = ureg.Quantity(text)
    except (pint.errors.UndefinedUnitError, pint.errors.DefinitionSyntaxError) as err:
        raise ValueError(f"parameter {name!r}: unknown unit in {text!r} ({err})") from None
    except (TypeError, ValueError, AttributeError, SyntaxError, AssertionError,
            ZeroDivisionError) as err:
        raise ValueError(
            f"parameter {name!r}: cannot read {text!r} as a number with a unit ({err})"
        ) from None
    if not isinstance(q, pint.Quantity) or (q.dimensionless and not target.dimensionless):
        raise ValueError(f"parameter {name!r}: {text!r} has no unit, expected {si_unit}")
    if q.dimensionality != target.dimensionality:
        raise ValueError(
            f"parameter {name!r}: {text!r} has dimension {q.dimensionality}, "
            f"expected a quantity in {si_unit} ({target.dimensionality})"
        )
    return float(q.to(si_unit).magnitude)


def weight_inertia(mass: float, radius: float) -> float:
    """Moment of inertia (kg m^2) of a point weight ``mass`` (kg) at ``radius`` (m).

    Examples
    --------
    >>> round(weight_inertia(0.020, 0.02), 12)
    8e-06
    """
    for name, value in (("mass", mass), ("radius", radius)):
        if not math.isfinite(value) or value < 0:
            raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return mass * radius**2


@dataclass(frozen=True)
class MotorParams:
    """Physical parameters of a DC motor with a load, in SI units.

    Parameters
    ----------
    J_rotor : float
        Rotor moment of inertia, kg m^2.
    b : float
        Viscous damping, N m s (per rad/s).
    K : float
        Torque constant = back-emf constant, N m/A = V s/rad.
    R : float
        Armature resistance, ohm.
    L : float
        Armature inductance, H.
    disk_mass, disk_radius : float
        Load disk (uniform) mass in kg and radius in m; adds 1/2 M r^2.
    V_max : float
        Amplifier voltage limit, V.
    I_max : float
        Amplifier current limit, A.
    J_added : float
        Any further inertia on the shaft (added weights), kg m^2.

    Examples
    --------
    >>> p = MotorParams(J_rotor=1e-6, b=1e-5, K=0.05, R=10.0, L=1e-3,
    ...                 disk_mass=0.1, disk_radius=0.02)
    >>> round(p.J_total, 12)
    2.1e-05
    >>> MotorParams(J_rotor=1e-6, b=1e-5, K=0.05, R=-1.0, L=1e-3)
    Traceback (most recent call last):
    ...
    ValueError: MotorParams: R (armature resistance, ohm) must be a finite number > 0, got -1.0
    """

    J_rotor: float
    b: float
    K: float
    R: float
    L: float
    disk_mass: float = 0.0
    disk_radius: float = 0.0
    V_max: float = 15.0
    I_max: float = 1.5
    J_added: float = 0.0

    _POSITIVE = {
        "J_rotor": "rotor inertia, kg m^2",
        "b": "viscous damping, N m s",
        "K": "torque/back-emf constant, N m/A",
        "R": "armature resistance, ohm",
        "L": "armature inductance, H",
        "V_max": "voltage limit, V",
        "I_max": "current limit, A",
    }
    _NON_NEGATIVE = {
        "disk_mass": "load disk mass, kg",
        "disk_radius": "load disk radius, m",
        "J_added": "added inertia, kg m^2",
    }

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise ValueError(
                    f"MotorParams: {f.name} must be a number in SI units, got {value!r} "
                    "(to give units, use motorlib.params_from_datasheet)"
                )
            object.__setattr__(self, f.name, float(value))
        for name, what in self._POSITIVE.items():
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(
                    f"MotorParams: {name} ({what}) must be a finite number > 0, got {value!r}"
                )
        for name, what in self._NON_NEGATIVE.items():
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(
                    f"MotorParams: {name} ({what}) must be a finite number >= 0, got {value!r}"
                )
        _warn_if_inductance_slipped(self.R, self.L)

    @property
    def J_disk(self) -> float:
        """Inertia of the uniform load disk, 1/2 M r^2 (kg m^2)."""
        return 0.5 * self.disk_mass * self.disk_radius**2

    @property
    def J_total(self) -> float:
        """Rotor + load disk + added inertia (kg m^2)."""
        return self.J_rotor + self.J_disk + self.J_added

    @property
    def tau_m(self) -> float:
        """Mechanical time constant of the bare rotor, R J_rotor / K^2 (s)."""
        return self.R * self.J_rotor / self.K**2

    @property
    def tau_e(self) -> float:
        """Electrical time constant L/R (s)."""
        return self.L / self.R

    @property
    def dc_gain(self) -> float:
        """Steady velocity per volt, K / (b R + K^2) (rad/s per V)."""
        return self.K / (self.b * self.R + self.K**2)

    def with_(self, **changes: float) -> MotorParams:
        """A copy with some parameters changed (validated again).

        Examples
        --------
        >>> import motorlib as ml
        >>> ml.DCMCT.with_(b=0.0).b
        Traceback (most recent call last):
        ...
        ValueError: MotorParams: b (viscous damping, N m s) must be a finite number > 0, got 0.0
        """
        return replace(self, **changes)


# Inductances further than this factor from the datasheet's put the electrical
# pole R/L closer to a decade away than to the datasheet's: warn.
_INDUCTANCE_WARN_FACTOR = math.sqrt(10.0)
_DATASHEET_R = 10.6
_DATASHEET_L = 0.82e-3


def _warn_if_inductance_slipped(R: float, L: float) -> None:
    pole = R / L
    reference = _DATASHEET_R / _DATASHEET_L
    ratio = pole / reference
    if ratio > _INDUCTANCE_WARN_FACTOR or ratio < 1 / _INDUCTANCE_WARN_FACTOR:
        warnings.warn(
            f"L = {L:.3g} H puts the electrical pole R/L at {pole:,.0f} rad/s, "
            f"{ratio:.2g} x the DCMCT datasheet's {reference:,.0f} rad/s (L = 0.82 mH = "
            "8.2e-4 H). Check the unit: 1 mH = 1e-3 H.",
            UserWarning,
            stacklevel=4,
        )


def params_from_datasheet(table: dict[str, tuple[str, str] | str]) -> MotorParams:
    """Build :class:`MotorParams` from a table of values with units.

    Parameters
    ----------
    table : dict
        name -> ``"value unit"`` (or ``(value unit, description)``), with the
        names of :class:`MotorParams` fields; other entries (ratings) are
        checked for their unit but not stored.

    Examples
    --------
    >>> p = params_from_datasheet({"J_rotor": "1.16e-6 kg m^2", "K": "50.2 mN m/A",
    ...     "R": "10.6 ohm", "L": "0.82 mH", "b": "3.3e-5 N m s"})
    >>> p.K
    0.0502
    """
    names = {f.name for f in fields(MotorParams)}
    si: dict[str, float] = {}
    for name, entry in table.items():
        text = entry[0] if isinstance(entry, tuple) else entry
        value = parse_quantity(name, text)
        if name in names:
            si[name] = value
    missing = {"J_rotor", "b", "K", "R", "L"} - si.keys()
    if missing:
        raise ValueError(f"datasheet table: missing {sorted(missing)}")
    return MotorParams(**si)


#: The DCMCT of the datasheet (b is an estimate): ``params_from_datasheet(DATASHEET)``,
#: written out in SI.
DCMCT: MotorParams = MotorParams(J_rotor=1.16e-6, b=3.3e-5, K=0.0502, R=_DATASHEET_R,
                                 L=_DATASHEET_L, disk_mass=0.068, disk_radius=0.0248,
                                 V_max=15.0, I_max=1.5)

#: The datasheet's ratings (SI floats): torque_max N m, power_rating W,
#: amp_power W, amp_gain V/V, tau_m s; each is ``parse_quantity`` of its DATASHEET entry.
DCMCT_RATINGS: dict[str, float] = {
    "torque_max": 0.035, "power_rating": 18.0, "amp_power": 22.0, "amp_gain": 3.0,
    "tau_m": 5e-3,
}


def consistency_report(p: MotorParams = DCMCT, rtol: float = 0.1) -> list[dict]:
    """Quantities derived from ``p`` against the datasheet, saying what is printed there.

    Each row: ``quantity``, ``derived`` (computed from ``p``), ``reference``,
    ``reference_is`` (where the reference comes from: a value printed on the
    datasheet, or one computed from printed values when the datasheet prints no
    such quantity), relative difference ``rel_diff``, and ``ok`` (within ``rtol``).

    Examples
    --------
    >>> rows = consistency_report()
    >>> rows[0]["quantity"], round(rows[0]["derived"] * 1e3, 2), rows[0]["ok"]
    ('mechanical time constant R J_rotor / K^2 (s)', 4.88, True)
    >>> rows[0]["reference_is"]
    'printed (5 ms)'
    >>> rows[1]["reference_is"]
    'not printed: R/L of the printed R = 10.6 ohm, L = 0.82 mH'
    """
    table = _profile_table(p)
    if table is not None:     # a QUBE-Servo: the rows its own manual can check
        return _profile_report(p, table, rtol)
    rows = []

    def row(quantity: str, derived: float, reference: float, reference_is: str) -> None:
        rel = (derived - reference) / reference
        rows.append(
            {
                "quantity": quantity,
                "derived": derived,
                "reference": reference,
                "reference_is": reference_is,
                "rel_diff": rel,
                "ok": abs(rel) <= rtol,
            }
        )

    row("mechanical time constant R J_rotor / K^2 (s)", p.tau_m, DCMCT_RATINGS["tau_m"],
        f"printed ({DATASHEET['tau_m'][0]})")
    row("electrical pole R/L (rad/s)", p.R / p.L, _DATASHEET_R / _DATASHEET_L,
        f"not printed: R/L of the printed R = {DATASHEET['R'][0]}, L = {DATASHEET['L'][0]}")
    return rows


# --- Quanser QUBE-Servo 2 and 3 --------------------------------------------------
#
# The motor, the module attachment hub and the inertia disc module as Quanser's user
# manuals print them (the same form as DATASHEET: name -> (value with unit, what it
# is and where it comes from)). Neither manual gives a viscous damping: Quanser's own
# models of the disc leave it out, so b here is an assumption (MotorParams needs b > 0).
# The voltage limit is the amplifier's recommended output range, +/-10 V (the maximum
# is +/-15 V); the current limit is the amplifier's peak current.

_ASSUMED_B = "assumed, not in the manual: 1 % of the back-emf damping K^2/R"

#: QUBE-Servo 2: Quanser, *QUBE-Servo 2 User Manual*, v1.0 (2016), Table 2.2 "QUBE-Servo 2
#: system parameters". Not read from Quanser's PDF here: the values were checked against
#: copies of the table (the issue's list, several public course repositories that
#: reproduce it, and a copy of the manual's amplifier specifications); see
#: tests/test_params.py.
QUBE_SERVO_2_DATASHEET: dict[str, tuple[str, str]] = {
    "V_nom": ("18.0 V", "nominal input voltage (Table 2.2)"),
    "torque_nom": ("22.0 mN m", "nominal torque (Table 2.2)"),
    "speed_nom": ("3050 rpm", "nominal speed (Table 2.2)"),
    "I_nom": ("0.540 A", "nominal current (Table 2.2)"),
    "R": ("8.4 ohm", "terminal resistance R_m (Table 2.2)"),
    "K": ("0.042 N m/A", "torque constant k_t = back-emf constant k_m 0.042 V/(rad/s) "
          "(Table 2.2)"),
    "J_rotor": ("4.0e-6 kg m^2", "rotor inertia J_m (Table 2.2)"),
    "L": ("1.16 mH", "rotor inductance L_m (Table 2.2)"),
    "hub_mass": ("0.0106 kg", "load hub mass m_h (Table 2.2)"),
    "hub_radius": ("0.0111 m", "load hub radius r_h (Table 2.2)"),
    "hub_inertia": ("0.6e-6 kg m^2", "load hub inertia J_h (Table 2.2)"),
    "disk_mass": ("0.053 kg", "mass of disk load m_d (Table 2.2)"),
    "disk_radius": ("0.0248 m", "radius of disk load r_d (Table 2.2)"),
    "V_max": ("10 V", "amplifier output voltage range, recommended +/-10 V (maximum "
              "+/-15 V); manual's amplifier specifications, from a copy, unverified"),
    "I_max": ("2 A", "amplifier peak current (continuous 0.5 A); manual's amplifier "
              "specifications, from a copy, unverified"),
    "b": (f"{0.01 * 0.042**2 / 8.4:.4g} N m s", f"viscous damping ({_ASSUMED_B})"),
}

#: QUBE-Servo 3: Quanser, *Qube-Servo 3 User Manual*, Table 2.2 "Qube-Servo 3 System
#: Parameters" (section 2.4 System Parameters), read from a public copy of the manual.
QUBE_SERVO_3_DATASHEET: dict[str, tuple[str, str]] = {
    "V_nom": ("24.0 V", "nominal input voltage (Table 2.2)"),
    "torque_nom": ("20.4 mN m", "nominal torque (Table 2.2)"),
    "speed_nom": ("5400 rpm", "nominal speed (Table 2.2)"),
    "I_nom": ("0.5 A", "nominal current (Table 2.2)"),
    "R": ("7.5 ohm", "terminal resistance R_m (Table 2.2)"),
    "K": ("0.0422 N m/A", "torque constant k_t = motor back-emf constant k_m "
          "0.0422 V/(rad/s) (Table 2.2)"),
    "J_rotor": ("1.4e-6 kg m^2", "rotor inertia J_m (Table 2.2)"),
    "L": ("1.15 mH", "rotor inductance L_m (Table 2.2)"),
    "hub_mass": ("0.0106 kg", "module attachment hub mass m_h (Table 2.2)"),
    "hub_radius": ("0.0111 m", "module attachment hub radius r_h (Table 2.2)"),
    "hub_inertia": ("0.6e-6 kg m^2", "module attachment moment of inertia J_h (Table 2.2)"),
    "disk_mass": ("0.053 kg", "inertia disc module: disc mass m_d (Table 2.2)"),
    "disk_radius": ("0.0248 m", "inertia disc module: disc radius r_d (Table 2.2)"),
    "V_max": ("10 V", "amplifier output voltage range, recommended +/-10 V (maximum "
              "+/-15 V; default deadband 0.65 V) (Table 2.2)"),
    "I_max": ("1.8 A", "amplifier peak stall current, 1.8 A at 15 V (continuous "
              "0.58 A at 5 V) (Table 2.2)"),
    "b": (f"{0.01 * 0.0422**2 / 7.5:.4g} N m s", f"viscous damping ({_ASSUMED_B})"),
}


# The hub is a uniform disc: 1/2 m_h r_h^2 of the tables' hub_mass and hub_radius.

#: The QUBE-Servo 2 with its hub (as J_added) and inertia disc (b assumed, see
#: QUBE_SERVO_2_DATASHEET): its table's values in SI.
QUBE_SERVO_2: MotorParams = MotorParams(J_rotor=4.0e-6, b=2.1e-6, K=0.042, R=8.4, L=1.16e-3,
                                        disk_mass=0.053, disk_radius=0.0248, V_max=10.0,
                                        I_max=2.0, J_added=0.5 * 0.0106 * 0.0111**2)

#: The Qube-Servo 3 with its hub (as J_added) and inertia disc (b assumed, see
#: QUBE_SERVO_3_DATASHEET): its table's values in SI.
QUBE_SERVO_3: MotorParams = MotorParams(J_rotor=1.4e-6, b=2.374e-6, K=0.0422, R=7.5, L=1.15e-3,
                                        disk_mass=0.053, disk_radius=0.0248, V_max=10.0,
                                        I_max=1.8, J_added=0.5 * 0.0106 * 0.0111**2)

#: name -> (profile, its printed table); the QUBE-Servos follow the DCMCT.
PROFILES: dict[str, tuple[MotorParams, dict[str, tuple[str, str]]]] = {
    "DCMCT": (DCMCT, DATASHEET),
    "QUBE-Servo 2": (QUBE_SERVO_2, QUBE_SERVO_2_DATASHEET),
    "QUBE-Servo 3": (QUBE_SERVO_3, QUBE_SERVO_3_DATASHEET),
}


def _matching_table(p: MotorParams, names: list[str]) -> tuple[str, dict] | None:
    """The (name, table) of the profile in ``names`` whose motor (R, K, L, J_rotor) ``p``
    has, else None."""
    for name in names:
        motor, table = PROFILES[name]
        if (p.R, p.K, p.L, p.J_rotor) == (motor.R, motor.K, motor.L, motor.J_rotor):
            return name, table
    return None


def _profile_table(p: MotorParams) -> dict[str, tuple[str, str]] | None:
    """The QUBE-Servo table whose motor (R, K, L, J_rotor) ``p`` has, else None."""
    match = _matching_table(p, ["QUBE-Servo 2", "QUBE-Servo 3"])
    return None if match is None else match[1]


def rig_datasheet(p: MotorParams) -> tuple[str, dict[str, tuple[str, str]]]:
    """The name and the printed table of the rig profile whose motor ``p`` has.

    A notebook that takes its rig as ``RIG = ml.DCMCT`` (or ``ml.QUBE_SERVO_2``,
    ``ml.QUBE_SERVO_3``) names the rig and quotes its table with this. The motor is
    matched by R, K, L and J_rotor, so a profile with added weights still matches.

    Raises
    ------
    ValueError
        If ``p``'s motor is none of the three profiles.

    Examples
    --------
    >>> import motorlib as ml
    >>> name, table = ml.params.rig_datasheet(ml.QUBE_SERVO_2.with_(J_added=1e-6))
    >>> name, table["R"][0]
    ('QUBE-Servo 2', '8.4 ohm')
    """
    match = _matching_table(p, list(PROFILES))
    if match is None:
        raise ValueError("rig_datasheet: p's motor (R, K, L, J_rotor) is none of the profiles "
                         "ml.DCMCT, ml.QUBE_SERVO_2, ml.QUBE_SERVO_3")
    return match


def _profile_report(p: MotorParams, table: dict[str, tuple[str, str]],
                    rtol: float) -> list[dict]:
    """consistency_report's rows for a QUBE-Servo: what its manual's table can check.

    The table prints a nominal operating point (voltage, current, torque, speed) and
    the hub's inertia beside its mass and radius; the motor equations
    V = R I + K w and T = K I, and 1/2 m r^2, must reproduce them.
    """
    si = {name: parse_quantity(name, text) for name, (text, _) in table.items()}

    def row(quantity: str, derived: float, printed: str) -> dict:
        reference = si[printed]
        rel = (derived - reference) / reference
        return {"quantity": quantity, "derived": derived, "reference": reference,
                "datasheet": reference, "reference_is": f"printed ({table[printed][0]})",
                "rel_diff": rel, "ok": abs(rel) <= rtol}

    return [
        row("speed at the nominal point (V_nom - R I_nom) / K (rad/s)",
            (si["V_nom"] - p.R * si["I_nom"]) / p.K, "speed_nom"),
        row("speed without load V_nom / K (rad/s)", si["V_nom"] / p.K, "speed_nom"),
        row("torque at the nominal point K I_nom (N m)", p.K * si["I_nom"], "torque_nom"),
        row("hub inertia 1/2 m_h r_h^2 (kg m^2)",
            0.5 * si["hub_mass"] * si["hub_radius"] ** 2, "hub_inertia"),
    ]
