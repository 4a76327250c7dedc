"""pytest, for the whole workbook: ``make unit`` collects ``tests/`` and the doctests.

The students' copy (``make student-release``) has no ``instructor/`` and no git history,
which the instructor's tools' doctests read: there they are not collected.

The doctests' examples make folders with ``tempfile.mkdtemp()``, as a reader would at a
prompt; they go under pytest's own temporary folder (without that, each ``make test`` left
about twenty in the system's).
"""

import tempfile
from pathlib import Path

import pytest

collect_ignore = [] if (Path(__file__).parent / "instructor").is_dir() else [
    "motorlib/instructor"]


@pytest.fixture(autouse=True)
def _doctest_temporary_folder(request, tmp_path, monkeypatch):
    if isinstance(request.node, pytest.DoctestItem):
        monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
