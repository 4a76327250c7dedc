"""The PID tuner: its pure update and the view, without a browser."""

import math

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import motorlib as ml  # noqa: E402

K2, TAU2 = 17.49, 0.0815
T = ml.time_vector(5.0, 1e-3)


@pytest.fixture(scope="module")
def model2():
    return ml.first_order(K2, TAU2) * ml.integrator()


def values(**changes):
    return {**ml.widgets.PID_TUNER_DEFAULTS, **changes}


def test_first_response_kp1_is_the_second_order_closed_form(model2):
    """kp = 1: tau s^2 + s + K kp = 0, zeta = 1/(2 sqrt(K kp tau)); overshoot
    exp(-pi zeta / sqrt(1 - zeta^2)) (standard second-order result, e.g. Ogata)."""
    out = ml.widgets.pid_tuner_update(model2, T, **values())
    zeta = 1 / (2 * math.sqrt(K2 * TAU2))
    expected = 100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
    assert out["metrics"]["overshoot"] == pytest.approx(expected, abs=0.1)
    assert out["metrics"]["settled"]
    assert "overshoot (%)" in out["table"] and "IAE" in out["table"]


def test_unstable_gains_say_did_not_settle(model2):
    out = ml.widgets.pid_tuner_update(model2, T, **values(ki=50.0))
    assert out["result"].finite
    assert "did not settle" in out["table"]
    assert "nan" not in out["table"].lower()


def test_saturation_switch_changes_the_voltage(model2):
    lab = dict(kp=5.0, ki=0.2, kd=0.15)
    on = ml.widgets.pid_tuner_update(model2, T, **values(**lab))
    off = ml.widgets.pid_tuner_update(model2, T, **values(**lab, saturation=False))
    assert on["metrics"]["peak_voltage"] == pytest.approx(15.0)
    # derivative kick of a 2 rad edge: (kp + kd/tf) * 2 = 60 V without the limit
    assert off["metrics"]["peak_voltage"] == pytest.approx((5 + 0.15 / 0.006) * 2, rel=1e-6)


def test_sine_reference_has_no_step_metrics(model2):
    out = ml.widgets.pid_tuner_update(model2, T, **values(reference="sine", frequency=5.0))
    assert "rise_time" not in out["metrics"]
    assert out["metrics"]["iae"] > 0
    with pytest.raises(ValueError, match="reference must be"):
        ml.widgets.pid_tuner_update(model2, T, **values(reference="ramp"))


@pytest.mark.parametrize(("reference", "between"), [("sine", "linear"), ("square", "hold")])
def test_tuner_ramps_a_sine_and_holds_a_square(model2, reference, between):
    """A function generator's sine is continuous; the staircase would kick a short-tf
    derivative against the limit at every sample (kd = 2, tf = 0.1 ms here)."""
    settings = values(reference=reference, frequency=10.0, kp=10.0, ki=0.2, kd=2.0, tf=1e-4)
    out = ml.widgets.pid_tuner_update(model2, T, **settings)
    ctrl = ml.PID(kp=10.0, ki=0.2, kd=2.0, tf=1e-4, bsp=settings["bsp"], bsd=settings["bsd"],
                  antiwindup=settings["antiwindup"])
    r = ml.sine(T, settings["amplitude"], 10.0) if reference == "sine" else \
        ml.square(T, settings["amplitude"], 10.0)
    for b in ("hold", "linear"):
        same = ml.simulate(model2, ctrl, T, r, r_between=b)
        assert np.array_equal(same.y, out["result"].y) == (b == between)


def test_tuner_moves_lines_resets_and_overlays(model2):
    rec_t = np.linspace(0, 5, 501)
    tuner = ml.widgets.PIDTuner(model2, recording=(rec_t, np.sin(rec_t)))
    first = tuner.line_y.get_ydata().copy()
    tuner.sliders["kp"].value = 5.0
    moved = tuner.line_y.get_ydata()
    assert not np.allclose(moved, first)
    assert "overshoot" in tuner.info.value
    tuner.reset()
    np.testing.assert_allclose(tuner.line_y.get_ydata(), first)
    assert not tuner.line_rec.get_visible()
    tuner.overlay_button.value = True
    assert tuner.line_rec.get_visible()
    np.testing.assert_allclose(tuner.line_rec.get_xdata(), rec_t)
    assert ml.widgets.PIDTuner(model2).overlay_button.disabled


def test_tuner_autotune_button_improves_itae(model2):
    tuner = ml.widgets.PIDTuner(model2, kp=5.0, ki=0.2, kd=0.15, autotune_budget=math.inf)
    before = ml.itae(T, tuner.last["result"].r, tuner.last["result"].y)
    tuner.autotune_button.click()
    after = ml.itae(T, tuner.last["result"].r, tuner.last["result"].y)
    assert tuner.sliders["kp"].value != 5.0
    assert "autotune: ITAE" in tuner.status.value
    assert after < before


def test_velocity_control_with_model2():
    tuner = ml.widgets.PIDTuner(ml.first_order(K2, TAU2), output="velocity", kp=0.05,
                                ki=0.05 / TAU2, amplitude=10.0)
    m = tuner.last["metrics"]
    assert m["settled"] and m["steady_state_error"] < 1e-3
    assert "rad/s" in tuner.info.value
    assert tuner.axes[0].get_ylabel() == "velocity (rad/s)"


def test_tuner_rejects_unknown_values(model2):
    with pytest.raises(ValueError, match="unknown values"):
        ml.widgets.PIDTuner(model2, kq=1.0)


def test_legend_lists_the_recording_only_when_overlaid(model2):
    tuner = ml.widgets.PIDTuner(model2, t=T, recording=(T[::10], np.zeros(T[::10].size)))

    def legend():
        return [text.get_text() for text in tuner.axes[0].get_legend().get_texts()]

    assert "recording" not in legend()
    tuner.overlay(True)
    assert legend()[-1] == "recording"
    tuner.overlay(False)
    assert "recording" not in legend()


def test_digital_switch_runs_the_dcmct_digital_pid(model2):
    """The switch: the digital PID every 1 ms (ml.simulate with ts = 1e-3), the continuous
    loop kept as a faint line and the first metrics column; off again, continuous only."""
    lab = dict(kp=5.0, ki=0.2, kd=0.15)
    tuner = ml.widgets.PIDTuner(model2, t=T, **lab)
    r = ml.square(T, 1.0, 0.4)
    continuous = ml.simulate(model2, ml.PID(**lab, tf=0.006), T, r)
    digital = ml.simulate(model2, ml.PID(**lab, tf=0.006, ts=1e-3), T, r)
    assert np.max(np.abs(digital.y - continuous.y)) > 1e-3     # the switch changes something
    np.testing.assert_array_equal(tuner.line_y.get_ydata(), continuous.y)
    assert not tuner.line_cmp.get_visible()
    assert tuner.info.value.splitlines()[0].split()[1:] == ["continuous"]

    tuner.sliders["digital"].value = True
    assert tuner.last["ctrl"].ts == 1e-3
    np.testing.assert_array_equal(tuner.last["result"].y, digital.y)
    np.testing.assert_array_equal(tuner.line_y.get_ydata(), digital.y)
    np.testing.assert_array_equal(tuner.line_u.get_ydata(), digital.u)
    assert tuner.line_cmp.get_visible()
    np.testing.assert_array_equal(tuner.line_cmp.get_ydata(), continuous.y)
    legend = [text.get_text() for text in tuner.axes[0].get_legend().get_texts()]
    assert legend == ["reference", "position (simulated, digital 1 kHz PID)",
                      "continuous PID (simulated, for comparison)"]
    header = tuner.info.value.splitlines()[0]
    assert header.split()[1:] == ["continuous", "digital", "1", "kHz", "change"]
    assert f"{digital.metrics()['overshoot']:.4g}" in tuner.info.value

    tuner.sliders["digital"].value = False
    np.testing.assert_array_equal(tuner.line_y.get_ydata(), continuous.y)
    assert not tuner.line_cmp.get_visible()
    legend = [text.get_text() for text in tuner.axes[0].get_legend().get_texts()]
    assert legend == ["reference", "position (simulated, continuous PID)"]


def test_digital_switch_is_a_starting_value_and_resets(model2):
    tuner = ml.widgets.PIDTuner(model2, t=T, digital=True)
    assert tuner.last["ctrl"].ts == ml.widgets.DIGITAL_TS
    tuner.sliders["digital"].value = False
    tuner.reset()
    assert tuner.sliders["digital"].value and tuner.line_cmp.get_visible()


def test_tuner_names_values_it_cannot_run_and_keeps_the_last_run(model2):
    tuner = ml.widgets.PIDTuner(model2, antiwindup="backcalc", digital=True, kp=1.0, ki=1.0)
    ran = tuner.last
    tuner.set_values(kp=0.01, ki=50.0)          # Ti = 0.2 ms, shorter than the 1 ms sample
    assert tuner.last is ran
    assert "shorter than the sample time" in tuner.info.value
    assert "last values that ran" in tuner.info.value
    tuner.set_values(kp=1.0)                    # Ti = 20 ms again: it runs
    assert tuner.last is not ran and "<pre>" in tuner.info.value
    assert "shorter" not in tuner.info.value
    with pytest.raises(ValueError, match="shorter than the sample time"):
        ml.widgets.PIDTuner(model2, antiwindup="backcalc", digital=True, kp=0.01, ki=50.0)
