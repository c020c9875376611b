"""rosbag2-layout MCAP bags without rosbag2: a folder with metadata.yaml and <name>_0.mcap,
ros2msg schemas and CDR messages, the offered QoS in each channel's metadata, so that
`ros2 bag info/play`, Foxglove and the `rosbags` library open them.

Writing is chunked and flushed, and metadata.yaml is written at the start and again on
close, so a recording cut short still leaves a readable bag. Reading survives a truncated
file or a corrupt chunk: what can be read is read, and what cannot becomes one warning."""
from __future__ import annotations

import dataclasses
import os
import re
import warnings
from pathlib import Path

import yaml

from glocdiff_ros.core.errors import GlocDiffError

BUILTIN_TYPES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
                 "uint32", "int64", "uint64", "string", "wstring"}
DEFAULT_QOS = {"history": "keep_last", "depth": 10, "reliability": "reliable", "durability": "volatile",
               "deadline": {"sec": 9223372036, "nsec": 854775807}, "lifespan": {"sec": 9223372036, "nsec": 854775807},
               "liveliness": "automatic", "liveliness_lease_duration": {"sec": 9223372036, "nsec": 854775807},
               "avoid_ros_namespace_conventions": False}


class BagError(GlocDiffError):
    """A bag that cannot be opened or written; the message names the file."""


def _share_dirs():
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        yield Path(prefix) / "share"


def _msg_file(msgtype: str) -> Path:
    pkg, kind, name = _split(msgtype)
    for share in _share_dirs():
        f = share / pkg / kind / f"{name}.msg"
        if f.is_file():
            return f
    raise BagError(f"no message definition for {msgtype} under AMENT_PREFIX_PATH")


def _split(msgtype: str):
    parts = msgtype.split("/")
    if len(parts) == 3:
        return parts[0], parts[1], parts[2]
    if len(parts) == 2:
        return parts[0], "msg", parts[1]
    raise BagError(f"message type {msgtype!r} is not package/msg/Type")


def message_definition(msgtype: str) -> str:
    """The ros2msg text rosbag2 stores: the type's .msg, then each dependency once, after a
    line of 80 '=' and 'MSG: package/Type'."""
    pkg, _, _ = _split(msgtype)
    main = _msg_file(msgtype).read_text()
    seen, out, todo = set(), [main], list(_deps(main, pkg))
    while todo:
        dep = todo.pop(0)
        if dep in seen:
            continue
        seen.add(dep)
        text = _msg_file(dep).read_text()
        out.append("=" * 80 + f"\nMSG: {dep.replace('/msg/', '/')}\n" + text)
        todo.extend(_deps(text, dep.split("/")[0]))
    return "\n".join(out)


def _deps(text: str, pkg: str):
    """Types of the non-builtin fields of a .msg text, as pkg/msg/Type (constants skipped)."""
    for line in text.splitlines():
        words = line.split("#", 1)[0].split()
        if len(words) < 2 or "=" in words[1] or (len(words) > 2 and words[2].startswith("=")):
            continue  # blank, comment, or a constant (TYPE NAME=value / TYPE NAME = value)
        ftype = re.sub(r"(\[[^\]]*\]|<=\d+)$", "", words[0])
        if ftype in BUILTIN_TYPES or re.sub(r"<=\d+$", "", ftype) in BUILTIN_TYPES:
            continue
        p, _, name = ftype.rpartition("/")
        yield f"{p.split('/')[0] if p else pkg}/msg/{name}"


def type_class(msgtype: str):
    """The Python class of 'pkg/msg/Type' (None when the package is not installed)."""
    import importlib

    pkg, kind, name = _split(msgtype)
    try:
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ImportError, AttributeError):
        return None


def qos_to_dict(qos) -> dict:
    """An rclpy QoSProfile as rosbag2 writes it in offered_qos_profiles."""
    d = dict(DEFAULT_QOS)
    if qos is not None:
        d["history"] = qos.history.name.lower().replace("keep_", "keep_")
        d["depth"] = int(qos.depth)
        d["reliability"] = qos.reliability.name.lower()
        d["durability"] = qos.durability.name.lower()
    return d


@dataclasses.dataclass
class _Topic:
    name: str
    msgtype: str
    channel: int
    qos: list
    count: int = 0


class BagWriter:
    def __init__(self, folder, chunk_size: int = 256 * 1024, compression: str = "zstd"):
        from mcap.writer import CompressionType, Writer

        self.folder = Path(folder)
        if self.folder.exists() and any(self.folder.iterdir()):
            raise BagError(f"{self.folder}: exists and is not empty")
        self.folder.mkdir(parents=True, exist_ok=True)
        self.file_name = f"{self.folder.name}_0.mcap"
        self._fh = open(self.folder / self.file_name, "wb")
        comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}[compression]
        self._writer = Writer(self._fh, chunk_size=chunk_size, compression=comp)
        self._writer.start(profile="ros2", library="glocdiff_ros bag")
        self.topics: dict[str, _Topic] = {}
        self._schemas: dict[str, int] = {}
        self.first_ns = self.last_ns = None
        self._closed = False
        self._write_metadata()

    def add_topic(self, topic: str, msgtype: str, qos_profiles: list | None = None):
        if topic in self.topics:
            return
        if msgtype not in self._schemas:
            self._schemas[msgtype] = self._writer.register_schema(msgtype, "ros2msg",
                                                                  message_definition(msgtype).encode())
        qos = qos_profiles or [dict(DEFAULT_QOS)]
        meta = {"offered_qos_profiles": yaml.safe_dump(qos, sort_keys=False)}
        channel = self._writer.register_channel(topic, "cdr", self._schemas[msgtype], meta)
        self.topics[topic] = _Topic(topic, msgtype, channel, qos)

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None):
        t = self.topics[topic]
        self._writer.add_message(t.channel, log_time=int(log_time_ns), data=bytes(data),
                                 publish_time=int(publish_time_ns if publish_time_ns is not None else log_time_ns),
                                 sequence=t.count)
        t.count += 1
        self.first_ns = log_time_ns if self.first_ns is None else min(self.first_ns, log_time_ns)
        self.last_ns = log_time_ns if self.last_ns is None else max(self.last_ns, log_time_ns)

    def _write_metadata(self):
        info = {
            "version": 9, "storage_identifier": "mcap", "relative_file_paths": [self.file_name],
            "duration": {"nanoseconds": int((self.last_ns or 0) - (self.first_ns or 0))},
            "starting_time": {"nanoseconds_since_epoch": int(self.first_ns or 0)},
            "message_count": sum(t.count for t in self.topics.values()),
            "topics_with_message_count": [
                {"topic_metadata": {"name": t.name, "type": t.msgtype, "serialization_format": "cdr",
                                    "offered_qos_profiles": t.qos, "type_description_hash": ""},
                 "message_count": t.count} for t in self.topics.values()],
            "compression_format": "", "compression_mode": "",
            "relative_file_paths_note": None,
            "files": [{"path": self.file_name, "starting_time": {"nanoseconds_since_epoch": int(self.first_ns or 0)},
                       "duration": {"nanoseconds": int((self.last_ns or 0) - (self.first_ns or 0))},
                       "message_count": sum(t.count for t in self.topics.values())}],
            "custom_data": {}, "ros_distro": "jazzy"}
        info.pop("relative_file_paths_note")
        tmp = self.folder / "metadata.yaml.tmp"
        tmp.write_text(yaml.safe_dump({"rosbag2_bagfile_information": info}, sort_keys=False))
        tmp.replace(self.folder / "metadata.yaml")

    def flush(self):
        self._fh.flush()
        self._write_metadata()

    def close(self):
        if self._closed:
            return
        self._closed = True
        self._writer.finish()
        self._fh.close()
        self._write_metadata()


@dataclasses.dataclass
class BagMessage:
    topic: str
    msgtype: str
    data: bytes
    log_time_ns: int


class BagReader:
    """Messages of a bag folder (or a bare .mcap), in log-time order as written."""

    def __init__(self, path):
        path = Path(path)
        if path.is_dir():
            files = sorted(path.glob("*.mcap"))
            if not files:
                raise BagError(f"{path}: no .mcap file in the bag folder")
            self.files = files
        elif path.is_file():
            self.files = [path]
        else:
            raise BagError(f"{path}: no such bag")
        self.path = path
        self.warnings: list[str] = []

    def _warn(self, text):
        self.warnings.append(text)
        warnings.warn(text, stacklevel=3)

    def topics(self) -> dict:
        """{topic: msgtype} of every channel (read from the stream: a truncated file works)."""
        return {ch.topic: name for ch, name in self._scan(channels_only=True)}

    def offered_qos(self) -> dict:
        """{topic: the first offered QoS profile as a dict} (rosbag2's offered_qos_profiles)."""
        out = {}
        for ch, _ in self._scan(channels_only=True):
            try:
                profiles = yaml.safe_load(ch.metadata.get("offered_qos_profiles", "") or "[]") or []
            except yaml.YAMLError:
                profiles = []
            out[ch.topic] = profiles[0] if profiles and isinstance(profiles[0], dict) else {}
        return out

    def messages(self, topics=None):
        """BagMessages in file order; a corrupt chunk is skipped and a truncated end stops the
        file, each with one warning."""
        wanted = set(topics) if topics else None
        for m in self._scan(wanted=wanted):
            yield m

    def _scan(self, wanted=None, channels_only=False):
        from mcap.exceptions import McapError
        from mcap.reader import StreamReader, breakup_chunk
        from mcap.records import Channel, Chunk, Message, Schema

        for f in self.files:
            schemas, channels, reported = {}, {}, set()
            with open(f, "rb") as fh:
                records = iter(StreamReader(fh, skip_magic=False, emit_chunks=True).records)
                while True:
                    try:
                        record = next(records)
                    except StopIteration:
                        break
                    except (McapError, EOFError, ValueError, KeyError, IndexError) as e:
                        self._warn(f"{f}: truncated or damaged after the last good record "
                                   f"({type(e).__name__}: {e}); read what came before")
                        break
                    if isinstance(record, Chunk):
                        try:
                            inner = breakup_chunk(record, validate_crc=True)
                        except Exception as e:  # noqa: BLE001 - a corrupt chunk: skip it, keep going
                            self._warn(f"{f}: skipped a corrupt chunk ({type(e).__name__}: {e})")
                            continue
                    else:
                        inner = [record]
                    for r in inner:
                        if isinstance(r, Schema):
                            schemas[r.id] = r
                        elif isinstance(r, Channel):
                            channels[r.id] = r
                            if channels_only and r.topic not in reported:
                                reported.add(r.topic)
                                name = schemas[r.schema_id].name if r.schema_id in schemas else ""
                                yield r, name
                        elif isinstance(r, Message) and not channels_only:
                            ch = channels.get(r.channel_id)
                            if ch is None or (wanted and ch.topic not in wanted):
                                continue
                            name = schemas[ch.schema_id].name if ch.schema_id in schemas else ""
                            yield BagMessage(ch.topic, name, r.data, r.log_time)
