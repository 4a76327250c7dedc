"""Limits that keep a crafted MAT file from exhausting the reader, checked before scipy reads it.

A damaged or crafted MAT file can make a reader recurse without end (deep nesting),
allocate without bound (a decompression bomb, a declared size of 2**60 cells, an
8 TB HDF5 dataset), loop for ever or crash the interpreter (scipy's compiled v5
reader on unknown tags or too few nested matrices). Each limit here is far beyond a
lab recording (QETii files hold one plain 2-D array of some 100 kB), and each is
checked from what the file declares, before the data are inflated or walked:

* v5: :func:`check_v5_tags` checks every data element of a matrix, and
  :func:`v5_element_body` inflates a compressed variable in bounded chunks;
* v7.3: :func:`check_hdf5` walks, without recursion, what the reader will visit.

A :class:`Budget` carries what is left of the limits while one file is checked;
:mod:`motorlib.matfile` uses these checks to read any MAT file safely.

Examples
--------
>>> import numpy as np, scipy.io, io
>>> buf = io.BytesIO()
>>> scipy.io.savemat(buf, {"c": np.array([[np.ones(2)]], dtype=object)})
>>> raw = buf.getvalue()[128:]
>>> body = v5_element_body(raw, "<")
>>> check_v5_tags(body, "<", Path("c.mat"), 128) is None
True
>>> check_v5_tags(body[:-8], "<", Path("c.mat"), 128)
Traceback (most recent call last):
...
ValueError: c.mat: damaged variable at offset 128 (...)
"""

from __future__ import annotations

import math
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "MAX_NESTING",
    "MAX_NESTED_VALUES",
    "MAX_INFLATED_BYTES",
    "MI_MATRIX",
    "MI_COMPRESSED",
    "Budget",
    "v5_subelements",
    "v5_element_body",
    "check_v5_tags",
    "check_hdf5",
]

#: v5 data element types of a top-level variable: miMATRIX and miCOMPRESSED.
MI_MATRIX, MI_COMPRESSED = 14, 15
_V5_TYPES = frozenset({1, 2, 3, 4, 5, 6, 7, 9, 12, 13, 14, 15, 16, 17, 18})  # miINT8 .. miUTF32

# Limits that keep a crafted file from exhausting the reader (each is far beyond a
# lab recording: QETii files hold one plain 2-D array of some 100 kB):
#: Deepest nesting of cells, structs and objects (v5) or groups and references (v7.3).
MAX_NESTING = 100
#: Most nested values (cell elements, struct fields, references) in one file.
MAX_NESTED_VALUES = 100_000
#: Most bytes a file's variables may declare or inflate to, unless the file itself is
#: larger (compressed v5 variables, chunked or compressed v7.3 datasets).
MAX_INFLATED_BYTES = 256 * 2**20
_INFLATE_CHUNK = 2**20
_V5_PEEK = 128  # bytes of a compressed body inflated first, to read its declared dimensions
_V5_MAX_PARTS = 12  # data elements of one array besides nested ones (flags, dims, name, ...)


@dataclass
class Budget:
    """What is left of the limits while one file is checked.

    Examples
    --------
    >>> b = Budget(Path("run.mat"))
    >>> b.take_nested(MAX_NESTED_VALUES, "cell 'c'")
    >>> b.take_nested(1, "cell 'c'")
    Traceback (most recent call last):
    ...
    ValueError: run.mat: cell 'c': more than MAX_NESTED_VALUES = 100000 nested values ...
    """

    path: Path
    nested: int = MAX_NESTED_VALUES
    inflated: int = MAX_INFLATED_BYTES

    @classmethod
    def for_file(cls, path: Path, size: int) -> Budget:
        return cls(path, inflated=max(MAX_INFLATED_BYTES, size))

    def too_many(self, where: str) -> ValueError:
        return ValueError(
            f"{self.path}: {where}: more than MAX_NESTED_VALUES = {MAX_NESTED_VALUES} "
            f"nested values (cell elements, struct fields, references) in the file; "
            f"refused as a crafted or damaged file"
        )

    def take_nested(self, n: int, where: str) -> None:
        self.nested -= n
        if self.nested < 0:
            raise self.too_many(where)

    def take_bytes(self, n: int, where: str) -> None:
        self.inflated -= n
        if self.inflated < 0:
            raise ValueError(
                f"{self.path}: {where}: the variables declare more than MAX_INFLATED_BYTES = "
                f"{MAX_INFLATED_BYTES} bytes (or the file size) of data once inflated; "
                f"refused as a decompression bomb or damaged file"
            )

    def check_depth(self, depth: int, where: str) -> None:
        if depth > MAX_NESTING:
            raise ValueError(
                f"{self.path}: {where}: nested more than MAX_NESTING = {MAX_NESTING} levels "
                f"deep; refused as a crafted or damaged file"
            )


def v5_subelements(body: bytes, order: str) -> list[tuple[int, int]]:
    """(start, end) of the first three sub-elements of a miMATRIX body: array flags,
    dimensions and name (end includes padding).

    Examples
    --------
    >>> import numpy as np, scipy.io, io
    >>> buf = io.BytesIO()
    >>> scipy.io.savemat(buf, {"x": np.eye(2)})
    >>> v5_subelements(v5_element_body(buf.getvalue()[128:], "<"), "<")
    [(0, 16), (16, 32), (32, 40)]
    """
    spans, pos = [], 0
    while pos + 8 <= len(body) and len(spans) < 3:  # flags, dimensions, name
        (first,) = struct.unpack_from(order + "I", body, pos)
        if first >> 16:  # small data element: 2-byte size, 2-byte type, 4 bytes data
            spans.append((pos, pos + 8))
            pos += 8
        else:
            (nbytes,) = struct.unpack_from(order + "I", body, pos + 4)
            end = pos + 8 + nbytes + (-nbytes) % 8
            spans.append((pos, end))
            pos = end
    return spans


def _declared_count(subs: list[tuple[int, bytes]], order: str) -> tuple[int, int] | None:
    """(class, number of nested values) a cell, struct or object declares; else None."""
    if len(subs) < 2 or len(subs[0][1]) < 4 or len(subs[1][1]) % 4:
        return None
    mclass = struct.unpack_from(order + "I", subs[0][1])[0] & 0xFF
    return mclass, math.prod(struct.unpack(order + f"{len(subs[1][1]) // 4}i", subs[1][1]))


def _inflate(packed: bytes, order: str, budget: Budget | None, where: str) -> bytes:
    """The miMATRIX body inside a miCOMPRESSED element, inflated in bounded chunks.

    The inner tag's declared size is checked against ``budget`` before the rest is
    inflated, and no more than that size (and one byte, to find data beyond it)
    is ever inflated.
    """
    stream = zlib.decompressobj()
    tag = stream.decompress(packed, 8)
    while len(tag) < 8 and stream.unconsumed_tail:
        tag += stream.decompress(stream.unconsumed_tail, 8 - len(tag))
    if len(tag) < 8:
        raise zlib.error("the compressed data end before the matrix tag")
    _, nbytes = struct.unpack(order + "2I", tag)
    if budget is not None:
        budget.take_bytes(nbytes, where)
    chunks, need = [], nbytes
    while need > 0:
        chunk = stream.decompress(stream.unconsumed_tail,
                                  min(need, _INFLATE_CHUNK if chunks else _V5_PEEK))
        if not chunk:
            break  # the stream ends early: the checks and scipy report the damage
        if not chunks and budget is not None:
            _refuse_declared_count(chunk, order, budget, where)
        chunks.append(chunk)
        need -= len(chunk)
    if need <= 0 and stream.decompress(stream.unconsumed_tail, 1):
        raise zlib.error(f"the compressed data hold more than the {nbytes} bytes declared")
    return b"".join(chunks)


def _refuse_declared_count(head: bytes, order: str, budget: Budget, where: str) -> None:
    """Refuse a cell, struct or object whose dimensions declare more nested values than
    the budget allows, from the first bytes of its body (before the rest is inflated)."""
    spans = v5_subelements(head, order)[:2]
    if len(spans) < 2 or spans[1][1] > len(head):
        return  # too short to tell: check_v5_tags decides once the body is inflated
    subs = []
    for start, _ in spans:
        first, nbytes = struct.unpack_from(order + "2I", head, start)
        small = first >> 16
        subs.append((first & 0xFFFF, head[start + 4 : start + 4 + small]) if small
                    else (first, head[start + 8 : start + 8 + nbytes]))
    declared = _declared_count(subs, order)
    if declared is not None and declared[0] in (1, 2, 3) and declared[1] > budget.nested:
        raise budget.too_many(where)


def v5_element_body(raw: bytes, order: str, budget: Budget | None = None,
                     where: str = "") -> bytes:
    """The miMATRIX body of a top-level element (inflated if needed, within ``budget``)."""
    mdtype, nbytes = struct.unpack_from(order + "2I", raw, 0)
    if mdtype == MI_COMPRESSED:
        return _inflate(raw[8 : 8 + nbytes], order, budget, where)
    return raw[8 : 8 + nbytes]


def check_v5_tags(body: bytes, order: str, path: Path, offset: int,
                   budget: Budget | None = None, depth: int = 1) -> None:
    """Check the data elements of a miMATRIX body before scipy reads them.

    Every element must have a known type and fit, and a cell, struct or object
    must hold as many nested matrices as its dimensions (and fields) say. On such
    damage scipy's compiled reader crashes the interpreter (unknown type tag) or
    loops for ever (too few nested matrices), so it is caught here first. Nesting
    deeper than MAX_NESTING and more than MAX_NESTED_VALUES nested values in the
    file are refused before they are walked (the declared count is checked first).
    """

    def damaged(what: str) -> ValueError:
        return ValueError(f"{path}: damaged variable at offset {offset} ({what})")

    budget = Budget(path) if budget is None else budget
    where = f"variable at offset {offset}"
    budget.check_depth(depth, where)
    subs: list[tuple[int, bytes]] = []  # (type, data) of each element
    parts = pos = 0  # parts: elements that are not nested matrices
    while pos < len(body):
        if len(body) - pos < 8:
            raise damaged("stray bytes")
        first, nbytes = struct.unpack_from(order + "2I", body, pos)
        small = first >> 16
        if small:
            mdtype, data, size = first & 0xFFFF, body[pos + 4 : pos + 4 + small], 8
        else:
            mdtype, data = first, body[pos + 8 : pos + 8 + nbytes]
            size = 8 + nbytes + (-nbytes) % 8
        if mdtype not in _V5_TYPES or small > 4 or pos + 8 + (0 if small else nbytes) > len(body):
            raise damaged(f"data element of type {mdtype}, {nbytes} bytes, does not fit")
        subs.append((mdtype, data))
        pos += size
        if len(subs) == 2 and (declared := _declared_count(subs, order)) is not None:
            if declared[0] in (1, 2, 3) and declared[1] > budget.nested:  # before walking
                budget.take_nested(declared[1], where)
        if mdtype == MI_MATRIX:
            budget.take_nested(1, where)
            if data:
                check_v5_tags(data, order, path, offset, budget, depth + 1)
        elif (parts := parts + 1) > _V5_MAX_PARTS:
            raise damaged(f"more than {_V5_MAX_PARTS} data elements in one array")
    if not subs:
        return
    if len(subs) < 3 or _declared_count(subs, order) is None:
        raise damaged("no array flags, dimensions and name")
    mclass, count = _declared_count(subs, order)
    if mclass in (2, 3):  # struct, object: [class name,] field name length, names
        k = 4 if mclass == 3 else 3
        if len(subs) < k + 2 or len(subs[k][1]) < 4:
            raise damaged("no field names")
        (width,) = struct.unpack_from(order + "i", subs[k][1])
        count *= len(subs[k + 1][1]) // width if width > 0 else 0
    if mclass in (1, 2, 3) and sum(t == MI_MATRIX for t, _ in subs) != count:
        raise damaged(f"{count} nested values expected, the file holds a different number")


def _hdf5_children(obj: Any, budget: Budget, where: str) -> list[Any]:
    """The objects a v7.3 reader visits below ``obj``: group members and references."""
    import h5py

    def damaged(err: Exception) -> ValueError:
        return ValueError(f"{budget.path}: {where}: damaged v7.3 structure "
                          f"({type(err).__name__}: {err})")

    # h5py raises KeyError, OSError, TypeError, ValueError or RuntimeError on dangling or
    # self-referring links, null or bad references and damaged headers
    try:
        if isinstance(obj, h5py.Group):
            # the file's own #refs# is where references point; any other group's member of
            # that name is read like the rest when the group is reached through a reference
            keys = [k for k in obj.keys() if k != "#refs#" or obj.name != "/"]
        else:
            keys = None
            empty = not isinstance(obj, h5py.Dataset) or "MATLAB_empty" in obj.attrs
            size, itemsize = (0, 0) if empty else (obj.size or 0, obj.dtype.itemsize)
            refs = not empty and h5py.check_ref_dtype(obj.dtype) is not None
    except Exception as err:  # noqa: BLE001  (every failure of a damaged file, named)
        raise damaged(err) from None
    if keys is not None:
        budget.take_nested(len(keys), where)
    else:
        budget.take_bytes(size * itemsize, where)  # declared, before reading
        if not refs:
            return []
        budget.take_nested(size, where)
    try:
        if keys is not None:
            return [obj[k] for k in keys]
        return [obj.file[ref] for ref in np.asarray(obj[()]).flat]
    except Exception as err:  # noqa: BLE001
        raise damaged(err) from None


def check_hdf5(f: Any, names: list[str], budget: Budget) -> None:
    """Walk what the v7.3 reader will read, without recursion, before it reads it.

    Refuses nesting deeper than MAX_NESTING, reference cycles, more than
    MAX_NESTED_VALUES values (counted as often as the reader visits them, so
    shared references cannot multiply its work) and datasets declaring more than
    the inflated-size budget.

    Examples
    --------
    >>> import h5py, tempfile, pathlib
    >>> f = h5py.File(pathlib.Path(tempfile.mkdtemp()) / "deep.h5", "w")
    >>> _ = f.create_group("g/" * 150 + "x")
    >>> check_hdf5(f, ["g"], Budget(Path("deep.mat")))
    Traceback (most recent call last):
    ...
    ValueError: deep.mat: variable 'g': nested more than MAX_NESTING = 100 levels deep; ...
    >>> f.close()
    """
    height: dict[Any, int] = {}  # object -> levels below it (inclusive)
    visits: dict[Any, int] = {}  # object -> values the reader visits in its subtree
    total = 0
    for name in names:
        where = f"variable {name!r}"
        try:
            root = f[name]
        except Exception as err:  # noqa: BLE001  (a link to itself: RuntimeError)
            raise ValueError(f"{budget.path}: {where}: damaged v7.3 structure "
                             f"({type(err).__name__}: {err})") from None
        if root.id in height:
            total += visits[root.id]
            continue
        stack = [[root, _hdf5_children(root, budget, where), 0, 1, 1]]  # obj, kids, i, h, n
        on_path = {root.id}
        while stack:
            frame = stack[-1]
            obj, kids, i = frame[:3]
            if i == len(kids):
                stack.pop()
                on_path.discard(obj.id)
                height[obj.id], visits[obj.id] = frame[3], frame[4]
                if stack:
                    stack[-1][3] = max(stack[-1][3], frame[3] + 1)
                    stack[-1][4] += frame[4]
                continue
            frame[2] += 1
            kid = kids[i]
            if kid.id in on_path:
                raise ValueError(f"{budget.path}: {where}: a reference or link cycle; refused "
                                 f"as a crafted or damaged file")
            if kid.id in height:
                budget.check_depth(len(stack) + height[kid.id], where)
                frame[3] = max(frame[3], height[kid.id] + 1)
                frame[4] += visits[kid.id]
            else:
                budget.check_depth(len(stack) + 1, where)
                stack.append([kid, _hdf5_children(kid, budget, where), 0, 1, 1])
                on_path.add(kid.id)
            if total + sum(fr[4] for fr in stack) > MAX_NESTED_VALUES:
                raise budget.too_many(where)
        total += visits[root.id]
