"""Shared fixtures: small MAT files written in every format the lab meets; Model 2."""

from __future__ import annotations

import math
from pathlib import Path

import control
import nbformat
import numpy as np
import pytest

import motorlib as ml

#: Model 2 (issue 5's values; the lab report's fit: K = 17.491) and the lab report's hand
#: tuning (tf of QETii).
K2, TAU2 = 17.49, 0.0815
LAB = dict(kp=5.0, ki=0.2, kd=0.15, tf=0.006)


@pytest.fixture(scope="module")
def model2() -> control.TransferFunction:
    return ml.first_order(K2, TAU2) * ml.integrator()


def model1_poles(p):
    """Roots of J L s^2 + (J R + b L) s + (b R + K^2) by the quadratic formula (closed form)."""
    a, b, c = p.J_total * p.L, p.J_total * p.R + p.b * p.L, p.b * p.R + p.K**2
    d = math.sqrt(b * b - 4 * a * c)
    return [(-b + d) / (2 * a), (-b - d) / (2 * a)]


def write_v73(path: Path, variables: dict[str, np.ndarray]) -> Path:
    """Write a minimal MATLAB v7.3 file (HDF5 behind a 512-byte MAT header) with h5py.

    Layout as MATLAB writes it (MathWorks, "MAT-File Versions"; the header is the
    v5 one with version 0x0200): each double array is a root dataset stored
    transposed (MATLAB is column-major) with the attribute MATLAB_class = "double".
    """
    import h5py

    with h5py.File(path, "w", userblock_size=512) as f:
        for name, value in variables.items():
            arr = np.atleast_2d(np.asarray(value, dtype=float))
            ds = f.create_dataset(name, data=arr.T)
            ds.attrs["MATLAB_class"] = np.bytes_("double")
    return stamp_v73_header(path)


def stamp_v73_header(path: Path) -> Path:
    """Write the MAT header into the 512-byte user block of an HDF5 file made by h5py."""
    text = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Sun Dec 13 20:00:00 2026 HDF5"
    header = text.ljust(116, b" ") + b"\x00" * 8 + b"\x00\x02" + b"IM"
    with open(path, "r+b") as fh:
        fh.write(header.ljust(512, b"\x00")[:512])
    return path


def execute_notebook(nb, cwd: Path, timeout: float = 600) -> None:
    """Run ``nb`` top to bottom in a fresh kernel (nbclient), in place, from folder ``cwd``.

    The kernel talks over IPC sockets in ``cwd``, not TCP ports: kernels started at the
    same moment elsewhere (the grader's, the browser tests' JupyterLab) cannot take its
    ports. A cell still running after ``timeout`` s (the notebooks' slowest cell needs a
    few seconds, so that is a lost message, not a slow machine) is run once more in a
    fresh kernel; a second timeout fails the test.
    """
    import nbclient
    from jupyter_client.manager import KernelManager

    for attempt in range(2):
        work = nbformat.from_dict(nb)
        km = KernelManager(kernel_name="python3", transport="ipc",
                           ip=str(cwd / f"kernel-{attempt}"))
        client = nbclient.NotebookClient(work, km=km, timeout=timeout,
                                         resources={"metadata": {"path": str(cwd)}})
        try:
            client.execute()
        except nbclient.exceptions.CellTimeoutError:
            if attempt:
                raise
            continue
        finally:
            # nbclient stops only the kernels it made, and leaves the channels (zmq sockets)
            # of a kernel manager it was given open until garbage collection warns of them
            if client.kc is not None:
                client.kc.stop_channels()
            if km.has_kernel:
                km.shutdown_kernel(now=True)
        nb.cells = work.cells
        return
