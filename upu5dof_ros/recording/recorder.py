"""The recorder: an rclpy node with raw subscriptions that writes every message it receives, as received (CDR
bytes), into a BagWriter, with the receive time as log time and the publisher's source time as publish time.

Each wanted topic is subscribed as soon as a publisher of it shows in the graph (looked at every GRAPH_PERIOD_S,
re-asked only when a topic's publisher count changes), with the publisher's type and a QoS that connects to every
publisher seen (best effort if any of them is, else reliable; transient local when all of them are, as the latched
/tf_static and robot_description publishers are, so that their one message is recorded); a later publisher that the
subscription could not connect to makes it be created again with the weaker QoS, on the same channel of the file.

A topic's recording starts when DDS matches its subscription with a publisher (the `matched` event): only then do
messages flow, and on a loaded machine that can come a second or two after the topic shows in the graph (DDS
discovery of the publishing node's participant). So the recorder keeps, per topic, when it showed in the graph, was
subscribed, was matched and gave its first message (TopicTimes, seconds from the recording's start), prints them
at the end and stores them in the file (metadata record `upu5dof_record`; a folder's metadata.yaml custom_data).

`record()` runs it in a context of its own (the caller's default context is left alone) until the duration has
passed, a stop is requested, or SIGINT/SIGTERM; what DDS has already delivered is still written (a short drain),
and the file is closed properly in every case but SIGKILL.
"""
from __future__ import annotations

import importlib
import json
import signal
import threading
import time
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional, Sequence

import rclpy
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from ..core.errors import Upu5dofError
from . import DEFAULT_TOPICS
from . import LATCHED_TOPICS
from .bag import BagWriter
from .rosbag2 import offered_qos_profiles, type_hash_string

#: History of each subscription: deep, so that a burst (a plan on actuator/command) is not cut while writing.
DEPTH = 500
#: How often the graph is looked at for wanted topics (s): a topic is subscribed at most this long after its
#: publisher shows (looking costs one graph query plus one publisher count per wanted topic).
GRAPH_PERIOD_S = 0.1
#: At the stop, messages DDS has delivered are still written for at most this long (s).
DRAIN_S = 1.0
#: The largest domain id whose ports Fast DDS can compute (with the default port base).
MAX_DOMAIN_ID = 232
#: The name of the MCAP metadata record (and metadata.yaml custom_data key) with the per-topic times.
METADATA_NAME = "upu5dof_record"


class RecorderError(Upu5dofError):
    """The recorder could not start (ROS would not initialise)."""


@dataclass
class TopicTimes:
    """When a topic showed in the graph with a publisher, was subscribed, was first matched with a publisher and
    gave its first message (ns since the epoch, 0 = never). Receive times come from the middleware (system clock)."""

    in_graph: int = 0
    subscribed: int = 0
    matched: int = 0
    first_message: int = 0

    def relative(self, start_ns: int) -> Dict[str, Optional[float]]:
        """Seconds from start_ns ({"in_graph_s", "subscribed_s", "matched_s", "first_message_s"}; None = never).
        The matched event is handled by the executor, possibly after the first message: matched is no later."""
        ns = dict(vars(self))
        if ns["first_message"] and (not ns["matched"] or ns["matched"] > ns["first_message"]):
            ns["matched"] = ns["first_message"]
        return {f"{k}_s": (None if v == 0 else round((v - start_ns) * 1e-9, 6)) for k, v in ns.items()}


@dataclass
class _Subscribed:
    channel: int
    type: str
    reliability: ReliabilityPolicy
    durability: DurabilityPolicy
    subscription: object


@dataclass
class RecordResult:
    """What a recording did: per topic (type, count, times in s from `start_time_ns`: in_graph_s, subscribed_s,
    matched_s, first_message_s), the topics never seen, why it stopped, its length (s)."""

    path: str
    topics: Dict[str, dict] = field(default_factory=dict)
    missing: List[str] = field(default_factory=list)
    stopped_by: str = ""
    duration_s: float = 0.0
    start_time_ns: int = 0
    notes: List[str] = field(default_factory=list)


def subscription_qos(publishers) -> tuple[ReliabilityPolicy, DurabilityPolicy]:
    """Reliability and durability that connect to every one of the publishers (graph endpoint infos)."""
    rel = [p.qos_profile.reliability for p in publishers]
    dur = [p.qos_profile.durability for p in publishers]
    reliability = ReliabilityPolicy.BEST_EFFORT if any(r == ReliabilityPolicy.BEST_EFFORT for r in rel) \
        else ReliabilityPolicy.RELIABLE
    durability = DurabilityPolicy.TRANSIENT_LOCAL if dur and all(d == DurabilityPolicy.TRANSIENT_LOCAL for d in dur) \
        else DurabilityPolicy.VOLATILE
    return reliability, durability


def _message_class(type_name: str):
    """The Python class of `pkg/msg/Name` (raw subscriptions still need the type support)."""
    package, namespace, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{namespace}"), name)


class Recorder(Node):
    def __init__(self, writer: BagWriter, topics: Sequence[str], say: Callable[[str], None] = lambda s: None,
                 start_ns: Optional[int] = None, **kwargs) -> None:
        super().__init__("upu5dof_recorder", enable_rosout=False, start_parameter_services=False, **kwargs)
        self.writer = writer
        self.wanted = list(topics)
        self.say = say
        self.start_ns = time.time_ns() if start_ns is None else start_ns
        self.subscribed: Dict[str, _Subscribed] = {}
        self.failed: Dict[str, str] = {}
        self.times: Dict[str, TopicTimes] = {t: TopicTimes() for t in self.wanted}
        self.received = 0
        self.stop_ns: Optional[int] = None              # set at the stop: later messages are not written
        self._publisher_counts: Dict[str, int] = {}

    def discover(self) -> None:
        """Subscribe the wanted topics that have publishers now (or re-subscribe with a QoS that connects)."""
        types = dict(self.get_topic_names_and_types())
        for topic in self.wanted:
            if topic not in types or topic in self.failed:
                continue
            count = self.count_publishers(topic)
            if count == self._publisher_counts.get(topic, 0):
                continue                                    # no publisher came or went: nothing to do
            publishers = self.get_publishers_info_by_topic(topic)
            self._publisher_counts[topic] = len(publishers)   # (a count that disagrees is asked again)
            if publishers:
                self._subscribe(topic, types[topic], publishers)

    def _subscribe(self, topic: str, type_names: List[str], publishers) -> None:
        times = self.times[topic]
        times.in_graph = times.in_graph or time.time_ns()
        reliability, durability = subscription_qos(publishers)
        have = self.subscribed.get(topic)
        if have is not None:
            weaker = (have.reliability == ReliabilityPolicy.RELIABLE and reliability != have.reliability) or \
                     (have.durability == DurabilityPolicy.TRANSIENT_LOCAL and durability != have.durability)
            if not weaker:
                return
            self.destroy_subscription(have.subscription)
        type_name = type_names[0]
        if len(type_names) > 1:
            self.say(f"{topic} has several types {type_names}: recording {type_name}")
        try:
            msg_class = _message_class(type_name)
        except (ImportError, AttributeError, ValueError) as exc:
            self.failed[topic] = f"type {type_name} not importable ({exc})"
            self.say(f"not recording {topic}: {self.failed[topic]}")
            return
        if have is None:
            hashes = {type_hash_string(p.topic_type_hash) for p in publishers} - {""}
            channel = self.writer.add_topic(topic, type_name, offered_qos_profiles(p.qos_profile for p in publishers),
                                            sorted(hashes)[0] if hashes else "")
        else:
            channel = have.channel
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=DEPTH, reliability=reliability, durability=durability)
        times.subscribed = times.subscribed or time.time_ns()  # (before: a message can come before the call returns)
        sub = self.create_subscription(msg_class, topic, self._writer_of(channel, times), qos, raw=True,
                                       event_callbacks=SubscriptionEventCallbacks(matched=self._on_matched(times)))
        self.subscribed[topic] = _Subscribed(channel, type_name, reliability, durability, sub)
        self.say(f"recording {topic} [{type_name}, {reliability.name.lower()}, {durability.name.lower()}]"
                 + (" (again, to reach a new publisher)" if have is not None else ""))
        if topic in LATCHED_TOPICS and durability != DurabilityPolicy.TRANSIENT_LOCAL:
            self.say(f"{topic} has a volatile publisher: the messages sent before the recording are not recorded")

    @staticmethod
    def _on_matched(times: TopicTimes):
        def on_matched(info) -> None:
            if info.current_count > 0 and not times.matched:
                times.matched = time.time_ns()
        return on_matched

    def _writer_of(self, channel: int, times: TopicTimes):
        write = self.writer.write

        def on_message(data: bytes, info: dict) -> None:       # two parameters: rclpy passes the MessageInfo
            received = info.get("received_timestamp") or time.time_ns()
            if self.stop_ns is not None and received > self.stop_ns:
                return                                      # after the stop: not part of the recording
            if not times.first_message:
                times.first_message = received
            write(channel, received, data, info.get("source_timestamp") or received)
            self.received += 1
        return on_message

    def drain(self, executor, seconds: float = DRAIN_S) -> None:
        """At the stop: write the messages DDS received before it and that are still queued (spin until a spin
        brings none five times running, at most `seconds`); what arrives later is left out."""
        self.stop_ns = time.time_ns()
        deadline = time.monotonic() + seconds
        idle = 0
        while time.monotonic() < deadline and idle < 5:
            before = self.received
            executor.spin_once(timeout_sec=0.01)
            idle = idle + 1 if self.received == before else 0

    def report(self) -> Dict[str, dict]:
        """Per wanted topic seen: type, count and its times (s from the start; None = never)."""
        counts = {t.name: (t.type, t.count) for t in self.writer.topics.values()}
        out = {}
        for topic in self.wanted:
            if topic in counts:
                out[topic] = {"type": counts[topic][0], "count": counts[topic][1],
                              **self.times[topic].relative(self.start_ns)}
        return out


def record(path: str, topics: Sequence[str] = DEFAULT_TOPICS, duration: Optional[float] = None,
           overwrite: bool = False, stop: Optional[threading.Event] = None,
           say: Callable[[str], None] = lambda s: None) -> RecordResult:
    """Record `topics` into `path` (an MCAP file, or a rosbag2 folder when it does not end in .mcap) until `duration`
    seconds have passed, `stop` is set, or SIGINT / SIGTERM arrives (handled only when called from the main thread;
    the previous handlers are put back)."""
    writer = BagWriter(path, overwrite=overwrite)          # BagError (bad --out) before anything starts
    stop = stop or threading.Event()
    why = {"signal": None}
    previous = {}
    context = rclpy.Context()
    result = RecordResult(str(writer.path), start_time_ns=time.time_ns())
    node = executor = None
    failed = True
    t0 = time.monotonic()
    try:
        if threading.current_thread() is threading.main_thread():
            def on_signal(signum, _frame):
                why["signal"] = signal.Signals(signum).name
                stop.set()
            for sig in (signal.SIGINT, signal.SIGTERM):
                previous[sig] = signal.signal(sig, on_signal)
        say(f"writing {writer.path}" + (f" for {duration:g} s" if duration else " until Ctrl-C (or SIGTERM)")
            + f"; waiting for {len(topics)} topics")
        try:
            rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
        except RuntimeError as exc:        # rclpy's RCLError (e.g. ROS_DOMAIN_ID out of range): one line, no traceback
            raise RecorderError(f"cannot start ROS: {str(exc).split(', at ')[0]}") from None
        if context.get_domain_id() > MAX_DOMAIN_ID:  # Fast DDS would end the process from inside create_node
            raise RecorderError(f"ROS_DOMAIN_ID {context.get_domain_id()} is out of range: Fast DDS takes 0 to "
                                f"{MAX_DOMAIN_ID}")
        node = Recorder(writer, topics, say, result.start_time_ns, context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        deadline = None if duration is None else t0 + duration
        next_graph = t0
        while not stop.is_set() and context.ok():
            now = time.monotonic()
            if deadline is not None and now >= deadline:
                break
            if now >= next_graph:
                node.discover()
                next_graph = now + GRAPH_PERIOD_S
            executor.spin_once(timeout_sec=min(0.05, max(0.0, next_graph - time.monotonic())))
        result.stopped_by = why["signal"] or ("duration" if deadline is not None and not stop.is_set() else "stop")
        result.duration_s = time.monotonic() - t0
        node.drain(executor)
        failed = False
    finally:
        result.duration_s = result.duration_s or time.monotonic() - t0
        if executor is not None:
            executor.shutdown()
        if node is not None:
            result.missing = [t for t in topics if t not in node.subscribed]
            result.notes += [f"not recorded {t}: {why_}" for t, why_ in node.failed.items()]
            result.topics = node.report()
            node.destroy_node()
        context.try_shutdown()
        if not writer.closed:
            writer.add_metadata(METADATA_NAME, {
                "start_time_ns": str(result.start_time_ns), "duration_s": f"{result.duration_s:.6f}",
                "stopped_by": result.stopped_by, "topics": json.dumps(result.topics, sort_keys=True)})
        writer.close()
        if failed and not any(t.count for t in writer.topics.values()):
            writer.remove()                             # a start that failed leaves no empty file behind
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    result.notes += [f"recorded without a definition: {m}" for m in writer.missing_definitions]
    return result
