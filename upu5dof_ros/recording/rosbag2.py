"""What rosbag2 stores beside the serialized bytes, done as rosbag2 does it (no bag library, no rclpy here).

- The complete message definition of a type (`ros2msg`): the type's own .msg text, then each dependency's, each
  after a two-line delimiter (80 `=` and `MSG: pkg/Type`), depth first in sorted order, each type once: the
  algorithm of rosbag2_cpp's LocalMessageDefinitionSource, reading the .msg files that the message wheels install
  under `<prefix>/share/<package>/msg/`. A type without a .msg file falls back to its .idl files (`ros2idl`), as
  rosbag2 does. Readers that know no types (mcap-ros2-support, rosbags) decode the messages from this text alone.
- The offered QoS profiles of a topic's publishers as rosbag2 (Jazzy, metadata version 9) writes them: YAML, enum
  names in lower case, durations as sec/nsec.
- A type hash from the graph (`RIHS01_<hex>`), which rosbag2 stores as `topic_type_hash`.
"""
from __future__ import annotations

import os
import re
import sys
from functools import lru_cache
from pathlib import Path
from typing import Any, Iterable, List, Optional, Sequence, Tuple

import yaml

from ..core.errors import Upu5dofError

DELIMITER = "=" * 80 + "\n"
#: Field types in .msg text ("foo_msgs/Bar" in "foo_msgs/Bar[] bar"): rosbag2's MSG_FIELD_TYPE_REGEX.
MSG_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
#: Dependencies of .idl text (`#include <foo_msgs/msg/Bar.idl>`): rosbag2's IDL_FIELD_TYPE_REGEX.
IDL_INCLUDE = re.compile(r"(?:^|\n)#include\s+(?:\"|<)([a-zA-Z0-9_/]+)\.idl(?:\"|>)")
PRIMITIVES = frozenset({"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
                        "uint32", "int64", "uint64", "string"})
_ROS_NAME = r"[a-zA-Z][a-zA-Z0-9_]*"
_TYPE_NAME = re.compile(rf"^({_ROS_NAME})/(?:({_ROS_NAME})/)?({_ROS_NAME})$")
#: rmw's infinite duration (INT64_MAX ns), written by rosbag2 as sec 9223372036, nsec 854775807.
DURATION_INFINITE_NS = 2 ** 63 - 1


class DefinitionNotFound(Upu5dofError):
    """No .msg (or .idl) file of a message type is installed."""


def share_directories(package: str) -> List[Path]:
    """Where a package's interface files may be: every AMENT_PREFIX_PATH entry, then this Python's prefix (the
    ROS wheels install `share/<package>/` into the venv without an ament index in AMENT_PREFIX_PATH)."""
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes += [sys.prefix, sys.base_prefix]
    seen, out = set(), []
    for prefix in prefixes:
        path = Path(prefix) / "share" / package
        if path not in seen and path.is_dir():
            seen.add(path)
            out.append(path)
    return out


def split_type(type_name: str) -> Tuple[str, str, str]:
    """(package, namespace, name) of `pkg/msg/Name` or `pkg/Name` (namespace msg)."""
    mt = _TYPE_NAME.match(type_name)
    if not mt:
        raise DefinitionNotFound(f"message type name {type_name!r} is not pkg/msg/Name")
    return mt.group(1), mt.group(2) or "msg", mt.group(3)


@lru_cache(maxsize=None)
def interface_text(type_name: str, extension: str) -> str:
    package, namespace, name = split_type(type_name)
    for share in share_directories(package):
        path = share / namespace / f"{name}{extension}"
        if path.is_file():
            return path.read_text(encoding="utf-8")
    raise DefinitionNotFound(f"no {namespace}/{name}{extension} of package {package!r} installed "
                             f"(looked in AMENT_PREFIX_PATH and {sys.prefix}/share)")


def _dependencies(text: str, fmt: str, package: str) -> List[str]:
    if fmt == "ros2idl":
        return sorted(set(IDL_INCLUDE.findall(text)))
    deps = set()
    for field_type in MSG_FIELD_TYPE.findall(text):
        if field_type in PRIMITIVES:
            continue
        deps.add(field_type if "/" in field_type else f"{package}/{field_type}")
    return sorted(deps)


def _full_text(root: str, fmt: str) -> str:
    extension, tag = (".msg", "MSG") if fmt == "ros2msg" else (".idl", "IDL")
    seen = set()

    def append(type_name: str, depth: int) -> str:
        if depth <= 0:
            raise DefinitionNotFound(f"definition of {root} nests deeper than 50 types")
        text = interface_text(type_name, extension)
        out = text
        for dep in _dependencies(text, fmt, split_type(type_name)[0]):
            if dep not in seen:
                seen.add(dep)
                out += "\n" + DELIMITER + f"{tag}: {dep}\n" + append(dep, depth - 1)
        return out

    body = append(root, 50)
    return body if fmt == "ros2msg" else DELIMITER + f"IDL: {root}\n" + body


@lru_cache(maxsize=None)
def message_definition(type_name: str) -> Tuple[str, str]:
    """(encoding, text) of the complete definition of `pkg/msg/Name`: `ros2msg` from .msg files, else `ros2idl`
    from .idl files (DefinitionNotFound when neither is installed)."""
    try:
        return "ros2msg", _full_text(type_name, "ros2msg")
    except DefinitionNotFound as msg_error:
        try:
            return "ros2idl", _full_text(type_name, "ros2idl")
        except DefinitionNotFound:
            raise msg_error from None


def _duration(ns: Optional[int]) -> dict:
    ns = DURATION_INFINITE_NS if ns is None or ns < 0 or ns >= DURATION_INFINITE_NS else int(ns)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _ns(duration: Any) -> Optional[int]:
    return getattr(duration, "nanoseconds", None)


def qos_dict(profile: Any) -> dict:
    """One rclpy QoSProfile (as the graph reports a publisher's) in rosbag2's metadata-version-9 form."""
    return {"history": profile.history.name.lower(), "depth": int(profile.depth),
            "reliability": profile.reliability.name.lower(), "durability": profile.durability.name.lower(),
            "deadline": _duration(_ns(profile.deadline)), "lifespan": _duration(_ns(profile.lifespan)),
            "liveliness": profile.liveliness.name.lower(),
            "liveliness_lease_duration": _duration(_ns(profile.liveliness_lease_duration)),
            "avoid_ros_namespace_conventions": bool(profile.avoid_ros_namespace_conventions)}


def offered_qos_profiles(profiles: Iterable[Any]) -> str:
    """The `offered_qos_profiles` string of a topic: a YAML list, one entry per publisher ("" for none)."""
    items = [qos_dict(p) for p in profiles]
    return yaml.safe_dump(items, sort_keys=False, default_flow_style=False).strip() if items else ""


def type_hash_string(type_hash: Any) -> str:
    """`RIHS01_<64 hex digits>` of an rclpy TypeHash ("" when the graph gave none)."""
    version, value = getattr(type_hash, "version", -1), bytes(getattr(type_hash, "value", b""))
    if version != 1 or not any(value):
        return ""
    return f"RIHS{version:02d}_{value.hex()}"


def topic_list(names: Sequence[str]) -> List[str]:
    """Topic names made absolute (relative names are taken from the root namespace), order kept, once each."""
    out: List[str] = []
    for name in names:
        full = name if name.startswith("/") else "/" + name
        if full not in out:
            out.append(full)
    return out


#: The metadata file of a rosbag2 folder, and the version of its format written here (Jazzy's).
METADATA_FILE, METADATA_VERSION = "metadata.yaml", 9


def bagfile_information(files: Sequence[dict], topics: Sequence[dict], custom_data: Optional[dict] = None) -> dict:
    """rosbag2's `rosbag2_bagfile_information` (metadata version 9, storage mcap) of a folder.

    files: {"path" (relative), "start" (ns), "end" (ns), "count"} per file; topics: {"name", "type",
    "offered_qos_profiles" (the channel's YAML text), "type_hash", "count"} per topic."""
    used = [f for f in files if f["count"]]
    start = min((f["start"] for f in used), default=0)
    end = max((f["end"] for f in used), default=0)
    return {
        "version": METADATA_VERSION, "storage_identifier": "mcap",
        "duration": {"nanoseconds": max(0, end - start)}, "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(f["count"] for f in files),
        "topics_with_message_count": [{
            "topic_metadata": {"name": t["name"], "type": t["type"], "serialization_format": "cdr",
                               "offered_qos_profiles": yaml.safe_load(t["offered_qos_profiles"] or "[]") or [],
                               "type_description_hash": t["type_hash"]},
            "message_count": t["count"]} for t in topics],
        "compression_format": "", "compression_mode": "",
        "relative_file_paths": [f["path"] for f in files],
        "files": [{"path": f["path"], "starting_time": {"nanoseconds_since_epoch": f["start"] if f["count"] else 0},
                   "duration": {"nanoseconds": max(0, f["end"] - f["start"]) if f["count"] else 0},
                   "message_count": f["count"]} for f in files],
        "custom_data": dict(custom_data or {}), "ros_distro": "jazzy"}


def metadata_text(information: dict) -> str:
    """The text of metadata.yaml: `rosbag2_bagfile_information:` and the information under it."""
    return yaml.safe_dump({"rosbag2_bagfile_information": information}, sort_keys=False, default_flow_style=False)


def bag_files(information: Any, folder: Path) -> List[str]:
    """The relative paths of a folder's bag files from its parsed metadata.yaml; ValueError with the reason when it
    is not a bag this package reads (only MCAP storage, no file compression)."""
    if not isinstance(information, dict) or not isinstance(information.get("rosbag2_bagfile_information"), dict):
        raise ValueError(f"{folder / METADATA_FILE} has no rosbag2_bagfile_information")
    info = information["rosbag2_bagfile_information"]
    storage = info.get("storage_identifier", "")
    if storage != "mcap":
        raise ValueError(f"{folder} is a {storage or 'unknown'}-storage bag: only MCAP is read (record it with "
                         f"`ros2 bag record -s mcap`, or convert it with `ros2 bag convert`)")
    if str(info.get("compression_mode", "") or "").lower() not in ("", "none"):
        raise ValueError(f"{folder} is compressed per {info['compression_mode']} ({info.get('compression_format')}): "
                         f"decompress it first (`ros2 bag convert`)")
    paths = info.get("relative_file_paths") or [f.get("path") for f in info.get("files") or []
                                                if isinstance(f, dict)]
    if not paths or not all(isinstance(p, str) and p for p in paths):
        raise ValueError(f"{folder / METADATA_FILE} lists no bag files")
    return list(paths)
