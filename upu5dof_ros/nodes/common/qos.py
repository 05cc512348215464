"""QoS per topic (documented in the topic tables of docs/nodes.md).

Streaming inputs are subscribed best effort (connects to reliable and best-effort publishers alike, and a late
sample is worth less than the next one); trajectories are plans and are subscribed reliable; every output is
published reliable (connects to subscribers of either kind).
"""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

STREAM_IN = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.BEST_EFFORT,
                       durability=DurabilityPolicy.VOLATILE)
PLAN_IN = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
OUT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.VOLATILE)
#: A state published when it changes (servo/status): latched, so that a late subscriber gets the present one (the
#: last of the latest ten; depth 10 so that a subscriber that is a little behind misses no change).
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: A plan's outputs (actuator/command, controller/joint_trajectory) go through publishers of their own on the same
#: topics: in the streamed publishers' depth-10 history, ten 1 kHz set-points would replace a large plan sample
#: before the middleware had delivered all of its fragments.
PLAN_OUT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=2, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
