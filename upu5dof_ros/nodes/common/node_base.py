"""What both nodes share: parameters, status and diagnostics, markers throttling, reset and self-test services."""
from __future__ import annotations

import math
import time
import traceback
from typing import Callable, Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from diagnostic_msgs.srv import SelfTest
from rclpy.node import Node
from std_msgs.msg import Header
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from ...config import Settings
from ...core.backend import backend, kernels_cold
from ...core.warm_up import warm_up
from . import outputs
from . import qos
from . import ros_params
from . import self_test
from ...core.errors import InputRejected
from .status import NodeStatus

#: Immediate diagnostics after a rejection are published at most this often (s); the 1 Hz timer covers the rest.
REJECTION_DIAGNOSTICS_PERIOD = 0.1
#: How long (s) a publisher's "anyone subscribed?" answer is reused (a new subscriber waits at most this long).
SUBSCRIBER_CHECK_PERIOD = 0.1


class Upu5dofNode(Node):
    """Base of both nodes. Subclasses set `diagnostic_name` and may override `on_settings` and `on_reset`."""

    diagnostic_name = "upu5dof"

    def __init__(self, name: str, **kwargs) -> None:
        super().__init__(name, **kwargs)
        self.settings: Settings = ros_params.declare(self)
        if kernels_cold():
            self.get_logger().info("compiling the kernels: the first start after an install or an update takes "
                                   "about 40 s (the compiled code is cached: later starts load it in about 1 s)")
        t0 = time.perf_counter()
        warm_up(self.settings.geometry)                  # load the compiled kernels now, not at the first message
        self.kernel_load_s = time.perf_counter() - t0
        g, lim = self.settings.geometry, self.settings.limits
        self.get_logger().info(
            f"geometry L = {g.base_side} m, l = {g.platform_side} m; legs [{lim.leg_min}, {lim.leg_max}] m, alpha "
            f"{list(lim.alpha)}, beta {list(lim.beta)}, lambda {list(lim.lambda_)} rad, max condition "
            f"{lim.max_condition:g}; constraint policy '{self.settings.constraint_policy}'; frames "
            f"{self.settings.base_frame} -> {self.settings.platform_frame}; {self.settings.mass.summary()}; kernels "
            f"{backend()} loaded in {self.kernel_load_s:.2f} s")
        ros_params.on_change(self, self._set_settings)
        self.status = NodeStatus()
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", qos.OUT)
        self.marker_pub = self.create_publisher(MarkerArray, "markers", qos.OUT)
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(SelfTest, "~/self_test", self._on_self_test)
        self.create_timer(1.0, self.publish_diagnostics)
        self._last_marker = -math.inf
        self._subscribers: dict = {}
        self._last_reject_diag = 0.0
        self._clock_handle = self.get_clock()

    # -- settings -----------------------------------------------------------------------------------------
    def _set_settings(self, settings: Settings) -> None:
        self.settings = settings
        self.on_settings(settings)

    def on_settings(self, settings: Settings) -> None:
        """Hook: the parameters changed (already validated)."""

    # -- inputs -------------------------------------------------------------------------------------------
    def guarded(self, what: str, fn: Callable[[], None]) -> None:
        """Run a callback body: InputRejected is counted and reported; any other error too, never raised."""
        try:
            fn()
        except InputRejected as exc:
            self.reject(f"{what}: {exc}")
        except Exception as exc:  # noqa: BLE001 - a callback must never take the node down
            self._internal_error(what, exc)

    def subscribe(self, msg_type, topic: str, handler: Callable[[object], None], qos_profile, raw: bool = False):
        """A subscription whose messages go to handler(msg) under `guarded(topic, ...)`: a rejected or failing
        message is reported with the topic's name, never raised. raw: handler gets the serialised bytes."""
        def callback(msg) -> None:
            try:
                handler(msg)
            except InputRejected as exc:
                self.reject(f"{topic}: {exc}")
            except Exception as exc:  # noqa: BLE001 - a callback must never take the node down
                self._internal_error(topic, exc)
        return self.create_subscription(msg_type, topic, callback, qos_profile, raw=raw)

    def _internal_error(self, what: str, exc: Exception) -> None:
        self.get_logger().error(f"{what}: internal error {type(exc).__name__}: {exc}\n{traceback.format_exc()}")
        self.reject(f"{what}: internal error {type(exc).__name__}: {exc}")

    def reject(self, reason: str) -> None:
        self.status.reject(reason)
        self.get_logger().warning(f"rejected {reason}", throttle_duration_sec=1.0)
        now = time.monotonic()
        if now - self._last_reject_diag >= REJECTION_DIAGNOSTICS_PERIOD:
            self._last_reject_diag = now
            self.publish_diagnostics()

    def now_s(self) -> float:
        """The node's clock in seconds, for durations (input timeout, marker throttling): ROS time when it is
        simulated (use_sim_time, bag replay), else the monotonic clock, which measures the same durations for the
        price of one call instead of a ROS Time object (about 9 us at 1 kHz)."""
        clock = self._clock_handle
        if clock.ros_time_is_active:
            return clock.now().nanoseconds * 1e-9
        return time.monotonic()

    def header(self, stamp) -> Header:
        return Header(stamp=stamp, frame_id=self.settings.base_frame)

    def wanted(self, publisher) -> bool:
        """True if anyone subscribes: an output nobody receives is not built (saves its cost at 1 kHz). The count
        is asked of the middleware at most every SUBSCRIBER_CHECK_PERIOD s per publisher (asking costs ~2.5 us)."""
        now = time.monotonic()
        entry = self._subscribers.get(publisher)
        if entry is None or now - entry[0] > SUBSCRIBER_CHECK_PERIOD:
            entry = self._subscribers[publisher] = (now, publisher.get_subscription_count() > 0)
        return entry[1]

    def markers_due(self) -> bool:
        if not self.wanted(self.marker_pub):
            return False
        rate = self.settings.marker_rate
        now = self.now_s()
        if rate <= 0 or 0.0 <= now - self._last_marker < 1.0 / rate:      # (a clock set back: draw again)
            return False
        self._last_marker = now
        return True

    # -- diagnostics and services -------------------------------------------------------------------------
    def disabled_reason(self) -> Optional[str]:
        return None

    def publish_diagnostics(self) -> None:
        level, message, values = self.status.summary(self.disabled_reason())
        header = Header(stamp=self.get_clock().now().to_msg(), frame_id=self.settings.base_frame)
        self.diag_pub.publish(outputs.diagnostics(header, f"{self.get_name()}: {self.diagnostic_name}", level,
                                                  message, values))

    def on_reset(self) -> str:
        """Hook: clear node-specific state; return what was reset."""
        return ""

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        try:
            what = self.on_reset()
        except InputRejected as exc:                     # not now (the inverse node while a stop is braking)
            response.success, response.message = False, str(exc)
            return response
        self.status.reset()
        response.success, response.message = True, f"reset: counters{', ' + what if what else ''}"
        self.publish_diagnostics()
        return response

    def _on_self_test(self, request: SelfTest.Request, response: SelfTest.Response) -> SelfTest.Response:
        checks = self_test.run_all(self.settings)
        response.id = self.get_name()
        response.passed = bytes([1 if all(ok for _, ok, _ in checks) else 0])   # octet: bytes, not int
        response.status = [DiagnosticStatus(level=DiagnosticStatus.OK if ok else DiagnosticStatus.ERROR,
                                            name=name, message=msg, hardware_id="2SPS+UPU",
                                            values=[KeyValue(key="passed", value=str(ok))])
                           for name, ok, msg in checks]
        return response
