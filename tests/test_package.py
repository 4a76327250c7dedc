"""The package's shape: a small flat namespace, one idea per module (lazy heavy modules:
tests/test_import.py)."""

from __future__ import annotations

import ast
from pathlib import Path

import motorlib as ml

PACKAGE = Path(ml.__file__).parent


def test_flat_namespace_is_small_and_complete():
    assert len(ml.__all__) <= 60 and len(set(ml.__all__)) == len(ml.__all__)
    assert all(hasattr(ml, name) for name in ml.__all__)
    # byte-level and rig plumbing stay in their modules
    for name in ("with_variable_names", "MATLAB_KEYWORDS", "SIDE_A", "RAW_FILES",
                 "write_atomic", "write_mat_raw_names"):
        assert name not in ml.__all__ and not hasattr(ml, name)
    assert ml.labdata.write_mat_raw_names and ml.virtual_lab.SIDE_A


def test_modules_are_small_and_import_no_private_names_of_each_other():
    for path in sorted(PACKAGE.rglob("*.py")):
        text = path.read_text(encoding="utf-8")
        assert text.count("\n") <= 700, \
            f"{path.name} has more than 700 lines"
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.ImportFrom) and node.level > 0:
                private = [a.name for a in node.names if a.name.startswith("_")]
                assert not private, \
                    f"{path.relative_to(PACKAGE)} imports {private} from .{node.module}"


def test_readme_counts_and_lists_every_public_name():
    import re

    readme = (PACKAGE.parent / "README.md").read_text(encoding="utf-8")
    counted = re.search(r"\(`ml\.__all__`, (\d+) names\)", readme)
    assert counted and int(counted.group(1)) == len(ml.__all__)
    table = readme[readme.index("| name | module | what it is |"):]
    table = table[:table.index("\n\n")]
    assert [name for name in ml.__all__ if f"`ml.{name}" not in table] == []
