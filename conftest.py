"""pytest, for the whole workbook: ``make unit`` collects ``tests/`` and the doctests.

The students' copy (``make student-release``) has no ``instructor/`` and no git history,
which the instructor's tools' doctests read: there they are not collected.
"""

from pathlib import Path

collect_ignore = [] if (Path(__file__).parent / "instructor").is_dir() else [
    "motorlib/instructor"]
