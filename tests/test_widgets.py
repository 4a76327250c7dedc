"""Notebook 01's explorer: the pure update and the view, without a browser."""

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from conftest import model1_poles  # noqa: E402

import motorlib as ml  # noqa: E402


def test_motor_step_update_matches_closed_forms():
    p = ml.DCMCT
    out = ml.widgets.motor_step_update(J=p.J_total, b=p.b, R=p.R, L=p.L,
                                       t=np.linspace(0, 1, 1001))
    assert out["omega"][-1] == pytest.approx(p.dc_gain, rel=1e-4)  # settled after ~12 tau
    # the angle is the integral of the velocity (trapezoid, 1 ms steps)
    integral = np.concatenate([[0.0], np.cumsum(np.diff(out["t"]) *
                                                (out["omega"][1:] + out["omega"][:-1]) / 2)])
    assert out["theta"] == pytest.approx(integral, abs=2e-4)
    assert out["tau_dominant"] == pytest.approx(-1 / model1_poles(p)[0], rel=1e-9)


def test_explorer_moves_lines_when_a_slider_moves():
    ex = ml.widgets.MotorExplorer(t=np.linspace(0, 2, 2001))
    before = ex.line_w.get_ydata().copy()
    ex.sliders["J"].value = 2 * ml.DCMCT.J_total  # twice the inertia: slower rise
    after = ex.line_w.get_ydata()
    assert after[100] < before[100]
    assert after[-1] == pytest.approx(before[-1], rel=1e-3)  # same DC gain
    ex.reset()
    assert ex.line_w.get_ydata() == pytest.approx(before)
    assert "DC gain 17.49" in ex.info.value


def test_hand_fit_update_scores_the_true_parameters_best():
    t = ml.time_vector(9.99, 0.01)
    u = ml.square(t, amplitude=2.0, frequency=0.4, phase=0.3)
    y = ml.first_order_response(t, u, 17.5, 0.08, y0=-35.0)
    best = ml.widgets.hand_fit_update(t, u, y, 17.5, 0.08)
    assert best["fit_percent"] == pytest.approx(100.0)
    assert best["average_deviation"] == pytest.approx(0.0, abs=1e-9)
    worse = ml.widgets.hand_fit_update(t, u, y, 15.0, 0.08)
    # a 2.5 rad/s/V gain error on a 2 V square wave: 5 rad/s off once settled, less
    # during each edge's transient (both start from the same speed)
    assert 4.0 < worse["average_deviation"] < 5.0
    assert worse["fit_percent"] < best["fit_percent"]
    assert "fit" in worse["text"]


def test_hand_fit_tuner_moves_the_model_line():
    t = ml.time_vector(4.99, 0.01)
    u = ml.square(t, amplitude=2.0, frequency=0.4)
    y = ml.first_order_response(t, u, 17.5, 0.08)
    tuner = ml.widgets.HandFitTuner(t, u, y, K=10.0, tau=0.2)
    assert "K = 10" in tuner.info.value           # drawn once at the defaults
    tuner.sliders["K"].value = 17.5
    tuner.sliders["tau"].value = 0.08
    assert tuner.line_model.get_ydata() == pytest.approx(y)
    assert "fit 100.0 %" in tuner.info.value
    assert tuner.axes[0].get_legend_handles_labels()[1] == ["recording", "Model 2"]


def test_hand_fit_tuner_names_its_recording():
    t = ml.time_vector(1.0, 0.01)
    u = ml.square(t, amplitude=2.0, frequency=0.4)
    y = ml.first_order_response(t, u, 17.5, 0.08)
    tuner = ml.widgets.HandFitTuner(t, u, y, label="recording (simulated, virtual rig)")
    assert tuner.axes[0].get_legend_handles_labels()[1][0] == "recording (simulated, virtual rig)"
