"""Tests of motorlib.tune: ITAE and autotune (no timing asserts)."""

from __future__ import annotations

import io
import math

import control
import nbformat
import numpy as np
import pytest
from conftest import LAB, execute_notebook

import motorlib as ml


def test_itae_of_a_first_order_step_is_tau_squared():
    # ITAE of e = exp(-t/tau): int t exp(-t/tau) dt = tau^2
    t = np.linspace(0, 20, 200001)      # 40 tau: the tail beyond is 41 tau^2 e^-40
    assert ml.itae(t, np.ones_like(t), 1 - np.exp(-t / 0.5)) == pytest.approx(0.25, rel=1e-6)


def test_autotune_improves_on_the_hand_tuning_within_the_limits(model2):
    # only max_evals may stop it (no time budget: the result must not depend on the machine)
    res = ml.autotune(model2, max_evals=80, time_budget=math.inf)
    assert res.stopped_by == "converged" and res.n_evals <= 80
    assert res.cost < 0.05 * res.initial_cost          # the hand tuning's step overshoots 5 %
    assert res.overshoot <= 5.0
    assert res.ctrl.u_max == 15.0 and res.ctrl.tf == LAB["tf"]
    t = ml.time_vector(3.75, 1e-3)                     # autotune's test: 1.5 square periods
    run = ml.simulate(model2, res.ctrl, t, ml.square(t, 1.0, 0.4))
    assert np.max(np.abs(run.u)) <= 15.0 and ml.itae(t, run.r, run.y) == pytest.approx(res.itae)


def test_autotune_finds_the_itae_optimal_second_order_form():
    # 1/s^2 under PD without limits, derivative on the measurement only (bsd = 0):
    # Y/R = kp / (s^2 + kd s + kp), the zero-free second-order form. Its ITAE for a unit
    # step scales as 1/omega^2 (omega^2 = kp), so kp goes to its bound, and the
    # ITAE-optimal shape is s^2 + 1.505 omega s + omega^2 (Y. Cao 1989, recomputed in
    # MATLAB File Exchange 18547 "The optimal ITAE transfer function for step input";
    # Graham and Lathrop's 1953 analog-computer table rounds it to 1.4).
    plant = control.tf([1.0], [1.0, 0.0, 0.0])
    t = ml.time_vector(20.0, 2e-3)
    start = ml.PID(kp=0.2, ki=1e-7, kd=0.2, bsd=0.0, u_min=-math.inf, u_max=math.inf)
    res = ml.autotune(plant, start, t, np.ones_like(t), overshoot_max=100.0,
                      bounds={"kp": (0.01, 1.0), "ki": (1e-8, 1e-7), "kd": (1e-3, 10.0)},
                      time_budget=math.inf)
    assert res.stopped_by == "converged"
    assert res.ctrl.kp == 1.0
    assert res.ctrl.kd / math.sqrt(res.ctrl.kp) == pytest.approx(1.505, rel=0.01)


def test_autotune_converges_on_the_notebook_case():
    # notebook 04b: Model 2 fitted to LabData.mat, with an integrator, from the hand tuning.
    # Nelder-Mead (this module before issue 16) ran into max_evals=150 at ITAE 0.0019942.
    lab = ml.load_lab_data(ml.data_path("LabData.mat"))
    plant = ml.fit_first_order(lab.t, lab.voltage, lab.motor).model * ml.integrator()
    hand = ml.PID(**LAB)
    res = ml.autotune(plant, hand, overshoot_max=5.0, max_evals=150, time_budget=math.inf)
    assert res.stopped_by == "converged" and res.message.startswith("converged after")
    assert res.n_evals < 150
    assert res.itae <= 0.0019942 and res.overshoot <= 5.0
    assert res.ctrl.kp == ml.AUTOTUNE_BOUNDS["kp"][1]        # ITAE asks for more gain


def test_autotune_takes_one_path_whatever_the_last_bits():
    # the notebook's autotune took 41 simulations on one machine and 42 on another (and the
    # doctest 44 against 45): a step there and back landed a rounding error away and was
    # simulated anew, and which points did depended on the machine's arithmetic. Rounding
    # -sized changes of the plant (as another CPU's BLAS or exp would make) now change
    # neither the count nor the gains
    runs = [ml.autotune(ml.first_order(17.49 * (1 + k * 1e-14), 0.0815) * ml.integrator(),
                        time_budget=math.inf) for k in (0, 1, -1, 30)]
    assert len({r.n_evals for r in runs}) == 1, [r.n_evals for r in runs]
    for r in runs[1:]:
        assert [r.ctrl.kp, r.ctrl.ki, r.ctrl.kd] == pytest.approx(
            [runs[0].ctrl.kp, runs[0].ctrl.ki, runs[0].ctrl.kd], rel=1e-9)


def test_the_search_does_not_follow_rounding_noise():
    # a cost flat but for noise at the level of rounding (1e-15 relative): no point is
    # lower, so the search ends where it started (its steps shrink to the poll's on a
    # flat cost; with a plain "<" it wandered after the noise)
    from motorlib.tune import _Axes, _pattern_search

    rng = np.random.default_rng(0)
    axes = _Axes(["kp", "ki", "kd"], ml.AUTOTUNE_BOUNDS)
    start = axes.point(np.array([5.0, 0.2, 0.15]))
    calls = []

    def cost(u):
        calls.append(u)
        return 1.0 + 1e-15 * rng.standard_normal()

    x, _ = _pattern_search(cost, axes, start, 0.5, 0.005)
    assert np.array_equal(x, axes.project(start))


def test_autotune_says_which_safety_limit_stopped_it(model2):
    res = ml.autotune(model2, max_evals=5)
    assert (res.stopped_by, res.n_evals) == ("max_evals", 5)
    assert res.message.startswith("max_evals after 5 simulations")
    assert res.cost <= res.initial_cost
    res = ml.autotune(model2, time_budget=1e-9)       # spent as soon as the start is run
    assert (res.stopped_by, res.n_evals) == ("time_budget", 1)
    assert res.cost == res.initial_cost
    assert "the limit came before convergence" in res.message


class FakeTerminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_autotune_progress_line_ends_with_why_it_stopped(model2, monkeypatch):
    err = FakeTerminal()
    monkeypatch.setattr("sys.stderr", err)
    res = ml.autotune(model2, max_evals=4, progress=True)
    shown = err.getvalue()
    assert "\rautotune: simulation 3, best cost" in shown
    assert shown.endswith(f"\rautotune: {res.message}\n") and "\n" not in shown[:-1]
    err.truncate(0)
    ml.autotune(model2, max_evals=4)
    assert err.getvalue() == ""


def test_autotune_progress_in_a_notebook_keeps_the_final_message(tmp_path):
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(
        "import motorlib as ml\n"
        "res = ml.autotune(ml.first_order(17.49, 0.0815) * ml.integrator(), max_evals=3, "
        "progress=True)\n"
        "print(res.message)")]
    execute_notebook(nb, tmp_path)
    shown, printed = nb.cells[0].outputs
    assert shown["data"]["text/plain"] == "autotune: " + printed["text"].strip()
    assert printed["text"].startswith("max_evals after 3 simulations")


def test_autotune_rejects_bad_arguments(model2):
    with pytest.raises(ValueError, match="overshoot_max"):
        ml.autotune(model2, overshoot_max=-1)
    with pytest.raises(ValueError, match="r must be given"):
        ml.autotune(model2, t=np.linspace(0, 1, 11))
    with pytest.raises(ValueError, match="bounds: 'kq'"):
        ml.autotune(model2, bounds={"kq": (1.0, 2.0)})
    with pytest.raises(ValueError, match="0 < low < high"):
        ml.autotune(model2, bounds={"kp": (2.0, 1.0)})
    with pytest.raises(ValueError, match="xtol must be in"):
        ml.autotune(model2, xtol=0.0)
    with pytest.raises(ValueError, match="max_evals must be a whole number >= 1"):
        ml.autotune(model2, max_evals=0)
    with pytest.raises(ValueError, match="time_budget must be a time > 0 s"):
        ml.autotune(model2, time_budget=0.0)
    with pytest.raises(ValueError, match="ctrl must be a motorlib.PID"):
        ml.autotune(model2, ctrl={"kp": 1.0})


def test_autotune_stays_in_its_box(model2):
    res = ml.autotune(model2, bounds={"kp": (1.0, 8.0)}, max_evals=40)
    assert 1.0 <= res.ctrl.kp <= 8.0          # a gain at its bound is the bound itself


def test_autotune_steps_over_gains_a_digital_back_calculation_refuses(model2):
    # ts = 10 ms: a tracking time sqrt(Ti Td) = sqrt(kd/ki) below it is refused by ml.PID,
    # so the search must treat those gains as infeasible rather than stop on the error; the
    # start's is 14 ms, one step from the refused region
    start = ml.PID(kp=5.0, ki=5.0, kd=1e-3, tf=0.006, antiwindup="backcalc", ts=0.01)
    refused = []
    with_ = ml.PID.with_

    def counted(self, **changes):
        try:
            return with_(self, **changes)
        except ValueError:
            refused.append(changes)
            raise

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(ml.PID, "with_", counted)
        res = ml.autotune(model2, start, bounds={"kd": (1e-4, 1e-2), "ki": (1e-3, 1e3)},
                          max_evals=80, time_budget=math.inf)
    assert refused                                  # the search did reach refused gains
    assert res.stopped_by == "converged"
    assert res.ctrl.tracking_time >= 0.01 and res.cost < res.initial_cost


@pytest.mark.parametrize(("t", "r", "y", "match"), [
    ([0.0, 1.0, 2.0], [1.0, 1.0, 1.0], [0.0, np.nan, 1.0], "y contains NaN"),
    ([2.0, 1.0, 0.0], [1.0, 1.0, 1.0], [0.0, 0.5, 1.0], "t must be strictly increasing"),
    ([], [], [], "at least 2 times"),
    ([0.0, 1.0], "r", [0.0, 1.0], "r must hold numbers"),
    ([0.0, 1.0], [1.0, 1.0], [0.0, 1.0, 2.0], "same length"),
])
def test_itae_names_what_is_wrong(t, r, y, match):
    # NaN gave nan, a decreasing t a positive number, and [] an IndexError
    with pytest.raises(ValueError, match=match):
        ml.itae(t, r, y)


@pytest.mark.parametrize(("kwargs", "match"), [
    (dict(overshoot_max="5"), "overshoot_max .* must be a number"),
    (dict(max_evals="3"), "max_evals must be a whole number >= 1"),
    (dict(max_evals=2.5), "max_evals must be a whole number >= 1"),
    (dict(time_budget="10"), "time_budget must be a time > 0 s"),
    (dict(bounds={"kp": 5}), "bounds: 'kp' must be a \\(low, high\\) pair"),
    (dict(bounds=[("kp", (0.1, 5.0))]), "bounds must be a dict"),
    (dict(r=np.ones(3751)), "t must be given with r"),
    # a string bound read character by character as (1, 2); flags that are text counted
    # as True; a text xtol and text in r raised TypeError or named nothing
    (dict(bounds={"kp": "12"}), "bounds: 'kp' must be a \\(low, high\\) pair, got '12'"),
    (dict(tune_tf="yes"), "tune_tf must be True or False, got 'yes'"),
    (dict(progress="no"), "progress must be True or False"),
    (dict(xtol="0.01"), "xtol must be a number"),
    (dict(t=np.arange(3) * 1e-3, r=["a", "b", "c"]), "r must hold numbers"),
])
def test_autotune_names_a_bad_argument(model2, kwargs, match):
    with pytest.raises(ValueError, match=match):
        ml.autotune(model2, **kwargs)


def test_initial_cost_is_the_given_controllers_and_a_start_refused_everywhere_says_so(model2):
    # kp = 100 lies outside the default box (the search starts at its edge), yet
    # initial_cost must be the cost of the controller given: the one a box that holds it
    # reports for the same controller
    ctrl = ml.PID(kp=100.0, ki=0.2, kd=3.0)
    wide = ml.autotune(model2, ctrl, bounds={"kp": (0.1, 200.0), "kd": (1e-3, 5.0)},
                       max_evals=1)
    boxed = ml.autotune(model2, ctrl, max_evals=3)
    assert ctrl.kp > ml.AUTOTUNE_BOUNDS["kp"][1]
    assert boxed.initial_cost == pytest.approx(wide.initial_cost, rel=1e-12)
    # every gain tried is one the PID refuses (a digital back-calculation's default tt,
    # from kd = 1e-3, is shorter than ts): an error that says so, not a KeyError
    digital = ml.PID(kp=5, ki=0.5, ts=0.1, antiwindup="backcalc")
    with pytest.raises(ValueError, match="refused every gain tried.*tt >= ts"):
        ml.autotune(model2, digital, max_evals=3)
