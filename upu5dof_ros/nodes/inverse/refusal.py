"""What a refused input does besides being counted and reported (log, /diagnostics): a value each input declares,
so that no behaviour depends on the text of a reason."""
from __future__ import annotations

import enum


class OnRefusal(enum.Enum):
    """The effect of an input's refusal on the streams (InverseNode.refused applies it)."""

    #: Nothing beyond the report (target/accel, target/wrench, target/path, target/tool_path).
    NOTHING = "nothing"
    #: A refused streamed target (target/pose, target/trajectory): with the online filter the drives brake to rest.
    BRAKE = "the online filter brakes to rest"
    #: A refused jog command (target/twist, target/actuator_jog) with servo.enabled: the jog stops.
    STOP_JOG = "the jog stops"


__all__ = ["OnRefusal"]
