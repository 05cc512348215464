"""The recorder: an rclpy node with raw subscriptions that writes every message it receives, as received (CDR
bytes), into a BagWriter, with the receive time as log time and the publisher's source time as publish time.

Topics are looked up in the graph at the start and every second after (five times a second in the first three
seconds): a wanted topic is subscribed as soon as it has a publisher, with its type from the graph and a QoS that
connects to every publisher seen (best effort if any of them is, else reliable; transient local only when all of
them are, so that latched samples are recorded); a later publisher that the subscription could not connect to makes
it be created again with the weaker QoS, on the same channel of the file. Messages of a topic are only received
once DDS discovery has matched the recorder with the publishing node's participant, which on a loaded machine can
take a second or two after the topic shows in the graph.

`record()` runs it in a context of its own (the caller's default context is left alone) until the duration has
passed, a stop is requested, or SIGINT/SIGTERM; the file is closed properly in every case but SIGKILL.
"""
from __future__ import annotations

import signal
import threading
import time
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional, Sequence

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from ..core.errors import Upu5dofError
from . import DEFAULT_TOPICS
from .bag import BagWriter
from .rosbag2 import offered_qos_profiles, type_hash_string

#: History of each subscription: deep, so that a burst (a plan on actuator/command) is not cut while writing.
DEPTH = 500
#: How often the graph is looked at for wanted topics (s) ...
GRAPH_PERIOD_S = 1.0
#: ... and five times a second during the first seconds, while discovery is still filling the graph.
GRAPH_PERIOD_START_S, GRAPH_START_S = 0.2, 3.0
#: The largest domain id whose ports Fast DDS can compute (with the default port base).
MAX_DOMAIN_ID = 232


class RecorderError(Upu5dofError):
    """The recorder could not start (ROS would not initialise)."""


@dataclass
class _Subscribed:
    channel: int
    type: str
    reliability: ReliabilityPolicy
    durability: DurabilityPolicy
    subscription: object


@dataclass
class RecordResult:
    """What a recording did: per topic (type, count), the topics never seen, why it stopped, its length (s)."""

    path: str
    topics: Dict[str, dict] = field(default_factory=dict)
    missing: List[str] = field(default_factory=list)
    stopped_by: str = ""
    duration_s: float = 0.0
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
    import importlib
    package, namespace, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{namespace}"), name)


class Recorder(Node):
    def __init__(self, writer: BagWriter, topics: Sequence[str], say: Callable[[str], None] = lambda s: None,
                 **kwargs) -> None:
        super().__init__("upu5dof_recorder", enable_rosout=False, start_parameter_services=False, **kwargs)
        self.writer = writer
        self.wanted = list(topics)
        self.say = say
        self.subscribed: Dict[str, _Subscribed] = {}
        self.failed: Dict[str, str] = {}

    def discover(self) -> None:
        """Subscribe the wanted topics that have publishers now (or re-subscribe with a QoS that connects)."""
        types = dict(self.get_topic_names_and_types())
        for topic in self.wanted:
            if topic not in types or topic in self.failed:
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            reliability, durability = subscription_qos(publishers)
            have = self.subscribed.get(topic)
            if have is not None:
                weaker = (have.reliability == ReliabilityPolicy.RELIABLE and reliability != have.reliability) or \
                         (have.durability == DurabilityPolicy.TRANSIENT_LOCAL and durability != have.durability)
                if not weaker:
                    continue
                self.destroy_subscription(have.subscription)
            type_name = types[topic][0]
            if len(types[topic]) > 1:
                self.say(f"{topic} has several types {types[topic]}: recording {type_name}")
            try:
                msg_class = _message_class(type_name)
            except (ImportError, AttributeError, ValueError) as exc:
                self.failed[topic] = f"type {type_name} not importable ({exc})"
                self.say(f"not recording {topic}: {self.failed[topic]}")
                continue
            if have is None:
                hashes = {type_hash_string(p.topic_type_hash) for p in publishers} - {""}
                channel = self.writer.add_topic(topic, type_name,
                                                offered_qos_profiles(p.qos_profile for p in publishers),
                                                sorted(hashes)[0] if hashes else "")
            else:
                channel = have.channel
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=DEPTH, reliability=reliability,
                             durability=durability)
            sub = self.create_subscription(msg_class, topic, self._writer_of(channel), qos, raw=True)
            self.subscribed[topic] = _Subscribed(channel, type_name, reliability, durability, sub)
            self.say(f"recording {topic} [{type_name}, {reliability.name.lower()}, {durability.name.lower()}]"
                     + (" (again, to reach a new publisher)" if have is not None else ""))

    def _writer_of(self, channel: int):
        write = self.writer.write

        def on_message(data: bytes, info: dict) -> None:       # two parameters: rclpy passes the MessageInfo
            received = info.get("received_timestamp") or time.time_ns()
            write(channel, received, data, info.get("source_timestamp") or received)
        return on_message


def record(path: str, topics: Sequence[str] = DEFAULT_TOPICS, duration: Optional[float] = None,
           overwrite: bool = False, stop: Optional[threading.Event] = None,
           say: Callable[[str], None] = lambda s: None) -> RecordResult:
    """Record `topics` into `path` (an MCAP file) until `duration` seconds have passed, `stop` is set, or SIGINT /
    SIGTERM arrives (handled only when called from the main thread; the previous handlers are put back)."""
    writer = BagWriter(path, overwrite=overwrite)          # BagError (bad --out) before anything starts
    stop = stop or threading.Event()
    why = {"signal": None}
    previous = {}
    context = rclpy.Context()
    result = RecordResult(str(path))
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
        say(f"writing {path}" + (f" for {duration:g} s" if duration else " until Ctrl-C (or SIGTERM)")
            + f"; waiting for {len(topics)} topics")
        try:
            rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
        except RCLError as exc:            # e.g. ROS_DOMAIN_ID out of range: one error line, not a traceback
            raise RecorderError(f"cannot start ROS: {str(exc).split(', at ')[0]}") from None
        if context.get_domain_id() > MAX_DOMAIN_ID:  # Fast DDS would end the process from inside create_node
            raise RecorderError(f"ROS_DOMAIN_ID {context.get_domain_id()} is out of range: Fast DDS takes 0 to "
                                f"{MAX_DOMAIN_ID}")
        node = Recorder(writer, topics, say, context=context)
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
                next_graph = now + (GRAPH_PERIOD_START_S if now - t0 < GRAPH_START_S else GRAPH_PERIOD_S)
            executor.spin_once(timeout_sec=0.05)
        result.stopped_by = why["signal"] or ("duration" if deadline is not None and not stop.is_set() else "stop")
        failed = False
    finally:
        result.duration_s = time.monotonic() - t0
        if executor is not None:
            executor.shutdown()
        if node is not None:
            result.missing = [t for t in topics if t not in node.subscribed]
            result.notes += [f"not recorded {t}: {why_}" for t, why_ in node.failed.items()]
            node.destroy_node()
        context.try_shutdown()
        writer.close()
        if failed and not any(t.count for t in writer.topics.values()):
            writer.path.unlink(missing_ok=True)         # a start that failed leaves no empty file behind
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    result.notes += [f"recorded without a definition: {m}" for m in writer.missing_definitions]
    result.topics = {t.name: {"type": t.type, "count": t.count} for t in writer.topics.values()}
    return result
