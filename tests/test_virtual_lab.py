"""Tests of motorlib.virtual_lab: physics sanity, the committed data set, bad input."""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import control
import numpy as np
import pytest
import scipy.io
from scipy.integrate import solve_ivp

import motorlib as ml
from motorlib import virtual_lab as vl

DATA = Path(__file__).resolve().parent.parent / "data"
P = ml.DCMCT
# closed form of the steady state of K i = b w + Tc, V = R i + K w
DEN = P.b * P.R + P.K**2
# MATLAB's rule for variable names (MATLAB documentation, "Variable Names"):
# a letter, then letters, digits or underscores.
MATLAB_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


def loadmat(path: Path) -> dict[str, np.ndarray]:
    return {k: v for k, v in scipy.io.loadmat(path).items() if not k.startswith("__")}


def plateau(t: np.ndarray, frequency: float, after: float = 2.0) -> np.ndarray:
    """Mask of the last 10 % of every half period of a square wave, after ``after`` s."""
    phase = np.mod(t * frequency, 0.5)
    return (phase > 0.45) & (t > after)


def fundamental(t: np.ndarray, x: np.ndarray, frequency: float) -> complex:
    """Complex amplitude of x's component at ``frequency`` (least squares)."""
    basis = np.column_stack([np.sin(2 * np.pi * frequency * t),
                             np.cos(2 * np.pi * frequency * t), np.ones_like(t)])
    (s, c, _), *_ = np.linalg.lstsq(basis, x, rcond=None)
    return complex(s, c)


@pytest.fixture(scope="module")
def fresh(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("dataset")
    vl.generate_dataset(folder)
    return folder


# --- the data set -----------------------------------------------------------------------------

def test_committed_files_equal_a_fresh_regeneration(fresh: Path) -> None:
    committed = sorted(p.relative_to(DATA) for p in DATA.rglob("*.mat"))
    regenerated = sorted(p.relative_to(fresh) for p in fresh.rglob("*.mat"))
    assert committed == regenerated
    assert len(committed) == 1 + len(vl.EXPERIMENTS) + len(vl.RAW_FILES)
    for rel in committed:
        old, new = loadmat(DATA / rel), loadmat(fresh / rel)
        assert old.keys() == new.keys(), rel
        for name in old:
            assert old[name].dtype == np.float64
            np.testing.assert_array_equal(old[name], new[name], err_msg=f"{rel}: {name}")


def test_lab_files_have_the_qetii_shape() -> None:
    for name, s in vl.EXPERIMENTS.items():
        data = loadmat(DATA / "lab" / f"{name}.mat")
        assert list(data) == [f"{name}_Value"]
        value = data[f"{name}_Value"]
        assert value.shape == (round(s.duration * 100), 2)
        assert 1000 <= value.shape[0] <= 6000
        t = np.arange(value.shape[0]) / 100.0
        np.testing.assert_array_equal(value[:, 1], s.reference(t))
        # at least 10 s after settling (2 s), and one full period more than a period
        assert s.duration - 2.0 >= max(10.0, 1.0 / s.frequency)


def test_raw_files_keep_names_matlab_refuses() -> None:
    assert len(vl.RAW_FILES) == 6
    for stem, name in vl.RAW_FILES.items():
        data = loadmat(DATA / "raw" / f"{stem}.mat")
        assert list(data) == [f"{stem}_Value"]          # the exact name round-trips
        assert not MATLAB_NAME.match(f"{stem}_Value")
        lab = loadmat(DATA / "lab" / f"{name}.mat")[f"{name}_Value"]
        np.testing.assert_array_equal(data[f"{stem}_Value"], lab)
    kinds = "".join(vl.RAW_FILES)
    assert " " in kinds and "#" in kinds
    assert any(s[0].isdigit() for s in vl.RAW_FILES) and any(s[0] == "_" for s in vl.RAW_FILES)


def test_labdata_variables() -> None:
    lab = loadmat(DATA / "LabData.mat")
    assert set(lab) == {"Time", "Motor", "Model", "Voltage"}
    t = lab["Time"][:, 0]
    assert all(v.shape == (1000, 1) for v in lab.values())
    assert t[0] == pytest.approx(0.14) and np.allclose(np.diff(t), 0.01)
    # 2 V square wave at 0.4 Hz that started at t = 0 (QETii/Simulink convention: high first)
    np.testing.assert_array_equal(lab["Voltage"][:, 0], ml.square(t, 2.0, 0.4))
    K, tau = vl.provided_model()
    # the provided model follows y' = (K u - y) / tau exactly at the samples (ZOH)
    y, u = lab["Model"][:, 0], lab["Voltage"][:, 0]
    a = math.exp(-0.01 / tau)
    np.testing.assert_allclose(y[1:], a * y[:-1] + K * (1 - a) * u[:-1], rtol=0, atol=1e-9)


def test_generation_never_overwrites_foreign_files(tmp_path: Path) -> None:
    (tmp_path / "lab").mkdir()
    mine = tmp_path / "lab" / "no_weights.mat"
    scipy.io.savemat(mine, {"no_weights_Value": np.zeros((3, 2))})   # a user's real export
    before = mine.read_bytes()
    with pytest.raises(FileExistsError, match="not written by motorlib.virtual_lab"):
        vl.generate_dataset(tmp_path)
    assert mine.read_bytes() == before
    assert not list(tmp_path.rglob(".tmp-*"))


# --- physics sanity ---------------------------------------------------------------------------

def test_steady_velocity_under_2V_is_the_closed_form_less_friction() -> None:
    lab = loadmat(DATA / "LabData.mat")
    t, motor, u = lab["Time"][:, 0], lab["Motor"][:, 0], lab["Voltage"][:, 0]
    sel = plateau(t, 0.4, after=0.5)
    steady = np.abs(motor[sel]).mean()          # same magnitude on both half waves
    no_friction = 2 * P.K / DEN                 # K V / (b R + K^2): 34.98 rad/s
    friction_share = P.R * vl.RIG.coulomb / DEN
    assert steady == pytest.approx(no_friction - friction_share, abs=0.05)
    assert no_friction - steady > 0.5 * friction_share
    assert np.all(np.sign(motor[sel]) == np.sign(u[sel]))
    # the noise is the documented white noise: its spread about the plateau mean
    assert np.std(np.abs(motor[sel]) - steady) == pytest.approx(vl.RIG.velocity_noise, rel=0.2)


def gravity_offset(settings: vl.ExperimentSettings) -> float:
    t, y, r, _ = vl.run_experiment(settings)
    sel = plateau(t, settings.frequency)
    return float(np.mean(y[sel] - r[sel]))


def test_one_weight_settles_offset_the_way_gravity_pulls() -> None:
    # P-only static estimate: the PID's kp (V/rad) turns error into torque K kp / R (N m/rad);
    # the weight's torque at theta = +-1 rad on side A is -m g r cos(1), at side B +m g r cos(1).
    stiffness = P.K * 5.0 / P.R
    for side, sign in ((vl.SIDE_A, -1.0), (vl.SIDE_B, +1.0)):
        for mass in (vl.ALUMINIUM, vl.BRASS):
            s = vl.ExperimentSettings("one", weights=(vl.Weight(mass, side),))
            offset = gravity_offset(s)
            static = sign * mass * ml.G * vl.WEIGHT_RADIUS * math.cos(1.0) / stiffness
            assert np.sign(offset) == sign
            # the slow integral (ki = 0.2) removes part of it; friction blurs it a little
            assert 0.5 * abs(static) < abs(offset) < 1.1 * abs(static), (mass, side)


def test_balanced_pair_gives_no_gravity_offset() -> None:
    dead_band = vl.RIG.coulomb * P.R / (P.K * 5.0) + vl.RIG.count
    for name in ("weights_2a", "weights_2b"):
        offset = gravity_offset(vl.EXPERIMENTS[name])
        assert abs(offset) < dead_band
    single = gravity_offset(vl.EXPERIMENTS["weights_1b"])
    assert abs(single) > 5 * dead_band


def test_amplitude_10_saturates_the_amplifier() -> None:
    _, _, _, small = vl.run_experiment("no_weights_A01")
    _, _, _, big = vl.run_experiment("no_weights_A10")
    v_max = P.V_max
    assert np.max(np.abs(small["voltage"])) < v_max
    saturated = np.abs(big["voltage"]) == v_max
    assert saturated.mean() > 0.02                       # several 10 ms samples every edge
    assert np.any(np.abs(big["command"]) == v_max)       # the PID output itself is clipped


def test_current_never_exceeds_the_amplifier_limit() -> None:
    # a stiff loop reversing 10 rad moves at full voltage: back-emf + 15 V would drive
    # (15 + K w) / R > 1.5 A without the amplifier's current limit
    s = vl.ExperimentSettings("stiff", amplitude=10.0, kp=50.0, kd=0.5)
    _, _, _, extra = vl.run_experiment(s)
    current = np.abs(extra["current"])
    assert current.max() == P.I_max
    assert np.all(current <= P.I_max)
    assert np.max(P.K * np.abs(extra["velocity"])) > P.I_max * P.R - P.V_max


def test_4Hz_tracking_lags_and_loses_amplitude() -> None:
    # reference: the linear closed loop of Model 1 (datasheet) with the same PID, computed
    # with python-control: at 4 Hz it would amplify the fundamental (peaking), lag ~29 deg
    s = control.tf("s")
    loop = ml.position_tf(P) * (5.0 + 0.2 / s + 0.15 * s / (0.006 * s + 1))
    linear = complex(control.feedback(loop, 1)(2j * np.pi * 4.0))
    ratios = {}
    for name in ("no_weights", "no_weights_F4"):
        f = vl.EXPERIMENTS[name].frequency
        t, y, r, _ = vl.run_experiment(name)
        sel = t >= 2.0
        ratios[name] = fundamental(t[sel], y[sel], f) / fundamental(t[sel], r[sel], f)
    slow, fast = ratios["no_weights"], ratios["no_weights_F4"]
    assert abs(slow) == pytest.approx(1.0, abs=0.02) and abs(np.angle(slow, deg=True)) < 5
    assert abs(fast) < 1.0 < abs(linear)                 # amplitude lost (saturation)
    assert np.angle(fast, deg=True) < np.angle(linear, deg=True) - 10   # and more lag


def test_sub_stepping_matches_a_stiff_reference_solver() -> None:
    # open loop, one brass weight, Coulomb friction, a voltage reversal: compare with
    # scipy's Radau (implicit, rtol 1e-10) integrating the same equations per segment
    weight = vl.Weight(vl.BRASS, vl.SIDE_A)
    rig = vl.RIG
    plant = vl._SubStep.build(rig, (weight,))
    n = 1250
    command = ml.square(np.arange(n) / 1000.0, 2.0, 0.8).tolist()
    log = vl._simulate(rig, plant, n, lambda k, y: command[k], [0.0] * n)
    J = P.J_total + weight.inertia

    def f(t: float, x: np.ndarray, v: float) -> list[float]:
        i, w, th = x
        torque = P.K * i - P.b * w - rig.coulomb * np.sign(w)
        torque -= weight.mass * ml.G * weight.radius * math.sin(th + weight.angle)
        return [(v - P.R * i - P.K * w) / P.L, torque / J, w]

    x, states = np.zeros(3), []
    for a, b in ((0, 625), (625, n)):
        te = np.arange(a, b + 1) / 1000.0
        sol = solve_ivp(f, (te[0], te[-1]), x, method="Radau", t_eval=te, rtol=1e-10,
                        atol=[1e-12, 1e-10, 1e-12], args=(command[a],))
        states.append(sol.y[:, :-1])
        x = sol.y[:, -1]
    ref = np.hstack(states)[:, ::10]
    assert np.abs(ref[1]).max() > 30                          # it did spin up and reverse
    np.testing.assert_allclose(log["current"], ref[0], rtol=0, atol=1e-4)
    np.testing.assert_allclose(log["velocity"], ref[1], rtol=0, atol=0.01)
    np.testing.assert_allclose(log["angle"], ref[2], rtol=0, atol=rig.count)


def test_friction_holds_the_shaft_against_small_voltages() -> None:
    # stall torque K V / R below the Coulomb level: the shaft must not move at all
    v = 0.9 * vl.RIG.coulomb * P.R / P.K
    log = vl._simulate(vl.RIG, vl._SubStep.build(vl.RIG, ()), 500, lambda k, y: v, [0.0] * 500)
    assert np.all(log["velocity"] == 0.0) and np.all(log["angle"] == 0.0)
    assert log["current"][-1] == pytest.approx(v / P.R)


# --- reproducibility and bad input ------------------------------------------------------------

def test_same_seed_same_bits_other_seed_other_data() -> None:
    a = vl.run_experiment("weights_1a", seed=7)
    b = vl.run_experiment("weights_1a", seed=7)
    c = vl.run_experiment("weights_1a", seed=8)
    for x, y in zip(a[:3], b[:3], strict=True):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(a[3]["voltage"], b[3]["voltage"])
    assert not np.array_equal(a[3]["voltage"], c[3]["voltage"])
    va, vb = vl.velocity_test(seed=3), vl.velocity_test(seed=3)
    np.testing.assert_array_equal(va["Motor"], vb["Motor"])
    assert not np.array_equal(va["Motor"], vl.velocity_test(seed=4)["Motor"])


def test_unknown_experiment_lists_the_valid_names() -> None:
    with pytest.raises(ValueError, match="unknown experiment 'no weights'") as err:
        vl.run_experiment("no weights")
    assert all(name in str(err.value) for name in vl.EXPERIMENTS)


@pytest.mark.parametrize("mass", [-0.02, math.nan])
def test_negative_mass_is_refused(mass: float) -> None:
    with pytest.raises(ValueError, match="mass must be a finite number >= 0 kg"):
        vl.Weight(mass, vl.SIDE_A)


def test_record_shorter_than_one_period_is_refused() -> None:
    with pytest.raises(ValueError, match="shorter than one period of the reference"):
        vl.ExperimentSettings("slow", frequency=0.04, duration=20.0)
    vl.ExperimentSettings("slow", frequency=0.04, duration=25.0)   # exactly one period is fine


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [({"waveform": "triangle"}, "waveform must be one of"),
     ({"frequency": 0.0}, "frequency must be a finite number > 0"),
     ({"kd": -1.0}, "kd must be a finite number >= 0"),
     ({"weights": (0.02,)}, "weights must be Weight objects")],
)
def test_bad_settings(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        vl.ExperimentSettings("bad", **kwargs)


def test_bad_rig() -> None:
    with pytest.raises(ValueError, match="control_rate / log_rate must be a whole number"):
        vl.Rig(log_rate=300.0)
    with pytest.raises(ValueError, match="substeps must be a whole number >= 1"):
        vl.Rig(substeps=0)


def test_generate_refuses_a_file_as_folder(tmp_path: Path) -> None:
    path = tmp_path / "data.txt"
    path.write_text("x")
    with pytest.raises(ValueError, match="not a folder"):
        vl.generate_dataset(path)


@pytest.mark.parametrize(("kwargs", "match"), [
    (dict(seed="1"), "seed must be a whole number >= 0"), (dict(seed=1.5), "seed must be"),
    (dict(seed=-1), "seed must be"),
    (dict(rig=ml.DCMCT), "rig must be a Rig \\(ml.virtual_lab.RIG\\)"),
])
def test_run_experiment_names_a_bad_seed_or_rig(kwargs, match):
    with pytest.raises(ValueError, match=f"run_experiment: {match}"):
        ml.run_experiment("no_weights", **kwargs)


@pytest.mark.parametrize("weights", [ml.Weight(ml.virtual_lab.BRASS, ml.virtual_lab.SIDE_A), None])
def test_settings_name_weights_that_are_not_a_tuple(weights):
    # one Weight gave "'Weight' object is not iterable"
    with pytest.raises(ValueError, match=r"weights must be a tuple of Weight objects \(one weight"):
        ml.ExperimentSettings("mine", weights=weights)


@pytest.mark.parametrize(("kwargs", "match"), [
    (dict(seed="a"), "velocity_test: seed must be a whole number >= 0, got 'a'"),
    (dict(rig=None), "velocity_test: rig must be a Rig \\(ml.virtual_lab.RIG\\), got None"),
    # 500 Hz at the 1 kHz controller aliased to 0 V; 1 ms gave empty (0, 1) arrays
    (dict(frequency=500.0), "frequency must be at most 250 Hz"),
    (dict(duration=0.001), "duration must hold at least two logged samples"),
])
def test_velocity_test_names_what_it_cannot_record(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ml.velocity_test(**kwargs)


def test_the_rigs_coefficients_are_the_same_bits_on_any_machine() -> None:
    # LabData.mat's velocity differed in its last bits on a machine with other BLAS kernels
    # (AVX2 rather than AVX-512): scipy's expm multiplies through BLAS. The sub-step
    # coefficients now come from motorlib.portable, in Python floats; OpenBLAS's kernels for
    # other CPUs (OPENBLAS_CORETYPE) and numpy without its AVX2 loops give the same bits.
    import json
    import subprocess
    import sys

    code = ("import json; from motorlib import virtual_lab as vl; "
            "s = vl._SubStep.build(vl.RIG, [vl.Weight(vl.BRASS, vl.SIDE_A)]); "
            "print(json.dumps([s.full, s.limited, s.stuck]))")
    here = json.loads(json.dumps([list(x) for x in (lambda s: (s.full, s.limited, s.stuck))(
        vl._SubStep.build(vl.RIG, [vl.Weight(vl.BRASS, vl.SIDE_A)]))]))
    root = Path(__file__).resolve().parent.parent
    for env in ({"OPENBLAS_CORETYPE": "Sandybridge"},
                {"OPENBLAS_CORETYPE": "Prescott", "NPY_DISABLE_CPU_FEATURES": "X86_V3"}):
        run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             env=os.environ | env | {"PYTHONPATH": str(root)}, timeout=300)
        assert run.returncode == 0, run.stderr
        assert json.loads(run.stdout) == here, env
