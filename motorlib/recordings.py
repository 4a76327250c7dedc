"""Which signal is which in a recording: column roles by name, by mapping or by detection.

A recording holds several signals side by side: QUARC's "To File" block writes one
matrix (often called ``data``) whose rows (or columns) are time followed by the
signals in the order the student wired them; a CSV or TXT file names its columns in a
header (``time,reference,position``, ``t,u,y``, ``t,r,y,u``, ``Channel 1,...``). This
module decides the role of each signal -- ``"time"``, ``"reference"``, ``"position"``,
``"input"`` (the voltage), ``"error"`` -- and :func:`motorlib.load_experiment` builds
the record from them. The rules, in order:

1. a mapping given by the caller (``columns=``) decides;
2. a header decides by name (:data:`ALIASES`, case-insensitive, the unit in brackets
   or as a suffix aside: ``"Time (s)"`` and ``"time_ms"`` are time), and the unit it
   gives is converted to s, rad or V (:data:`UNITS`, :func:`to_si`; another unit is
   refused);
3. a matrix without names: the time is the row that increases in uniform steps;
   the reference is the signal made of piecewise-constant levels, the position the
   one that moves continuously (:func:`detect_roles`). The rule used goes into the
   record's ``meta`` and a warning says so;
4. otherwise the file is refused with an error that shows the call to make.

A signal is never given a role silently by its place alone.

Examples
--------
>>> import numpy as np
>>> t = 0.01 * np.arange(500)
>>> r = np.where(t < 1.0, 0.0, 1.0)
>>> y = 1 - np.exp(-np.clip(t - 1.0, 0, None) / 0.1)
>>> roles, rule = detect_roles([t, r, y])
>>> roles
{'time': 0, 'reference': 1, 'position': 2}
>>> roles_from_names(["t", "r", "y", "u"])
{'time': 0, 'reference': 1, 'position': 2, 'input': 3}
"""

from __future__ import annotations

import csv
import re
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

__all__ = ["ROLES", "ALIASES", "UNITS", "roles_from_names", "roles_from_mapping",
           "detect_roles", "read_text_table", "signals_of", "unit_of", "to_si"]

#: The roles a signal can have.
ROLES = ("time", "reference", "position", "input", "error")

#: Column names (lower case, without units) that name each role.
ALIASES: dict[str, tuple[str, ...]] = {
    "time": ("time", "t", "times", "seconds", "sec", "s"),
    "reference": ("reference", "ref", "r", "setpoint", "set point", "sp", "command",
                  "desired"),
    "position": ("position", "pos", "y", "theta", "angle", "output", "measured"),
    "input": ("u", "voltage", "v", "vm", "input", "control", "pwm", "duty"),
    "error": ("error", "e", "err"),
}
_ROLE_OF = {alias: role for role, names in ALIASES.items() for alias in names}

# Detection thresholds: a piecewise-constant signal holds each level for at least
# _MIN_HOLD samples on average; a jump of at least _BIG_JUMP of its range is a step,
# while a continuous signal moves at most _SMALL_JUMP of its range per sample.
_MIN_HOLD = 20
_BIG_JUMP = 0.5
_SMALL_JUMP = 0.2


_UNIT_SUFFIX = re.compile(r"[ _](rad|deg|degrees|s|sec|ms|v|volts|rad/s|deg/s|rpm|%)$")


#: The units a header may give each role, as factors to the package's SI units (s, rad,
#: V). A duty cycle in % is kept as it is.
UNITS: dict[str, dict[str, float]] = {
    "time": {"s": 1.0, "sec": 1.0, "ms": 1e-3},
    "reference": {"rad": 1.0, "deg": np.pi / 180, "degrees": np.pi / 180},
    "position": {"rad": 1.0, "deg": np.pi / 180, "degrees": np.pi / 180},
    "error": {"rad": 1.0, "deg": np.pi / 180, "degrees": np.pi / 180},
    "input": {"v": 1.0, "volts": 1.0, "mv": 1e-3, "%": 1.0},
}


def unit_of(name: str) -> str | None:
    """The unit a column name gives, lower case: in brackets or as a suffix; else None.

    Examples
    --------
    >>> unit_of("Time (ms)"), unit_of("angle_deg"), unit_of("u [V]"), unit_of("u(t)")
    ('ms', 'deg', 'v', None)
    """
    text = str(name).strip().lower()
    bracket = re.search(r"[\(\[\{]\s*([^\)\]\}]*?)\s*[\)\]\}]\s*$", text)
    if bracket:                          # "u(t)" names a signal of time, not a unit
        return bracket.group(1) if bracket.group(1) not in ("", "t", "k", "n") else None
    suffix = _UNIT_SUFFIX.search(text.strip("_"))
    return suffix.group(1) if suffix else None


def to_si(name: str, role: str, values: np.ndarray) -> tuple[np.ndarray, str | None]:
    """A column in the package's SI units (s, rad, V), by the unit its name gives, and
    what was converted (None when nothing was).

    Raises
    ------
    ValueError
        A unit that is not one for the role (``"Time (min)"``, ``"angle (rad/s)"``).

    Examples
    --------
    >>> import numpy as np
    >>> to_si("Time (ms)", "time", np.array([0.0, 10.0]))
    (array([0.  , 0.01]), 'ms -> s')
    """
    unit = unit_of(name)
    if unit is None or role not in UNITS:
        return values, None
    factors = UNITS[role]
    if unit not in factors:
        raise ValueError(f"column {name!r} (the {role}) is in {unit!r}; expected one of "
                         f"{', '.join(factors)}")
    if factors[unit] == 1.0:
        return values, None
    si = {"time": "s", "input": "V"}.get(role, "rad")
    return values * factors[unit], f"{unit} -> {si}"


def _bare(name: str) -> str:
    """``"Time (s)"``, ``"time_s"`` -> ``"time"``: lower case, units stripped."""
    bare = re.sub(r"[\(\[\{].*?[\)\]\}]", "", str(name)).strip().strip("_").lower()
    return _UNIT_SUFFIX.sub("", bare).strip()


def roles_from_names(names: Sequence[str]) -> dict[str, int]:
    """Role -> column index, for the columns whose names say their role.

    Raises ValueError when two columns claim one role.

    Examples
    --------
    >>> roles_from_names(["Time (s)", "Reference [rad]", "Position [rad]"])
    {'time': 0, 'reference': 1, 'position': 2}
    >>> roles_from_names(["time_s", "angle_deg", "setpoint_deg", "u(t)"])
    {'time': 0, 'position': 1, 'reference': 2, 'input': 3}
    >>> roles_from_names(["Channel 1", "Channel 2"])
    {}
    """
    roles: dict[str, int] = {}
    for i, name in enumerate(names):
        role = _ROLE_OF.get(_bare(name))
        if role is None:
            continue
        if role in roles:
            raise ValueError(f"columns {names[roles[role]]!r} and {name!r} both name the "
                             f"{role}; say which is which with columns=")
        roles[role] = i
    return roles


def roles_from_mapping(columns: Sequence[str | None] | Mapping[str | int, str],
                       names: Sequence[str]) -> dict[str, int]:
    """Role -> column index from a caller's ``columns=``.

    ``columns`` is either one role per column, in order (``None`` or ``"ignore"`` to
    skip one), or a mapping from column name (or 0-based index) to role.

    Examples
    --------
    >>> roles_from_mapping(("time", "reference", "position"), ["0", "1", "2"])
    {'time': 0, 'reference': 1, 'position': 2}
    >>> roles_from_mapping({"Channel 2": "position", "Channel 1": "reference"},
    ...                    ["Channel 1", "Channel 2", "Channel 3"])
    {'position': 1, 'reference': 0}
    >>> roles_from_mapping(("time", "angle"), ["a", "b"])
    Traceback (most recent call last):
    ...
    ValueError: columns: unknown role 'angle'; the roles are time, reference, position, \
input, error (None or 'ignore' skips a column)
    """
    if isinstance(columns, str):
        raise ValueError(f"columns must be a sequence of roles or a mapping, got the "
                         f"string {columns!r}; e.g. columns=('time', 'reference', 'position')")
    if isinstance(columns, Mapping):
        pairs = []
        for key, role in columns.items():
            if isinstance(key, int) and not isinstance(key, bool):
                index = key
            elif key in names:
                index = list(names).index(key)
            else:
                raise ValueError(f"columns: no column {key!r}; the columns are "
                                 f"{', '.join(map(repr, names))}")
            if not 0 <= index < len(names):
                raise ValueError(f"columns: index {key} out of range for {len(names)} columns")
            pairs.append((index, role))
    else:
        if len(columns) != len(names):
            raise ValueError(f"columns names {len(columns)} roles for {len(names)} signals "
                             f"({', '.join(map(repr, names))}); give one role per signal "
                             "(None to skip one)")
        pairs = list(enumerate(columns))
    roles: dict[str, int] = {}
    for index, role in pairs:
        if role is None or role == "ignore":
            continue
        if role not in ROLES:
            raise ValueError(f"columns: unknown role {role!r}; the roles are "
                             f"{', '.join(ROLES)} (None or 'ignore' skips a column)")
        if role in roles:
            raise ValueError(f"columns: the role {role!r} is given twice")
        roles[role] = index
    return roles


def _uniform_time(x: np.ndarray) -> bool:
    steps = np.diff(x)
    if steps.size == 0 or not np.all(steps > 0):
        return False
    dt = float(np.median(steps))
    return bool(np.max(np.abs(steps - dt)) <= 1e-3 * dt)


def _held(x: np.ndarray) -> bool:
    """Piecewise constant: each level held for at least _MIN_HOLD samples on average."""
    changes = int(np.count_nonzero(np.diff(x)))
    return (changes + 1) * _MIN_HOLD <= x.size


def _jump(x: np.ndarray) -> float:
    """Largest sample-to-sample change over the range (0 for a constant)."""
    span = float(np.ptp(x))
    return float(np.max(np.abs(np.diff(x)))) / span if span > 0 else 0.0


def detect_roles(signals: Sequence[np.ndarray]) -> tuple[dict[str, int], str]:
    """Role -> index of time, reference and position among unnamed signals, and the rule.

    * time (when there are more than two signals): the signal that increases in
      uniform steps (the first if several do, as QUARC's To File writes time first);
    * reference and position, the two other signals: the reference is piecewise
      constant (levels held 20 samples or more on average) and the position is not;
      or, failing that, the reference jumps by half its range or more in one sample
      and the position by at most a fifth of its range (continuity).

    Raises
    ------
    ValueError
        When the signals are not time + two, or no rule tells them apart (say, a sine
        reference the position follows closely): the caller must say, with ``columns=``.

    Examples
    --------
    >>> import numpy as np
    >>> t = 0.01 * np.arange(400)
    >>> detect_roles([t, np.sin(t), np.sin(t - 0.1)])
    Traceback (most recent call last):
    ...
    ValueError: no rule tells the reference from the position (signals 1 and 2 are both \
continuous, neither piecewise constant)
    """
    arrays = [np.asarray(s, dtype=float) for s in signals]
    timed = [i for i, x in enumerate(arrays) if _uniform_time(x)] if len(arrays) > 2 else []
    rest = [i for i in range(len(arrays)) if i not in timed[:1]]
    if len(rest) != 2 or (len(arrays) > 2 and not timed):
        raise ValueError(f"{len(arrays)} signals, {len(timed)} of them a uniform time: "
                         "detection needs time and exactly two others (or just two)")
    a, b = rest
    held = {i: _held(arrays[i]) for i in rest}
    jump = {i: _jump(arrays[i]) for i in rest}
    time_rule = f"time = signal {timed[0]} (increases in uniform steps); " if timed else ""
    if held[a] != held[b]:
        ref, pos = (a, b) if held[a] else (b, a)
        levels = len(np.unique(arrays[ref]))
        rule = (f"{time_rule}reference = signal {ref} (piecewise constant: {levels} "
                f"levels); position = signal {pos} (continuous)")
    elif (jump[a] >= _BIG_JUMP) != (jump[b] >= _BIG_JUMP) and min(jump.values()) <= _SMALL_JUMP:
        ref, pos = (a, b) if jump[a] >= _BIG_JUMP else (b, a)
        rule = (f"{time_rule}reference = signal {ref} (jumps {jump[ref]:.0%} of its "
                f"range in one sample); position = signal {pos} (continuous: at most "
                f"{jump[pos]:.0%} per sample)")
    else:
        kind = "piecewise constant" if held[a] else "continuous"
        other = "continuous" if held[a] else "piecewise constant"
        raise ValueError(f"no rule tells the reference from the position (signals {a} and "
                         f"{b} are both {kind}, neither {other})")
    roles = {"time": timed[0]} if timed else {}
    return {**roles, "reference": ref, "position": pos}, rule


def signals_of(value: np.ndarray) -> np.ndarray | None:
    """An N x m matrix of m signals (2 <= m <= 8, N > m), transposing m x N; else None.

    QUARC's To File writes m x N (one row per signal); other tools write N x m.

    Examples
    --------
    >>> import numpy as np
    >>> signals_of(np.zeros((3, 100))).shape, signals_of(np.zeros((100, 4))).shape
    ((100, 3), (100, 4))
    >>> signals_of(np.zeros((5, 5))) is None
    True
    """
    a = np.asarray(value)
    if a.ndim != 2 or a.dtype.kind not in "iuf":
        return None
    if 2 <= a.shape[1] <= 8 and a.shape[0] > a.shape[1]:
        return a
    if 2 <= a.shape[0] <= 8 and a.shape[1] > a.shape[0]:
        return a.T
    return None


def _delimiter(line: str) -> str | None:
    for d in (",", ";", "\t"):
        if d in line:
            return d
    return None                      # whitespace


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def read_text_table(path: Path) -> tuple[list[str] | None, np.ndarray]:
    """Column names (None without a header) and the N x m numbers of a CSV/TXT file.

    The delimiter is a comma, semicolon, tab or white space (the first one the
    first line holds); a header is a first line with any non-numeric field. Lines
    starting with ``#`` or ``%`` are comments; fields may be quoted (``"Time, s"``), and
    a delimiter ending every line (an empty last column) is dropped.

    Raises
    ------
    ValueError
        Empty file, rows of unequal length, or fields that are not numbers; the
        message names the file and the line.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "run.csv"
    >>> _ = f.write_text("t,r,y\\n0,1,0\\n0.01,1,0.5\\n")
    >>> names, data = read_text_table(f)
    >>> names, data.shape
    (['t', 'r', 'y'], (2, 3))
    """
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as err:
        raise ValueError(f"{path}: not a text table (not UTF-8 text: {err})") from None
    lines = [(n, line) for n, line in enumerate(text.splitlines(), 1)
             if line.strip() and not line.lstrip().startswith(("#", "%"))]
    if not lines:
        raise ValueError(f"{path}: empty file, expected a table of numbers")
    delimiter = _delimiter(lines[0][1])
    trailing = delimiter is not None and all(line.rstrip().endswith(delimiter)
                                             for _, line in lines)

    def fields(line: str) -> list[str]:
        line = line.strip()
        if delimiter is None:
            return line.split()
        row = next(csv.reader([line[:-1] if trailing else line], delimiter=delimiter))
        return [f.strip() for f in row]

    first = fields(lines[0][1])
    names = None if all(_is_number(f) for f in first) else first
    rows = lines[1:] if names is not None else lines
    if not rows:
        raise ValueError(f"{path}: a header ({', '.join(first)}) and no data rows")
    width = len(first)
    data = np.empty((len(rows), width))
    for k, (n, line) in enumerate(rows):
        values = fields(line)
        if len(values) != width:
            spaced = (" (a header name with a space in it, in a file separated by spaces? "
                      "separate the columns with commas)" if k == 0 and names is not None
                      and delimiter is None else "")
            raise ValueError(f"{path}, line {n}: {len(values)} fields, expected {width} as "
                             f"{'in the header' if names is not None else 'on line 1'}{spaced}")
        try:
            data[k] = [float(v) for v in values]
        except ValueError:
            raise ValueError(f"{path}, line {n}: a field is not a number: {line.strip()!r}"
                             ) from None
    return names, data
