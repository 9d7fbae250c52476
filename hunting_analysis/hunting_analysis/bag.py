"""Reading recorded bags (rosbag2 layout, MCAP storage) into numpy arrays; info and repair.

Everything decodes with the definitions embedded in the file (``mcap`` + ``mcap-ros2-support``),
so a bag opens on a machine without this workspace. A bag is a directory (metadata.yaml +
*.mcap) or a bare .mcap file.

* :func:`load` -> :class:`Bag`: per topic arrays. ``vehicle_state``: t (header stamp, s, the
  simulation time), seq, speed, y_lead / y_trail (leading / trailing wheelset of bogie 0),
  frame_yaw, frame_yaw_rate, acc_centre, acc_sensor (frame lateral acc., bogie 0), carbody_acc,
  stroke, stroke_rate, force (n x n_actuators), fallback; per-bogie 2-D arrays too.
  ``actuator_command``: t, seq, force. ``clock``: t. Every array also has ``log_time`` (ns,
  the recorder's receive time).
* Damaged files (recorder killed: no summary, no footer, maybe a torn last chunk) are read with
  the streaming reader up to the last complete record (:func:`iter_messages` with
  ``tolerant=True``, used automatically when the file has no valid footer).
* :func:`repair` rewrites a killed bag: a complete .mcap (summary, indexes) from the readable
  chunks, then metadata.yaml and recorder_summary.json; the original is kept as
  ``*.mcap.damaged``.
"""

from __future__ import annotations

import io
import json
import shutil
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory

MCAP_MAGIC = b"\x89MCAP0\r\n"


# ---------------------------------------------------------------------------------------------
# locating the files


def mcap_files(bag: Path | str) -> list[Path]:
    """The .mcap files of a bag directory (metadata.yaml order when present) or [bag]."""
    bag = Path(bag)
    if bag.is_file():
        return [bag]
    meta = bag / "metadata.yaml"
    if meta.is_file():
        import yaml

        info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
        files = [bag / p for p in info.get("relative_file_paths", [])]
        if files and all(f.is_file() for f in files):
            return files
    files = sorted(bag.glob("*.mcap"))
    if not files:
        raise FileNotFoundError(f"no .mcap file in {bag}")
    return files


def has_valid_footer(path: Path) -> bool:
    """True when the file ends with the MCAP magic (i.e. was finished, summary present)."""
    size = path.stat().st_size
    if size < 8 + 37:
        return False
    with path.open("rb") as fh:
        fh.seek(-8, io.SEEK_END)
        return fh.read(8) == MCAP_MAGIC


# ---------------------------------------------------------------------------------------------
# message iteration


@dataclass
class ReadReport:
    """What a tolerant read got through."""

    path: str
    complete: bool = True          # the file had its summary/footer
    messages: int = 0
    readable_bytes: int = 0        # offset after the last complete record
    size: int = 0
    error: str | None = None       # why the streaming read stopped early


@dataclass
class RawMessage:
    topic: str
    msgtype: str
    log_time: int
    publish_time: int
    data: bytes
    schema: Schema | None
    channel: Channel


def _iter_stream(fh, report: ReadReport) -> Iterator[tuple[Schema | None, Channel, Message]]:
    """Streaming (non-seeking) read that stops quietly at the first incomplete record."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    reader = StreamReader(fh, skip_magic=False, validate_crcs=True)
    try:
        for rec in reader.records:
            if isinstance(rec, Schema):
                schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                channels[rec.id] = rec
            elif isinstance(rec, Message):
                ch = channels.get(rec.channel_id)
                if ch is None:
                    continue
                report.messages += 1
                yield schemas.get(ch.schema_id), ch, rec
            # outer-record offset: the stream position once a top-level record is consumed
            report.readable_bytes = fh.tell()
    except (McapError, EOFError, ValueError, OSError) as exc:  # torn tail of a killed write
        report.error = f"{type(exc).__name__}: {exc}"
    except Exception as exc:  # zstd/lz4 errors on a torn chunk have library-specific types
        report.error = f"{type(exc).__name__}: {exc}"


def iter_messages(bag: Path | str, topics: list[str] | None = None, *, tolerant: bool | None = None,
                  reports: list[ReadReport] | None = None) -> Iterator[RawMessage]:
    """Raw messages of a bag in file order (log-time order within a file).

    ``tolerant`` (default: automatic) reads with the streaming reader and stops at the first
    incomplete record instead of raising; files without a footer are always read that way.
    """
    want = None if topics is None else {t if t.startswith("/") else "/" + t for t in topics}
    for path in mcap_files(bag):
        report = ReadReport(str(path), size=path.stat().st_size)
        if reports is not None:
            reports.append(report)
        use_stream = tolerant if tolerant is not None else not has_valid_footer(path)
        report.complete = has_valid_footer(path)
        with path.open("rb") as fh:
            if use_stream:
                it = _iter_stream(fh, report)
            else:
                it = SeekingReader(fh).iter_messages(log_time_order=True)
            for schema, channel, msg in it:
                if want is not None and channel.topic not in want:
                    continue
                if not use_stream:
                    report.messages += 1
                yield RawMessage(channel.topic, schema.name if schema else "", msg.log_time,
                                 msg.publish_time, msg.data, schema, channel)
            if not use_stream:
                report.readable_bytes = report.size


class _Decoders:
    """One mcap_ros2 decoder per schema (definitions from the file, nothing from the machine)."""

    def __init__(self):
        self._factory = DecoderFactory()
        self._cache: dict[tuple[str, bytes], Any] = {}

    def decode(self, m: RawMessage):
        key = (m.msgtype, m.schema.data if m.schema else b"")
        dec = self._cache.get(key)
        if dec is None:
            dec = self._factory.decoder_for("cdr", m.schema)
            if dec is None:
                raise ValueError(f"no decoder for {m.topic} ({m.msgtype})")
            self._cache[key] = dec
        return dec(m.data)


def iter_decoded(bag: Path | str, topics: list[str] | None = None, **kw):
    """(RawMessage, decoded message object) pairs."""
    decoders = _Decoders()
    for m in iter_messages(bag, topics, **kw):
        yield m, decoders.decode(m)


# ---------------------------------------------------------------------------------------------
# arrays


def _stamp(h) -> float:
    return h.stamp.sec + 1e-9 * h.stamp.nanosec


@dataclass
class Bag:
    """A bag's content as arrays; ``topics[name]`` is a dict of numpy arrays."""

    path: str
    topics: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)
    types: dict[str, str] = field(default_factory=dict)
    reports: list[ReadReport] = field(default_factory=list)
    diagnostics: list[dict] = field(default_factory=list)

    @property
    def vehicle_state(self) -> dict[str, np.ndarray]:
        return self.topics.get("/vehicle_state", {})

    @property
    def actuator_command(self) -> dict[str, np.ndarray]:
        return self.topics.get("/actuator_command", {})

    @property
    def complete(self) -> bool:
        return all(r.complete for r in self.reports)


def _pad(rows: list[list[float]]) -> np.ndarray:
    n = max((len(r) for r in rows), default=0)
    out = np.full((len(rows), n), np.nan)
    for i, r in enumerate(rows):
        out[i, :len(r)] = r
    return out


def _vehicle_state_arrays(msgs: list, log_times: list[int]) -> dict[str, np.ndarray]:
    n_b = max((len(m.bogies) for m in msgs), default=0)
    d: dict[str, Any] = {
        "t": np.array([_stamp(m.header) for m in msgs]),
        "seq": np.array([m.seq for m in msgs], dtype=np.int64),
        "log_time": np.array(log_times, dtype=np.int64),
        "speed": np.array([m.speed for m in msgs]),
        "carbody_acc": np.array([m.carbody_lateral_acc for m in msgs]),
        "stroke": _pad([list(m.actuator_stroke) for m in msgs]),
        "stroke_rate": _pad([list(m.actuator_stroke_rate) for m in msgs]),
        "force": _pad([list(m.actuator_force) for m in msgs]),
        "fallback": np.array([bool(m.fallback) for m in msgs]),
    }
    for key, attr in (("frame_yaw", "frame_yaw"), ("frame_yaw_rate", "frame_yaw_rate"),
                      ("acc_centre", "frame_lateral_acc_centre"),
                      ("acc_sensor", "frame_lateral_acc_sensor")):
        d[key + "_bogies"] = _pad([[getattr(b, attr) for b in m.bogies] for m in msgs])
        d[key] = d[key + "_bogies"][:, 0] if n_b else np.full(len(msgs), np.nan)
    ws = _pad([[y for b in m.bogies for y in b.wheelset_lateral] for m in msgs])
    d["wheelset_lateral"] = ws
    d["y_lead"] = ws[:, 0] if ws.shape[1] > 0 else np.full(len(msgs), np.nan)
    d["y_trail"] = ws[:, 1] if ws.shape[1] > 1 else np.full(len(msgs), np.nan)
    return d


def load(bag: Path | str, topics: list[str] | None = None, *, tolerant: bool | None = None) -> Bag:
    """Read a bag into arrays (see the module docstring for the field names)."""
    out = Bag(str(bag))
    per_topic: dict[str, tuple[list, list]] = {}
    for raw, msg in iter_decoded(bag, topics, tolerant=tolerant, reports=out.reports):
        msgs, times = per_topic.setdefault(raw.topic, ([], []))
        msgs.append(msg)
        times.append(raw.log_time)
        out.types[raw.topic] = raw.msgtype
    for topic, (msgs, times) in per_topic.items():
        out.counts[topic] = len(msgs)
        mtype = out.types[topic]
        if mtype == "hunting_msgs/msg/VehicleState":
            arrays = _vehicle_state_arrays(msgs, times)
        elif mtype == "hunting_msgs/msg/ActuatorCommand":
            arrays = {"t": np.array([_stamp(m.header) for m in msgs]),
                      "seq": np.array([m.seq for m in msgs], dtype=np.int64),
                      "log_time": np.array(times, dtype=np.int64),
                      "force": _pad([list(m.force) for m in msgs])}
        elif mtype == "rosgraph_msgs/msg/Clock":
            arrays = {"t": np.array([m.clock.sec + 1e-9 * m.clock.nanosec for m in msgs]),
                      "log_time": np.array(times, dtype=np.int64)}
        elif mtype == "diagnostic_msgs/msg/DiagnosticArray":
            for m, lt in zip(msgs, times, strict=True):
                for st in m.status:
                    out.diagnostics.append({
                        "t": _stamp(m.header), "log_time": lt, "name": st.name,
                        "level": int(st.level[0]) if isinstance(st.level, bytes) else
                        int(st.level), "message": st.message,
                        "values": {kv.key: kv.value for kv in st.values}})
            arrays = {"log_time": np.array(times, dtype=np.int64)}
        else:
            arrays = {"log_time": np.array(times, dtype=np.int64)}
        out.topics[topic] = arrays
    return out


# ---------------------------------------------------------------------------------------------
# info


def info(bag: Path | str) -> dict[str, Any]:
    """Counts per topic, types, time range, files, and whether each file is complete."""
    bag = Path(bag)
    counts: dict[str, int] = {}
    types: dict[str, str] = {}
    t_min, t_max = None, None
    reports: list[ReadReport] = []
    for m in iter_messages(bag, reports=reports):
        counts[m.topic] = counts.get(m.topic, 0) + 1
        types[m.topic] = m.msgtype
        t_min = m.log_time if t_min is None else min(t_min, m.log_time)
        t_max = m.log_time if t_max is None else max(t_max, m.log_time)
    out: dict[str, Any] = {
        "bag": str(bag), "message_count": sum(counts.values()),
        "duration_s": (t_max - t_min) * 1e-9 if t_min is not None else 0.0,
        "start_ns": t_min, "topics": {t: {"type": types[t], "count": counts[t]}
                                      for t in sorted(counts)},
        "files": [r.__dict__ for r in reports],
        "metadata_yaml": (bag / "metadata.yaml").is_file() if bag.is_dir() else None,
    }
    summary = bag / "recorder_summary.json" if bag.is_dir() else None
    if summary is not None and summary.is_file():
        out["recorder_summary"] = json.loads(summary.read_text())
    return out


# ---------------------------------------------------------------------------------------------
# repair


def repair(bag: Path | str, *, chunk_size: int | None = None) -> dict[str, Any]:
    """Rebuild a bag whose recorder was killed: a finished .mcap from every readable message
    (schemas, channels, QoS and type hashes from the file), metadata.yaml, recorder_summary.json.

    Returns the new recorder summary (received vs expected per seq topic) plus what was read.
    A bag that is already complete is left alone (``{"repaired": False}``).
    """
    from rosbags.rosbag2.metadata import parse_qos

    from .recorder import DEFAULT_CHUNK_SIZE, BagRecorder, mcap_file_name

    bag = Path(bag)
    if bag.is_file():
        raise ValueError("repair works on a bag directory (metadata.yaml is written beside)")
    files = sorted(bag.glob("*.mcap"))
    if not files:
        raise FileNotFoundError(f"no .mcap file in {bag}")
    if all(has_valid_footer(f) for f in files) and (bag / "metadata.yaml").is_file():
        return {"repaired": False, "bag": str(bag)}
    work = bag.parent / f".{bag.name}.repair"
    if work.exists():
        shutil.rmtree(work)
    work.mkdir()
    tmp = work / bag.name  # same name, so the new file gets this bag's rosbag2 file name
    reports: list[ReadReport] = []
    rec = BagRecorder(tmp, chunk_size=chunk_size or DEFAULT_CHUNK_SIZE, flush_interval_s=1e9,
                      custom_data={"repaired_from": ",".join(f.name for f in files)})
    try:
        for f in files:
            for m in iter_messages(f, tolerant=True, reports=reports):
                if not rec.has_topic(m.topic):
                    meta = m.channel.metadata or {}
                    rec.add_topic(m.topic, m.msgtype,
                                  parse_qos(meta.get("offered_qos_profiles", "")) or [],
                                  type_hash=meta.get("topic_type_hash", ""),
                                  definition=m.schema.data.decode() if m.schema else "")
                rec.write(m.topic, m.data, m.log_time, m.publish_time)
        summary = rec.close()
    except BaseException:
        rec.abort()
        shutil.rmtree(work, ignore_errors=True)
        raise
    # Swap in: originals kept as .damaged, the repaired file takes rosbag2's name for this dir.
    for f in files:
        f.rename(f.with_name(f.name + ".damaged"))
    target = bag / mcap_file_name(bag)
    (tmp / mcap_file_name(tmp)).rename(target)
    (tmp / "metadata.yaml").rename(bag / "metadata.yaml")
    summary = dict(summary, bag=str(bag), mcap=str(target), repaired=True,
                   read=[r.__dict__ for r in reports])
    (bag / "recorder_summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    shutil.rmtree(work, ignore_errors=True)
    return summary
