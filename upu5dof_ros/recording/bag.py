"""MCAP files in rosbag2's layout: the writer and reader wrappers, the only module that imports a bag library.

The writer (`mcap`) lays the file out as rosbag2's MCAP storage plugin does: profile `ros2`, one schema per type
(`ros2msg` or `ros2idl`, the complete definition text), one channel per topic (message encoding `cdr`, metadata
`offered_qos_profiles` and `topic_type_hash`), log time = receive time, zstd chunks, a `rosbag2` metadata record
(`ROS_DISTRO`, and `serialized_metadata`: the bag's information, as rosbags writes it) and the summary
(statistics, chunk indexes, summary offsets) written on close. Given a path that does not end in .mcap it writes a
rosbag2 folder instead, as `ros2 bag record -s mcap -o DIR` does: DIR/DIR_0.mcap and DIR/metadata.yaml (version 9).
`ros2 bag info/play` read either as it is.

The reader (`mcap` with `mcap-ros2-support`'s decoder) decodes each message from the definition stored in the file,
so that plotting needs neither the message packages nor rclpy. `open_bag` opens an MCAP file or a rosbag2 folder
(its metadata.yaml names the .mcap files, read as one bag in log-time order).
"""
from __future__ import annotations

import heapq
import io
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any, BinaryIO, Dict, Iterable, Iterator, List, Optional, Union

import yaml

from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader, make_reader
from mcap.writer import CompressionType, Writer
from mcap_ros2.decoder import DecoderFactory

from ..core.errors import Upu5dofError
from .rosbag2 import (METADATA_FILE, DefinitionNotFound, bag_files, bagfile_information, message_definition,
                      metadata_text)

PROFILE = "ros2"
MESSAGE_ENCODING = "cdr"


class BagError(Upu5dofError):
    """A bag that cannot be written or read (with the file and the reason)."""


def _library() -> str:
    try:
        return f"upu5dof_ros record (mcap {version('mcap')})"
    except PackageNotFoundError:  # pragma: no cover
        return "upu5dof_ros record"


@dataclass
class Topic:
    """One channel of a bag."""

    name: str
    type: str
    count: int = 0
    offered_qos_profiles: str = ""
    type_hash: str = ""
    definition_encoding: str = ""


@dataclass
class Recorded:
    """One message read back: topic, type, receive time and publish time (ns), the CDR bytes, and `msg`, the message
    decoded from the file's own definition (attribute access as on a ROS message; None when decode=False)."""

    topic: str
    type: str
    log_time: int
    publish_time: int
    data: bytes
    msg: Any = None


class BagWriter:
    """Writes one MCAP file, or a rosbag2 folder (`path` not ending in .mcap: path/<name>_0.mcap and metadata.yaml);
    `close()` (also on `with` exit) writes the summary. Not thread-safe: one thread writes."""

    def __init__(self, path: str | Path, overwrite: bool = False) -> None:
        self.path = Path(path)
        self.folder = self.path.suffix != ".mcap"
        self._made_folder = False
        if self.folder:
            self._prepare_folder(overwrite)
        self.file_path = self.path / f"{self.path.name}_0.mcap" if self.folder else self.path
        try:
            self._file: Optional[BinaryIO] = open(self.file_path, "wb" if overwrite else "xb")
        except FileExistsError:
            raise BagError(f"{self.path} exists already (give another --out, or --overwrite)") from None
        except OSError as exc:
            self._remove_folder()
            raise BagError(f"cannot write {self.path}: {exc.strerror or exc}") from None
        self._writer = Writer(self._file, compression=CompressionType.ZSTD)
        self._writer.start(profile=PROFILE, library=_library())
        self._schemas: Dict[str, int] = {}
        self.topics: Dict[int, Topic] = {}
        self.missing_definitions: List[str] = []
        self.custom_data: Dict[str, str] = {}
        self._span = [0, 0]                              # first and last log time written

    def _prepare_folder(self, overwrite: bool) -> None:
        """A folder for the bag: new, or with --overwrite an old bag folder emptied (never another folder)."""
        p = self.path
        if p.exists() and not p.is_dir():
            raise BagError(f"{p} exists already and is not a folder (give another --out)")
        if p.is_dir():
            if not overwrite:
                raise BagError(f"{p} exists already (give another --out, or --overwrite)")
            other = [e.name for e in p.iterdir() if not (e.is_file() and (e.suffix == ".mcap" or
                                                                            e.name == METADATA_FILE))]
            if other:
                raise BagError(f"{p} is a folder that is not a bag (it holds {other[0]}): not replaced")
            for e in p.iterdir():
                e.unlink()
            return
        try:
            p.mkdir()
        except OSError as exc:
            raise BagError(f"cannot write {p}: {exc.strerror or exc}") from None
        self._made_folder = True

    def remove(self) -> None:
        """Delete what this writer wrote, once closed (a start that failed leaves nothing behind)."""
        if self.closed:
            self.file_path.unlink(missing_ok=True)
            if self.folder:
                (self.path / METADATA_FILE).unlink(missing_ok=True)
            self._remove_folder()

    def _remove_folder(self) -> None:
        if self._made_folder and self.path.is_dir() and not any(self.path.iterdir()):
            self.path.rmdir()

    def _schema(self, type_name: str) -> tuple[int, str]:
        if type_name not in self._schemas:
            try:
                encoding, text = message_definition(type_name)
                self._schemas[type_name] = self._writer.register_schema(type_name, encoding, text.encode())
            except DefinitionNotFound as exc:     # recorded all the same, without a schema (as rosbag2 does)
                self.missing_definitions.append(str(exc))
                self._schemas[type_name] = 0
        schema_id = self._schemas[type_name]
        return schema_id, ("" if schema_id == 0 else message_definition(type_name)[0])

    def add_topic(self, name: str, type_name: str, offered_qos_profiles: str = "", type_hash: str = "") -> int:
        """A channel for a topic: its id, for write()."""
        schema_id, encoding = self._schema(type_name)
        channel = self._writer.register_channel(name, MESSAGE_ENCODING, schema_id, {
            "offered_qos_profiles": offered_qos_profiles, "topic_type_hash": type_hash})
        self.topics[channel] = Topic(name, type_name, 0, offered_qos_profiles, type_hash, encoding)
        return channel

    def write(self, channel: int, log_time: int, data: bytes, publish_time: Optional[int] = None) -> None:
        self._writer.add_message(channel, log_time=log_time, data=data,
                                 publish_time=log_time if publish_time is None else publish_time)
        self.topics[channel].count += 1
        span = self._span
        if log_time < span[0] or span[0] == 0:
            span[0] = log_time
        if log_time > span[1]:
            span[1] = log_time

    def add_metadata(self, name: str, data: Dict[str, str]) -> None:
        """An MCAP metadata record (and, in a folder, the same in metadata.yaml's custom_data as name.key)."""
        self._writer.add_metadata(name, dict(data))
        self.custom_data.update({f"{name}.{k}": v for k, v in data.items()})

    def information(self) -> dict:
        """rosbag2's bagfile information of what was written (metadata.yaml's content)."""
        count = sum(t.count for t in self.topics.values())
        return bagfile_information(
            [{"path": self.file_path.name, "start": self._span[0], "end": self._span[1], "count": count}],
            [{"name": t.name, "type": t.type, "offered_qos_profiles": t.offered_qos_profiles,
              "type_hash": t.type_hash, "count": t.count} for t in self.topics.values()],
            self.custom_data if self.folder else None)

    @property
    def closed(self) -> bool:
        return self._file is None

    def close(self) -> None:
        """Write the summary (and a folder's metadata.yaml) and close the file (once; later calls do nothing)."""
        if self._file is None:
            return
        f, self._file = self._file, None
        information = self.information()
        try:
            self._writer.add_metadata("rosbag2", {"ROS_DISTRO": information["ros_distro"],   # (as rosbag2, rosbags)
                                                  "serialized_metadata": yaml.safe_dump(
                                                      information, sort_keys=False, default_flow_style=False).strip()})
            self._writer.finish()
        finally:
            f.close()
        if self.folder:
            (self.path / METADATA_FILE).write_text(metadata_text(information), encoding="utf-8")

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class BagReader:
    """Reads an MCAP file written by BagWriter or rosbag2 (`with BagReader(path) as bag: ...`)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        try:
            self._file: BinaryIO = open(self.path, "rb")
        except OSError as exc:
            raise BagError(f"cannot read {self.path}: {exc.strerror or exc}") from None
        try:
            self._reader = make_reader(self._file, decoder_factories=[DecoderFactory()])
            header = self._reader.get_header()
        except (McapError, EOFError, ValueError) as exc:
            self._file.close()
            raise BagError(f"{self.path}: not an MCAP file ({exc})") from None
        if header.profile != PROFILE:
            self._file.close()
            raise BagError(f"{self.path}: MCAP profile {header.profile!r}, not a ROS 2 bag ({PROFILE!r})")
        self.library = header.library
        try:
            self.summary = self._reader.get_summary()
        except (McapError, EOFError, ValueError):
            self.summary = None             # no footer: a recording that was killed; read it linearly
        self.notes: List[str] = [] if self.summary is not None else [
            f"{self.path}: no summary (the recording did not end cleanly): read to its last complete record"]

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> "BagReader":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def topics(self) -> Dict[str, Topic]:
        """Topic name -> Topic (type, message count, QoS, type hash, definition encoding)."""
        if self.summary is not None:
            out = {}
            counts = self.summary.statistics.channel_message_counts if self.summary.statistics else {}
            for cid, ch in self.summary.channels.items():
                schema = self.summary.schemas.get(ch.schema_id)
                out[ch.topic] = Topic(ch.topic, schema.name if schema else "", counts.get(cid, 0),
                                      ch.metadata.get("offered_qos_profiles", ""),
                                      ch.metadata.get("topic_type_hash", ""), schema.encoding if schema else "")
            return out
        out = {}
        for m in self.messages(decode=False):
            t = out.setdefault(m.topic, Topic(m.topic, m.type))
            t.count += 1
        return out

    def messages(self, topics: Optional[Iterable[str]] = None, decode: bool = True) -> Iterator[Recorded]:
        """The messages of `topics` (default: all) in log-time order."""
        wanted = None if topics is None else list(topics)
        factory = DecoderFactory()
        try:
            if self.summary is not None:
                source = self._reader.iter_messages(topics=wanted, log_time_order=True)
            else:
                self._file.seek(0, io.SEEK_SET)
                source = NonSeekingReader(self._file).iter_messages(topics=wanted, log_time_order=False)
            for schema, channel, message in source:
                msg = None
                if decode and schema is not None:
                    decoder = factory.decoder_for(channel.message_encoding, schema)
                    msg = decoder(message.data) if decoder else None
                yield Recorded(channel.topic, schema.name if schema else "", message.log_time, message.publish_time,
                               message.data, msg)
        except (McapError, EOFError) as exc:
            if self.summary is not None:
                raise BagError(f"{self.path}: {exc}") from None
            why = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
            note = f"{self.path}: stopped reading at a truncated record ({why})"
            if note not in self.notes:
                self.notes.append(note)


class BagFolder:
    """A rosbag2 folder read as one bag: its metadata.yaml's files (else every .mcap in it), topics merged, messages
    in log-time order across the files. The same interface as BagReader."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        meta = self.path / METADATA_FILE
        self._notes: List[str] = []
        if meta.is_file():
            try:
                names = bag_files(yaml.safe_load(meta.read_text(encoding="utf-8")), self.path)
            except (yaml.YAMLError, ValueError, UnicodeDecodeError) as exc:
                raise BagError(f"{meta}: {exc}" if isinstance(exc, yaml.YAMLError) else str(exc)) from None
            files = []
            for name in names:              # (rosbag2 before Humble wrote the folder's name in front)
                candidates = [self.path / name, self.path.parent / name, self.path / Path(name).name]
                found = next((c for c in candidates if c.is_file()), None)
                if found is None:
                    raise BagError(f"{self.path / name}, listed in {meta}, is missing")
                files.append(found)
        else:
            files = sorted(self.path.glob("*.mcap"))
            if not files:
                raise BagError(f"{self.path}: not a rosbag2 folder (no {METADATA_FILE}, no .mcap file)")
            self._notes.append(f"{self.path}: no {METADATA_FILE}: read the {len(files)} .mcap file(s) in it")
        self.readers: List[BagReader] = []
        try:
            for f in files:
                self.readers.append(BagReader(f))
        except BagError:
            self.close()
            raise
        self.library = self.readers[0].library

    @property
    def notes(self) -> List[str]:
        return self._notes + [n for r in self.readers for n in r.notes]

    def close(self) -> None:
        for r in self.readers:
            r.close()

    def __enter__(self) -> "BagFolder":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def topics(self) -> Dict[str, Topic]:
        out: Dict[str, Topic] = {}
        for r in self.readers:
            for name, t in r.topics().items():
                if name in out:
                    out[name].count += t.count
                else:
                    out[name] = t
        return out

    def messages(self, topics: Optional[Iterable[str]] = None, decode: bool = True) -> Iterator[Recorded]:
        wanted = None if topics is None else list(topics)
        return heapq.merge(*(r.messages(wanted, decode) for r in self.readers), key=lambda m: m.log_time)


def open_bag(path: str | Path) -> Union[BagReader, BagFolder]:
    """An MCAP file or a rosbag2 folder, for reading (BagError when it is neither)."""
    p = Path(path)
    if p.is_dir():
        return BagFolder(p)
    if not p.is_file():
        raise BagError(f"{p}: no such file or folder")
    return BagReader(p)
