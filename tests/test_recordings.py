"""Reading any lab's own files: QUARC "To File" matrices, CSV/TXT tables, column roles.

References: QUARC's To File block writes one matrix whose first row is time and whose
other rows are the logged signals in the order they are wired (Quanser QUARC
documentation, "To File"); MATLAB saves it as an m x N variable, often ``data``. The
real CSVs are the bundled measurements of data/README.md ("Real recordings"):
DCMotor.jl (commit 19f60f4, MIT) columns t,r,y,u at 0.02 s; gkeiel's position PID
(commit b9a466d, MIT) columns Channel 1..4 = r, y, e, u at 2 ms with e = r - y.
"""

import itertools
import warnings

import numpy as np
import pytest
from conftest import write_v73

import motorlib as ml

DT = 0.002                     # QUARC models commonly run at 500 Hz
ROLES = ("time", "reference", "position")


def _qube_run():
    """t, r, y of a QUBE-Servo 3 position loop (simulated here, ml.simulate): a 1 rad
    square wave at 0.5 Hz tracked by a PD controller."""
    t = ml.time_vector(3.998, DT)
    r = ml.square(t, amplitude=1.0, frequency=0.5)
    res = ml.simulate(ml.QUBE_SERVO_3, ml.PID(4.0, kd=0.1, tf=0.005, u_min=-10, u_max=10),
                      t, r)
    return {"time": t, "reference": r, "position": res.y}


def _quarc(tmp_path, order, transpose, fmt="5"):
    run = _qube_run()
    data = np.vstack([run[role] for role in order])   # To File: one row per signal
    if transpose:
        data = data.T
    f = tmp_path / f"quarc_{'_'.join(order)}_{int(transpose)}.mat"
    if fmt == "7.3":
        write_v73(f, {"data": data})
    else:
        ml.labdata.write_mat_raw_names(f, {"data": data}, format=fmt)
    return f, run


@pytest.mark.parametrize("transpose", [False, True])
@pytest.mark.parametrize("order", list(itertools.permutations(ROLES)))
def test_quarc_matrix_with_columns_any_order(tmp_path, order, transpose):
    f, run = _quarc(tmp_path, order, transpose)
    with warnings.catch_warnings():
        warnings.simplefilter("error")                 # a given mapping needs no warning
        exp = ml.load_experiment(f, columns=order)
    np.testing.assert_array_equal(exp.t, run["time"])
    np.testing.assert_array_equal(exp.position, run["position"])
    np.testing.assert_array_equal(exp.reference, run["reference"])
    assert exp.meta["columns_rule"] == "columns= given"
    assert exp.meta["columns"] == {role: order.index(role) for role in ROLES}
    assert exp.dt == DT and exp.meta["time_from"] == "column"


@pytest.mark.parametrize("transpose", [False, True])
@pytest.mark.parametrize("order", list(itertools.permutations(ROLES)))
def test_quarc_matrix_detected_any_order_never_swapped(tmp_path, order, transpose):
    f, run = _quarc(tmp_path, order, transpose)
    with pytest.warns(UserWarning, match="detected, not given.*columns=") as caught:
        exp = ml.load_experiment(f)
    assert str(f) in str(caught[0].message)
    np.testing.assert_array_equal(exp.position, run["position"])
    np.testing.assert_array_equal(exp.reference, run["reference"])
    np.testing.assert_array_equal(exp.t, run["time"])
    rule = exp.meta["columns_rule"]
    assert rule.startswith("detected") and "piecewise constant" in rule


def test_the_issue_qube_servo_3_rows_time_reference_angle(tmp_path):
    # the issue: rows (time, reference, angle) used to come back with position and
    # reference swapped, as the old N x 3 layout was [time, position, reference]
    f, run = _quarc(tmp_path, ("time", "reference", "position"), transpose=False, fmt="7.3")
    with pytest.warns(UserWarning):
        exp = ml.load_experiment(f)
    np.testing.assert_array_equal(exp.reference, run["reference"])
    np.testing.assert_array_equal(exp.position, run["position"])


def test_undecidable_matrix_is_refused_with_the_call_to_make(tmp_path):
    # a sine reference the position follows: both continuous, no rule decides
    t = ml.time_vector(3.998, DT)
    r = np.sin(2 * np.pi * 0.5 * t)
    data = np.vstack([t, r, np.sin(2 * np.pi * 0.5 * t - 0.2)])
    f = ml.labdata.write_mat_raw_names(tmp_path / "sine.mat", {"data": data})
    with pytest.raises(ValueError, match="cannot tell which") as err:
        ml.load_experiment(f)
    msg = str(err.value)
    assert str(f) in msg and "variable='data', columns=(" in msg
    assert "columns=('time', 'reference', 'position')" in msg
    exp = ml.load_experiment(f, columns=("time", "reference", "position"))
    np.testing.assert_array_equal(exp.reference, r)


def test_a_mapping_must_name_position_and_reference(tmp_path):
    t = ml.time_vector(0.998, DT)
    f = ml.labdata.write_mat_raw_names(tmp_path / "m.mat", {"data": np.vstack([t, t, t])})
    with pytest.raises(ValueError, match="no position") as err:
        ml.load_experiment(f, columns=("time", "reference", None))
    assert str(f) in str(err.value)
    with pytest.raises(ValueError, match="3 roles for 2 signals|2 roles for 3 signals"):
        ml.load_experiment(f, columns=("time", "reference"))
    with pytest.raises(ValueError, match="unknown role 'angle'"):
        ml.load_experiment(f, columns=("time", "reference", "angle"))
    with pytest.raises(ValueError, match="given twice"):
        ml.load_experiment(f, columns=("time", "position", "position"))


def test_jump_rule_when_the_reference_changes_too_often_to_be_held(tmp_path):
    # a reference stepping every 10 samples (not held 20 on average) still jumps by its
    # whole range in one sample, while the position moves a little per sample
    t = ml.time_vector(1.998, DT)
    r = np.where((np.arange(t.size) // 10) % 2 == 0, 0.0, 1.0)
    y = ml.first_order_response(t, r, 1.0, 0.05)
    f = ml.labdata.write_mat_raw_names(tmp_path / "fast.mat", {"data": np.vstack([t, y, r])})
    with pytest.warns(UserWarning):
        exp = ml.load_experiment(f)
    np.testing.assert_array_equal(exp.reference, r)
    assert "jumps 100% of its range" in exp.meta["columns_rule"]


def test_qetii_layout_kept_and_a_swapped_one_refused(tmp_path):
    run = _qube_run()
    good = np.column_stack([run["position"], run["reference"]])
    f = ml.labdata.write_mat_raw_names(tmp_path / "ok.mat", {"ok_Value": good})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        exp = ml.load_experiment(f, dt=DT)
    np.testing.assert_array_equal(exp.position, run["position"])
    assert "detection agrees" in exp.meta["columns_rule"]
    f = ml.labdata.write_mat_raw_names(tmp_path / "swapped.mat", {"swapped_Value": good[:, ::-1]})
    with pytest.raises(ValueError, match="look the other way round") as err:
        ml.load_experiment(f)
    assert "columns=(" in str(err.value)
    exp = ml.load_experiment(f, columns=("reference", "position"), dt=DT)
    np.testing.assert_array_equal(exp.position, run["position"])
    # the bundled sine run (data/README.md): both columns continuous, QETii's layout holds
    exp = ml.load_experiment(ml.data_path("lab", "no_weights_sine.mat"))
    assert exp.meta["columns_rule"] == "QETii layout [position, reference]"


def test_separate_vectors_by_variable_mapping(tmp_path):
    run = _qube_run()
    f = ml.labdata.write_mat_raw_names(tmp_path / "v.mat", {"tout": run["time"],
                                                            "ref": run["reference"],
                                                            "theta": run["position"]})
    exp = ml.load_experiment(f, variable={"time": "tout", "reference": "ref",
                                          "position": "theta"})
    np.testing.assert_array_equal(exp.position, run["position"])
    np.testing.assert_array_equal(exp.t, run["time"])
    assert exp.meta["columns_rule"] == "variable= given"
    with pytest.raises(ValueError, match="no numeric vector 'angle'"):
        ml.load_experiment(f, variable={"reference": "ref", "position": "angle"})


# --- CSV and TXT ---

def _csv_columns(path):
    d = np.genfromtxt(path, delimiter=",", names=True)     # independent reader
    return {name: d[name] for name in d.dtype.names}


@pytest.mark.parametrize("name", ["DCmotor_step_closed_exp.csv",
                                  "DCmotor_profile_closed_exp.csv",
                                  "DCmotor_stairs_closed_exp.csv"])
def test_real_closed_loop_csv_by_header(name):
    path = ml.data_path("real", "dcmotor-jl", name)
    cols = _csv_columns(path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        exp = ml.load_experiment(path)
    np.testing.assert_array_equal(exp.t, cols["t"])
    np.testing.assert_array_equal(exp.reference, cols["r"])
    np.testing.assert_array_equal(exp.position, cols["y"])
    np.testing.assert_array_equal(exp.meta["signals"]["input"], cols["u"])
    assert exp.dt == 0.02 and exp.meta["columns_rule"] == "header names (t, r, y, u)"


def test_real_step_closed_reference_and_saturation():
    # data/README.md: reference step 0 -> 100 deg at 0.5 s; u saturates at 5 V
    exp = ml.load_experiment(ml.data_path("real", "dcmotor-jl", "DCmotor_step_closed_exp.csv"))
    assert exp.reference[exp.t < 0.5].max() == 0 and exp.reference[exp.t >= 0.5].min() == 100
    assert exp.meta["signals"]["input"].max() == 5.0


def test_open_loop_csv_is_refused_with_the_way_to_read_it():
    path = ml.data_path("real", "dcmotor-jl", "DCmotor_step_open_exp.csv")
    with pytest.raises(ValueError, match="no reference column") as err:
        ml.load_experiment(path)
    msg = str(err.value)
    assert str(path) in msg and "'t', 'u', 'y'" in msg and "read_text_table" in msg
    names, data = ml.recordings.read_text_table(path)
    assert names == ["t", "u", "y"] and data.shape == (302, 3)
    # data/README.md: speed steps are multiples of 360/2800/0.02 = 6.43 deg/s
    counts = np.diff(data[:, 2]) / (360 / 2800 / 0.02)
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-4)


def test_channel_headers_need_columns_and_dt():
    path = ml.data_path("real", "keiel-position-pid", "data.csv")
    with pytest.raises(ValueError, match="no reference and no position") as err:
        ml.load_experiment(path)
    assert "'Channel 1', 'Channel 2', 'Channel 3', 'Channel 4'" in str(err.value)
    exp = ml.load_experiment(path, columns=("reference", "position", "error", "input"),
                             dt=0.002)
    assert exp.t.size == 20000 and exp.duration == pytest.approx(39.998)
    assert exp.meta["time_from"] == "sample time"
    # e = r - y exactly, as logged with two decimals
    np.testing.assert_allclose(exp.meta["signals"]["error"], exp.error, atol=0.011)
    by_name = ml.load_experiment(path, columns={"Channel 2": "position",
                                                "Channel 1": "reference"}, dt=0.002)
    np.testing.assert_array_equal(by_name.position, exp.position)


@pytest.mark.parametrize("text, sep", [
    ("Time (s);Position [rad];Reference [rad]\n", ";"),
    ("time\treference\tposition\n", "\t"),
    ("t  y  r\n", "  "),
])
def test_header_variants_read_by_name(tmp_path, text, sep):
    run = _qube_run()
    names = [n.strip() for n in text.strip().split(sep.strip() or None)]
    roles = [ml.recordings.roles_from_names([n]) for n in names]
    order = [next(iter(r)) for r in roles]
    rows = "".join(sep.join(repr(float(run[role][k])) for role in order) + "\n"
                   for k in range(run["time"].size))
    f = tmp_path / "run.txt"
    f.write_text(text + rows)
    exp = ml.load_experiment(f)
    np.testing.assert_array_equal(exp.position, run["position"])
    np.testing.assert_array_equal(exp.reference, run["reference"])
    np.testing.assert_array_equal(exp.t, run["time"])


def test_headerless_and_bad_tables(tmp_path):
    run = _qube_run()
    f = tmp_path / "plain.csv"
    np.savetxt(f, np.column_stack([run["time"], run["reference"], run["position"]]),
               delimiter=",")
    with pytest.raises(ValueError, match="no header") as err:
        ml.load_experiment(f)
    assert str(f) in str(err.value) and "columns=('time', 'reference', 'position')" in str(
        err.value)
    exp = ml.load_experiment(f, columns=("time", "reference", "position"))
    np.testing.assert_allclose(exp.position, run["position"], rtol=1e-15)
    cases = {"dup.csv": ("t,y,position\n0,1,2\n1,2,3\n", "both name the position"),
             "ragged.csv": ("t,r,y\n0,1,2\n1,2\n", "line 3: 2 fields, expected 3"),
             "word.csv": ("t,r,y\n0,1,2\n1,two,3\n", "line 3: a field is not a number"),
             "nan.csv": ("t,r,y\n0,1,2\n1,nan,3\n", "NaN or inf"),
             "empty.csv": ("\n\n", "empty file"),
             "time.csv": ("t,r,y\n0,1,2\n0,1,3\n", "strictly increasing")}
    for name, (text, phrase) in cases.items():
        g = tmp_path / name
        g.write_text(text)
        with pytest.raises(ValueError, match=phrase) as err:
            ml.load_experiment(g)
        assert str(g) in str(err.value), name


def test_real_recordings_keep_their_licences():
    # data/README.md, "Real recordings": MIT, with the copyright lines of the sources
    for folder, line in (("dcmotor-jl", "Copyright (c) 2026 LB, HD"),
                         ("keiel-position-pid", "Copyright (c) 2025 Guilherme Keiel")):
        text = ml.data_path("real", folder, "LICENSE").read_text()
        assert text.startswith("MIT License") and line in text
    readme = ml.data_path("README.md").read_text()
    section = readme[readme.index("## Real recordings"):]
    for fact in ("19f60f4", "b9a466d", "nebisman/DCMotor.jl", "gkeiel/dc_motor_position_control"):
        assert fact in section
    for path in ml.data_path("real").rglob("*.*"):
        assert path.name in section or path.name == "LICENSE", path


def test_keiel_square_wave_overshoots_about_40_percent():
    # data/README.md: a 0 <-> 90 deg square wave of 10 s period, about 40 % overshoot
    path = ml.data_path("real", "keiel-position-pid", "data.csv")
    exp = ml.load_experiment(path, columns=("reference", "position", "error", "input"),
                             dt=0.002)
    assert set(np.unique(exp.reference)) == {0.0, 90.0}
    tm = ml.tracking_metrics(exp.t, exp.reference, exp.position)
    assert tm.mean["n_edges"] >= 6
    assert 35 < tm.mean["overshoot"] < 45


@pytest.mark.parametrize("header, scale, units", [
    ("Time (ms),r,y,u", [1e3, 1, 1, 1], {"time": "ms -> s"}),
    ("time_s,setpoint_deg,angle_deg,u", [1, 180 / np.pi, 180 / np.pi, 1],
     {"reference": "deg -> rad", "position": "deg -> rad"}),
    ("t,r,y,u [mV]", [1, 1, 1, 1e3], {"input": "mv -> V"}),
])
def test_header_units_are_converted_to_si(tmp_path, header, scale, units):
    """A header's units were stripped and ignored: 'Time (ms)' gave dt = 10 s (found by an
    attack outside the suite). Now they are converted to s, rad and V, and meta says so."""
    t = 0.01 * np.arange(200)
    r = np.where(t < 0.5, 0.0, 1.0)
    y = 1 - np.exp(-np.clip(t - 0.5, 0, None) / 0.1)
    table = np.column_stack([t, r, y, 2 * r]) * scale
    path = tmp_path / "run.csv"
    path.write_text(header + "\n" + "\n".join(",".join(f"{v:.12g}" for v in row)
                                              for row in table) + "\n")
    exp = ml.load_experiment(path)
    np.testing.assert_allclose(exp.t, t, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(exp.position, y, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(exp.meta["signals"]["input"], 2 * r, rtol=1e-9, atol=1e-12)
    assert exp.meta["units"] == units


def test_a_unit_that_is_not_the_roles_is_refused(tmp_path):
    path = tmp_path / "run.csv"
    path.write_text("Time (min),r,y\n0,0,0\n1,1,1\n2,1,1\n")
    with pytest.raises(ValueError, match=r"run.csv: column 'Time \(min\)' \(the time\) is "
                                         r"in 'min'; expected one of s, sec, ms"):
        ml.load_experiment(path)


@pytest.mark.parametrize("rows", ["0.0,1.0,0.5\n", ""])
def test_a_table_of_fewer_than_two_rows_is_refused(tmp_path, rows):
    # one row once loaded with dt = nan
    path = tmp_path / "short.csv"
    path.write_text("t,r,y\n" + rows)
    with pytest.raises(ValueError, match=r"short\.csv"):
        ml.load_experiment(path)


def test_a_sample_time_that_is_no_number_is_named():
    with pytest.raises(ValueError, match="dt must be a finite sample time > 0 in s, got '0.01'"):
        ml.load_experiment(ml.data_path("lab", "no_weights.mat"), dt="0.01")


def test_a_nan_in_a_table_names_its_column_and_row(tmp_path):
    path = tmp_path / "gap.csv"
    path.write_text("t,r,y\n0.0,1.0,0.5\n0.01,1.0,nan\n0.02,1.0,0.7\n")
    with pytest.raises(ValueError, match=r"gap\.csv: column 'y' holds nan in data row 2"):
        ml.load_experiment(path)


def test_common_text_exports_read_or_say_why(tmp_path):
    # what spreadsheets and loggers write: quoted names, a comment line, an empty last column
    good = {"quoted.csv": '"Time, s","Reference","Position"\n0,1,0\n0.01,1,0.5\n',
            "comment.csv": "# logged by the rig\nt,r,y\n0,1,0\n0.01,1,0.5\n",
            "trailing.csv": "t,r,y,\n0,1,0,\n0.01,1,0.5,\n"}
    for name, text in good.items():
        (tmp_path / name).write_text(text)
        names, data = ml.recordings.read_text_table(tmp_path / name)
        assert len(names) == 3 and data.tolist() == [[0, 1, 0], [0.01, 1, 0.5]], name
    (tmp_path / "spaced.txt").write_text("Time (s) Reference Position\n0 1 0\n0.01 1 0.5\n")
    with pytest.raises(ValueError, match=r"line 2: 3 fields, expected 4 as in the header \(a "
                                         "header name with a space in it"):
        ml.recordings.read_text_table(tmp_path / "spaced.txt")
