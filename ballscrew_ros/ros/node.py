"""The ``feed_axis`` node: the model as a real-time virtual CNC feed axis (a thin adapter on
:class:`~ballscrew_ros.session.Session`).

Two threads. The executor thread runs the subscriptions, services and parameter callbacks; they
only put what arrived into a lock-protected hand-over slot. The simulation thread takes the slot
once per output period, applies it (:class:`~ballscrew_ros.ros.driver.AxisDriver`), advances the
model one output period, publishes (rclpy publishers are thread-safe) and records, then sleeps to
an absolute deadline on the monotonic clock (period / speed_factor apart). When the model cannot
keep up, model time falls behind: no physics is skipped, the overrun is counted, and once the lag
exceeds ``max_lag`` the deadline is moved to now (no unbounded catch-up), with a throttled warning.
"""

from __future__ import annotations

import threading
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import (AccelStamped, PoseStamped, Twist, TwistStamped, Vector3Stamped,
                               WrenchStamped)
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos_overriding_options import QoSOverridingOptions
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from geometry_msgs.msg import PointStamped  # noqa: I001 (motion inputs, issue 10)
from std_msgs.msg import Float64
from trajectory_msgs.msg import JointTrajectory

from ballscrew_ros.bag import BagError
from ballscrew_ros.params import ModelParams, to_dict
from ballscrew_ros.ros import cdr, convert
from ballscrew_ros.ros.driver import CMD_FORCE, CMD_VEL, AxisDriver, Handover, Received
from ballscrew_ros.ros.live_view import LiveView, LiveViewError
from ballscrew_ros.ros import command_msgs
from ballscrew_ros.ros.driver import CMD_POSITION, JOINT_COMMANDS, JOINT_TRAJECTORY
from ballscrew_ros.ros.parameters import (declare_model_parameters, declare_node_parameters,
                                          parameter_values, validate_change)
from ballscrew_ros.ros.recorder import Recorder, custom_data, record_topics
from ballscrew_ros.ros.report import AxisReport, preload_values
from ballscrew_ros.ros.settings import RUNTIME, Settings, Structure, runtime_settings, structure
from ballscrew_ros.session import Samples, Session, default_limits
from ballscrew_ros.solvers.errors import ConvergenceError

#: commands kept between two output periods before the oldest are dropped (and counted)
MAX_PENDING = 10000
WARN_PERIOD = 2.0   # s between repeats of a throttled warning
LIMIT_TEXT = {"speed": "speed limit (limits.max_speed) reached",
              "travel": "soft travel limit reached: decelerating to a stop",
              "timeout": "no fresh cmd_vel within command_timeout: ramping to 0 and holding"}


class Slot:
    """The lock-protected hand-over from the executor thread to the simulation thread."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._pending = Handover()
        self.dropped = 0

    def put(self, received: Received) -> None:
        with self._lock:
            self._pending.received.append(received)
            if len(self._pending.received) > MAX_PENDING:
                del self._pending.received[0]
                self.dropped += 1

    def put_settings(self, settings: Settings) -> None:
        with self._lock:
            self._pending.settings = settings

    def put_reset(self) -> None:
        with self._lock:
            self._pending.reset = True

    def take(self) -> Handover:
        with self._lock:
            h, self._pending = self._pending, Handover()
        return h


class FeedAxisNode(Node):
    """The virtual feed axis; :meth:`start` the simulation thread after construction and
    :meth:`stop` it before the context shuts down."""

    def __init__(self, name: str = "feed_axis", **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        values = declare_node_parameters(self)
        self.structure: Structure = structure(values)
        self.model_params: ModelParams = declare_model_parameters(self, values["model_params_file"])
        settings = runtime_settings(values)
        st = self.structure
        self.frames = convert.Frames(base=st.frame_id, imu=st.imu_frame_id, joint=st.joint_name)
        session = Session(self.model_params, position=st.start_position,
                          output_period=st.output_period, backend=st.backend,
                          limits=default_limits(self.model_params),
                          fixed_position=st.fixed_position,
                          axial_weight=values["axis.gravity_axial"]
                          * self.model_params.geometry.table_mass)
        self.driver = AxisDriver(session, settings, st.frame_id, st.joint_name)
        self.report = AxisReport()
        self.slot = Slot()
        self.recorder: Recorder | None = None
        self._stop = threading.Event()
        self._reset_done = threading.Condition()
        self._resets = 0
        self._thread = threading.Thread(target=self._run, name="feed_axis_sim", daemon=True)

        qos = QoSOverridingOptions.with_default_policies()
        self.pub_pose = self.create_publisher(PoseStamped, "worktable/pose", 10,
                                              qos_overriding_options=qos)
        self.pub_accel = self.create_publisher(AccelStamped, "worktable/accel", 10,
                                               qos_overriding_options=qos)
        self.pub_imu = self.create_publisher(Imu, "worktable/imu", 10, qos_overriding_options=qos)
        self.pub_deflection = self.create_publisher(Vector3Stamped, "worktable/deflection", 10,
                                                    qos_overriding_options=qos)
        self.pub_joint = self.create_publisher(JointState, "joint_states", 10,
                                               qos_overriding_options=qos)
        self.pub_contact = self.create_publisher(Float64MultiArray, "worktable/contact", 10,
                                                 qos_overriding_options=qos)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.pub_clock = (self.create_publisher(Clock, "/clock", 10) if st.publish_clock
                          else None)
        self.publishers_by_role = {
            "pose": self.pub_pose, "accel": self.pub_accel, "imu": self.pub_imu,
            "deflection": self.pub_deflection, "joint_states": self.pub_joint,
            "contact": self.pub_contact, "diagnostics": self.pub_diag,
            **({"clock": self.pub_clock} if self.pub_clock is not None else {})}
        self.live = self._live_view(values["foxglove.address"], values["foxglove.port"])
        self.publishers_by_role["following_error"] = self.create_publisher(
            Float64, "worktable/following_error", 10, qos_overriding_options=qos)
        vel_type = TwistStamped if st.cmd_vel_stamped else Twist
        self.create_subscription(vel_type, "cmd_vel", lambda m: self._receive(CMD_VEL, m), 10)
        self.create_subscription(WrenchStamped, "cmd_force",
                                 lambda m: self._receive(CMD_FORCE, m), 10)
        for kind, msg_type in ((CMD_POSITION, PointStamped), (JOINT_COMMANDS, JointState),
                               (JOINT_TRAJECTORY, JointTrajectory)):   # motion inputs
            self.create_subscription(msg_type, kind,
                                     lambda m, kind=kind: self._receive(kind, m), 10)
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(Trigger, "~/record/start", self._on_record_start)
        self.create_service(Trigger, "~/record/stop", self._on_record_stop)
        self.add_on_set_parameters_callback(self._check_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.context.on_shutdown(self._stop.set)
        if values["record.path"]:
            error = self.start_recording(values["record.path"])
            if error:   # the simulation goes on without a recording
                self.get_logger().error(f"not recording: {error}")

    # -- topic names (fully resolved, as recorded) ------------------------------------------
    def topic(self, name: str) -> str:
        return self.resolve_topic_name(name)

    def _live_view(self, address: str, port: int) -> LiveView | None:
        """The Foxglove live view of the outputs (foxglove.port; 0 = none)."""
        if not port:
            return None
        try:
            live = LiveView(address, port, self.get_fully_qualified_name())
        except LiveViewError as exc:   # the simulation goes on without it
            self.get_logger().error(f"no live view: {exc}")
            return None
        topics = record_topics({r: p.topic_name for r, p in self.publishers_by_role.items()},
                               self.get_fully_qualified_name())
        for role, pub in self.publishers_by_role.items():
            live.add_topic(pub.topic_name, topics.types[role])
        self.get_logger().info(f"live view: ws://{address}:{live.port} (Foxglove)")
        return live

    # -- executor thread --------------------------------------------------------------------
    def receive_ns(self) -> int:
        """The time a command's stamp is checked against: model time with /clock, else wall."""
        if self.pub_clock is not None:
            return convert.to_ns(self.driver.model_time)
        return time.time_ns()

    def _receive(self, kind: str, msg: Any) -> None:
        self.slot.put(Received(kind, msg, self.receive_ns()))

    def _check_parameters(self, changes: list[Parameter]) -> SetParametersResult:
        reason = validate_change(self, changes)
        if not reason and any(p.name in RUNTIME for p in changes):   # issue 16 D3
            values = {name: self.get_parameter(name).value for name in RUNTIME}
            values.update({p.name: p.value for p in changes if p.name in RUNTIME})
            reason = self.driver.cannot_stop(runtime_settings(values))
        return SetParametersResult(successful=not reason, reason=reason)

    def _apply_parameters(self, changes: list[Parameter]) -> None:
        if any(p.name in RUNTIME for p in changes):
            self.slot.put_settings(runtime_settings(
                {name: self.get_parameter(name).value for name in RUNTIME}))

    def _on_reset(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        with self._reset_done:
            target = self._resets + 1
            self.slot.put_reset()
            done = self._reset_done.wait_for(lambda: self._resets >= target, timeout=30.0)
        response.success = bool(done)
        response.message = (f"reset to the initial state at model time "
                            f"{self.driver.model_time:.6f} s" if done else
                            "reset requested; the simulation thread did not confirm")
        return response

    # -- simulation thread ------------------------------------------------------------------
    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        """Stop the simulation thread (then the recorder can be closed)."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()
        if self.live is not None:
            self.live.close()
            self.live = None

    def _run(self) -> None:
        try:
            self._loop()
        except Exception as exc:   # the context went away under a publish, or a bug: say so
            if not self._stop.is_set() and self.context.ok():
                self.get_logger().error(f"simulation thread stopped: {exc!r}")

    def _loop(self) -> None:
        st = self.structure
        period = self.driver.session.output_period
        last = deadline = time.monotonic()
        next_diag = last + st.diagnostics_period
        samples: Samples | None = None
        n = 0
        while not self._stop.is_set():
            h = self.slot.take()
            self._handover(h)
            if h.settings is not None:
                deadline = time.monotonic()   # a new speed_factor paces from now
            if not self.report.model_error:
                try:
                    samples, t_ns = self.driver.advance()
                except ConvergenceError as exc:
                    self.report.model_error = str(exc)
                    self.get_logger().error(f"model stopped (call ~/reset): {exc}")
                else:
                    self._publish(samples, t_ns, n % st.pose_every == 0)
                    n += 1
            now = time.monotonic()
            self.report.tick(now - last, period if not self.report.model_error else 0.0)
            last = now
            speed = self.driver.settings.speed_factor
            if self.report.model_error:
                time.sleep(0.05)
            elif speed > 0:
                deadline += period / speed
                lag = now - deadline
                if lag > 0:
                    self.report.step_overruns += 1
                    if lag > self.driver.settings.max_lag:
                        deadline = now
                        self.get_logger().warning(
                            f"model behind the wall clock by more than max_lag = "
                            f"{self.driver.settings.max_lag:g} s: model time falls behind "
                            "(see rtf in /diagnostics)", throttle_duration_sec=WARN_PERIOD)
                else:
                    time.sleep(deadline - now)
            if now >= next_diag:
                next_diag = now + st.diagnostics_period
                self._diagnostics(samples)

    def _handover(self, h: Handover) -> None:
        boundary_ns = convert.to_ns(self.driver.model_time)
        rejected = self.driver.handover(h)
        rec = self.recorder
        if rec is not None:
            with rec.lock:
                rec.handover(h, boundary_ns)
        for r in rejected:
            self.report.reject(r.reason)
            self.get_logger().warning(f"{self.topic(r.received.kind)} not applied: {r.reason}",
                                      throttle_duration_sec=WARN_PERIOD)
        if h.reset:
            with self._reset_done:
                self._resets += 1
                self._reset_done.notify_all()
            self.report.model_error = ""

    def _publish(self, s: Samples, t_ns: int, with_pose: bool) -> None:
        out = cdr.output_cdr(s, 0, t_ns, self.frames, self.driver.settings.gravity, with_pose,
                             self.pub_clock is not None)
        if with_pose:
            out.append(("following_error", command_msgs.following_error_msg(s, 0)))
        self._send([(self.publishers_by_role[role], data) for role, data in out], t_ns)
        for name in self.report.sample(s, 0):
            self.get_logger().warning(f"{LIMIT_TEXT[name]} at model time {s.t[0]:.4f} s (nut at "
                                      f"{s.nut_position[0]:.4f} m)",
                                      throttle_duration_sec=WARN_PERIOD)

    def _diagnostics(self, s: Samples | None) -> None:
        self.report.dropped_commands = self.slot.dropped
        d = self.driver
        extra = {"backend": d.session.backend.name,
                 "command_age_s": f"{d.model_time - d.last_velocity_time:.6f}",
                 "commanded_velocity_m_s": f"{d.velocity:g}",
                 "motion_mode": d.motion.mode,
                 "commanded_position_m": f"{d.commanded_position:.9f}",
                 "following_error_m": (f"{float(s.following_error()[0]):.9f}"
                                       if s is not None else "n/a"),
                 **preload_values(d.session.model)}
        rec = self.recorder
        extra.update(rec.status() if rec is not None else {"recording": "off"})
        level, message, values = self.report.summary(s, d.settings.speed_factor, extra)
        msg = convert.diagnostics_msg(convert.to_ns(d.model_time),
                                      f"{self.get_fully_qualified_name()}: feed axis", level,
                                      message, values)
        self._send([(self.pub_diag, msg)], convert.to_ns(d.model_time))

    def _send(self, pairs: list[tuple[Any, Any]], t_ns: int) -> None:
        """Publish (publisher, message or CDR bytes) pairs; with a recording or a live view,
        serialize each message once and give the same bytes to DDS, the bag and the live view."""
        rec, live = self.recorder, self.live
        if rec is None and live is None:
            for pub, msg in pairs:
                pub.publish(msg)
            return
        data = [(pub.topic_name, msg if isinstance(msg, bytes) else serialize_message(msg))
                for pub, msg in pairs]
        for (pub, _), (_, raw) in zip(pairs, data):
            pub.publish(raw)
        if rec is not None:
            with rec.lock:
                rec.serialized(data, t_ns)
        if live is not None:
            for topic, raw in data:
                live.publish(topic, raw, t_ns)

    # -- recording ----------------------------------------------------------------------------
    def start_recording(self, path: str) -> str:
        """Record from the next output period into a new bag at ``path``; '' or the error."""
        if self.recorder is not None:
            return f"already recording to {self.recorder.path}"
        if not path:
            return "record.path is empty: set it to a bag directory that does not exist yet"
        st = self.structure
        names = {role: pub.topic_name for role, pub in self.publishers_by_role.items()}
        names.update({k: self.topic(k) for k in (CMD_VEL, CMD_FORCE, CMD_POSITION,
                                                 JOINT_COMMANDS, JOINT_TRAJECTORY)})
        fqn = self.get_fully_qualified_name()
        topics = record_topics(names, fqn)
        info = custom_data(parameter_values(self), to_dict(self.model_params),
                           self.driver.session.backend.name, fqn, topics)
        vel_type = ("geometry_msgs/msg/TwistStamped" if st.cmd_vel_stamped
                    else "geometry_msgs/msg/Twist")
        try:
            self.recorder = Recorder(path, self.get_parameter("record.flush_period").value,
                                     topics, info, convert.to_ns(self.driver.model_time),
                                     vel_type)
        except BagError as exc:
            return str(exc)
        self.get_logger().info(f"recording to {path}")
        return ""

    def close_recording(self) -> str:
        """Finalize the bag being recorded (safe from any thread); '' or what went wrong."""
        rec, self.recorder = self.recorder, None
        if rec is None:
            return "not recording"
        with rec.lock:      # the simulation thread is not writing now
            rec.close()
        self.get_logger().info(f"recording finalized: {rec.path} "
                               f"({rec.writer.message_count} messages)")
        if rec.error:
            self.get_logger().error(f"recording {rec.path}: {rec.error}")
        return rec.error

    def _on_record_start(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        error = self.start_recording(self.get_parameter("record.path").value)
        res.success, res.message = not error, error or f"recording to {self.recorder.path}"
        return res

    def _on_record_stop(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        path = self.recorder.path if self.recorder is not None else ""
        error = self.close_recording()
        res.success, res.message = not error, error or f"finalized {path}"
        return res
