"""Self-checks for the exercise cells: one PASS/FAIL line with a hint, never the answer.

Every check prints one deterministic line (``PASS``, ``FAIL`` or ``TODO`` and the
check's label) and leaves its result in the cell output in machine-readable form:
the output's MIME bundle carries, beside the text, a JSON record under
:data:`MIME_TYPE` (``check``, ``passed``, ``status``, ``answer`` and any key
numbers) that ``python -m motorlib.grade`` reads from executed notebooks.

Examples
--------
>>> from motorlib import check
>>> result = check.close_to("plate area, 2 m by 3 m (m^2)", 6.0, 6.0, hint="width times height")
PASS plate area, 2 m by 3 m (m^2)
>>> result.passed
True
>>> _ = check.close_to("plate area, 2 m by 3 m (m^2)", None, 6.0, hint="width times height")
TODO plate area, 2 m by 3 m (m^2): not answered yet (replace None with your answer). Hint: \
width times height

The exercise checks' own examples show only TODO and FAIL lines, never an answer or a
value one unit slip away from it (``tests/test_check.py`` holds the passing cases).
"""

from . import control_and_lab, core, modelling
from .control_and_lab import *  # noqa: F403
from .core import *  # noqa: F403
from .core import CheckFailed, CheckResult, ClaimError
from .modelling import *  # noqa: F403

# Shown as motorlib.check.X (in tracebacks and reprs), wherever they are defined.
for _cls in (CheckFailed, CheckResult, ClaimError):
    _cls.__module__ = __name__
del _cls

__all__ = [*core.__all__, *modelling.__all__, *control_and_lab.__all__]
