"""The loaders against crafted MAT files: a ValueError naming the file and the limit,
never RecursionError or MemoryError, in bounded memory (measured with tracemalloc,
not with a clock).

The files come from tests/crafted.py. Sizes of issue 12's reproductions: 1000
nested cells in v5 (2 kB here, compressed), 3000 nested groups in v7.3, a 1 MB
zip bomb inflating to 1 GiB, a 119 kB file of about 10**7 empty cells.
"""

from __future__ import annotations

import io
import os
import struct
import tracemalloc
import zlib

import crafted
import h5py
import numpy as np
import pytest
import scipy.io
from conftest import write_v73

import motorlib as ml
from motorlib import matlimits

CASES = {  # generator, what the message must say
    "nested cells v5": (crafted.nested_cells, "MAX_NESTING = 100"),
    "10**7 empty cells": (crafted.empty_cells, "MAX_NESTED_VALUES = 100000"),
    "zip bomb 1 GiB": (crafted.zip_bomb, "MAX_INFLATED_BYTES"),
    "zip bomb, lying size": (lambda p: crafted.zip_bomb(p, lie=True), "more than the 16056"),
    "2**60 declared cells": (lambda p: crafted.huge_dims(p, crafted.CELL), "MAX_NESTED_VALUES"),
    "2**60 declared struct": (lambda p: crafted.huge_dims(p, crafted.STRUCT), "MAX_NESTED_VALUES"),
    "2**60 declared doubles": (crafted.huge_dims, "cannot reshape"),
    "2**60 declared sparse": (lambda p: crafted.huge_dims(p, 5), "damaged data"),
    "nested groups v7.3": (crafted.nested_groups_v73, "MAX_NESTING = 100"),
    "reference chain v7.3": (lambda p: crafted.cell_chain_v73(p, 300), "MAX_NESTING = 100"),
    "shared references 2**40": (lambda p: crafted.cell_chain_v73(p, 40, fan=2),
                                "MAX_NESTED_VALUES"),
    "reference cycle v7.3": (lambda p: crafted.cell_chain_v73(p, 5, cycle=True), "cycle"),
    "8 TB dataset v7.3": (crafted.huge_dataset_v73, "MAX_INFLATED_BYTES"),
    # found by attacks outside the suite: a member named #refs# below the root was skipped
    # by the limits but read by pymatreader (1.7 GB read; RecursionError)
    "structs nested under #refs# v7.3": (lambda p: crafted.hidden_refs_v73(p, "deep"),
                                         "MAX_NESTING = 100"),
    "1.5 GiB under #refs# v7.3": (lambda p: crafted.hidden_refs_v73(p, "big"),
                                  "MAX_INFLATED_BYTES"),
    # ... and other exceptions than ValueError, which stopped a matfix batch
    "3-D char v7.3": (lambda p: crafted.odd_v73(p, "3-D char"), "RuntimeError"),
    "char code 2**40 v7.3": (lambda p: crafted.odd_v73(p, "char code 2**40"), "OverflowError"),
    "numeric MATLAB_class v7.3": (lambda p: crafted.odd_v73(p, "numeric class"), "v7.3"),
    "soft link to itself v7.3": (lambda p: crafted.odd_v73(p, "self link"), "damaged v7.3"),
    "null reference v7.3": (lambda p: crafted.odd_v73(p, "null reference"), "damaged v7.3"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_crafted_file_gives_a_named_value_error(tmp_path, case):
    make, why = CASES[case]
    path = make(tmp_path / "crafted run.mat")
    assert path.stat().st_size < 4 * 2**20           # small files ...
    tracemalloc.start()
    try:
        for reader in (ml.read_mat_variables, ml.load_experiment):
            with pytest.raises(ValueError) as err:
                reader(path)
            assert str(path) in str(err.value) and why in str(err.value)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    # ... that may not make the reader allocate much more than they hold
    assert peak < 16 * 2**20


def test_limits_leave_real_structures_alone(tmp_path):
    # nested cells and structs a few levels deep, as MATLAB users write them
    value = {"a": np.arange(3.0)}
    for _ in range(20):
        value = {"inner": value, "c": np.array([np.ones(2), "text"], dtype=object)}
    f = tmp_path / "nested.mat"
    scipy.io.savemat(f, {"s": value, "run_Value": np.zeros((50, 2))}, do_compression=True)
    names = [n for n, _ in ml.read_mat_variables(f)]
    assert names == ["s", "run_Value"]
    cells = tmp_path / "cells.mat"   # 50 000 cells: under MAX_NESTED_VALUES
    scipy.io.savemat(cells, {"c": np.array([np.zeros(1)] * 50_000, dtype=object)})
    assert ml.read_mat_variables(cells)[0][1].size == 50_000


def test_truncated_and_garbled_compressed_variables(tmp_path):
    good = ml.labdata.write_mat_raw_names(tmp_path / "good.mat", {"run_Value": np.ones((100, 2))},
                                  do_compression=True).read_bytes()
    for name, data in {
        "cut.mat": good[:-10],
        "garbled.mat": good[:140] + bytes(b ^ 0x5A for b in good[140:160]) + good[160:],
        "tail.mat": good[:132] + struct.pack("<I", len(good) - 128 - 8 + 8) + good[136:]
                    + zlib.compress(b"x" * 8),
    }.items():
        (tmp_path / name).write_bytes(data)
        with pytest.raises(ValueError, match=name):
            ml.load_experiment(tmp_path / name)


def test_a_matfix_batch_goes_on_past_a_file_the_readers_fail_on(tmp_path):
    src = tmp_path / "runs"
    src.mkdir()
    crafted.odd_v73(src / "a_3d_char.mat", "3-D char")
    scipy.io.savemat(src / "b_ok.mat", {"v": np.ones((3, 2))})
    report = ml.repair_files([src], out=tmp_path / "out", progress=False)
    assert [r.status for r in report] == ["failed", "already fine"]
    assert "a_3d_char.mat" in report[0].reason and (tmp_path / "out" / "b_ok.mat").exists()


def test_dangling_external_link_is_a_named_error(tmp_path):
    f = crafted.external_link_v73(tmp_path / "ext.mat", tmp_path / "target.h5")
    (tmp_path / "target.h5").unlink()
    with pytest.raises(ValueError, match="ext.mat"):
        ml.read_mat_variables(f)


def test_v73_reading_is_linear_in_the_number_of_variables(tmp_path, monkeypatch):
    # issue 12: 2000 variables took 18 s (v5: 0.6 s), because every variable reopened
    # and listed the file. Count those operations instead of timing them.
    opens, listings = [], []
    real_open, real_keys = h5py.File.__init__, h5py.Group.keys

    def counting_open(self, *args, **kwargs):
        if isinstance(args[0], str | os.PathLike):  # not pymatreader's File(id) wrappers
            opens.append(args[0])
        real_open(self, *args, **kwargs)

    def counting_keys(self):
        if self.name == "/":
            listings.append(1)
        return real_keys(self)

    for n in (20, 200):
        f = write_v73(tmp_path / f"many{n}.mat", {f"v{i}": np.full((3, 2), i) for i in range(n)})
        monkeypatch.setattr(h5py.File, "__init__", counting_open)
        monkeypatch.setattr(h5py.Group, "keys", counting_keys)
        got = ml.read_mat_variables(f)
        monkeypatch.undo()
        assert len(got) == n and len(opens) == 1 and len(listings) == 1
        assert sorted(int(name[1:]) for name, _ in got) == list(range(n))
        opens.clear()
        listings.clear()


def test_inflation_reads_bounded_chunks():
    # the inflater asks zlib for at most the declared size, in chunks of _INFLATE_CHUNK
    element = crafted.matrix(crafted.DOUBLE, (1000, 2), "x",
                             crafted.tag(crafted.MI_DOUBLE, bytes(16000)))
    packed = zlib.compress(element)
    body = matlimits._inflate(packed, "<", matlimits.Budget(ml.data_path(must_exist=False)), "v")
    assert len(body) == len(element) - 8
    with pytest.raises(ValueError, match="MAX_INFLATED_BYTES"):
        matlimits._inflate(packed, "<", matlimits.Budget(ml.data_path(must_exist=False),
                                                         inflated=100), "v")
    data = io.BytesIO(crafted.header() + crafted.compressed(element))
    assert ml.read_mat_variables(data)[0][1].shape == (1000, 2)


def test_a_variable_without_a_name_loads_and_is_repaired(tmp_path):
    """v5 without a name (scipy keeps it as __function_workspace__), v4 without a name,
    and a v4 name behind a NUL (scipy strips NULs at both ends): found by an attack
    outside the suite, the v5 one and the NUL one could not be read."""
    values = np.arange(6.0)
    v5 = tmp_path / "v5.mat"
    data = crafted.tag(crafted.MI_DOUBLE, values.tobytes())
    v5.write_bytes(crafted.header() + crafted.matrix(crafted.DOUBLE, (3, 2), "", data))
    v4 = tmp_path / "v4.mat"
    v4.write_bytes(struct.pack("<5i", 0, 3, 2, 0, 1) + b"\x00" + values.tobytes())
    nul = tmp_path / "nul.mat"
    nul.write_bytes(struct.pack("<5i", 0, 3, 2, 0, 4) + b"\x00ab\x00" + values.tobytes())
    for path, name in ((v5, ""), (v4, ""), (nul, "ab")):
        [(got, value)] = ml.read_mat_variables(path)
        assert got == name and np.array_equal(value, values.reshape(2, 3).T), path.name
    [fixed] = ml.repair_files([v5], out=tmp_path / "out", progress=False)
    assert fixed.status == "fixed" and fixed.renamed == (("", "x"),)


def test_a_named_variable_at_the_subsystem_offset_is_a_variable(tmp_path):
    """A header whose subsystem offset points at a named variable hid it (scipy lists
    it; found by an attack outside the suite). MATLAB's subsystem data has no name."""
    buf = io.BytesIO()
    scipy.io.savemat(buf, {"run_Value": np.ones((5, 2)), "b": np.zeros(3)})
    data = bytearray(buf.getvalue())
    data[116:124] = struct.pack("<Q", 128)          # the offset of the first variable
    path = tmp_path / "odd.mat"
    path.write_bytes(bytes(data))
    assert [n for n, _ in ml.read_mat_variables(path)] == ["run_Value", "b"]
