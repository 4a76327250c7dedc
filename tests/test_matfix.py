"""Tests for motorlib.matfix: renaming rules, never losing data, the CLI.

Outside references:
- MATLAB ``isvarname`` (MathWorks docs): begins with a letter, letters, digits and
  underscores only, at most namelengthmax characters (63 in the MAT-file releases
  the lab used), not a keyword; examples '8th_column' (invalid), 'column_8' (valid).
- MATLAB ``matlab.lang.makeValidName`` docs example:
  {'Item_#','Price/Unit','1st order','Contact'} -> {'Item__','Price_Unit','x1stOrder','Contact'}.
- MATLAB ``matlab.lang.makeUniqueStrings`` docs example:
  {'John','Sue','Nick','John','Campion','John','Jason'}
  -> {'John','Sue','Nick','John_1','Campion','John_2','Jason'}.
- lab-reference.md: the unreadable runs ('1a weights.mat', '2a weights A10.mat', ...,
  QETii variable '<file name>_Value').
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
import scipy.io
from conftest import write_v73
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import motorlib as ml
from motorlib.matfix import main

REPO = Path(__file__).resolve().parent.parent
RUN = np.column_stack([np.linspace(0, 1, 50), np.ones(50)])


# --- names ---

def test_isvarname_examples():
    assert not ml.matfix.is_valid_name("8th_column") and ml.matfix.is_valid_name("column_8")
    assert ml.matfix.is_valid_name("a" * 63) and not ml.matfix.is_valid_name("a" * 64)
    assert not any(ml.matfix.is_valid_name(n) for n in ["", "_a", "a b", "a#", "end", "é"])


def test_make_valid_name_docs_example():
    assert [ml.matfix.clean_name(n) for n in ["Item_#", "Price/Unit", "1st order", "Contact"]] == [
        "Item__", "Price_Unit", "x1stOrder", "Contact"]


def test_clean_lab_names():
    assert ml.matfix.clean_name("1a weights_Value") == "x1aWeights_Value"
    assert ml.matfix.clean_name("2a weights A10_Value") == "x2aWeightsA10_Value"
    assert ml.matfix.clean_name("_1a_weights_Value") == "x_1a_weights_Value"
    assert ml.matfix.clean_name("run #3") == "run_3"
    assert ml.matfix.clean_name("") == "x" and ml.matfix.clean_name("while") == "xWhile"
    long = ml.matfix.clean_name("9" * 100)
    assert long == "x" + "9" * 62 and ml.matfix.is_valid_name(long)
    assert ml.matfix.safe_file_name("1a weights.mat") == "x1aWeights.mat"
    assert ml.matfix.safe_file_name("con.MAT") == "con_.mat"   # a reserved device name on Windows


def test_make_unique_strings_docs_example():
    s = ["John", "Sue", "Nick", "John", "Campion", "John", "Jason"]
    assert ml.matfix.unique_names(s) == ["John", "Sue", "Nick", "John_1", "Campion", "John_2",
                                         "Jason"]


def test_unique_names_long_and_casefold():
    names = ["#" + "a" * 70, "_" + "a" * 70]
    out = ml.matfix.unique_names(names)
    assert out == ["x_" + "a" * 61, "x_" + "a" * 59 + "_1"]
    assert ml.matfix.unique_names(["Ab", "aB"], casefold=True) == ["Ab", "aB_1"]


NAME_CHARS = st.sampled_from(list("aAbZ09_ #-.é\t"))
NAMES = st.one_of(
    st.text(NAME_CHARS, min_size=1, max_size=70),
    st.sampled_from(["1a weights_Value", "x1aWeights_Value", "_1a_weights_Value",
                     "x_1a_weights_Value", "a b", "aB", "aB_1", "end", "xEnd", "a" * 64]),
)


@settings(max_examples=500, deadline=None)
@given(st.lists(NAMES, max_size=8), st.lists(NAMES, max_size=3))
def test_unique_names_property(names, taken):
    out = ml.matfix.unique_names(names, taken=taken)
    assert len(out) == len(names) and len(set(out)) == len(out)
    assert all(ml.matfix.is_valid_name(n) for n in out) and not set(out) & set(taken)
    assert out == ml.matfix.unique_names(names, taken=taken)            # deterministic
    for i, name in enumerate(names):
        if ml.matfix.is_valid_name(name) and name not in taken and names.index(name) == i:
            assert out[i] == name                  # the first of each valid name is kept


# --- repair_mat / repair_in_place ---

def _lab_folder(folder: Path) -> dict[str, bytes]:
    """Files like the lab's: unreadable names, a fine one, v4 and v7.3."""
    folder.mkdir(exist_ok=True)
    ml.labdata.write_mat_raw_names(folder / "1a weights.mat", {"1a weights_Value": RUN})
    ml.labdata.write_mat_raw_names(folder / "_2a_weights_A10.mat",
                                   {"_2a_weights_A10_Value": 2 * RUN}, do_compression=True)
    ml.labdata.write_mat_raw_names(folder / "no_weights.mat", {"no_weights_Value": 3 * RUN})
    ml.labdata.write_mat_raw_names(folder / "#4 v4.mat", {"#4 v4_Value": 4 * RUN}, format="4")
    write_v73(folder / "5 hdf.mat", {"5 hdf_Value": 5 * RUN, "Time": np.arange(50.0)})
    return {p.name: p.read_bytes() for p in folder.iterdir()}


def test_repair_folder_lab_files(tmp_path):
    src = tmp_path / "raw"
    before = _lab_folder(src)
    results = ml.repair_files([src], out=tmp_path / "fixed", progress=False)
    assert [r.status for r in results] == ["fixed", "fixed", "fixed", "fixed", "already fine"]
    assert {p.name: p.read_bytes() for p in src.iterdir()} == before   # sources untouched
    assert sorted(p.name for p in (tmp_path / "fixed").iterdir()) == [
        "no_weights.mat", "x1aWeights.mat", "x5Hdf.mat", "x_2a_weights_A10.mat", "x_4V4.mat"]
    for r in results:
        exp = ml.load_experiment(r.output)
        np.testing.assert_array_equal(exp.position, ml.load_experiment(r.source).position)
        assert all(ml.matfix.is_valid_name(n) for n, _ in ml.read_mat_variables(r.output))
        assert ml.labdata.mat_format(r.output) == ml.labdata.mat_format(r.source)
    assert ml.read_mat_variables(tmp_path / "fixed" / "x5Hdf.mat")[1][0] == "x5Hdf_Value"


def test_never_overwrite_without_force(tmp_path):
    src = ml.labdata.write_mat_raw_names(tmp_path / "a b.mat", {"a b": RUN})
    out = tmp_path / "out"
    out.mkdir()
    (out / "aB.mat").write_bytes(b"precious")
    with pytest.raises(FileExistsError, match="aB.mat exists"):
        ml.repair_mat(src, out)
    assert (out / "aB.mat").read_bytes() == b"precious"
    [r] = ml.repair_files([src], out=out, progress=False)
    assert r.status == "failed" and "--force" in r.reason and str(out / "aB.mat") in r.reason
    assert (out / "aB.mat").read_bytes() == b"precious"
    [r] = ml.repair_files([src], out=out, force=True, progress=False)   # not an earlier output
    assert r.status == "failed" and "not an earlier matfix output" in r.reason
    assert (out / "aB.mat").read_bytes() == b"precious"
    (out / "aB.mat").unlink()
    ml.repair_files([src], out=out, progress=False)
    first = (out / "aB.mat").read_bytes()
    ml.labdata.write_mat_raw_names(src, {"a b": 2 * RUN}, overwrite=True)   # the source changed
    [r] = ml.repair_files([src], out=out, force=True, progress=False)   # an earlier output
    assert r.status == "fixed" and (out / "aB.mat").read_bytes() != first
    assert ml.read_mat_variables(out / "aB.mat")[0][0] == "aB"
    assert r.backup == out / "aB.mat.bak" and r.backup.read_bytes() == first   # other data: kept
    assert sorted(p.name for p in out.iterdir()) == ["aB.mat", "aB.mat.bak"]   # no temporary files


def test_output_never_replaces_its_source(tmp_path):
    src = ml.labdata.write_mat_raw_names(tmp_path / "run.mat", {"_run": RUN})
    before = src.read_bytes()
    with pytest.raises(ValueError, match="in-place"):
        ml.repair_mat(src, src, force=True)
    [r] = ml.repair_files([tmp_path], out=tmp_path, force=True, progress=False)
    assert r.status == "failed" and src.read_bytes() == before
    ok = ml.labdata.write_mat_raw_names(tmp_path / "ok.mat", {"ok": RUN})
    assert ml.repair_mat(ok, tmp_path / "ok.mat").status == "already fine"


def test_in_place_keeps_backup(tmp_path):
    f = ml.labdata.write_mat_raw_names(tmp_path / "1b weights.mat", {"1b weights_Value": RUN})
    original = f.read_bytes()
    (tmp_path / "1b weights.mat.bak").write_bytes(b"an older backup")
    r = ml.matfix.repair_in_place(f)
    assert r.status == "fixed" and r.backup == tmp_path / "1b weights.mat.1.bak"
    assert r.backup.read_bytes() == original
    assert (tmp_path / "1b weights.mat.bak").read_bytes() == b"an older backup"
    [(name, value)] = ml.read_mat_variables(f)
    assert name == "x1bWeights_Value"
    np.testing.assert_array_equal(value, RUN)
    again = ml.matfix.repair_in_place(f)
    assert again.status == "already fine" and again.backup is None
    assert len(list(tmp_path.iterdir())) == 3


def test_in_place_v73_and_dry_run(tmp_path):
    f = write_v73(tmp_path / "h.mat", {"_h": RUN})
    before = f.read_bytes()
    r = ml.matfix.repair_in_place(f, dry_run=True)
    assert r.status == "fixed" and r.dry_run and f.read_bytes() == before
    assert list(tmp_path.iterdir()) == [f]
    ml.matfix.repair_in_place(f)
    [(name, value)] = ml.read_mat_variables(f)
    assert name == "x_h" and ml.labdata.same_mat_value(
        value, ml.read_mat_variables(r.source.with_name("h.mat.bak"))[0][1])


def test_verification_failure_replaces_nothing(tmp_path, monkeypatch):
    # a writer that corrupts the data must be caught by the re-read comparison
    f = ml.labdata.write_mat_raw_names(tmp_path / "x.mat", {"_x": RUN})
    before = f.read_bytes()
    real = ml.labdata.with_variable_names

    def corrupting(data, names, source="<bytes>"):
        out = bytearray(real(data, names, source))
        out[-1] ^= 0xFF
        return bytes(out)

    monkeypatch.setattr("motorlib.matfix.with_variable_names", corrupting)
    with pytest.raises(ValueError, match="verification failed") as err:
        ml.matfix.repair_in_place(f)
    assert str(f) in str(err.value)
    [r] = ml.repair_files([f], out=tmp_path / "out", progress=False)
    assert r.status == "failed" and "verification failed" in r.reason
    assert f.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "x.mat"]
    assert list((tmp_path / "out").iterdir()) == []


def test_bad_inputs_are_reported_and_named(tmp_path):
    (tmp_path / "notes.mat").write_text("not a mat file" * 20)
    (tmp_path / "empty").mkdir()
    results = ml.repair_files([tmp_path / "notes.mat", tmp_path / "gone.mat",
                               tmp_path / "empty"], out=tmp_path / "o", progress=False)
    assert [r.status for r in results] == ["failed"] * 3
    for r in results:
        assert str(r.source) in r.line()
    reasons = " | ".join(r.reason for r in results)
    assert "no such file" in reasons and "no .mat files" in reasons
    assert "not a .mat file" in reasons
    with pytest.raises(ValueError, match="exactly one"):
        ml.repair_files([tmp_path], out=tmp_path / "o", in_place=True)


# --- the command line ---

def test_cli(tmp_path, capsys):
    src = tmp_path / "raw"
    before = _lab_folder(src)
    (src / "broken.mat").write_bytes(b"MATLAB 5.0 MAT-file" + bytes(50))
    out = tmp_path / "fixed"
    assert main([str(src), "--out", str(out), "--dry-run", "--no-progress"]) == 1
    text = capsys.readouterr().out
    assert not out.exists() and "would be fixed" in text and "dry run: 4 fixed" in text
    assert main([str(src), "--out", str(out)]) == 1
    captured = capsys.readouterr()
    assert "4 fixed, 1 already fine, 1 failed" in captured.out
    assert f"failed: {str(src / 'broken.mat')!r}: " in captured.out
    assert "repairing .mat files" in captured.err and "100%" in captured.err   # progress bar
    assert {p.name: p.read_bytes() for p in src.iterdir() if p.name != "broken.mat"} == before
    (src / "broken.mat").unlink()
    assert main([str(src), "--out", str(out), "--no-progress"]) == 1        # outputs exist
    assert main([str(src), "--out", str(out), "--force", "--no-progress"]) == 0
    assert main([str(src / "1a weights.mat"), "--in-place", "--no-progress"]) == 0
    assert (src / "1a weights.mat.bak").read_bytes() == before["1a weights.mat"]
    with pytest.raises(SystemExit):
        main([str(src)])   # neither --out nor --in-place


def test_python_dash_m(tmp_path):
    src = ml.labdata.write_mat_raw_names(tmp_path / "1a weights.mat", {"1a weights_Value": RUN})
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.run([sys.executable, "-m", "motorlib.matfix", str(src), "--out",
                           str(tmp_path / "o")], capture_output=True, text=True, env=env,
                          check=False)
    assert proc.returncode == 0, proc.stderr
    assert "1 fixed, 0 already fine, 0 failed" in proc.stdout
    assert "Warning" not in proc.stderr
    assert (tmp_path / "o" / "x1aWeights.mat").exists()


# --- property tests: nothing is ever lost ---

FILE_NAMES = st.one_of(
    st.text(st.sampled_from(list("aB1_ #-")), min_size=1, max_size=12),
    st.sampled_from(["1a weights", "x1aWeights", "_1a_weights", "x_1a_weights", "a b", "aB"]),
)


@st.composite
def ARRAYS(draw) -> np.ndarray:
    """Small 2-D arrays of several classes; values from a drawn seed (fast to generate),
    floats with NaN and inf mixed in."""
    dtype = draw(st.sampled_from([np.float64, np.float32, np.int32, np.uint8, np.complex128]))
    shape = (draw(st.integers(0, 4)), draw(st.integers(0, 4)))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    values = rng.normal(scale=100.0, size=shape) + 1j * rng.normal(size=shape)
    if np.dtype(dtype).kind in "fc":
        values[rng.random(shape) < 0.2] = rng.choice([np.nan, np.inf, -np.inf])
        return values.astype(dtype) if np.dtype(dtype).kind == "c" else values.real.astype(dtype)
    info = np.iinfo(dtype)
    return rng.integers(info.min, info.max, size=shape, endpoint=True).astype(dtype)


VARIABLES = st.lists(st.tuples(NAMES, ARRAYS()), min_size=1, max_size=4)
FILES = st.lists(  # (file stem, format: v4, v5, v5 compressed, variables)
    st.tuples(FILE_NAMES, st.sampled_from(["4", "5", "5z"]), VARIABLES),
    min_size=1, max_size=3, unique_by=lambda f: f[0].casefold())


def _write_sources(folder: Path, files) -> dict[Path, list]:
    written = {}
    for stem, fmt, variables in files:
        if fmt == "4":  # v4 stores real numbers of the classic classes
            variables = [(n, a.real.astype(np.float64)) for n, a in variables]
        path = ml.labdata.write_mat_raw_names(folder / f"{stem}.mat", variables,
                                      format=fmt[0], do_compression=fmt == "5z")
        written[path] = ml.read_mat_variables(path)
    return written


def _assert_found_exactly_once(inputs: list, outputs: list) -> None:
    remaining = list(outputs)
    for value in inputs:
        hits = [i for i, o in enumerate(remaining) if ml.labdata.same_mat_value(value, o)]
        assert hits, "an input array is missing from the outputs"
        remaining.pop(hits[0])
    assert not remaining, "the outputs hold arrays that were not in the inputs"


@pytest.mark.property
@settings(max_examples=500, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(files=FILES, occupy_first=st.booleans())
def test_repair_loses_nothing(tmp_path_factory, files, occupy_first):
    with tempfile.TemporaryDirectory(dir=tmp_path_factory.getbasetemp()) as tmp:
        src, out = Path(tmp) / "src", Path(tmp) / "out"
        src.mkdir()
        sources = _write_sources(src, files)
        before = {p: p.read_bytes() for p in sources}
        planned = ml.repair_files([src], out=out, dry_run=True, progress=False)
        assert not out.exists()                                   # a dry run writes nothing
        if occupy_first:
            out.mkdir()
            (out / planned[0].output.name).write_bytes(b"precious")
        results = ml.repair_files([src], out=out, progress=False)
        assert [r.output for r in results] == [r.output for r in planned]
        assert {p: p.read_bytes() for p in sources} == before     # sources byte-identical
        outputs = []
        for i, r in enumerate(results):
            if occupy_first and i == 0:
                assert r.status == "failed" and "exists" in r.reason
                assert r.output.read_bytes() == b"precious"
                continue
            assert r.ok, r.reason
            assert ml.matfix.is_valid_name(r.output.stem) and r.output.suffix == ".mat"
            got = ml.read_mat_variables(r.output)
            names = [n for n, _ in got]
            assert all(ml.matfix.is_valid_name(n) for n in names) and len(set(names)) == len(names)
            _assert_found_exactly_once([v for _, v in sources[r.source]], [v for _, v in got])
            outputs += [v for _, v in got]
        kept = [v for p in sorted(sources) for _, v in sources[p]]
        if occupy_first:
            kept = [v for p in sorted(sources)[1:] for _, v in sources[p]]
        _assert_found_exactly_once(kept, outputs)
        assert len({r.output.name.casefold() for r in results}) == len(results)


@pytest.mark.property
@settings(max_examples=500, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(files=FILES)
def test_in_place_loses_nothing(tmp_path_factory, files):
    with tempfile.TemporaryDirectory(dir=tmp_path_factory.getbasetemp()) as tmp:
        sources = _write_sources(Path(tmp), files)
        before = {p: p.read_bytes() for p in sources}
        results = ml.repair_files(list(sources), in_place=True, progress=False)
        for r in results:
            assert r.ok, r.reason
            got = ml.read_mat_variables(r.source)
            assert all(ml.matfix.is_valid_name(n) for n, _ in got)
            _assert_found_exactly_once([v for _, v in sources[r.source]], [v for _, v in got])
            if r.status == "fixed":
                assert r.backup.read_bytes() == before[r.source]   # original kept, intact
            else:
                assert r.source.read_bytes() == before[r.source] and r.backup is None


# --- the bundled recordings ---

def _bundled(sub: str) -> list[Path]:
    folder = ml.data_path(sub, must_exist=False)
    files = sorted(folder.glob("*.mat")) if folder.is_dir() else []
    assert files, f"no bundled recordings in {folder}"
    return files


def test_bundled_lab_files_load():
    for f in _bundled("lab"):
        exp = ml.load_experiment(f)
        assert exp.t.size > 0 and ml.matfix.is_valid_name(exp.meta["variable"])
    lab = ml.load_lab_data(ml.data_path("LabData.mat"))
    assert lab.t.size == lab.motor.size > 0


def test_bundled_raw_files_repair_and_equal_their_sources(tmp_path):
    files = _bundled("raw")
    before = {f: f.read_bytes() for f in files}
    results = ml.repair_files(files, out=tmp_path, progress=False)
    assert all(r.ok for r in results), [r.line() for r in results if not r.ok]
    assert {f: f.read_bytes() for f in files} == before
    for r in results:
        got, src = ml.read_mat_variables(r.output), ml.read_mat_variables(r.source)
        assert all(ml.matfix.is_valid_name(n) for n, _ in got)
        assert ml.matfix.is_valid_name(r.output.stem)
        _assert_found_exactly_once([v for _, v in src], [v for _, v in got])
        exp, orig = ml.load_experiment(r.output), ml.load_experiment(r.source)
        np.testing.assert_array_equal(exp.position, orig.position)
        np.testing.assert_array_equal(exp.reference, orig.reference)


def test_repair_files_takes_one_path_as_one_input(tmp_path):
    src = tmp_path / "runs"
    src.mkdir()
    scipy.io.savemat(src / "1a weights.mat", {"v": np.ones(3)})
    # a str is one folder, not a sequence of one-letter paths (which once scanned "/")
    for one in (str(src), src):
        out = tmp_path / f"out_{type(one).__name__}"
        [result] = ml.repair_files(one, out=out, progress=False)
        assert result.status != "failed" and result.output.parent == out


@pytest.mark.parametrize(("kwargs", "match"), [
    (dict(in_place="no"), "in_place must be True or False"),
    (dict(force=1), "force must be True or False"),
    (dict(dry_run="yes"), "dry_run must be True or False"),
    (dict(progress="off"), "progress must be None, True or False"),
])
def test_repair_files_refuses_flags_that_are_not_bools(tmp_path, kwargs, match):
    src = tmp_path / "a b.mat"
    scipy.io.savemat(src, {"v": np.ones(3)})
    before = src.read_bytes()
    out = None if "in_place" in kwargs else tmp_path / "out"
    with pytest.raises(ValueError, match=match):
        ml.repair_files([src], out=out, **kwargs)
    assert src.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["a b.mat"]


@pytest.mark.parametrize("inputs", [None, 3, [None], [b"a.mat"]])
def test_repair_files_names_inputs_that_are_not_paths(tmp_path, inputs):
    with pytest.raises(ValueError, match="repair_files: inputs must be"):
        ml.repair_files(inputs, out=tmp_path / "out")
