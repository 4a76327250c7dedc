"""Interactive explorers for the notebooks.

Each explorer has a *pure* update function of its slider values (testable
without a browser) and an ipywidgets view that builds one figure once and only
moves line data on each change. The figure is shown through an
``ipywidgets.Output`` with the inline backend, so the notebook also works
headless: the view calls its update once at the defaults when it is built.

Examples
--------
>>> import matplotlib
>>> matplotlib.use("Agg")
>>> import motorlib as ml
>>> out = ml.widgets.motor_step_update(J=ml.DCMCT.J_total, b=ml.DCMCT.b,
...                                    R=ml.DCMCT.R, L=ml.DCMCT.L)
>>> round(out["dc_gain"], 2)
17.49
"""

from __future__ import annotations

import html
import warnings

import control
import ipywidgets as w
import matplotlib.pyplot as plt
import numpy as np
from IPython.display import display

from .identify import first_order_response
from .metrics import average_deviation, fit_percent, metrics_table
from .models import pole_summary, velocity_tf
from .params import DCMCT, MotorParams
from .pid import ANTIWINDUP_MODES, PID
from .signals import sine, square, time_vector
from .simulator import simulate
from .statespace import one_blas_thread
from .tune import autotune

__all__ = ["FigureView", "motor_step_update", "MotorExplorer", "hand_fit_update",
           "HandFitTuner", "PID_TUNER_DEFAULTS", "DIGITAL_TS", "pid_tuner_update", "PIDTuner"]


class FigureView:
    """A matplotlib figure shown in an ``ipywidgets.Output`` and redrawn on demand.

    The figure is built once by the caller; :meth:`refresh` re-displays it
    after the caller has moved line data (``set_data``).
    """

    def __init__(self, fig: plt.Figure):
        self.fig = fig
        self.output = w.Output()
        plt.close(fig)  # shown only through the Output, never twice

    def refresh(self) -> None:
        """Redraw the figure into the output area (``display`` renders it: one draw)."""
        with self.output:
            self.output.clear_output(wait=True)
            display(self.fig)


def motor_step_update(J: float, b: float, R: float, L: float, *, K: float = DCMCT.K,
                      voltage: float = 1.0, t: np.ndarray | None = None) -> dict:
    """Step response of Model 1 for one set of slider values (pure function).

    Parameters
    ----------
    J, b, R, L, K : float
        Total inertia (kg m^2), damping (N m s), resistance (ohm),
        inductance (H), motor constant (N m/A).
    voltage : float
        Step height, V.
    t : array, optional
        Times, s (default 0 to 0.5 s, 1 ms).

    Returns
    -------
    dict
        t, omega (rad/s), theta (rad), poles, dc_gain (rad/s per V),
        tau_dominant (s) and a one-line ``text`` summary.
    """
    if t is None:
        t = np.linspace(0.0, 0.5, 501)
    with warnings.catch_warnings():
        # moving R and L apart on purpose is the point of the explorer; the poles
        # are printed in ``text``, so the datasheet-slip warning is not needed here
        warnings.filterwarnings("ignore", message="L = .* puts the electrical pole")
        p = MotorParams(J_rotor=J, b=b, K=K, R=R, L=L)
    G = velocity_tf(p)
    ss = control.ss(G)
    # the position is the integral of the velocity: augment with an integrator state
    A = np.block([[ss.A, np.zeros((ss.nstates, 1))], [ss.C, np.zeros((1, 1))]])
    B = np.vstack([ss.B, [[0.0]]])
    C = np.vstack([np.hstack([ss.C, [[0.0]]]), np.hstack([np.zeros_like(ss.C), [[1.0]]])])
    aug = control.ss(A, B, C, np.zeros((2, 1)))
    with one_blas_thread():         # scipy's expm wakes the BLAS threads for 0.1 s
        res = control.forced_response(aug, T=t, U=np.full_like(t, voltage))
    summary = pole_summary(G)
    tau = -1.0 / summary.dominant.real
    text = (f"poles {', '.join(f'{x.real:,.1f}' for x in summary.poles)} rad/s; "
            f"DC gain {p.dc_gain:.2f} rad/s per V; dominant tau {tau * 1e3:.1f} ms")
    return {"t": t, "omega": res.outputs[0], "theta": res.outputs[1], "poles": summary.poles,
            "dc_gain": p.dc_gain, "tau_dominant": tau, "text": text}


class MotorExplorer:
    """Sliders for J, b, R and L and Model 1's step response (velocity and angle).

    The datasheet response stays drawn (dashed) for comparison. Build it and
    display it in a notebook: ``ml.widgets.MotorExplorer().show()``.
    """

    def __init__(self, params: MotorParams = DCMCT, voltage: float = 1.0,
                 t: np.ndarray | None = None):
        self.params = params
        self.voltage = voltage
        self.t = np.linspace(0.0, 0.5, 501) if t is None else np.asarray(t, float)
        p = params

        def log_slider(description: str, value: float, decades: float = 1.0) -> w.FloatLogSlider:
            exponent = np.log10(value)
            return w.FloatLogSlider(value=value, base=10, min=exponent - decades,
                                    max=exponent + decades, step=0.01, description=description,
                                    readout_format=".3g", continuous_update=False)

        self.sliders = {
            "J": log_slider("J (kg m²)", p.J_total),
            "b": log_slider("b (N m s)", p.b),
            "R": log_slider("R (Ω)", p.R, 0.5),
            "L": log_slider("L (H)", p.L, 0.5),
        }
        self.info = w.HTML()
        self.reset_button = w.Button(description="reset to datasheet")
        self.reset_button.on_click(lambda _: self.reset())

        fig, (ax_w, ax_th) = plt.subplots(1, 2, figsize=(10, 3.6), layout="constrained")
        nominal = motor_step_update(J=p.J_total, b=p.b, R=p.R, L=p.L, K=p.K,
                                    voltage=voltage, t=self.t)
        for ax, key, label in ((ax_w, "omega", "velocity (rad/s)"),
                               (ax_th, "theta", "angle (rad)")):
            ax.plot(nominal["t"], nominal[key], "k--", lw=1, label="datasheet")
            ax.set_xlabel("time (s)")
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
        (self.line_w,) = ax_w.plot([], [], lw=2, label="sliders")
        (self.line_th,) = ax_th.plot([], [], lw=2, label="sliders")
        ax_w.set_title(f"velocity, {voltage:g} V step")
        ax_th.set_title(f"angle, {voltage:g} V step")
        ax_w.legend(loc="lower right")
        self.axes = (ax_w, ax_th)
        self.view = FigureView(fig)
        for slider in self.sliders.values():
            slider.observe(lambda _: self.redraw(), names="value")
        self.redraw()

    def update_values(self) -> dict:
        """The pure update at the current slider values."""
        values = {key: slider.value for key, slider in self.sliders.items()}
        return motor_step_update(K=self.params.K, voltage=self.voltage, t=self.t, **values)

    def redraw(self) -> dict:
        """Recompute, move the lines, rescale, and redraw; returns the update's values."""
        out = self.update_values()
        self.line_w.set_data(out["t"], out["omega"])
        self.line_th.set_data(out["t"], out["theta"])
        for ax in self.axes:
            ax.relim()
            ax.autoscale_view()
        self.info.value = out["text"]
        self.view.refresh()
        return out

    def reset(self) -> None:
        """Put every slider back to the datasheet value."""
        p = self.params
        for key, value in (("J", p.J_total), ("b", p.b), ("R", p.R), ("L", p.L)):
            self.sliders[key].value = value

    def widget(self) -> w.Widget:
        """The whole explorer as one widget."""
        controls = w.HBox([w.VBox(list(self.sliders.values())[:2]),
                           w.VBox(list(self.sliders.values())[2:]), self.reset_button])
        return w.VBox([controls, self.info, self.view.output])

    def show(self) -> None:
        """Display the explorer in the notebook."""
        display(self.widget())


def hand_fit_update(t: np.ndarray, u: np.ndarray, y: np.ndarray, K: float,
                    tau: float) -> dict:
    """Model 2 with slider values K, tau against a measured velocity (pure function).

    The model starts from the first measured sample and is simulated exactly for the
    voltage held per sample (:func:`motorlib.first_order_response`).

    Returns
    -------
    dict
        y_model (rad/s), residual (measured minus model), fit_percent,
        average_deviation (rad/s) and a one-line ``text`` summary.

    Examples
    --------
    >>> import motorlib as ml
    >>> t = ml.time_vector(4.99, 0.01)
    >>> u = ml.square(t, amplitude=2.0, frequency=0.4)
    >>> y = ml.first_order_response(t, u, K=17.5, tau=0.08, y0=35.0)
    >>> out = ml.widgets.hand_fit_update(t, u, y, K=17.5, tau=0.08)
    >>> round(out["fit_percent"], 6)
    100.0
    """
    y_model = first_order_response(t, u, K, tau, y0=float(y[0]))
    fit = fit_percent(y, y_model)
    dev = average_deviation(y, y_model)
    text = (f"K = {K:.3g} rad/s per V, tau = {tau * 1e3:.1f} ms: fit {fit:.1f} %, "
            f"average deviation {dev:.3g} rad/s")
    return {"y_model": y_model, "residual": y - y_model, "fit_percent": fit,
            "average_deviation": dev, "text": text}


class HandFitTuner:
    """Sliders for K and tau of Model 2 over a measured velocity, with a live fit %.

    What the lab did by trial and error in Simulink. One figure is built once (the
    measurement, the model and the residual); each slider move only moves the model's
    line data. Display it with ``ml.widgets.HandFitTuner(t, u, y).show()``.

    Parameters
    ----------
    t, u, y : array_like
        Uniform times (s), voltage (V), recorded velocity (rad/s).
    K, tau : float
        Starting slider values (rad/s per V, s).
    label : str
        The recording's legend entry: say where it comes from (measured on a motor, or
        simulated by the virtual rig).
    """

    def __init__(self, t: np.ndarray, u: np.ndarray, y: np.ndarray, K: float = 10.0,
                 tau: float = 0.2, label: str = "recording"):
        self.t = np.asarray(t, dtype=float)
        self.u = np.asarray(u, dtype=float)
        self.y = np.asarray(y, dtype=float)
        self.sliders = {
            "K": w.FloatSlider(value=K, min=1.0, max=30.0, step=0.05,
                               description="K (rad/s/V)", readout_format=".2f"),
            "tau": w.FloatSlider(value=tau, min=0.005, max=0.5, step=0.001,
                                 description="tau (s)", readout_format=".3f"),
        }
        self.info = w.HTML()
        fig, (ax_y, ax_r) = plt.subplots(2, 1, figsize=(9, 5), sharex=True,
                                         height_ratios=[3, 1], layout="constrained")
        ax_y.plot(self.t, self.y, color="0.6", lw=1, label=label)
        (self.line_model,) = ax_y.plot(self.t, np.zeros_like(self.t), lw=2, label="Model 2")
        (self.line_residual,) = ax_r.plot(self.t, np.zeros_like(self.t), lw=1)
        ax_r.axhline(0.0, color="k", lw=0.5)
        ax_y.set_ylabel("velocity (rad/s)")
        ax_r.set_ylabel("residual (rad/s)")
        ax_r.set_xlabel("time (s)")
        ax_y.legend(loc="upper right")
        for ax in (ax_y, ax_r):
            ax.grid(True, alpha=0.3)
        self.axes = (ax_y, ax_r)
        self.view = FigureView(fig)
        for slider in self.sliders.values():
            slider.observe(lambda _: self.redraw(), names="value")
        self.redraw()

    def redraw(self) -> dict:
        """Recompute at the slider values, move the lines, redraw; returns the update."""
        out = hand_fit_update(self.t, self.u, self.y, self.sliders["K"].value,
                              self.sliders["tau"].value)
        self.line_model.set_ydata(out["y_model"])
        self.line_residual.set_ydata(out["residual"])
        ax_r = self.axes[1]
        ax_r.relim()
        ax_r.autoscale_view()
        self.info.value = out["text"]
        self.view.refresh()
        return out

    def widget(self) -> w.Widget:
        """The whole tuner as one widget."""
        return w.VBox([w.HBox(list(self.sliders.values())), self.info, self.view.output])

    def show(self) -> None:
        """Display the tuner in the notebook."""
        display(self.widget())


#: The PID tuner's starting values: the lab's first response (kp = 1), tf of QETii, the
#: continuous PID (``digital``: the DCMCT's digital one, every :data:`DIGITAL_TS`).
PID_TUNER_DEFAULTS: dict = {
    "kp": 1.0, "ki": 0.0, "kd": 0.0, "bsp": 1.0, "bsd": 1.0, "tf": 0.006,
    "saturation": True, "antiwindup": "clamp",
    "reference": "square", "amplitude": 1.0, "frequency": 0.4, "digital": False,
}

#: Sample time of the DCMCT's digital PID (s): QETii runs the loop at 1 kHz.
DIGITAL_TS = 1e-3

#: The tuner's names of the two loops (metrics columns, legend).
_LOOP_NAMES = {False: "continuous", True: "digital 1 kHz"}


def pid_tuner_update(plant: control.LTI | MotorParams, t: np.ndarray, *, kp: float,
                     ki: float, kd: float, bsp: float, bsd: float, tf: float,
                     saturation: bool, antiwindup: str, reference: str, amplitude: float,
                     frequency: float, digital: bool = False, u_limit: float = 15.0,
                     output: str = "position") -> dict:
    """The PID loop for one set of tuner values (pure function).

    Parameters
    ----------
    plant : control.LTI or MotorParams
        As for :func:`motorlib.simulate`.
    t : numpy.ndarray
        Uniform times, s.
    kp, ki, kd, bsp, bsd, tf, antiwindup
        The :class:`motorlib.PID` settings.
    saturation : bool
        Limit the voltage to +/- ``u_limit`` V.
    reference : {"square", "sine"}
        The reference wave, of ``amplitude`` (rad) and ``frequency`` (Hz). The square
        is held between samples, the sine joined by straight lines (``r_between``
        of :func:`motorlib.simulate`): a function generator's wave, not a staircase
        whose steps the derivative would kick at every sample.
    digital : bool
        Run the DCMCT's digital PID (``ts =`` :data:`DIGITAL_TS`, output held between
        samples) and, for comparison, the continuous one too.

    Returns
    -------
    dict
        ``ctrl`` (PID), ``result`` (SimResult), ``metrics`` (its metrics dict),
        ``comparison`` (with ``digital``, the continuous loop's SimResult, else None) and
        ``table`` (the metrics as text, one column per loop headed by its name,
        "did not settle" where it applies).

    Examples
    --------
    >>> import motorlib as ml
    >>> P = ml.first_order(17.49, 0.0815) * ml.integrator()
    >>> out = ml.widgets.pid_tuner_update(P, ml.time_vector(5.0, 1e-3),
    ...                                   **ml.widgets.PID_TUNER_DEFAULTS)
    >>> round(out["metrics"]["overshoot"], 1), out["result"].saturation_reached
    (23.5, False)
    >>> out = ml.widgets.pid_tuner_update(P, ml.time_vector(5.0, 1e-3),
    ...                                   **{**ml.widgets.PID_TUNER_DEFAULTS, "digital": True})
    >>> out["ctrl"].ts, out["table"].splitlines()[0].split()
    (0.001, ['metric', 'continuous', 'digital', '1', 'kHz', 'change'])
    """
    if reference == "square":
        r, between = square(t, amplitude, frequency), "hold"
    elif reference == "sine":
        r, between = sine(t, amplitude, frequency), "linear"
    else:
        raise ValueError(f"reference must be 'square' or 'sine', got {reference!r}")
    limit = u_limit if saturation else np.inf
    ctrl = PID(kp=kp, ki=ki, kd=kd, bsp=bsp, bsd=bsd, tf=tf, u_min=-limit, u_max=limit,
               antiwindup=antiwindup, ts=DIGITAL_TS if digital else None)
    res = simulate(plant, ctrl, t, r, output=output, r_between=between)
    metrics = res.metrics()
    comparison = (simulate(plant, ctrl.with_(ts=None), t, r, output=output, r_between=between)
                  if digital else None)
    runs = {} if comparison is None else {_LOOP_NAMES[False]: comparison.metrics()}
    runs[_LOOP_NAMES[bool(digital)]] = metrics
    units = "rad" if output == "position" else "rad/s"
    return {"ctrl": ctrl, "result": res, "metrics": metrics, "comparison": comparison,
            "table": metrics_table(runs, units=units)}


class PIDTuner:
    """Sliders for the DCMCT PID on a plant, with the response, the voltage and live metrics.

    One figure is built once: reference and output (and, optionally, a lab recording)
    above, the voltage with the +/- 15 V band below; a metrics table beside the
    sliders. Buttons: reset, autotune (:func:`motorlib.autotune` from the current
    values, within ``autotune_budget`` seconds) and overlay of a lab recording. The
    "digital 1 kHz" switch runs the DCMCT's digital PID (sampled every
    :data:`DIGITAL_TS`, output held) and keeps the continuous loop as a faint line and a
    first metrics column, for comparison.
    Display it with ``ml.widgets.PIDTuner(plant).show()``.

    Parameters
    ----------
    plant : control.LTI or MotorParams
        As for :func:`motorlib.simulate`.
    t : array_like, optional
        Uniform times (default 5 s at 1 kHz).
    recording : (t, y) pair of arrays, optional
        A lab recording to overlay (e.g. ``(exp.t, exp.position)``).
    output : {"position", "velocity"}
        The controlled output (velocity control with Model 2 as the plant).
    autotune_budget : float
        Seconds the autotune button may take.
    **values
        Starting values overriding :data:`PID_TUNER_DEFAULTS`.
    """

    def __init__(self, plant: control.LTI | MotorParams, t: np.ndarray | None = None, *,
                 recording: tuple[np.ndarray, np.ndarray] | None = None,
                 output: str = "position", u_limit: float = 15.0,
                 autotune_budget: float = 3.0, **values):
        unknown = set(values) - set(PID_TUNER_DEFAULTS)
        if unknown:
            raise ValueError(f"PIDTuner: unknown values {sorted(unknown)}; expected some of "
                             f"{sorted(PID_TUNER_DEFAULTS)}")
        self.plant, self.output, self.u_limit = plant, output, u_limit
        self.t = time_vector(5.0, 1e-3) if t is None else np.asarray(t, dtype=float)
        self.initial = {**PID_TUNER_DEFAULTS, **values}
        self.autotune_budget = autotune_budget
        self.last: dict = {}
        self._hold = False
        self.sliders = self._make_sliders(self.initial)
        self.info = w.HTML()
        self.status = w.HTML()
        self.reset_button = w.Button(description="reset")
        self.autotune_button = w.Button(description="autotune")
        self.overlay_button = w.ToggleButton(description="overlay recording",
                                             disabled=recording is None)
        self.reset_button.on_click(lambda _: self.reset())
        self.autotune_button.on_click(lambda _: self.autotune())
        self.overlay_button.observe(lambda change: self.overlay(change["new"]), names="value")
        self._build_figure(recording)
        for slider in self.sliders.values():
            slider.observe(lambda _: self.redraw(), names="value")
        self.redraw()

    @staticmethod
    def _make_sliders(v: dict) -> dict[str, w.Widget]:
        def lin(description: str, value: float, lo: float, hi: float, step: float):
            return w.FloatSlider(value=value, min=lo, max=hi, step=step,
                                 description=description, continuous_update=False,
                                 readout_format=".3g")

        def log(description: str, value: float, lo: float, hi: float):
            return w.FloatLogSlider(value=value, base=10, min=lo, max=hi, step=0.01,
                                    description=description, continuous_update=False,
                                    readout_format=".3g")

        return {
            "kp": log("kp (V/rad)", v["kp"], -2, 2),
            "ki": lin("ki (V/rad/s)", v["ki"], 0.0, 50.0, 0.01),
            "kd": lin("kd (V s/rad)", v["kd"], 0.0, 2.0, 0.001),
            "bsp": lin("bsp", v["bsp"], 0.0, 1.0, 0.05),
            "bsd": lin("bsd", v["bsd"], 0.0, 1.0, 0.05),
            "tf": log("tf (s)", v["tf"], -4, -1),
            "saturation": w.Checkbox(value=v["saturation"], description="saturation ±15 V"),
            "antiwindup": w.Dropdown(options=list(ANTIWINDUP_MODES), value=v["antiwindup"],
                                     description="anti-windup"),
            "reference": w.ToggleButtons(options=["square", "sine"], value=v["reference"],
                                         description="reference"),
            "amplitude": lin("amplitude", v["amplitude"], 0.1, 10.0, 0.1),
            "frequency": log("frequency (Hz)", v["frequency"], -1.3, 1.0),
            "digital": w.Checkbox(value=v["digital"], description="digital 1 kHz"),
        }

    def _build_figure(self, recording: tuple[np.ndarray, np.ndarray] | None) -> None:
        fig, (ax_y, ax_u) = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True,
                                         height_ratios=[3, 2], layout="constrained")
        unit = "rad" if self.output == "position" else "rad/s"
        nan = np.full_like(self.t, np.nan)
        (self.line_r,) = ax_y.plot(self.t, nan, "k--", lw=1, label="reference")
        (self.line_y,) = ax_y.plot(self.t, nan, lw=2,
                                   label=f"{self.output} (simulated, continuous PID)")
        (self.line_cmp,) = ax_y.plot(self.t, nan, color="0.45", lw=1, alpha=0.8, visible=False,
                                     label="continuous PID (simulated, for comparison)")
        (self.line_rec,) = ax_y.plot([], [], color="C3", lw=1, label="recording",
                                     visible=False)
        if recording is not None:
            self.line_rec.set_data(np.asarray(recording[0], float),
                                   np.asarray(recording[1], float))
        (self.line_u,) = ax_u.plot(self.t, nan, color="C2", lw=1.5, label="voltage u")
        ax_u.axhspan(-self.u_limit, self.u_limit, color="C2", alpha=0.08,
                     label=f"±{self.u_limit:g} V")
        for sign in (-1, 1):
            ax_u.axhline(sign * self.u_limit, color="C2", ls=":", lw=1)
        ax_y.set_ylabel(f"{self.output} ({unit})")
        ax_u.set_ylabel("voltage (V)")
        ax_u.set_xlabel("time (s)")
        ax_u.legend(loc="upper right")
        for ax in (ax_y, ax_u):
            ax.grid(True, alpha=0.3)
        self.axes = (ax_y, ax_u)
        self._legend()
        self.view = FigureView(fig)

    def values(self) -> dict:
        """The current slider values."""
        return {key: slider.value for key, slider in self.sliders.items()}

    def update(self, **changes) -> dict:
        """Simulate at the slider values (with ``changes``), move the lines and the table.

        No redisplay: this is what a slider move costs before the figure is drawn.
        """
        values = {**self.values(), **changes}
        try:
            out = pid_tuner_update(self.plant, self.t, u_limit=self.u_limit,
                                   output=self.output, **values)
        except ValueError as err:     # values the loop cannot run, e.g. tt < ts digitally
            if not self.last:         # the starting values themselves: the caller's to fix
                raise
            self.info.value = (f"<pre>{html.escape(str(err))}\n"
                               "(the figure still shows the last values that ran)</pre>")
            return self.last
        res, comparison = out["result"], out["comparison"]
        self.line_r.set_ydata(res.r)
        self.line_y.set_ydata(res.y)
        self.line_u.set_ydata(res.u)
        self.line_cmp.set_visible(comparison is not None)
        if comparison is not None:
            self.line_cmp.set_ydata(comparison.y)
        label = f"{self.output} (simulated, {_LOOP_NAMES[bool(values['digital'])]} PID)"
        if self.line_y.get_label() != label:
            self.line_y.set_label(label)
            self._legend()
        for ax in self.axes:
            ax.relim(visible_only=True)
            ax.autoscale_view()
        self.info.value = f"<pre>{out['table']}</pre>"
        self.last = out
        return out

    def redraw(self) -> dict | None:
        """Update at the slider values and redraw the figure (skipped while values move)."""
        if self._hold:
            return None
        out = self.update()
        self.view.refresh()
        return out

    def set_values(self, **values) -> None:
        """Move several sliders at once, then redraw once."""
        self._hold = True
        try:
            for key, value in values.items():
                self.sliders[key].value = value
        finally:
            self._hold = False
        self.redraw()

    def reset(self) -> None:
        """Put every slider back to its starting value."""
        self.set_values(**self.initial)
        self.status.value = ""

    def autotune(self) -> None:
        """Run :func:`motorlib.autotune` from the current values and move the sliders."""
        ctrl = self.last["ctrl"]
        res = autotune(self.plant, ctrl.with_(ki=max(ctrl.ki, 1e-3), kd=max(ctrl.kd, 1e-3)),
                       time_budget=self.autotune_budget, output=self.output)
        self.set_values(kp=res.ctrl.kp, ki=res.ctrl.ki, kd=res.ctrl.kd)
        self.status.value = (f"autotune: ITAE {res.initial_cost:.3g} -> {res.cost:.3g} in "
                             f"{res.n_evals} simulations ({res.stopped_by})")

    def _legend(self) -> None:
        """Legend of the visible lines only (the recording appears when overlaid)."""
        lines = [line for line in (self.line_r, self.line_y, self.line_cmp, self.line_rec)
                 if line.get_visible()]
        self.axes[0].legend(handles=lines, loc="upper right")

    def overlay(self, show: bool) -> None:
        """Show or hide the lab recording."""
        self.line_rec.set_visible(bool(show))
        self._legend()
        self.view.refresh()

    def widget(self) -> w.Widget:
        """The whole tuner as one widget."""
        s = self.sliders
        gains = w.VBox([s[k] for k in ("kp", "ki", "kd", "tf", "bsp", "bsd")])
        loop = w.VBox([s[k] for k in ("saturation", "antiwindup", "reference", "amplitude",
                                      "frequency", "digital")])
        buttons = w.HBox([self.reset_button, self.autotune_button, self.overlay_button])
        return w.VBox([w.HBox([gains, loop, self.info]), buttons, self.status,
                       self.view.output])

    def show(self) -> None:
        """Display the tuner in the notebook."""
        display(self.widget())

