"""MotorParams and the DCMCT datasheet.

Reference values: the Quanser DCMCT datasheet as printed in the lab
(../shared/lab-reference.md): J_m = 1.16e-6 kg m^2, K = 0.0502 N m/A,
R = 10.6 ohm, L = 0.82 mH, load disk 0.068 kg and 0.0248 m, mechanical time
constant 5 ms; the lab quotes the load disk's inertia 1/2 M r^2 = 2.09e-5 kg m^2
and the total 2.21e-5 kg m^2.
"""

import math
import warnings

import numpy as np
import pytest

import motorlib as ml


def test_datasheet_values_in_si():
    p = ml.DCMCT
    assert p.J_rotor == pytest.approx(1.16e-6)
    assert p.K == pytest.approx(0.0502)
    assert p.R == pytest.approx(10.6)
    assert p.L == pytest.approx(0.82e-3)  # 0.82 mH, not 8.2e-5 H
    assert p.disk_mass == pytest.approx(0.068)
    assert p.disk_radius == pytest.approx(0.0248)
    assert p.V_max == pytest.approx(15.0)
    assert p.I_max == pytest.approx(1.5)
    assert p.b == pytest.approx(3.3e-5)  # the report's estimate


def test_load_disk_and_total_inertia_match_the_lab():
    # lab-reference: 1/2 M_1 r_1^2 = 2.09e-5, total 2.21e-5 kg m^2 (3 significant digits)
    assert ml.DCMCT.J_disk == pytest.approx(2.09e-5, rel=5e-3)
    assert ml.DCMCT.J_total == pytest.approx(2.21e-5, rel=5e-3)


def test_mechanical_time_constant_against_datasheet():
    # R J_m / K^2 = 10.6 * 1.16e-6 / 0.0502^2 = 4.879 ms; the datasheet prints 5 ms
    assert ml.DCMCT.tau_m == pytest.approx(10.6 * 1.16e-6 / 0.0502**2)
    rows = ml.consistency_report(ml.DCMCT)
    tau_row = rows[0]
    assert tau_row["reference"] == pytest.approx(5e-3)
    assert tau_row["reference_is"] == "printed (5 ms)"
    assert abs(tau_row["rel_diff"]) < 0.03
    assert all(row["ok"] for row in rows)


def test_ratings_parsed_from_the_datasheet():
    r = ml.DCMCT_RATINGS
    assert r["torque_max"] == pytest.approx(0.035)
    assert r["power_rating"] == pytest.approx(18.0)
    assert r["amp_power"] == pytest.approx(22.0)
    assert r["amp_gain"] == pytest.approx(3.0)
    assert r["tau_m"] == pytest.approx(0.005)


@pytest.mark.parametrize(
    ("name", "text", "si"),
    [("L", "0.82 mH", 8.2e-4), ("L", "820 uH", 8.2e-4), ("K", "50.2 mN m/A", 0.0502),
     ("J_rotor", "1.16 g cm^2", 1.16e-7), ("tau_m", "5 ms", 5e-3)],
)
def test_unit_conversion(name, text, si):
    assert ml.parse_quantity(name, text) == pytest.approx(si)


@pytest.mark.parametrize("text", ["0,82 mH", "1,5 mH", "2 2 ohm", "1 mH 2", "1/0 ohm", "mH",
                                  "__import__('os') H", "", "1.16e-6 kg m^2 3"])
def test_anything_but_one_number_and_its_unit_is_refused(text):
    # pint alone reads "0,82 mH" as 0 H, "1,5 mH" as 15 mH and "2 2 ohm" as 4 ohm
    with pytest.raises(ValueError, match=r"parameter 'L': .* is not a number and its unit"):
        ml.parse_quantity("L", text)


def test_a_decimal_comma_is_named():
    with pytest.raises(ValueError, match=r"\(use '\.' for decimals\)"):
        ml.parse_quantity("R", "10,6 ohm")


@pytest.mark.parametrize("text, si", [("1.16e-6 kg m^2", 1.16e-6), ("1.16e-6 kg*m**2", 1.16e-6),
                                      ("+.5 kg m^2", 0.5), ("2E-3 kg m ^ 2", 2e-3)])
def test_exponents_and_signs_still_read(text, si):
    assert ml.parse_quantity("J_rotor", text) == pytest.approx(si)


def test_unknown_unit_names_the_parameter():
    with pytest.raises(ValueError, match=r"parameter 'L'.*unknown unit"):
        ml.parse_quantity("L", "0.82 mHenryz")


def test_wrong_dimension_names_the_parameter():
    with pytest.raises(ValueError, match=r"parameter 'R'.*dimension.*ohm"):
        ml.parse_quantity("R", "10.6 kg")
    table = dict(ml.DATASHEET, L=("0.82 ms", "typo"))
    with pytest.raises(ValueError, match=r"parameter 'L'"):
        ml.params.params_from_datasheet(table)


def test_missing_unit_is_an_error():
    with pytest.raises(ValueError, match=r"parameter 'R'.*no unit"):
        ml.parse_quantity("R", "10.6")


@pytest.mark.parametrize("name", ["R", "J_rotor", "K", "L", "b"])
@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_non_positive_or_nan_parameters_are_rejected(name, bad):
    with pytest.raises(ValueError, match=rf"MotorParams: {name} .*must be a finite number > 0"):
        ml.DCMCT.with_(**{name: bad})


def test_non_numbers_are_rejected():
    with pytest.raises(ValueError, match="R must be a number in SI units"):
        ml.DCMCT.with_(R="10.6 ohm")
    with pytest.raises(ValueError, match="disk_mass .* >= 0"):
        ml.DCMCT.with_(disk_mass=-0.1)
    with pytest.raises(ValueError, match="R must be a number in SI units"):
        ml.DCMCT.with_(R=True)


def test_numpy_numbers_are_numbers():
    # values read from an array (a fit, a .mat file) are numpy scalars, not Python floats
    rig = ml.DCMCT.with_(R=np.float32(10.6), disk_mass=np.int64(0))
    assert (rig.R, rig.disk_mass) == (pytest.approx(10.6), 0.0)
    assert type(rig.R) is float and type(rig.disk_mass) is float


def test_inductance_slip_warns_and_datasheet_value_does_not():
    # The lab report's slip: 0.82 mH typed as 8.2e-5 H (ten times too small).
    with pytest.warns(UserWarning, match=r"electrical pole R/L at 129,268 rad/s.*1 mH = 1e-3 H"):
        ml.DCMCT.with_(L=8.2e-5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ml.DCMCT.with_(L=1.5e-3)  # within a factor sqrt(10): no warning


def test_params_are_frozen():
    with pytest.raises(AttributeError):
        ml.DCMCT.R = 1.0  # type: ignore[misc]


def test_weight_inertia_point_mass():
    # closed form m r^2; bad input is rejected with the argument's name
    assert ml.weight_inertia(0.020, 0.02) == pytest.approx(8e-6)
    with pytest.raises(ValueError, match="mass"):
        ml.weight_inertia(-0.02, 0.02)


# --- QUBE-Servo 2 and 3 (issue 15) ---
# QUBE-Servo 2: Quanser, "QUBE-Servo 2 User Manual" v1.0 (2016), Table 2.2, as the issue
# quotes it and as public copies of the table reproduce it: Rm = 8.4 ohm, kt = km = 0.042,
# Jm = 4.0e-6 kg m^2, Lm = 1.16 mH, hub 0.0106 kg / 0.0111 m (Jh = 0.6e-6 kg m^2), disk
# 0.053 kg / 0.0248 m; nominal 18 V, 0.540 A, 22.0 mN m, 3050 rpm.
# Qube-Servo 3: Quanser, "Qube-Servo 3 User Manual", section 2.4, Table 2.2: Rm = 7.5 ohm,
# kt = km = 0.0422, Jm = 1.4e-6 kg m^2, Lm = 1.15 mH, the same hub and disc; nominal 24 V,
# 0.5 A, 20.4 mN m, 5400 rpm; amplifier +/-10 V recommended, peak stall current 1.8 A.

QUBE_MANUALS = {
    "QUBE_SERVO_2": dict(R=8.4, K=0.042, J_rotor=4.0e-6, L=1.16e-3, V_max=10.0),
    "QUBE_SERVO_3": dict(R=7.5, K=0.0422, J_rotor=1.4e-6, L=1.15e-3, V_max=10.0),
}


@pytest.mark.parametrize("name", sorted(QUBE_MANUALS))
def test_qube_profiles_hold_the_manuals_values_in_si(name):
    p = getattr(ml, name)
    for field, value in QUBE_MANUALS[name].items():
        assert getattr(p, field) == pytest.approx(value), field
    assert (p.disk_mass, p.disk_radius) == (pytest.approx(0.053), pytest.approx(0.0248))
    # hub (uniform disc 1/2 m r^2) + inertia disc + rotor
    hub, disc = 0.5 * 0.0106 * 0.0111**2, 0.5 * 0.053 * 0.0248**2
    assert p.J_added == pytest.approx(hub)
    assert p.J_total == pytest.approx(QUBE_MANUALS[name]["J_rotor"] + hub + disc)
    # the assumed damping is small: the DC gain is within 1 % of the ideal 1/K
    assert p.dc_gain == pytest.approx(1 / p.K, rel=0.011)
    assert name in ml.__all__


def test_qube_servo_2_consistency_with_its_manual():
    rows = {r["quantity"].split(" (")[0]: r for r in ml.consistency_report(ml.QUBE_SERVO_2)}
    # V = R I + K w at the nominal point: (18 - 8.4 * 0.54) / 0.042 = 320.6 rad/s = 3061 rpm
    loaded = rows["speed at the nominal point"]
    assert loaded["reference"] == pytest.approx(3050 * 2 * math.pi / 60)
    assert loaded["derived"] == pytest.approx((18 - 8.4 * 0.54) / 0.042)
    assert abs(loaded["rel_diff"]) < 0.01 and loaded["ok"]
    assert rows["torque at the nominal point K I_nom"]["ok"]       # 22.7 vs 22.0 mN m
    assert rows["hub inertia 1/2 m_h r_h^2"]["derived"] == pytest.approx(6.53e-7, rel=1e-3)
    assert rows["hub inertia 1/2 m_h r_h^2"]["ok"]                 # the manual's 0.6e-6
    assert not rows["speed without load V_nom / K"]["ok"]          # 4093 rpm: not that one


def test_qube_servo_3_nominal_speed_is_the_no_load_speed():
    # The Qube-Servo 3 table's 5400 rpm is 15 % above V = R I + K w at 24 V and 0.5 A
    # (4582 rpm) but within 1 % of the no-load speed 24 / 0.0422 rad/s = 5431 rpm: the
    # report shows it rather than hiding it.
    rows = {r["quantity"].split(" (")[0]: r for r in ml.consistency_report(ml.QUBE_SERVO_3)}
    loaded = rows["speed at the nominal point"]
    assert loaded["rel_diff"] == pytest.approx((24 - 7.5 * 0.5) / 0.0422
                                               / (5400 * 2 * math.pi / 60) - 1)
    assert loaded["rel_diff"] < -0.1 and not loaded["ok"]
    assert abs(rows["speed without load V_nom / K"]["rel_diff"]) < 0.01
    assert rows["torque at the nominal point K I_nom"]["ok"]       # 21.1 vs 20.4 mN m


def test_qube_report_follows_the_motor_and_the_dcmct_keeps_its_own():
    # a QUBE-Servo 2 with a fitted damping is still checked against its manual
    fitted = ml.QUBE_SERVO_2.with_(b=5e-6)
    assert [r["quantity"] for r in ml.consistency_report(fitted)] == [
        r["quantity"] for r in ml.consistency_report(ml.QUBE_SERVO_2)]
    assert ml.consistency_report(ml.DCMCT)[0]["quantity"].startswith("mechanical")


@pytest.mark.parametrize("name", sorted(QUBE_MANUALS))
def test_qube_profiles_work_with_the_models(name):
    # Model 1's slow pole is near -1/tau with tau = R J / (K^2 + b R) (about 0.1 s for the
    # QUBE-Servo 2 with its disc), its fast pole near -R/L; no inductance warning.
    p = getattr(ml, name)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        G = ml.velocity_tf(p)
    poles = sorted(G.poles().real)
    assert poles[-1] == pytest.approx(-(p.K**2 + p.b * p.R) / (p.R * p.J_total), rel=0.01)
    assert poles[0] == pytest.approx(-p.R / p.L, rel=0.01)
    assert float(G.dcgain()) == pytest.approx(p.dc_gain)


def test_rig_datasheet_names_each_profile_and_refuses_other_motors():
    for rig, name, R in ((ml.DCMCT, "DCMCT", "10.6 ohm"),
                         (ml.QUBE_SERVO_2, "QUBE-Servo 2", "8.4 ohm"),
                         (ml.QUBE_SERVO_3, "QUBE-Servo 3", "7.5 ohm")):
        found, table = ml.params.rig_datasheet(rig.with_(J_added=rig.J_added + 8e-6))
        assert (found, table["R"][0]) == (name, R)       # the tables as printed (see above)
    with pytest.raises(ValueError, match="none of the profiles"):
        ml.params.rig_datasheet(ml.DCMCT.with_(R=11.0))


def test_each_profile_is_its_printed_table_parsed():
    # The profiles are written out in SI (so that import motorlib needs no pint); parsing
    # the printed table must give exactly the same floats, not merely close ones.
    for name, (profile, table) in ml.params.PROFILES.items():
        parsed = ml.params.params_from_datasheet(table)
        if "hub_mass" in table:     # a QUBE-Servo's hub, a uniform disc 1/2 m r^2
            hub = 0.5 * ml.parse_quantity("hub_mass", table["hub_mass"][0]) \
                * ml.parse_quantity("hub_radius", table["hub_radius"][0]) ** 2
            parsed = parsed.with_(J_added=hub)
        assert parsed == profile, name
    assert ml.DCMCT_RATINGS == {name: ml.parse_quantity(name, ml.DATASHEET[name][0])
                                for name in ml.DCMCT_RATINGS}
    assert list(ml.params.PROFILES) == ["DCMCT", "QUBE-Servo 2", "QUBE-Servo 3"]
    assert [p for p, _ in ml.params.PROFILES.values()] == [
        ml.DCMCT, ml.QUBE_SERVO_2, ml.QUBE_SERVO_3]


def _parse_in_fresh_process(cache_home):
    """``parse_quantity`` in a new interpreter whose user cache folder is ``cache_home``."""
    import os
    import subprocess
    import sys

    script = ("import motorlib as ml; print(ml.parse_quantity('L', '0.82 mH'), "
              "ml.parse_quantity('J_rotor', '1.16e-6 kg m^2'))")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          env=os.environ | {"XDG_CACHE_HOME": str(cache_home)}, timeout=600)
    assert done.returncode == 0, done.stderr
    return done.stdout.split()


def test_pints_cache_is_used_and_never_stops_a_parse(tmp_path):
    # the datasheet's 0.82 mH and 1.16e-6 kg m^2, in SI
    expected = ["0.00082", "1.16e-06"]
    assert _parse_in_fresh_process(tmp_path / "cache") == expected      # writes the cache
    cached = sorted((tmp_path / "cache").rglob("*"))
    assert any(path.is_file() for path in cached)
    assert _parse_in_fresh_process(tmp_path / "cache") == expected      # reads it
    for path in cached:                                   # a cache pint cannot read
        if path.is_file():
            path.write_bytes(b"not a pickle")
    assert _parse_in_fresh_process(tmp_path / "cache") == expected
    blocked = tmp_path / "a file"                          # no cache folder can be made
    blocked.write_text("")
    assert _parse_in_fresh_process(blocked / "cache") == expected
