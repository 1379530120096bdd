# SPDX-License-Identifier: Apache-2.0
"""A synthetic 'measured' run made with the model itself at known "true" parameters (TRUE):
a varying feed (two feeds, accelerations, a reversal), a band-limited random axial force on a
constant one, recorded at other rates than the model's, with a time offset, a sensor delay and
noise. The twin tests fit it, and examples/make_sample_data.py ships it as the sample
measured run (a CSV table and a sensor bag)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ballscrew_ros.operating_point import DEFAULT_POSITION, Load
from ballscrew_ros.params import load_params
from ballscrew_ros.session import AxisCommand, Samples, Session, default_limits
from ballscrew_ros.solvers.backend import DEFAULT_BACKEND

if TYPE_CHECKING:  # rosbags names its message protocol for type checkers only
    from rosbags.typesys.store import MsgType

TRUE = {"preload.axial_preload": 2000.0, "damping.zeta": 0.03, "contact.stiffness_scale": 0.85}
DT = 1e-5
PERIOD = 1e-4  # the model's output period [s]
DURATION = 1.2  # [s]
T0 = 3.7  # the log's clock at the start [s]
ACCEL_DELAY = 2.5e-3  # the accelerometer's latency [s]
ACCEL_RATE = 8000.0  # [Hz]
TABLE_RATE = 2000.0  # position and force in the CSV [Hz]
F_MEAN = 500.0  # [N]
F_BAND = (60.0, 1500.0)
F_RMS = 250.0  # [N]


def feed(t: np.ndarray) -> np.ndarray:
    """Feed velocity [m/s]: 0.04 m/s, up to 0.08, then a reversal to −0.05 (smooth ramps)."""

    def step(t0: float, width: float) -> np.ndarray:
        return 0.5 * (1 - np.cos(np.pi * np.clip((t - t0) / width, 0.0, 1.0)))

    return 0.04 + 0.04 * step(0.3, 0.04) - 0.13 * step(0.7, 0.06)


def position(t: np.ndarray) -> np.ndarray:
    """∫feed dt from 0 [m] (fine trapezoid, exact enough at 1e-10 m)."""
    fine = np.linspace(0.0, DURATION + 0.01, 200_001)
    x = np.concatenate([[0.0], np.cumsum(0.5 * (feed(fine)[1:] + feed(fine)[:-1]) * np.diff(fine))])
    on_t: np.ndarray = np.interp(t, fine, x)
    return on_t


@dataclass(frozen=True)
class Multisine:
    """A band-limited random force: many sinusoids with random phases, analytic at any t."""

    f: np.ndarray
    amp: np.ndarray
    phase: np.ndarray

    def __call__(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        out = np.full(t.shape, F_MEAN)
        for fk, ak, pk in zip(self.f, self.amp, self.phase):
            out += ak * np.sin(2 * math.pi * fk * t + pk)
        return out


def random_force(seed: int = 7) -> Multisine:
    rng = np.random.default_rng(seed)
    f = np.arange(F_BAND[0], F_BAND[1], 1.7)
    amp = np.full(f.size, F_RMS * math.sqrt(2.0 / f.size))
    return Multisine(f, amp, rng.uniform(0, 2 * math.pi, f.size))


@dataclass(frozen=True)
class TrueRun:
    t: np.ndarray  # model time of each output row [s], from 0
    accel: np.ndarray  # a_feed + a_z_w [m/s²]
    force: Multisine


def true_run(position_xi: float = DEFAULT_POSITION) -> TrueRun:
    """The model with the true parameters, driven period by period (the servo follows the
    feed exactly), the force held over each period at its mid-point value. Written out here,
    not through analysis/twin.py's driver, which it is the independent truth for."""
    params = load_params(overrides={**TRUE, "integrator.dt": DT})
    force = random_force()
    n = int(round(DURATION / PERIOD))
    grid = PERIOD * np.arange(n + 1)
    v = feed(grid)
    f_mid = force(grid[:-1] + PERIOD / 2)
    s = Session(
        params,
        position=position_xi,
        output_period=PERIOD,
        backend=DEFAULT_BACKEND,
        limits=default_limits(params, max_speed=1.0, max_acceleration=50.0),
        command=AxisCommand(feed_velocity=float(v[0]), load=Load.axial(float(f_mid[0]))),
    )
    rows = []
    for k in range(n):
        s.set_command(AxisCommand(feed_velocity=float(v[k + 1]), load=Load.axial(float(f_mid[k]))))
        rows.append(s.advance(1))
    out = Samples.concat(rows)
    return TrueRun(t=grid[1:], accel=out.feed_acceleration + out.a[:, 2], force=force)


def accel_record(run: TrueRun, noise: float = 0.05, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """The accelerometer: resampled to ACCEL_RATE, noisy (share of its RMS), on the log's
    clock and ACCEL_DELAY late (its sample at model time t carries the log time T0 + t + D)."""
    import scipy.signal

    rng = np.random.default_rng(seed)
    a = scipy.signal.resample_poly(run.accel, int(ACCEL_RATE / 400), int(1 / PERIOD / 400))
    a = a + rng.normal(0.0, noise * np.std(a), a.size)
    return T0 + ACCEL_DELAY + run.t[0] + np.arange(a.size) / ACCEL_RATE, a


def table(run: TrueRun) -> dict[str, np.ndarray]:
    """One time base (the accelerometer's): time, accel [g], position [mm], force [N]."""
    t, a = accel_record(run)
    model_t = t - T0
    keep = model_t <= DURATION
    t, a, model_t = t[keep], a[keep], model_t[keep]
    return {
        "time": t,
        "acc_g": a / 9.80665,
        "pos_mm": 1e3 * position(model_t),
        "force_n": run.force(model_t),
    }


def topic_series(
    run: TrueRun, position_rate: float = 1000.0, force_rate: float = 4000.0
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Each channel at its own rate: accel [m/s²], position [m], force [N]."""
    t_p = np.arange(int(DURATION * position_rate) + 1) / position_rate
    t_f = np.arange(int(DURATION * force_rate) + 1) / force_rate
    return {
        "accel": accel_record(run),
        "position": (T0 + t_p, position(t_p)),
        "force": (T0 + t_f, run.force(t_f)),
    }


def write_table(path: Path, tab: dict[str, np.ndarray]) -> Path:
    """A :func:`table` as CSV: a header of its column names, one row per sample."""
    np.savetxt(
        path,
        np.column_stack(list(tab.values())),
        delimiter=",",
        header=",".join(tab),
        comments="",
        fmt="%.12g",
    )
    return path


def _stamp(types: dict[str, type[MsgType]], t: float) -> MsgType:
    ns = int(round(t * 1e9))
    return types["std_msgs/msg/Header"](
        stamp=types["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
        frame_id="worktable",
    )


def write_bag(bag: Path, series: dict[str, tuple[np.ndarray, np.ndarray]]) -> Path:
    """:func:`topic_series` as a bag (the project's writer), each message stamped and logged on
    the log's clock: /worktable/imu (Imu, z), /joint_states (JointState position[0] [m]),
    /table/wrench (WrenchStamped force z [N]), and an empty /empty/wrench topic."""
    from rosbags.typesys import Stores, get_typestore

    from ballscrew_ros.bag.writer import BagWriter

    store = get_typestore(Stores.ROS2_KILTED)
    types = store.types
    vec = types["geometry_msgs/msg/Vector3"]
    with BagWriter(bag) as writer:
        for topic, msgtype in (
            ("/worktable/imu", "sensor_msgs/msg/Imu"),
            ("/joint_states", "sensor_msgs/msg/JointState"),
            ("/table/wrench", "geometry_msgs/msg/WrenchStamped"),
            ("/empty/wrench", "geometry_msgs/msg/WrenchStamped"),
        ):
            writer.add_topic(topic, msgtype)
        messages = []
        for t, a in zip(*series["accel"]):
            msg = types["sensor_msgs/msg/Imu"](
                header=_stamp(types, t),
                orientation=types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
                orientation_covariance=np.zeros(9),
                angular_velocity=vec(x=0.0, y=0.0, z=0.0),
                angular_velocity_covariance=np.zeros(9),
                linear_acceleration=vec(x=0.0, y=0.0, z=float(a)),
                linear_acceleration_covariance=np.zeros(9),
            )
            messages.append((t, "/worktable/imu", "sensor_msgs/msg/Imu", msg))
        for t, x in zip(*series["position"]):
            msg = types["sensor_msgs/msg/JointState"](
                header=_stamp(types, t),
                name=["table"],
                position=np.array([x]),
                velocity=np.array([]),
                effort=np.array([]),
            )
            messages.append((t, "/joint_states", "sensor_msgs/msg/JointState", msg))
        for t, f in zip(*series["force"]):
            msg = types["geometry_msgs/msg/WrenchStamped"](
                header=_stamp(types, t),
                wrench=types["geometry_msgs/msg/Wrench"](
                    force=vec(x=0.0, y=0.0, z=float(f)), torque=vec(x=0.0, y=0.0, z=0.0)
                ),
            )
            messages.append((t, "/table/wrench", "geometry_msgs/msg/WrenchStamped", msg))
        for t, topic, msgtype, msg in sorted(messages, key=lambda m: m[0]):
            writer.write(topic, store.serialize_cdr(msg, msgtype), int(round(t * 1e9)))
    return bag
