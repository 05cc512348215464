"""`upu5dof record` and `upu5dof plot`: record a run into a standard rosbag2/MCAP file without `ros2 bag`, and draw
it (see upu5dof_ros/recording/).

    upu5dof record [--topics T [T ...]] --out FILE.mcap|BAGDIR [--duration S] [--overwrite] [--json]
    upu5dof plot FILE.mcap|BAGDIR --out DIR [--config FILE] [--json]

BAGDIR is a rosbag2 folder (metadata.yaml and .mcap files), as `ros2 bag record -s mcap -o BAGDIR` writes it.

Bad input (an --out that cannot be written, a duration that is not a positive number, an unknown option) ends
with one line `upu5dof: error: ...` on stderr and exit status 2, before anything starts.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import List, NoReturn, Sequence, Tuple

from .config import Settings
from .core.errors import Upu5dofError


class RecordArgumentError(Upu5dofError):
    """An invalid argument of `upu5dof record` or `upu5dof plot`."""


class _OneLineErrors(argparse.ArgumentParser):
    """A sub-command parser whose errors (also unknown options, which argparse would otherwise leave to the
    top-level parser, with its usage text) are one line `upu5dof: error: ...`, exit status 2."""

    def error(self, message: str) -> NoReturn:
        sys.stderr.write(f"upu5dof: error: {self.prog.split()[-1]}: {message} (see {self.prog} --help)\n")
        sys.exit(2)

    def parse_known_args(self, args=None, namespace=None):
        namespace, extras = super().parse_known_args(args, namespace)
        if extras:
            self.error(f"unrecognized arguments: {' '.join(extras)}")
        return namespace, extras


def _one_line_errors(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    if type(parser) is argparse.ArgumentParser:
        parser.__class__ = _OneLineErrors
    return parser


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number of seconds: {text!r}") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"must be a positive number of seconds, got {text}")
    return value


def add_record_parsers(sub: argparse._SubParsersAction) -> Tuple[argparse.ArgumentParser, argparse.ArgumentParser]:
    """Add `record` and `plot` to the `upu5dof` sub-commands (each with its own --config and --json)."""
    from .recording import DEFAULT_TOPICS           # no rclpy import: every `upu5dof` command builds this parser
    rec = _one_line_errors(sub.add_parser(
        "record", help="record topics into a rosbag2/MCAP file or folder (no ros2 bag needed)",
        description="Record the nodes' topics, as received (CDR bytes), into a standard rosbag2/MCAP file, or a "
                    "rosbag2 folder (metadata.yaml and one .mcap file) when --out does not end in .mcap: each topic "
                    "is subscribed as soon as a publisher of it shows in the ROS graph, with the publisher's type "
                    "and QoS (transient local for latched topics such as /tf_static and robot_description), and "
                    "its recording starts when DDS matches the subscription with the publisher; when each topic's "
                    "first message came is printed at the end and stored in the bag. Stops after --duration, or on "
                    "Ctrl-C / SIGTERM, closing the file properly. DDS settings (ROS_DOMAIN_ID, "
                    "ROS_AUTOMATIC_DISCOVERY_RANGE) come from the environment."))
    rec.add_argument("--topics", nargs="+", metavar="TOPIC", default=list(DEFAULT_TOPICS),
                     help="topics to record (relative names are taken from the root namespace); default: "
                          + " ".join(DEFAULT_TOPICS))
    rec.add_argument("--out", required=True, metavar="FILE.mcap|BAGDIR",
                     help="the file to write, or the rosbag2 folder to create (a name without a suffix)")
    rec.add_argument("--duration", type=_seconds, metavar="S", help="stop after S seconds (default: until Ctrl-C)")
    rec.add_argument("--overwrite", action="store_true", help="replace FILE.mcap (or the bag in BAGDIR) if it exists")
    plo = _one_line_errors(sub.add_parser(
        "plot", help="figures of a recorded run: commanded vs measured actuators, following error, efforts in kN, "
                     "FK, tracking error, conditioning",
        description="Draw a recorded run (upu5dof record, or ros2 bag record -s mcap: an MCAP file or a rosbag2 "
                    "folder): actuator commands against the forward node's poses; commanded against measured "
                    "(joint_states) positions and the following error; commanded and measured efforts in kN and "
                    "kN m against limits.actuator_effort; the tracking error |target - FK| and the condition "
                    "number over time, as PNG files in DIR. A figure whose topics were not recorded is skipped "
                    "with a note."))
    plo.add_argument("bag", metavar="FILE.mcap|BAGDIR", help="the recording: an MCAP file or a rosbag2 folder")
    plo.add_argument("--out", required=True, metavar="DIR", help="folder for the PNG files (created if needed)")
    for p in (rec, plo):
        p.add_argument("--config", help="ROS 2 parameter file (default: built-in = msg_config/upu5dof.yaml); "
                                        "plot takes the limits from it")
        p.add_argument("--json", action="store_true", help="print one JSON object")
    return rec, plo


def _check_topics(topics: Sequence[str]) -> List[str]:
    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.validate_full_topic_name import validate_full_topic_name

    from .recording.rosbag2 import topic_list
    out = topic_list(topics)
    for name in out:
        try:
            validate_full_topic_name(name)
        except InvalidTopicNameException as exc:
            raise RecordArgumentError(f"--topics: {name!r} is not a valid topic name "
                                      f"({str(exc).splitlines()[0]})") from None
    return out


def record_command(args: argparse.Namespace, settings: Settings) -> dict:
    """Record until --duration, Ctrl-C or SIGTERM; the JSON-able summary of what was written."""
    from .recording.recorder import record
    out = Path(args.out)
    if out.suffix not in (".mcap", ""):
        raise RecordArgumentError(f"--out must name a .mcap file or a rosbag2 folder (a name without a suffix), "
                                  f"got {args.out!r}")
    if out.suffix == ".mcap" and out.is_dir():
        raise RecordArgumentError(f"--out {args.out} is a folder: give a FILE.mcap, or a folder name without .mcap")
    topics = _check_topics(args.topics)
    quiet = getattr(args, "json", False)

    def say(text: str) -> None:
        print(f"upu5dof record: {text}", file=sys.stderr if quiet else sys.stdout, flush=True)

    return summary(record(str(out), topics, args.duration, overwrite=args.overwrite, say=say))


def summary(r) -> dict:
    """The JSON-able summary of a RecordResult (what --json prints; print_record_table's input)."""
    return {"out": r.path, "duration_s": r.duration_s, "stopped_by": r.stopped_by, "start_time_ns": r.start_time_ns,
            "topics": r.topics, "messages": sum(t["count"] for t in r.topics.values()),
            "never_published": r.missing, "notes": r.notes}


def _at(seconds) -> str:
    return "-" if seconds is None else f"{seconds:.3f}"


def print_record_table(r: dict) -> None:
    """The summary; per topic its count, when (s from the start) it was matched and its first message came, type."""
    print(f"wrote {r['out']}: {r['messages']} messages in {r['duration_s']:.1f} s (stopped by {r['stopped_by']})")
    width = max([len(t) for t in r["topics"]] + [5])
    print(f"  {'topic':<{width}}  {'count':>7}  {'matched s':>9}  {'first msg s':>11}  type")
    for topic, t in r["topics"].items():
        print(f"  {topic:<{width}}  {t['count']:>7}  {_at(t.get('matched_s')):>9}  "
              f"{_at(t.get('first_message_s')):>11}  {t['type']}")
    if r["never_published"]:
        print("not published during the recording:", " ".join(r["never_published"]))
    for note in r["notes"]:
        print("note:", note)


def plot_command(args: argparse.Namespace, settings: Settings) -> dict:
    """Write the figures; the JSON-able list of files written and of figures skipped (with the reason)."""
    from .recording.plots import plot_bag
    return plot_bag(args.bag, args.out, settings)


def print_plot_table(r: dict) -> None:
    for f in r["figures"]:
        print("wrote", f)
    for name, why in r["skipped"].items():
        print(f"note: skipped {name}: {why}")
    for note in r["notes"]:
        print("note:", note)

