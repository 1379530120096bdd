# SPDX-License-Identifier: Apache-2.0
"""The ``feed_axis`` node: the model as a real-time virtual CNC feed axis (a thin adapter on
:class:`~ballscrew_ros.session.Session`).

Two threads. The executor thread runs the services and parameter callbacks; they only put what
arrived into a lock-protected hand-over slot and return at once (no callback ever waits for the
simulation). The command subscriptions are in a callback group the executor leaves alone
(:class:`~ballscrew_ros.ros.rclpy_private.PolledGroup`): the simulation thread takes the
commands that arrived itself, so a stream of commands costs no executor wake-up and no GIL
hand-off per message (at 2 kHz of commands those cost the model a fifth of its real time). The
simulation thread takes the slot and the commands once per output period, applies them
(:class:`~ballscrew_ros.axis.driver.AxisDriver`; recording start/stop too, so only this thread
touches a recorder), advances the model one output period, publishes and records, then sleeps to
an absolute deadline on the monotonic clock (period / speed_factor apart; :mod:`~ballscrew_ros.
ros.pacer`, which can also pace several axes in one thread). When the model cannot
keep up, model time falls behind: no physics is skipped, the overrun is counted, and once the lag
exceeds ``max_lag`` the deadline is moved to now (no unbounded catch-up).

Time: a stamp is ``origin + model time``, with model time an integer number of ns (output periods
× the period). ``origin`` is the node clock (ROS time) when the first output period runs (the
model loaded and compiled, the node up), so at speed_factor 1 the stamps run with every other
node's clock; it is 0 with ``publish_clock`` or ``use_sim_time`` (stamps = model time = /clock).
Command stamps are checked against the same clock: fresh within command_max_age of origin +
model time when they are taken, or of the node clock then (a controller on ROS time is not
refused for the model's lag; ``Received.window``).
When the model falls behind, stamps stay origin + model time (no jump: stamp − origin is exact
model time, which replay and the bag's readers rely on) and the lag is reported:
``stamp_lag_s`` (ROS now − latest stamp) in /diagnostics, WARN past ``max_lag``, ERROR past
a second threshold (:func:`~ballscrew_ros.ros.report.stamp_lag_problem`), judged at
speed_factor 1 (at another the stamps leave ROS time by request).

Logging from the simulation thread is counted, not per event: rejected commands, limit hits and
lag are summarised at most once per ``WARN_PERIOD`` (rclpy's throttled logging costs ~0.3 ms a
call even when it prints nothing).
"""

from __future__ import annotations

import functools
import os
import threading
import time
import traceback
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import (
    AccelStamped,
    PointStamped,  # noqa: I001 (motion inputs, issue 10)
    PoseStamped,
    Twist,
    TwistStamped,
    Vector3Stamped,
    WrenchStamped,
)
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.qos_overriding_options import QoSOverridingOptions
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64, Float64MultiArray, String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from ballscrew_ros.axis import outputs as axis_outputs
from ballscrew_ros.axis.driver import (
    CMD_FORCE,
    CMD_POSITION,
    CMD_VEL,
    COMMAND_KINDS,
    JOINT_COMMANDS,
    JOINT_TRAJECTORY,
    AxisDriver,
    Handover,
    Received,
)
from ballscrew_ros.axis.session_factory import axis_session
from ballscrew_ros.axis.settings import Settings, Structure, runtime_settings, structure
from ballscrew_ros.bag import BagError
from ballscrew_ros.bag.writer import refuse_existing
from ballscrew_ros.node_settings import RUNTIME
from ballscrew_ros.params import ModelParams, to_dict
from ballscrew_ros.recording import LABEL, custom_data, label_json, record_topics
from ballscrew_ros.ros import cdr, convert, rclpy_private
from ballscrew_ros.ros.live_view import LiveView, LiveViewError
from ballscrew_ros.ros.pacer import Pacer
from ballscrew_ros.ros.parameters import (
    declare_model_parameters,
    declare_node_parameters,
    parameter_values,
    validate_change,
)
from ballscrew_ros.ros.recorder import ALREADY, STARTED, Recorder
from ballscrew_ros.ros.report import ERROR, AxisReport, preload_values, stamp_lag_problem
from ballscrew_ros.session import Samples
from ballscrew_ros.solvers.errors import ConvergenceError

#: commands kept in the hand-over slot between two output periods before the oldest are dropped
#: (and counted)
MAX_PENDING = 10000
#: commands taken from one input in one output period (4 kHz at 1 kHz output): the model's
#: period is bounded under a flood of valid commands, whose surplus waits in the subscription
#: queue and, once that is full, is lost there (and counted, by sequence numbers)
MAX_TAKEN = 4
#: wall-clock time between two looks at which inputs have a publisher and which outputs a
#: subscriber [s]: a new publisher's first commands, a new subscriber's first outputs wait up to
#: this long (after its discovery took longer); ten output periods at 1 kHz, and at most one
#: look per period of a model slower than that
SWEEP_PERIOD = 0.01
#: the outputs published only while they have a subscriber (every output period's topics; not
#: /diagnostics nor /clock, which commanders on sim time need before they subscribe to anything)
LAZY_ROLES = frozenset(
    (
        "accel",
        "imu",
        "deflection",
        "pose",
        "joint_states",
        "contact",
        "following_error",
        "servo_state",
    )
)
#: subscription depth of the command topics: 0.5 s of a 2 kHz stream while the simulation stalls
COMMAND_DEPTH = 1000
#: request queue of each service: a burst of parallel calls is answered, not dropped
SERVICE_DEPTH = 1000
#: the label's QoS: REP 2003's latched pattern, recording.LATCHED_QOS (what a bag records)
LABEL_QOS = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
WARN_PERIOD = 2.0  # s between two summaries of the same kind of warning
MAX_REASONS = 8  # distinct rejection reasons named in one summary (the rest are counted)
LIMIT_TEXT = {
    "speed": "speed limit (limits.max_speed) reached",
    "travel": "soft travel limit reached: decelerating to a stop",
    "timeout": "no fresh cmd_vel within command_timeout: ramping to 0 and holding",
}
#: a stopped model (ConvergenceError) looks for a ~/reset this often [s]
MODEL_ERROR_POLL = 0.05
#: exit code of the process whose simulation thread died (cli/axis.py): not 0, so a launch
#: file's ``respawn`` restarts the axis
EXIT_SIMULATION_FAILED = 3
#: ERROR reports in /diagnostics (one per diagnostics_period) before that exit is asked for
FAILURE_REPORTS = 3
#: the simulation thread counts as stalled when a period is this late [s, wall clock]
STALL_AFTER = 5.0
STOP = None  # a record operation: detach and finalize the recorder
#: a bag asked for before the first period is made with the origin this far ahead [s], and the
#: first period waits for it: making a bag takes up to ~0.1 s, which must not delay the stamps
OPEN_AHEAD = 0.25


@dataclass
class Taken:
    """What the simulation thread takes at one boundary: the driver's hand-over and the
    recording operations in call order (a Recorder to attach, or STOP)."""

    handover: Handover
    record: list[Recorder | None] = field(default_factory=list)


class Slot:
    """The lock-protected hand-over from the executor thread to the simulation thread."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._pending = Taken(Handover())
        self.dropped = 0

    def put(self, received: Received) -> None:
        with self._lock:
            pending = self._pending.handover.received
            pending.append(received)
            if len(pending) > MAX_PENDING:
                del pending[0]
                self.dropped += 1

    def put_settings(self, settings: Settings) -> None:
        with self._lock:
            self._pending.handover.settings = settings

    def put_reset(self) -> None:
        with self._lock:
            self._pending.handover.reset = True

    def put_record(self, op: Recorder | None) -> None:
        with self._lock:
            self._pending.record.append(op)

    def urgent(self) -> bool:
        """Settings, a reset or a recording operation wait (applied before the next deadline:
        at a slow speed_factor that may be far off). A read without the lock: a stale answer
        is corrected at the pacer's next look."""
        p = self._pending
        return p.handover.settings is not None or p.handover.reset or bool(p.record)

    def take(self) -> Taken:
        with self._lock:
            t, self._pending = self._pending, Taken(Handover())
        return t


class Throttle:
    """True at most once per ``period`` of the monotonic clock (a float compare per call)."""

    def __init__(self, period: float = WARN_PERIOD) -> None:
        self.period = period
        self._next = 0.0

    def due(self, now: float) -> bool:
        if now < self._next:
            return False
        self._next = now + self.period
        return True


class SequenceGaps:
    """Commands lost before the executor took them (a full subscription queue): gaps in each
    publisher's publication sequence numbers, where the middleware provides them."""

    def __init__(self) -> None:
        self._last: dict[bytes, int] = {}
        self.lost = 0

    def seen(self, info: dict[str, Any]) -> None:
        seq = info.get("publication_sequence_number")
        gid = info.get("publisher_gid")
        if not seq or gid is None:
            return
        key = bytes(gid["data"]) if isinstance(gid, dict) else bytes(gid)
        last = self._last.get(key)
        if last is not None and seq > last + 1:
            self.lost += seq - last - 1
        if last is None or seq > last:
            self._last[key] = seq


class FeedAxisNode(Node):
    """The virtual feed axis; :meth:`start` the simulation thread after construction and
    :meth:`stop` it (which finalizes a recording) before the context shuts down."""

    def __init__(self, name: str = "feed_axis", **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        values = declare_node_parameters(self)
        self.structure: Structure = structure(values)
        self.model_params: ModelParams = declare_model_parameters(self, values["model_params_file"])
        settings = runtime_settings(values)
        st = self.structure
        #: a new Session of this axis at the start of its run (prepare's compile run too)
        self._new_session = functools.partial(axis_session, st, self.model_params, values)
        session = self._new_session()
        #: the drive's cascade servo in drive.model = servo, else None
        self.cascade = session.cascade
        self.frames = axis_outputs.output_frames(st, self.model_params, self.cascade is not None)
        self.driver = AxisDriver(
            session,
            settings,
            st.frame_id,
            st.joint_name,
            self.frames.motor_joint,
            values["servo.stream_stop_after"],
        )
        #: ROS time [ns] of model time 0 (see the module docstring): 0 on /clock, else taken
        #: when the first output period runs (None until then)
        self.origin_ns: int | None = (
            0 if st.publish_clock or self.get_parameter("use_sim_time").value else None
        )
        ns = self.get_namespace().strip("/")
        #: what /diagnostics names the axis by: its joint (namespaced), so axes differ
        self.hardware_id = (
            st.joint_name
            if not ns or st.joint_name.startswith(f"{ns}/")
            else f"{ns}/{st.joint_name}"
        )
        self.report = AxisReport(
            torque_limit=(
                self.model_params.drive.torque_limit if self.cascade is not None else None
            )
        )
        self.slot = Slot()
        self.gaps = SequenceGaps()
        self.recorder: Recorder | None = None  # simulation thread: the bag being written
        #: finalizes the bags the simulation thread detached, one after another, in order
        self._finalizer = ThreadPoolExecutor(max_workers=1, thread_name_prefix="bag_finalize")
        self._recording: Recorder | None = None  # executor thread: started and not stopped
        #: why the last recording asked for could not start ('' once one does): a WARN
        self.record_failure = ""
        self._stop = threading.Event()
        self._pacer: Pacer | None = None  # the simulation thread, once started
        #: why the simulation thread stopped ('' while it runs); set by that thread as it dies
        self.failure = ""
        self._failure_reports = 0  # watchdog: ERROR reports sent about it
        self._on_fatal: list[Callable[[], Any]] = []  # called once the reports are out
        # the simulation thread's heartbeat: monotonic time of its last period and the next due
        self._beat = self._due = 0.0
        #: what the watchdog saw of another node of this full name ('' = none): a WARN
        self.namesake = ""
        self.thread_priority: int = values["thread_priority"]  # asked for (0: normal)
        self._finished = False  # the recording finalized (simulation thread)
        # pacing state of the simulation thread (begin_periods)
        self._deadline = self._last = self._next_diag = 0.0
        self._samples: Samples | None = None  # the last period's outputs
        self._periods = 0
        self._rejected = 0  # since the last rejection summary
        self._rejections: dict[str, int] = {}  # each reason (the first few) → count, likewise
        self._throttles = {k: Throttle() for k in ("rejected", "limit", "lag", "publish")}
        self._said_once: set[str] = set()
        #: monotonic times of the next look at the inputs' publishers, the outputs' subscribers
        self._next_sweep = self._next_listen = 0.0
        self._published: list[tuple[str, Any]] = []  # the inputs with a publisher then
        self._draining: list[tuple[str, Any]] = []  # no publisher: taken from once a sweep
        self._listened: set[str] = set()  # the output roles with a subscription then

        qos = QoSOverridingOptions.with_default_policies()
        outputs = {
            "pose": (PoseStamped, "worktable/pose"),
            "accel": (AccelStamped, "worktable/accel"),
            "imu": (Imu, "worktable/imu"),
            "deflection": (Vector3Stamped, "worktable/deflection"),
            "joint_states": (JointState, "joint_states"),
            "contact": (Float64MultiArray, "worktable/contact"),
            "following_error": (Float64, "worktable/following_error"),
        }
        if self.cascade is not None:  # the drive's own quantities (drive.model = servo)
            outputs["servo_state"] = (Float64MultiArray, "servo/state")
        self.publishers_by_role = {
            role: self.create_publisher(cls, topic, 10, qos_overriding_options=qos)
            for role, (cls, topic) in outputs.items()
        }
        self.publishers_by_role["diagnostics"] = self.create_publisher(
            DiagnosticArray, "/diagnostics", 10
        )
        if st.publish_clock:  # global by design: one /clock per ROS graph (see _clock_check)
            self.publishers_by_role["clock"] = self.create_publisher(
                Clock, "/clock", 10, qos_overriding_options=qos
            )
        self.topics = {role: pub.topic_name for role, pub in self.publishers_by_role.items()}
        # the imperfections in effect, latched (a late subscriber gets it), the label a bag has
        # in custom_data. Published once: the model.* parameters are read-only and a reset
        # restarts the same model, so nothing at run time changes the label
        self.label_publisher = self.create_publisher(String, f"~/{LABEL}", LABEL_QOS)
        self.label_publisher.publish(String(data=label_json(to_dict(self.model_params))))
        self.live = self._live_view(values["foxglove.address"], values["foxglove.port"])
        #: kind → the message class of its input
        self.command_inputs: dict[str, type] = {
            CMD_VEL: TwistStamped if st.cmd_vel_stamped else Twist,
            CMD_FORCE: WrenchStamped,
            CMD_POSITION: PointStamped,
            JOINT_COMMANDS: JointState,
            JOINT_TRAJECTORY: JointTrajectory,
        }
        #: kind → the ROS type name of its messages
        self.command_types = {
            kind: f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"
            for kind, cls in self.command_inputs.items()
        }
        group = rclpy_private.PolledGroup()
        #: (kind, subscription) of every command input, taken by the simulation thread
        self.command_subscriptions = [
            (
                kind,
                self.create_subscription(
                    msg_type,
                    kind,
                    lambda m, i, kind=kind: self._receive(kind, m, i),
                    COMMAND_DEPTH,
                    callback_group=group,
                    # the CDR bytes, read by the driver (Received.message) as replay reads the
                    # bag: rclpy's deserialization cost more (a JointState 41 µs against 25, a
                    # 10 000-point trajectory ~0.4 s against ~10 ms with numpy), dropped bytes
                    # that are not the message silently (rmw's take failed; now a rejection
                    # names them), and the bag records the bytes as they came
                    raw=True,
                ),
            )
            for kind, msg_type in self.command_inputs.items()
        ]
        self.command_topics = {kind: self.topic(kind) for kind in COMMAND_KINDS}
        service_qos = QoSProfile(depth=SERVICE_DEPTH)
        self.create_service(Trigger, "~/reset", self._on_reset, qos_profile=service_qos)
        self.create_service(
            Trigger, "~/record/start", self._on_record_start, qos_profile=service_qos
        )
        self.create_service(Trigger, "~/record/stop", self._on_record_stop, qos_profile=service_qos)
        # the watchdog runs in the executor: it reports a dead or stalled simulation thread,
        # which can no longer report itself
        self.create_timer(self.structure.diagnostics_period, self._watchdog)
        self.add_on_set_parameters_callback(self._check_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.context.on_shutdown(self._stop.set)
        if values["record.path"]:
            error = self.start_recording(values["record.path"])
            if error:  # the simulation goes on without a recording (and says so: WARN)
                self.get_logger().error(f"not recording: {error}")

    def prepare(self, cancelled: threading.Event) -> bool:
        """Compile the model before anything is published (numba caches the machine code, so
        this takes long on the first start only); False if ``cancelled`` was set meanwhile."""
        if self.driver.session.backend.name != "reference":
            self.get_logger().info("compiling the model (first start only) ...")
            t0 = time.monotonic()
            self._new_session().advance(1)  # a throwaway run: the axis' state is untouched
            self.get_logger().info(f"model ready in {time.monotonic() - t0:.1f} s")
        # rosbags builds its type store (~0.2 s) and each type's reader (15-65 ms) at their
        # first use: here, not on the simulation thread at the first command of each kind
        for kind, cls in self.command_inputs.items():
            Received(kind, serialize_message(cls()), 0, None, self.command_types[kind]).message()
        return not cancelled.is_set()

    # -- time ---------------------------------------------------------------------------------
    def stamp_ns(self, model_ns: int) -> int:
        """The stamp (ROS time) of model time ``model_ns``."""
        origin = self.origin_ns
        assert origin is not None  # taken before the first period (begin_periods)
        return origin + model_ns

    def now_ns(self) -> int:
        """Now on the stamps' clock: origin + model time (model time on /clock); before the
        first period, the node clock (the origin it is about to take). A command's stamp is
        fresh near it, so one stamped with the twin's own latest output stamp is fresh however
        far the model lags, and near the node clock (``Received.window``)."""
        origin = self.origin_ns
        if origin is None:
            return self.get_clock().now().nanoseconds
        return origin + self.driver.model_time_ns

    def _node_ns(self) -> int | None:
        """The node clock (ROS time) a command's stamp may also be fresh on; None on /clock."""
        return None if self.origin_ns == 0 else self.get_clock().now().nanoseconds

    def _take_origin(self) -> None:
        if self.origin_ns is None:
            self.origin_ns = self.get_clock().now().nanoseconds

    def topic(self, name: str) -> str:
        return self.resolve_topic_name(name)

    def _live_view(self, address: str, port: int) -> LiveView | None:
        """The Foxglove live view of the outputs (foxglove.port; 0 = none)."""
        if not port:
            return None
        try:
            live = LiveView(address, port, self.get_fully_qualified_name())
        except LiveViewError as exc:  # the simulation goes on without it
            self.get_logger().error(f"no live view: {exc}")
            return None
        topics = record_topics(self.topics, self.get_fully_qualified_name())
        for role, topic in self.topics.items():
            live.add_topic(topic, topics.types[role])
        self.get_logger().info(f"live view: ws://{address}:{live.port} (Foxglove)")
        return live

    # -- executor thread: put and return ------------------------------------------------------
    def _receive(self, kind: str, msg: Any, info: dict[str, Any] | None = None) -> None:
        """A command subscription's callback (with its MessageInfo, for the lost count), for an
        executor that runs callbacks whatever their group says (the events executor)."""
        if info is not None:
            self.gaps.seen(info)
        self.slot.put(Received(kind, msg, self.now_ns(), self._node_ns(), self.command_types[kind]))

    def _check_parameters(self, changes: list[Parameter[Any]]) -> SetParametersResult:
        # runs before rclpy's TimeSource callback (callbacks added later run first), so a
        # refused use_sim_time never reaches the clock
        sim_time = next((p for p in changes if p.name == "use_sim_time"), None)
        if sim_time is not None and sim_time.value != self.get_parameter("use_sim_time").value:
            return SetParametersResult(
                successful=False,
                reason=(
                    "use_sim_time is fixed at the start: it sets the clock of every stamp and "
                    "their origin (stamp_origin_ns); restart the node with -p use_sim_time:="
                    f"{str(sim_time.value).lower()}"
                ),
            )
        reason = validate_change(self, changes)
        if not reason and any(p.name in RUNTIME for p in changes):  # issue 16 D3
            values = {name: self.get_parameter(name).value for name in RUNTIME}
            values.update({p.name: p.value for p in changes if p.name in RUNTIME})
            reason = self.driver.cannot_stop(runtime_settings(values))
        return SetParametersResult(successful=not reason, reason=reason)

    def _apply_parameters(self, changes: list[Parameter[Any]]) -> None:
        if any(p.name in RUNTIME for p in changes):
            self.slot.put_settings(
                runtime_settings({name: self.get_parameter(name).value for name in RUNTIME})
            )

    def _on_reset(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.slot.put_reset()
        response.success = True
        response.message = (
            f"reset queued: the model restarts from its initial state at the "
            f"next output period (model time > {self.driver.model_time:.6f} s)"
        )
        return response

    def _on_record_start(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        path = self.get_parameter("record.path").value
        error = self.start_recording(path)
        res.success = not error
        # named from the path given, not from self._recording: the simulation thread clears
        # that when the bag fails to open at the first period, which may happen meanwhile
        res.message = error or STARTED.format(path=os.path.abspath(path))
        return res

    def _on_record_stop(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        rec = self._recording
        if rec is None:
            res.success, res.message = False, "not recording"
            return res
        self._recording = None
        self.slot.put_record(STOP)
        res.success = True
        res.message = (
            f"stopping: {rec.path} ends at the next output period and is finalized then "
            "(log line 'recording finalized')"
        )
        return res

    def start_recording(self, path: str) -> str:
        """Open a new bag at ``path`` and hand it to the simulation thread, which records from
        the next output period on; '' or the error (executor thread or before :meth:`start`)."""
        current = self._recording  # one that failed (disk full) may be replaced
        if current is not None and not current.error:
            return ALREADY.format(path=current.path)
        if not path:
            return "record.path is empty: set it to a bag directory that does not exist yet"
        names = {**self.topics, **self.command_topics, LABEL: self.label_publisher.topic_name}
        fqn = self.get_fully_qualified_name()
        topics = record_topics(names, fqn)
        info = custom_data(
            parameter_values(self),
            to_dict(self.model_params),
            self.driver.session.backend.name,
            fqn,
            topics,
        )
        try:
            refuse_existing(path)
            rec = Recorder(
                path,
                self.get_parameter("record.flush_period").value,
                topics,
                info,
                self.command_types[CMD_VEL],
            )
            if self.origin_ns is not None:  # else opened at the first period (_record_ops)
                # model time of the first recorded boundary: the one the simulation thread is
                # heading for (it attaches there)
                rec.open(self.driver.model_time_ns, self.origin_ns)
        except BagError as exc:
            self.record_failure = str(exc)
            return str(exc)
        # a failed recording (disk full) is finalized where it failed: the simulation thread
        # closes the bag it holds before it attaches this one
        self.record_failure = ""
        self._recording = rec
        self.slot.put_record(rec)
        self.get_logger().info(f"recording to {path}")
        return ""

    # -- simulation thread --------------------------------------------------------------------
    def start(self) -> None:
        """Start this axis' own simulation thread."""
        FeedAxisNode.start_together([self])

    @staticmethod
    def start_together(nodes: list[FeedAxisNode]) -> None:
        """Start one simulation thread for all ``nodes`` (``ballscrew-machine --one-process``),
        at the highest thread_priority of theirs."""
        pacer = Pacer(nodes, max(node.thread_priority for node in nodes))
        for node in nodes:
            # the watchdog counts a stall from here until the first period beats
            node._beat = time.monotonic()
            node._pacer = pacer
        refused = pacer.start()
        for node in nodes:
            if refused and node.thread_priority:
                node.get_logger().warning(f"thread_priority {node.thread_priority}: {refused}")

    def stop(self) -> None:
        """Stop the simulation; the recording is finalized before this returns."""
        self._stop.set()
        if not (self._pacer is not None and self._pacer.wait(self)):
            self.finish()  # never ran: finalize what start_recording opened
        self._finalizer.shutdown(wait=True)  # every bag detached so far is finalized
        if self.live is not None:
            self.live.close()
            self.live = None

    @property
    def running(self) -> bool:
        """The simulation thread runs this axis' periods (started, not stopped or failed)."""
        return self._pacer is not None and not self._finished

    # -- PacedAxis: what the simulation thread calls ------------------------------------------
    def stopping(self) -> bool:
        return self._stop.is_set()

    def handed_over(self) -> bool:
        return self.slot.urgent()

    def simulation_failed(self, exc: Exception) -> None:
        if not self._stop.is_set() and self.context.ok():  # not the end of a run
            self.failure = repr(exc)
            # the traceback too: this is a defect, and its report needs where it happened
            where = "".join(traceback.format_exception(exc)).rstrip()
            self.get_logger().error(f"simulation thread stopped: {exc!r}\n{where}")

    def on_fatal(self, callback: Callable[[], Any]) -> None:
        """Call ``callback()`` (in the executor thread) once the simulation thread has died and
        that was reported; the process then ends with :data:`EXIT_SIMULATION_FAILED`."""
        self._on_fatal.append(callback)

    def _watchdog(self) -> None:
        """Executor thread, every diagnostics_period: a simulation thread that died (an
        exception the model's own recovery does not cover: a bug, its state unknown) or
        stalls is reported in /diagnostics as ERROR, since it cannot report itself. After
        FAILURE_REPORTS reports of a dead one, the on_fatal callbacks run (the process exits
        non-zero for ``respawn``: a fresh process, not a reset of a state nobody understands);
        a stalled one is reported while it stalls (it may resume)."""
        if self._pacer is None or self._stop.is_set():
            return
        self.namesake = self._namesake()
        now = time.monotonic()
        if not self.failure and not self._pacer.alive():
            self.failure = "the simulation thread ended"
        if self.failure:
            text = (
                f"simulation thread stopped: {self.failure}; no outputs any more, the node "
                f"exits with code {EXIT_SIMULATION_FAILED} (respawn restarts it)"
            )
        elif now > max(self._beat, self._due) + STALL_AFTER:
            text = (
                f"simulation thread stalled: no output period for "
                f"{now - self._beat:.1f} s (wall clock)"
            )
        else:
            return
        self._failure_reports += 1
        if self._failure_reports == 1 or not self.failure:
            self.get_logger().error(text)
        msg = convert.diagnostics_msg(
            self.now_ns(),
            f"{self.get_fully_qualified_name()}: feed axis",
            ERROR,
            text,
            {"model_time_s": f"{self.driver.model_time:.6f}"},
            self.hardware_id,
        )
        self._publish_one(self.publishers_by_role["diagnostics"], msg)
        if self.failure and self._failure_reports == FAILURE_REPORTS:
            for callback in self._on_fatal:
                callback()

    def finish(self) -> None:
        """Finalize the recording and any recorder handed over but not attached yet."""
        if self._finished:
            return
        self._finished = True
        self._take_origin()  # never ran: the bag start_recording made is still opened
        self._record_ops(self.slot.take().record)
        self._close_recorder()

    def begin_periods(self, now: float) -> None:
        rec = self._recording
        if self.origin_ns is None and rec is not None and rec.writer is None:
            self.origin_ns = self.get_clock().now().nanoseconds + int(OPEN_AHEAD * 1e9)
            self._open(rec)
            ahead = (self.origin_ns - self.get_clock().now().nanoseconds) * 1e-9
            if ahead > 0:
                time.sleep(ahead)
            now = time.monotonic() + min(ahead, 0.0)  # late: the pacing catches up
        self._take_origin()
        self._deadline = self._last = now
        self._next_diag = now + self.structure.diagnostics_period

    def run_period(self) -> float:
        """Take what arrived, advance the model one output period, publish and record; the
        monotonic time when the next period is due (the module docstring says how)."""
        self._beat = time.monotonic()
        taken = self.slot.take()
        taken.handover.received += self._take_commands()
        self._handover(taken)
        if taken.handover.settings is not None:
            self._deadline = time.monotonic()  # a new speed_factor paces from now
        if not self.report.model_error:
            try:
                samples, t_ns = self.driver.advance()
            except ConvergenceError as exc:
                self.report.model_error = str(exc)
                self.get_logger().error(f"model stopped (call ~/reset): {exc}")
            else:
                self._publish(samples, t_ns, self._periods % self.structure.pose_every == 0)
                self._samples = samples
                self._periods += 1
        period = self.driver.session.output_period
        now = time.monotonic()
        self.report.tick(now - self._last, period if not self.report.model_error else 0.0)
        self._last = now
        due = self._due = self._next_due(now, period)
        self._summaries(now)
        return due

    def _next_due(self, now: float, period: float) -> float:
        settings = self.driver.settings
        if self.report.model_error:
            return now + MODEL_ERROR_POLL
        if settings.speed_factor <= 0:  # as fast as it goes
            return now
        self._deadline += period / settings.speed_factor
        lag = now - self._deadline
        if lag > 0:
            self.report.step_overruns += 1
            if lag > settings.max_lag:
                self._deadline = now
                if self._throttles["lag"].due(now):
                    stamp_lag = self._stamp_lag()  # None on /clock: the stamps are the clock
                    behind = (
                        "ROS time follows it on /clock"
                        if stamp_lag is None
                        else f"the stamps lag ROS time by {stamp_lag:.3f} s"
                    )
                    self.get_logger().warning(
                        f"model behind the wall clock by more than max_lag = "
                        f"{settings.max_lag:g} s: model time falls behind, {behind} (see rtf "
                        "and stamp_lag_s in /diagnostics)"
                    )
        return self._deadline

    def _stamp_lag(self) -> float | None:
        """ROS now − the latest stamp [s]; None on /clock (the stamps are the clock there)."""
        if self.origin_ns == 0:
            return None
        latest = self.stamp_ns(self.driver.model_time_ns)
        return (self.get_clock().now().nanoseconds - latest) * 1e-9

    def _summaries(self, now: float) -> None:
        """The rejection summary and /diagnostics, when due."""
        if self._rejected and self._throttles["rejected"].due(now):
            reasons = "; ".join(f"{text} (×{n})" for text, n in self._rejections.items())
            self.get_logger().warning(
                f"{reasons} ({self._rejected} command(s) not applied since the last "
                "report; see rejected_messages in /diagnostics)"
            )
            self._rejected, self._rejections = 0, {}
        if now >= self._next_diag:
            self._next_diag = now + self.structure.diagnostics_period
            self._diagnostics(self._samples)

    def _take_commands(self) -> list[Received]:
        """The commands that arrived since the last period (at most MAX_TAKEN of each input: the
        rest wait for the next ones), in the order they arrived on any of the inputs."""
        wall = time.monotonic()
        if wall >= self._next_sweep:
            self._next_sweep = wall + SWEEP_PERIOD
            # every SWEEP_PERIOD: which inputs have a publisher now (even a count costs
            # ~4 µs: five a period were 2 % of a core); those are taken from every period, and
            # every other input once a sweep, until a take comes back short: what a publisher
            # left that went away, also one that came and went between two sweeps
            # (`ros2 topic pub --once` on a busy machine), whose command would else wait in
            # the reader for ever
            published = [
                (kind, sub)
                for kind, sub in self.command_subscriptions
                if sub.handle.get_publisher_count()
            ]
            self._draining = [i for i in self.command_subscriptions if i not in published]
            self._published = published
        got: list[tuple[int, str, Any]] = []
        for kind, sub in self._published + self._draining:
            taken = rclpy_private.take(sub, MAX_TAKEN)
            if len(taken) < MAX_TAKEN and (kind, sub) in self._draining:
                self._draining.remove((kind, sub))
            for msg, info in taken:
                self.gaps.seen(info)
                got.append((info.get("received_timestamp", 0), kind, msg))
        if not got:
            return []
        got.sort(key=lambda g: g[0])  # stable: one input's messages keep their order
        now, node_now = self.now_ns(), self._node_ns()
        types = self.command_types
        return [Received(kind, msg, now, node_now, types[kind]) for _, kind, msg in got]

    def _handover(self, taken: Taken) -> None:
        h = taken.handover
        boundary_ns = self.stamp_ns(self.driver.model_time_ns)
        self._record_ops(taken.record)
        rejected = self.driver.handover(h)
        if self.recorder is not None:
            self.recorder.handover(h, boundary_ns)
        for r in rejected:
            self.report.reject(r.reason)
            self._rejected += 1
            text = (
                f"{self.command_topics.get(r.received.kind, r.received.kind)} not applied: "
                f"{r.reason}"
            )
            if text in self._rejections or len(self._rejections) < MAX_REASONS:
                self._rejections[text] = self._rejections.get(text, 0) + 1
        if h.reset:
            self.report.model_error = ""

    def _record_ops(self, ops: list[Recorder | None]) -> None:
        for op in ops:
            if op is STOP:
                self._close_recorder()
            else:
                self._close_recorder()  # never two: the executor thread stops one first
                if op.writer is None and (op.error or not self._open(op)):
                    continue
                self.recorder = op

    def _open(self, rec: Recorder) -> bool:
        """Open a bag asked for before the first period, now that the origin is known."""
        assert self.origin_ns is not None  # begin_periods and finish take it first
        try:
            rec.open(self.driver.model_time_ns, self.origin_ns)
        except BagError as exc:
            rec.error = self.record_failure = str(exc)  # a WARN in /diagnostics, as at start
            if self._recording is rec:
                self._recording = None
            self.get_logger().error(f"not recording: {exc}")
            return False
        return True

    def _close_recorder(self) -> None:
        """Detach the bag (its last message is this boundary's) and finalize it on the
        finalizer thread: the summary and the fsyncs wait on the disk, which this real-time
        thread must not (on a loaded disk a bag's close took 0.3 s, and a burst of record
        start/stop cycles held the model still, its periods unrun)."""
        rec, self.recorder = self.recorder, None
        if rec is not None:
            self._finalizer.submit(self._finalize, rec)

    def _finalize(self, rec: Recorder) -> None:
        """Finalizer thread: close ``rec``, and say so."""
        rec.close()
        self._say(f"recording finalized: {rec.path} ({rec.message_count} messages)")
        if rec.error:
            self.get_logger().error(f"recording {rec.path}: {rec.error}")

    def _say(self, text: str) -> None:
        """Log while the context lives (never 'Failed to publish log message to rosout')."""
        if self.context.ok():
            self.get_logger().info(text)
        else:
            print(f"[{self.get_fully_qualified_name()}] {text}", flush=True)

    def _emit(self, role: str, msg: Any, t_ns: int) -> None:
        """Publish one output (a message, or its CDR bytes packed by ros/cdr.py; a LAZY_ROLES
        one only while it has a subscriber) and give the same bytes to the bag and the live
        view, which take every one: serialized once (the one publishing path)."""
        pub = self.publishers_by_role[role]
        rec, live = self.recorder, self.live
        listened = role in self._listened or role not in LAZY_ROLES
        if rec is None and live is None:
            if listened:
                self._publish_one(pub, msg)
            return
        data = msg if isinstance(msg, bytes) else serialize_message(msg)
        if listened:
            self._publish_one(pub, data)
        if rec is not None:
            rec.write(pub.topic_name, data, t_ns, t_ns)
        if live is not None:
            live.publish(pub.topic_name, data, t_ns)

    def _publish_one(self, pub: Any, data: Any) -> None:
        """A middleware that refuses a message (Fast DDS: "cannot publish data", seen when a
        subscriber that does not keep up holds the shared-memory buffers past the writer's
        blocking time) loses that message, counted; the model, the bag and the other topics go
        on. Once the context is gone, the error is the end of the run, as before."""
        try:
            pub.publish(data)
        except rclpy_private.RCLError as exc:
            if not self.context.ok():
                raise
            self.report.publish_failures += 1
            if self._throttles["publish"].due(time.monotonic()):
                self.get_logger().warning(
                    f"{pub.topic_name}: message not published ({str(exc).split(',')[0]}); the "
                    "model goes on (see publish_failures in /diagnostics)"
                )

    def _publish(self, s: Samples, model_ns: int, with_pose: bool) -> None:
        wall = time.monotonic()
        if wall >= self._next_listen:  # looked at as they are published (a slow model's
            self._next_listen = wall + SWEEP_PERIOD  # period sees who joined during it)
            # which outputs have a subscriber: the others are not published (a lazy
            # publisher: the 1 kHz topics nobody listens to cost ~0.1 core; all are volatile,
            # so a subscriber that joins misses only what it would have missed in discovery)
            self._listened = {
                role
                for role, pub in self.publishers_by_role.items()
                if role in LAZY_ROLES and pub.get_subscription_count()
            }
        t_ns = self.stamp_ns(model_ns)
        # a lazy output nobody takes (no subscriber, no bag, no live view) is not even packed
        taken_whole = self.recorder is not None or self.live is not None
        out = cdr.output_cdr(
            s,
            0,
            t_ns,
            self.frames,
            self.driver.settings.gravity,
            with_pose,
            "clock" in self.publishers_by_role,
            skip=() if taken_whole else LAZY_ROLES - self._listened,
        )
        for role, data in out:
            self._emit(role, data, t_ns)
        self._check_recorder()
        new = self.report.sample(s, 0)
        if new and self._throttles["limit"].due(time.monotonic()):
            for name in new:
                self.get_logger().warning(
                    f"{LIMIT_TEXT[name]} at model time {model_ns * 1e-9:.4f} s (nut at "
                    f"{s.nut_position[0]:.4f} m)"
                )

    def _check_recorder(self) -> None:
        """A failed recording (disk full, ...) is said once, when it happens."""
        rec = self.recorder
        if rec is not None and rec.error and rec.path not in self._said_once:
            self._said_once.add(rec.path)
            self.get_logger().error(
                f"recording {rec.path} failed, the simulation goes on: {rec.error}"
            )

    def _diagnostics(self, s: Samples | None) -> None:
        self.report.dropped_commands = self.slot.dropped
        self.report.lost_commands = self.gaps.lost
        d = self.driver
        extra = {
            "backend": d.session.backend.name,
            "command_age_s": f"{d.model_time - d.last_velocity_time:.6f}",
            "commanded_velocity_m_s": f"{d.velocity:g}",
            "motion_mode": d.motion.mode,
            "commanded_position_m": f"{d.commanded_position:.9f}",
            "following_error_m": (
                f"{axis_outputs.following_error_value(s, 0):.9f}" if s is not None else "n/a"
            ),
            **(self._servo_values(s) if self.cascade is not None else {}),
            **preload_values(d.session.model),
            "scheduling": (
                f"SCHED_FIFO {self._pacer.priority}"
                if self._pacer is not None and self._pacer.priority
                else "normal"
            ),
            "stamp_origin_ns": str(self.origin_ns),
        }
        problems = []
        rec = self.recorder
        extra.update(rec.status() if rec is not None else {"recording": "off"})
        if rec is not None and rec.error:
            problems.append(f"recording failed: {rec.error}")
        elif rec is None and self.record_failure:
            problems.append(f"not recording: {self.record_failure}")
            extra["record_error"] = self.record_failure
        clock = self._clock_check()
        if clock:
            problems.append(clock)
        lag = self._stamp_lag()
        extra["stamp_lag_s"] = "n/a (stamps are /clock)" if lag is None else f"{lag:.6f}"
        errors: list[str] = []
        if lag is not None:
            late = stamp_lag_problem(lag, d.settings.max_lag, d.settings.speed_factor)
            if late is not None:
                (errors if late[0] == ERROR else problems).append(late[1])
        if self.namesake:
            problems.append(self.namesake)
        level, message, values = self.report.summary(
            s, d.settings.speed_factor, extra, problems, errors
        )
        msg = convert.diagnostics_msg(
            self.stamp_ns(d.model_time_ns),
            f"{self.get_fully_qualified_name()}: feed axis",
            level,
            message,
            values,
            self.hardware_id,
        )
        self._emit("diagnostics", msg, self.stamp_ns(d.model_time_ns))

    def _servo_values(self, s: Samples | None) -> dict[str, str]:
        """/diagnostics keys of the drive (servo mode): its quantities now (those of
        servo/state, following_error_m is given with the servo's state) and the output periods
        spent at the torque limit so far."""
        now = (
            {
                k: f"{v:.9g}"
                for k, v in zip(
                    axis_outputs.SERVO_STATE,
                    axis_outputs.servo_state_values(s, 0, self.frames.torque_constant),
                )
                if k != "following_error_m"
            }
            if s is not None
            else dict.fromkeys(axis_outputs.SERVO_STATE[:-1], "n/a")
        )
        return {**now, "torque_saturated_periods": str(self.report.torque_saturated_periods)}

    def _namesake(self) -> str:
        """Another node of this full name in the graph (two axes then follow the same commands,
        /joint_states interleaves them, a service call reaches one): a WARN as long as it is
        seen, and one log line. Not a refusal at the start: discovery is not complete then (a
        refusal would be a race), and it would stop the second axis, not the first."""
        name, ns = self.get_name(), self.get_namespace()
        same = sum(1 for n, s in self.get_node_names_and_namespaces() if (n, s) == (name, ns))
        if same < 2:
            return ""
        text = (
            f"{same - 1} other node(s) named {self.get_fully_qualified_name()} in this ROS "
            "domain: they follow the same commands and publish on the same topics; give "
            "each axis its own namespace (-r __ns:=/x_axis) or name"
        )
        if "namesake" not in self._said_once:
            self._said_once.add("namesake")
            self.get_logger().warning(text)
        return text

    def _clock_check(self) -> str:
        """/clock is global (every node with use_sim_time reads it): a second publisher makes
        time jump back and forth, so say so (diagnostics WARN, one log line)."""
        if "clock" not in self.publishers_by_role:
            return ""
        others = self.count_publishers("/clock") - 1
        if others <= 0:
            return ""
        text = (
            f"{others} other publisher(s) of /clock: time jumps between them; set "
            "publish_clock on one axis only (or remap /clock)"
        )
        if "clock" not in self._said_once:
            self._said_once.add("clock")
            self.get_logger().warning(text)
        return text
