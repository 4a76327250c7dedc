"""Every matrix exponential the package computes runs with one BLAS thread (issue 16).

With more, scipy's ``expm`` of a 3 x 3 matrix wakes OpenBLAS's workers, which spin for
about 0.1 s of CPU after each call: a notebook's Run All spent up to 0.8 s of CPU so.
These tests record the BLAS thread count each ``scipy.linalg.expm`` call sees (through
threadpoolctl), so they hold whatever the machine's speed.
"""

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import scipy.linalg  # noqa: E402
import threadpoolctl  # noqa: E402

import motorlib as ml  # noqa: E402
from motorlib import statespace  # noqa: E402


@pytest.fixture
def expm_threads(monkeypatch):
    """The BLAS thread counts seen by each scipy.linalg.expm call in the test."""
    seen = []
    expm = scipy.linalg.expm

    def counting(*args, **kwargs):
        seen.append(max((lib["num_threads"] for lib in threadpoolctl.threadpool_info()
                         if lib["user_api"] == "blas"), default=1))
        return expm(*args, **kwargs)

    monkeypatch.setattr(scipy.linalg, "expm", counting)
    return seen


def _calls(seen):
    assert seen, "no expm call was seen: the test no longer watches the right function"
    return sorted(set(seen))


def test_zoh_and_its_inner_instants(expm_threads):
    A, B = np.array([[-1.0, 0.0], [1.0, 0.0]]), np.array([[1.0], [0.0]])
    statespace.zoh(A, B, 1e-3)
    statespace.zoh_inside(A, B, 1e-3, 4)
    assert _calls(expm_threads) == [1]


def test_plots_response_and_step(expm_threads):
    t = np.linspace(0.0, 0.2, 201)
    ml.plots.step(ml.velocity_tf(ml.DCMCT), t)
    ml.plots.response(ml.velocity_tf(ml.DCMCT), t, ml.square(t, 1.0, 5.0))
    assert _calls(expm_threads) == [1]


def test_motor_explorer_update(expm_threads):
    p = ml.DCMCT
    ml.widgets.motor_step_update(p.J_total, p.b, p.R, p.L)
    assert _calls(expm_threads) == [1]


def test_virtual_rig_run_calls_no_blas_exponential(expm_threads):
    # the rig's coefficients come from motorlib.portable (Python floats), so that its
    # recordings are the same bits on every machine: scipy's expm would bring BLAS back
    settings = ml.ExperimentSettings("short", frequency=10.0, duration=0.2)
    ml.run_experiment(settings, seed=0)
    assert expm_threads == []



def _blas_threads():
    return [lib["num_threads"] for lib in threadpoolctl.threadpool_info()
            if lib["user_api"] == "blas"]


def test_a_nested_block_keeps_the_outer_limit():
    before = _blas_threads()
    with statespace.one_blas_thread():
        with statespace.one_blas_thread():
            pass
        assert set(_blas_threads()) <= {1}       # the inner block did not restore early
    assert _blas_threads() == before
    with pytest.raises(KeyError), statespace.one_blas_thread():
        raise KeyError("an error inside the block")
    assert _blas_threads() == before             # restored, and the next block limits again
    with statespace.one_blas_thread():
        assert set(_blas_threads()) <= {1}
