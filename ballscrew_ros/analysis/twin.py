# SPDX-License-Identifier: Apache-2.0
"""The twin of a measured run: the model driven by the measured feed motion and force, and its
response compared with the measured acceleration, per segment of constant feed and over the
whole run (alignment and lag, spectra, envelope, NRMSE/correlation, FRF, orders), with the
parameters identified from the run when asked.

twin.json (``schema: ballscrew_ros.twin/1``; SI units, NaN → null)::

    schema, source, params_source, rate_hz, dt_s, position_xi, motion_from, t_start_s, t_end_s,
    lag_s, lag_samples,
    segments: [{t_start, t_end, feed_m_s, feed_mm_min, measured_rms, simulated_rms, nrmse,
                correlation, ball_passage_hz, spectral_distance_db, resolution_hz,
                characteristic_lines (as metrics.json's, roles measured, simulated) | null,
                metrics: {measured: ENTRY, simulated: ENTRY, comparison: COMPARISON}}],
    metrics: {measured: ENTRY, simulated: ENTRY (as metrics.json's channels),
              comparison: {lag_s, lag_samples, overlap_s, nrmse, correlation,
                           spectral_distance_db, distance_band_hz},
              frf: {measured: FRF, simulated: FRF} | null (FRF as metrics.json's frf),
              orders: {predicted_ball_passage_order, harmonics_orders, channels:
                       {measured, simulated: as metrics.json's orders}} | null},
    fit: {parameter key: {value, sigma, start}} | null, fit_band_hz, fit_rms_log_residual,
    static_fit: {source, rows, rms_um, correlation, contact.stiffness_scale: {value, sigma,
                 start}, preload key: {value, sigma, start}, axial_preload_n,
                 interference_m} | null  (the load–deflection test fitted first),
    motor_torque: {...} | null (motor_channel.motor_entry),
    params_file: the fitted parameter file in the folder (only when anything was fitted)

Each segment is analysed as ``ballscrew-compare`` analyses a record (spectra, envelope spectra,
the ball-passage line predicted at the segment's feed, NRMSE, correlation, spectral distance),
with the run's lag, at a bin width no finer than the segment allows (three half-overlapping
Welch windows: 2/duration).

The lag is how far the simulated record is delayed to match the measured one (a positive lag:
the measured acceleration arrives later than the motion and force that caused it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ballscrew_ros.analysis import identify, metrics, orders, signals, static_fit
from ballscrew_ros.analysis.calibrate import axial_mode
from ballscrew_ros.analysis.fitting import Fitted, fit_slip
from ballscrew_ros.analysis.identify import FrfFit
from ballscrew_ros.analysis.measured_run import MeasuredRun
from ballscrew_ros.analysis.metrics import AnalysisOptions, ChannelAnalysis, Comparison
from ballscrew_ros.analysis.motion import Segment, constant_feed_segments, speed_bounds
from ballscrew_ros.analysis.motor_channel import (
    FRICTION_KEYS,
    MotorComparison,
    check_servo,
    compare_motor,
    fit_friction,
    measured_torque,
    motor_entry,
)
from ballscrew_ros.analysis.signals import AnalysisError, FrequencyResponse
from ballscrew_ros.analysis.static_fit import LoadTest, StaticFit
from ballscrew_ros.axis.cascade import CascadeSettings
from ballscrew_ros.node_settings import drive_period, node_defaults
from ballscrew_ros.operating_point import DEFAULT_POSITION, Load
from ballscrew_ros.params import PRELOAD_FORMS, ModelParams
from ballscrew_ros.session import AxisCommand, Samples, Session, default_limits
from ballscrew_ros.solvers.backend import DEFAULT_BACKEND
from ballscrew_ros.units import feed_to_mm_min

SCHEMA = "ballscrew_ros.twin/1"
#: the default order bin: this many over the screw revolutions of the run (Welch averages)
ORDER_BINS_PER_RECORD = 4.0
#: the servo's limits are set this far above the measured motion's (it must follow, not limit)
LIMIT_MARGIN = 2.0
#: the measured force is low-passed to this share of the simulated rate before it is held
FORCE_BAND_SHARE = 0.4


@dataclass(frozen=True)
class TwinSettings:
    position: float = DEFAULT_POSITION  # ξ at the log's position zero
    rate: float | None = None  # output (analysis) rate [Hz]; None: the accel's
    backend: str = DEFAULT_BACKEND
    max_lag: float = 0.05  # [s]
    options: AnalysisOptions = AnalysisOptions(resolution=2.0)
    frf_band: tuple[float, float] | None = None
    order_resolution: float | None = None  # [orders]; None: ORDER_BINS_PER_RECORD over the run
    fit: tuple[str, ...] = ()  # parameter keys
    static_test: LoadTest | None = None  # fitted first: stiffness scale and preload
    #: the drive's cascade servo in drive.model = servo (None: the node's servo.*)
    cascade: CascadeSettings | None = None


@dataclass(frozen=True)
class SimulatedRun:
    """The model's response on the twin's time base t [s] (the measured clock)."""

    t: np.ndarray
    accel: np.ndarray  # what a worktable accelerometer reads: a_feed + a_z_w [m/s²]
    force: np.ndarray  # axial force applied [N]
    feed_velocity: np.ndarray
    nut_xi: np.ndarray
    samples: Samples


def output_period(dt: float, rate: float) -> float:
    """The largest whole multiple of dt (a Newmark step or a drive cycle) not longer than
    1/rate (at least dt)."""
    return dt * max(1, int(math.floor(1.0 / (rate * dt) + 1e-9)))


def simulate(params: ModelParams, run: MeasuredRun, settings: TwinSettings) -> SimulatedRun:
    """Session driven offline: each output period the feed velocity target is the measured
    velocity at the period's end (the servo then holds exactly that acceleration) and the axial
    force is the measured one at the period's middle."""
    # whole drive cycles in servo mode (every output period holds them whole)
    period = output_period(drive_period(params, settings.cascade), settings.rate or run.accel.rate)
    mo = run.motion
    n = int(math.floor((mo.t[-1] - mo.t[0]) / period + 1e-9))
    if n < 16:
        raise AnalysisError(f"the motion lasts {mo.t[-1] - mo.t[0]:.4g} s: too short to simulate")
    grid = mo.t[0] + period * np.arange(n + 1)
    velocity = np.interp(grid, mo.t, mo.velocity)
    if run.force is not None:
        f_sig = run.force
        f_vals = f_sig.values
        cut = FORCE_BAND_SHARE / period
        if cut < f_sig.rate / 2:
            f_vals = signals.bandpass(f_vals, f_sig.rate, (0.0, cut))
        force = np.interp(grid[:-1] + period / 2, f_sig.times, f_vals)
    else:
        force = np.zeros(n)
    length = params.geometry.screw_length
    start = settings.position + float(np.interp(grid[0], mo.t, mo.position)) / length
    v_max, a_max = speed_bounds(mo)
    node = node_defaults()  # at least the node's limits (config/feed_axis.yaml)
    limits = default_limits(
        params,
        max_speed=max(node["limits.max_speed"], LIMIT_MARGIN * v_max),
        max_acceleration=max(node["limits.max_acceleration"], LIMIT_MARGIN * a_max),
    )
    travel = start * length + (mo.position - float(np.interp(grid[0], mo.t, mo.position)))
    if travel.min() < limits.travel_min or travel.max() > limits.travel_max:
        raise AnalysisError(
            f"the measured motion takes the nut to {travel.min() / length:.3f}–"
            f"{travel.max() / length:.3f} of the screw from ξ = {start:.3f}, beyond the soft "
            f"travel limits ({limits.travel_min / length:.3f}–{limits.travel_max / length:.3f});"
            " give --position"
        )
    session = Session(
        params,
        position=start,
        output_period=period,
        limits=limits,
        backend=settings.backend,
        cascade=settings.cascade,
        command=AxisCommand(feed_velocity=float(velocity[0]), load=Load.axial(float(force[0]))),
    )
    rows = []
    for k in range(n):
        session.set_command(
            AxisCommand(feed_velocity=float(velocity[k + 1]), load=Load.axial(float(force[k])))
        )
        rows.append(session.advance(1))
    out = Samples.concat(rows)
    return SimulatedRun(
        t=grid[1:],
        accel=out.feed_acceleration + out.a[:, 2],
        force=out.external_force[:, 2],
        feed_velocity=out.feed_velocity,
        nut_xi=out.nut_position / length,
        samples=out,
    )


def on_grid(sig_values: np.ndarray, sig_rate: float, sig_start: float, t: np.ndarray) -> np.ndarray:
    """A channel brought onto the times t: resampled (anti-aliased) to their rate, then
    interpolated for the fractional offset."""
    rate = (t.size - 1) / (t[-1] - t[0])
    x = signals.resample(sig_values, sig_rate, rate)
    fs = signals.resampled_rate(sig_rate, rate)
    on_t: np.ndarray = np.interp(t, sig_start + np.arange(x.size) / fs, x)
    return on_t


#: Welch windows (half-overlapping) a segment's spectra average at least
SEGMENT_WINDOWS = 3


@dataclass(frozen=True)
class SegmentResult:
    """One segment of constant feed, measured and simulated (shifted by the run's lag)."""

    segment: Segment
    options: AnalysisOptions  # the run's, with bin widths the segment's length allows
    measured: ChannelAnalysis
    simulated: ChannelAnalysis
    comparison: Comparison | None  # None: a record constant over the segment
    lines: metrics.CharacteristicLines | None  # the screw's lines at its feed (None: 0)

    # the comparison's figures, NaN where the segment has none (a record constant over it)
    @property
    def nrmse(self) -> float:
        return self.comparison.nrmse if self.comparison else math.nan

    @property
    def correlation(self) -> float:
        return self.comparison.correlation if self.comparison else math.nan

    @property
    def spectral_distance_db(self) -> float:
        return self.comparison.spectral_distance_db if self.comparison else math.nan

    @property
    def ball_passage_hz(self) -> float:
        """The ball-passage line predicted at the segment's feed (0: no feed)."""
        passage = self.measured.passage
        return passage.predicted_hz if passage is not None else 0.0


def _segment_options(opts: AnalysisOptions, n: int, rate: float) -> AnalysisOptions:
    """The run's options with bin widths no finer than SEGMENT_WINDOWS windows of n samples."""
    floor = (SEGMENT_WINDOWS + 1) / 2 * rate / n
    return replace(
        opts,
        resolution=max(opts.resolution, floor),
        envelope_resolution=max(opts.envelope_bin, floor),
    )


@dataclass(frozen=True)
class TwinResult:
    run: MeasuredRun
    sim: SimulatedRun
    rate: float
    measured: ChannelAnalysis
    simulated: ChannelAnalysis
    comparison: Comparison
    segments: list[SegmentResult]
    frf_measured: FrequencyResponse | None
    frf_simulated: FrequencyResponse | None
    orders_measured: orders.OrderAnalysis | None
    orders_simulated: orders.OrderAnalysis | None
    predicted_order: float
    measured_force: np.ndarray | None  # on the twin's time base [N]
    fit: FrfFit | None
    fitted: list[Fitted]
    static: StaticFit | None
    params: ModelParams
    #: the measured motor torque against the drive's (a motor channel given; servo mode)
    motor: MotorComparison | None = None

    @property
    def overlap(self) -> float:
        """The aligned overlap of the measured and the simulated record [s]."""
        return self.comparison.alignment.reference.size / self.rate


def identify_parameters(
    params: ModelParams, run: MeasuredRun, settings: TwinSettings
) -> tuple[ModelParams, FrfFit | None, list[Fitted]]:
    """Fit the keys of settings.fit from the measured run alone (the FRF by the linearised
    model; the motor friction by the measured motor torque; the slip by the envelope order):
    the fitted parameters, the FRF fit, the values."""
    keys = [k for k in settings.fit if k not in FRICTION_KEYS]
    friction = [k for k in settings.fit if k in FRICTION_KEYS]
    if not keys and not friction:
        return params, None, []
    if "contact.slip_factor" in keys:
        keys.remove("contact.slip_factor")
        slip_wanted = True
    else:
        slip_wanted = False
    fitted: list[Fitted] = []
    frf_fit = None
    rate = run.accel.rate
    if keys:
        if run.force is None:
            raise AnalysisError(
                "--fit " + ",".join(keys) + " needs the measured force "
                "(--force-col / --force-topic)"
            )
        t = run.accel.times
        t = t[(t >= run.start) & (t <= run.end)]
        force = on_grid(run.force.values, run.force.rate, run.force.start_time, t)
        accel = np.interp(t, run.accel.times, run.accel.values)
        frf = signals.frf_h1(
            force - force.mean(), accel - accel.mean(), rate, settings.options.resolution
        )
        xi_mean = (
            settings.position + float(np.mean(run.motion.position)) / params.geometry.screw_length
        )
        model_hz = axial_mode(params, xi_mean, float(np.mean(force))).frequency_hz
        band = identify.fit_band(frf, settings.frf_band, model_hz, 0.45 * rate)
        frf_fit = identify.fit_frf(params, keys, frf, band, xi_mean, float(np.mean(force)))
        first = params.replace({v.key: v.value for v in frf_fit.values})
        # the linearised model sees the nonlinear one with a bias (vibration about the mean
        # state, ball passage, travel): fit it to the twin's own FRF at the first values and
        # take the difference off, in the logarithms (one correction: the bias varies slowly)
        sim = simulate(first, run, settings)
        sim_rate = 1.0 / (sim.t[1] - sim.t[0])
        frf_sim = signals.frf_h1(
            sim.force - sim.force.mean(),
            sim.accel - sim.accel.mean(),
            sim_rate,
            settings.options.resolution,
        )
        seen = identify.fit_frf(first, keys, frf_sim, band, xi_mean, float(np.mean(force)))
        corrected = []
        for v, w in zip(frf_fit.values, seen.values):
            value = v.value * v.value / w.value
            corrected.append(
                replace(
                    v, value=value, sigma=math.hypot(v.sigma / v.value, w.sigma / w.value) * value
                )
            )
        frf_fit = replace(frf_fit, values=corrected)
        fitted += corrected
        params = params.replace({v.key: v.value for v in corrected})
    if friction:
        fitted += _friction_fit(params, run, settings, friction)
        params = params.replace({v.key: v.value for v in fitted[-len(friction) :]})
    if slip_wanted:
        analysis, predicted = _orders(
            run.accel.values, run.accel.times, rate, run, params, settings
        )
        # a match without a line (order None) is what a log where it is not visible gives
        line = analysis.passage.order if analysis.passage is not None else None
        if line is None:
            raise AnalysisError(
                "--fit slip: no ball-passage line in the envelope order "
                "spectrum near the predicted order (not visible in this log)"
            )
        # one line, its σ the order bin over √12 (a uniform error within the bin)
        fitted.append(
            fit_slip(
                params.contact.slip_factor,
                [predicted],
                [line],
                [analysis.envelope.resolution / math.sqrt(12.0)],
            ).slip
        )
        params = params.replace({"contact.slip_factor": fitted[-1].value})
    return params, frf_fit, fitted


def _friction_fit(
    params: ModelParams, run: MeasuredRun, settings: TwinSettings, keys: list[str]
) -> list[Fitted]:
    """The motor friction terms ``keys`` from the measured motor torque: the twin run once with
    them 0, and what the measured torque has beyond that run's fitted on their regressors at
    its motor speed (motor_channel.fit_friction), over the segments of constant feed only:
    while the feed changes, the inertia torque of the twin's filtered motion differs from the
    measured one's by far more than the friction (5 N·m against 0.3 N·m in a 50 ms ramp)."""
    if run.motor is None:
        raise AnalysisError(
            f"--fit {','.join(keys)} needs a measured motor torque or current "
            "(--torque-col / --torque-topic)"
        )
    check_servo(params)
    sim = simulate(params.replace(dict.fromkeys(keys, 0.0)), run, settings)
    steady = np.zeros(sim.t.size, bool)
    for seg in constant_feed_segments(run.motion):
        steady |= (sim.t >= seg.t_start) & (sim.t <= seg.t_end)
    residual = measured_torque(run.motor, params, sim.t) - sim.samples.motor_torque
    return fit_friction(keys, params, sim.samples.motor_velocity[steady], residual[steady])


def _orders(
    x: np.ndarray,
    t: np.ndarray,
    rate: float,
    run: MeasuredRun,
    params: ModelParams,
    settings: TwinSettings,
) -> tuple[orders.OrderAnalysis, float]:
    lead = params.geometry.lead
    v = np.interp(t, run.motion.t, run.motion.velocity)
    angle = orders.screw_angle(t, v, lead)
    predicted = orders.screw_passage_order(params)
    revolutions = float(angle[-1]) / (2 * math.pi)
    analysis = orders.analyse_orders(
        x - np.mean(x),
        angle,
        rate,
        resolution=settings.order_resolution or ORDER_BINS_PER_RECORD / max(revolutions, 1e-9),
        samples_per_rev=orders.samples_per_rev_for(rate, float(np.max(np.abs(v))) / lead),
        n_peaks=settings.options.n_peaks,
        predicted=predicted,
        window=settings.options.passage_window,
        envelope_band=settings.options.envelope_band,
    )
    return analysis, predicted


def static_first(params: ModelParams, test: LoadTest) -> tuple[ModelParams, StaticFit]:
    """contact.stiffness_scale and the preload from a load–deflection test (static_fit), the
    preload in the form the parameters give it: the parameters with them, and the fit."""
    preload_as = "force" if params.preload.axial_preload is not None else "interference"
    fit = static_fit.fit_static(params, test, preload_as)
    return params.replace(_flat(fit.params_tree())), fit


def _flat(tree: dict[str, dict[str, float]]) -> dict[str, float]:
    return {f"{g}.{k}": v for g, values in tree.items() for k, v in values.items()}


def fitted_tree(result: TwinResult) -> dict[str, dict[str, float]]:
    """The partial parameter tree of everything fitted (the static test's values, then the
    run's, which win; one preload form: the last fitted)."""
    tree: dict[str, dict[str, float]] = result.static.params_tree() if result.static else {}
    for v in result.fitted:
        group, key = v.key.split(".")
        if group == "preload" and key in PRELOAD_FORMS:
            tree.pop("preload", None)
        tree.setdefault(group, {})[key] = v.value
    return tree


def run_twin(params: ModelParams, run: MeasuredRun, settings: TwinSettings) -> TwinResult:
    """Fit the static test (when given), identify from the run (when asked), simulate with the
    resulting parameters, and compare."""
    if run.motor is not None:
        check_servo(params)
    static = None
    if settings.static_test is not None:
        params, static = static_first(params, settings.static_test)
    params, frf_fit, fitted = identify_parameters(params, run, settings)
    sim = simulate(params, run, settings)
    rate = 1.0 / (sim.t[1] - sim.t[0])
    meas = on_grid(run.accel.values, run.accel.rate, run.accel.start_time, sim.t)
    opts = settings.options
    prediction = None
    channels = [
        metrics.analyse_channel(
            role,
            x - np.mean(x),
            rate,
            name=name,
            source=source,
            source_units=units,
            rate_in=rate_in,
            options=opts,
            prediction=prediction,
        )
        for role, x, name, source, units, rate_in in (
            ("measured", meas, run.accel.name, run.source, run.accel.source_units, run.accel.rate),
            ("simulated", sim.accel, "a_feed+a_z_w", "twin", "m/s2", rate),
        )
    ]
    comparison = metrics.compare_channels(channels[0], channels[1], opts, settings.max_lag)
    lag = comparison.alignment.lag_samples
    feeds = constant_feed_segments(run.motion)
    segments = [_segment(seg, channels, sim.t, lag, params, opts) for seg in feeds]
    motor = (
        compare_motor(run.motor, params, sim.t, sim.samples.motor_torque, feeds)
        if run.motor is not None
        else None
    )
    force_m = None
    frf_m = frf_s = None
    if run.force is not None:
        force_m = on_grid(run.force.values, run.force.rate, run.force.start_time, sim.t)
        frf_m = signals.frf_h1(force_m - force_m.mean(), channels[0].x, rate, opts.resolution)
        frf_s = signals.frf_h1(sim.force - sim.force.mean(), channels[1].x, rate, opts.resolution)
    om: orders.OrderAnalysis | None
    os_: orders.OrderAnalysis | None
    try:
        om, predicted = _orders(channels[0].x, sim.t, rate, run, params, settings)
        os_, _ = _orders(channels[1].x, sim.t, rate, run, params, settings)
    except AnalysisError:  # too few revolutions: no order analysis, said in the report
        om = os_ = None
        predicted = orders.screw_passage_order(params)
    return TwinResult(
        run=run,
        sim=sim,
        rate=rate,
        measured=channels[0],
        simulated=channels[1],
        comparison=comparison,
        segments=segments,
        frf_measured=frf_m,
        frf_simulated=frf_s,
        orders_measured=om,
        orders_simulated=os_,
        predicted_order=predicted,
        measured_force=force_m,
        fit=frf_fit,
        fitted=fitted,
        static=static,
        params=params,
        motor=motor,
    )


def _segment(
    seg: Segment,
    channels: list[ChannelAnalysis],
    t: np.ndarray,
    lag: int,
    params: ModelParams,
    opts: AnalysisOptions,
) -> SegmentResult:
    """One segment analysed and compared as a whole record is, the simulated record shifted by
    the run's lag (so the comparison aligns nothing itself: max_lag 0)."""
    measured, simulated = channels
    i = np.flatnonzero((t >= seg.t_start) & (t <= seg.t_end))
    i = i[(i - lag >= 0) & (i - lag < simulated.x.size)]
    seg_opts = _segment_options(opts, i.size, measured.rate)
    prediction = (
        metrics.screw_prediction(params, seg.feed_velocity) if seg.feed_velocity != 0 else None
    )
    parts = [
        metrics.analyse_channel(
            ch.role,
            x - x.mean(),
            ch.rate,
            name=ch.name,
            source=ch.source,
            source_units=ch.source_units,
            rate_in=ch.rate_in,
            options=seg_opts,
            prediction=prediction,
        )
        for ch, x in ((measured, measured.x[i]), (simulated, simulated.x[i - lag]))
    ]
    try:
        comparison = metrics.compare_channels(parts[0], parts[1], seg_opts, 0.0)
    except AnalysisError:  # a sensor that read a constant here: its figures are null
        comparison = None
    lines = (
        metrics.characteristic_lines(
            params,
            seg.feed_velocity,
            f"the segment's feed {feed_to_mm_min(seg.feed_velocity):g} mm/min",
            parts,
            seg_opts.passage_window,
        )
        if seg.feed_velocity != 0
        else None
    )
    return SegmentResult(
        segment=seg,
        options=seg_opts,
        measured=parts[0],
        simulated=parts[1],
        comparison=comparison,
        lines=lines,
    )


def _segment_entry(s: SegmentResult) -> dict[str, Any]:
    """One segment of twin.json: the figures of the table, then its metrics as metrics.json's."""
    c = s.comparison
    return {
        "t_start": s.segment.t_start,
        "t_end": s.segment.t_end,
        "feed_m_s": s.segment.feed_velocity,
        "feed_mm_min": feed_to_mm_min(s.segment.feed_velocity),
        "measured_rms": s.measured.stats.rms,
        "simulated_rms": s.simulated.stats.rms,
        "nrmse": s.nrmse,
        "correlation": s.correlation,
        "ball_passage_hz": s.ball_passage_hz,
        "spectral_distance_db": s.spectral_distance_db,
        "resolution_hz": s.options.resolution,
        "characteristic_lines": metrics.characteristic_entry(s.lines) if s.lines else None,
        "metrics": {
            "measured": metrics.channel_entry(s.measured, s.options),
            "simulated": metrics.channel_entry(s.simulated, s.options),
            "comparison": metrics.comparison_entry(c, s.measured.rate) if c else None,
        },
    }


@dataclass(frozen=True)
class TwinRun:
    """A finished twin run as its files tell it: the result, the settings it was made with,
    where the starting parameters came from, its folder and, when anything was fitted, the
    parameter file written there."""

    result: TwinResult
    settings: TwinSettings
    params_source: str  # the --params file, or "defaults"
    out: Path
    params_file: str | None = None

    @property
    def report_path(self) -> Path:
        return self.out / "report.md"


def frf_peaks(run: TwinRun) -> dict[str, dict[str, Any]] | None:
    """The main |H1| peak of the measured and of the simulated FRF, in the --frf-band or the
    fit's band (None without a measured force)."""
    result = run.result
    if result.frf_measured is None or result.frf_simulated is None:
        return None
    band = run.settings.frf_band or (result.fit.band if result.fit else None)
    return {
        "measured": metrics.frf_entry(metrics.frf_peak(result.frf_measured, band, "N")),
        "simulated": metrics.frf_entry(metrics.frf_peak(result.frf_simulated, band, "N")),
    }


def order_block(run: TwinRun) -> dict[str, Any] | None:
    """The order analysis of both channels (None: the run covers too few revolutions)."""
    result = run.result
    if result.orders_measured is None or result.orders_simulated is None:
        return None
    return {
        "predicted_ball_passage_order": result.predicted_order,
        "harmonics_orders": [
            k * result.predicted_order for k in range(1, run.settings.options.harmonics + 1)
        ],
        "channels": {
            "measured": orders.order_entry(result.orders_measured),
            "simulated": orders.order_entry(result.orders_simulated),
        },
    }


def twin_entry(run: TwinRun) -> dict[str, Any]:
    """The content of twin.json: the JSON form of the run, made only where it is written."""
    result, settings = run.result, run.settings
    opts = settings.options
    al = result.comparison.alignment
    entry = {
        "schema": SCHEMA,
        "source": result.run.source,
        "params_source": run.params_source,
        "rate_hz": result.rate,
        "dt_s": result.params.integrator.dt,
        "position_xi": settings.position,
        "motion_from": result.run.motion_from,
        "t_start_s": float(result.sim.t[0]),
        "t_end_s": float(result.sim.t[-1]),
        "lag_s": al.lag,
        "lag_samples": al.lag_samples,
        "segments": [_segment_entry(s) for s in result.segments],
        "metrics": {
            "measured": metrics.channel_entry(result.measured, opts),
            "simulated": metrics.channel_entry(result.simulated, opts),
            "comparison": metrics.comparison_entry(result.comparison, result.rate),
            "frf": frf_peaks(run),
            "orders": order_block(run),
        },
        "fit": {v.key: v.entry() for v in result.fitted} or None,
        "fit_band_hz": list(result.fit.band) if result.fit else None,
        "fit_rms_log_residual": result.fit.rms_log_residual if result.fit else None,
        "static_fit": _static_entry(result.static, settings.static_test),
        "motor_torque": motor_entry(result.motor) if result.motor is not None else None,
    }
    if run.params_file is not None:
        entry["params_file"] = run.params_file
    return entry


def _static_entry(fit: StaticFit | None, test: LoadTest | None) -> dict[str, Any] | None:
    if fit is None or test is None:
        return None
    return {
        "source": test.source,
        "rows": test.rows,
        "rms_um": fit.rms_um,
        "correlation": fit.correlation,
        fit.stiffness_scale.key: fit.stiffness_scale.entry(),
        fit.preload.key: fit.preload.entry(),
        "axial_preload_n": fit.axial_preload_n,
        "interference_m": fit.interference_m,
    }


def write_timeseries(path: Path, result: TwinResult) -> None:
    """The simulated run next to the measured one, on the same time base (CSV, SI units)."""
    cols = {
        "t": result.sim.t,
        "measured_accel": result.measured.x + 0.0,
        "simulated_accel": result.simulated.x,
        "feed_velocity": result.sim.feed_velocity,
        "nut_xi": result.sim.nut_xi,
        "force_applied": result.sim.force,
    }
    if result.measured_force is not None:
        cols["force_measured"] = result.measured_force
    header = ",".join(cols)
    np.savetxt(
        path,
        np.column_stack(list(cols.values())),
        delimiter=",",
        header=header,
        comments="# accelerations in m/s^2 (offset removed), velocity m/s, force N\n",
        fmt="%.10g",
    )
