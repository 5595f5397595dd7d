"""Recover a bag whose recorder was killed hard (SIGKILL, power loss), or whose file was damaged.

A killed recorder's MCAP file lacks its summary and footer, and metadata.yaml was never written:
every chunk the recorder flushed is complete on disk and is kept. In a damaged file every chunk
whose CRC holds is kept, as rosbag2's reindex does; a chunk that fails its CRC is dropped, and
after a damaged record header the scan goes on at the next chunk that parses whole. What was
dropped is counted and said. The recovered messages are written into a new, complete bag.

    soft_arm_bag recover runs/paper/bag            -> runs/paper/bag_recovered
"""
from __future__ import annotations

import io
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Message, Schema
from rosbags.rosbag2.metadata import parse_qos

from .errors import BagNotFoundError, BagWriteError, write_error
from .writer import BagWriter

MAGIC = b"\x89MCAP0\r\n"
_RECORDS = {Opcode.SCHEMA: Schema, Opcode.CHANNEL: Channel}
_KNOWN = {int(o) for o in Opcode}


@dataclass
class Damage:
    """What recover could not keep: chunks whose CRC fails (or that do not parse), and bytes that
    were no record (a damaged record header, or the truncated tail of a killed recorder)."""

    chunks_dropped: int = 0
    bytes_skipped: int = 0
    messages_without_channel: int = 0
    truncated_tail: bool = False
    notes: list = field(default_factory=list)

    def __bool__(self) -> bool:
        return bool(self.chunks_dropped or self.bytes_skipped or self.messages_without_channel)

    def text(self) -> str:
        parts = [f"{self.chunks_dropped} damaged chunk(s) dropped"] if self.chunks_dropped else []
        if self.bytes_skipped:
            parts.append(f"{self.bytes_skipped} bytes that are no record skipped")
        if self.messages_without_channel:
            parts.append(f"{self.messages_without_channel} message(s) of a channel defined in a dropped chunk")
        return "; ".join(parts) + (f" ({self.notes[0]})" if self.notes else "")


def _chunk_records(data: bytes, pos: int, end: int, damage: Damage, out: list) -> bool:
    """The records of the chunk record at data[pos:end] into out, if its CRC holds (else counted)."""
    try:
        chunk = Chunk.read(ReadDataStream(io.BytesIO(data[pos + 9:end])))
        if chunk.compression not in ("", "none"):
            raise ValueError(f"compression {chunk.compression!r}")
        if chunk.uncompressed_crc and zlib.crc32(chunk.data) != chunk.uncompressed_crc:
            raise ValueError("CRC mismatch")
        inner = list(_records(chunk.data, 0, Damage()))   # a chunk whose CRC holds is whole
    except (ValueError, struct.error, EOFError, McapError, UnicodeDecodeError) as e:
        damage.chunks_dropped += 1
        damage.notes.append(f"chunk at byte {pos}: {e}")
        return False
    out.extend(inner)
    return True


def _plausible_chunk(data: bytes, pos: int) -> bool:
    if pos + 9 > len(data) or data[pos] != Opcode.CHUNK:
        return False
    end = pos + 9 + struct.unpack_from("<Q", data, pos + 1)[0]
    return end <= len(data) and _chunk_records(data, pos, end, Damage(), [])


def _records(data: bytes, pos: int, damage: Damage):
    """Every record of data from pos: chunks opened (those whose CRC fails are dropped and counted),
    and, after a damaged record header, the scan goes on at the next chunk that parses whole."""
    while pos + 9 <= len(data):
        op = data[pos]
        end = pos + 9 + struct.unpack_from("<Q", data, pos + 1)[0]
        if op not in _KNOWN or op == 0 or end > len(data):
            if data[pos:].startswith(MAGIC):   # the footer's closing magic
                return
            nxt = next((k for k in _candidates(data, pos + 1) if _plausible_chunk(data, k)), None)
            if nxt is None:
                damage.truncated_tail = True
                damage.notes.append(f"no whole record after byte {pos} of {len(data)}")
                return
            damage.bytes_skipped += nxt - pos
            damage.notes.append(f"bytes {pos}..{nxt} are no record")
            pos = nxt
            continue
        if op == Opcode.CHUNK:
            found: list = []
            _chunk_records(data, pos, end, damage, found)
            yield from found
        elif op == Opcode.MESSAGE:
            yield Message.read(ReadDataStream(io.BytesIO(data[pos + 9:end])), end - pos - 9)
        elif op in _RECORDS:
            yield _RECORDS[op].read(ReadDataStream(io.BytesIO(data[pos + 9:end])))
        pos = end


def _candidates(data: bytes, start: int):
    k = data.find(bytes([Opcode.CHUNK]), start)
    while k != -1:
        yield k
        k = data.find(bytes([Opcode.CHUNK]), k + 1)


def read_records(mcap_path: Path, damage: Damage | None = None):
    """(schemas, channels, messages) readable from a possibly truncated or damaged MCAP file: every
    chunk whose CRC holds is kept (rosbag2's reindex does the same), the others are counted in
    `damage`; schemas and channels come from the chunks and from the summary section."""
    damage = Damage() if damage is None else damage
    schemas, channels, messages = {}, {}, []
    data = Path(mcap_path).read_bytes()
    start = len(MAGIC) if data.startswith(MAGIC) else 0
    if start == 0:
        damage.notes.append("the file does not start with the MCAP magic")
    for rec in _records(data, start, damage):
        if isinstance(rec, Schema):
            schemas[rec.id] = rec
        elif isinstance(rec, Channel):
            channels[rec.id] = rec
        else:
            messages.append(rec)
    return schemas, channels, messages


def recover(bag: Path, out: Path | None = None, damage: Damage | None = None):
    """(the recovered bag, its message counts per topic); what could not be kept is added to
    `damage` (chunks that fail their CRC, bytes that are no record, messages of a lost channel)."""
    bag = Path(bag)
    damage = Damage() if damage is None else damage
    files = sorted(bag.glob("*.mcap")) if bag.is_dir() else [bag]
    if not files or not files[0].exists():
        raise BagNotFoundError(f"no .mcap file in {bag}")
    out = Path(out) if out else bag.with_name(bag.name + "_recovered")
    try:
        return out, _copy(files, BagWriter(out), damage)
    except OSError as e:
        import shutil

        if out.exists():
            shutil.rmtree(out, ignore_errors=True)   # no half-written bag left behind
        err = write_error(out, e)
        raise BagWriteError(f"{err}: nothing recovered there (the partial output was removed); write it to "
                            f"another disk with `soft_arm_bag recover {bag} --out <dir>`") from None


def _copy(files, bag: BagWriter, damage: Damage) -> dict:
    with bag as writer:
        return _copy_into(files, writer, damage)


def _copy_into(files, writer: BagWriter, damage: Damage) -> dict:
    topics = {}
    for f in files:
        schemas, channels, messages = read_records(f, damage)
        for cid, ch in channels.items():
            if ch.topic not in topics:
                qos_text = ch.metadata.get("offered_qos_profiles", "")
                qos = parse_qos(yaml.safe_load(qos_text) or []) if qos_text else []
                sch = schemas[ch.schema_id]
                writer.add_topic(ch.topic, sch.name, qos,   # the definition the messages were written with
                                 schema=sch.data.decode() if sch.encoding == "ros2msg" and sch.data else None)
                topics[ch.topic] = cid
        lost = 0
        for m in messages:
            if m.channel_id not in channels:   # its channel was defined in a dropped chunk
                lost += 1
                continue
            writer.write(channels[m.channel_id].topic, m.log_time, m.data)
        if lost:
            damage.messages_without_channel += lost
    return writer.close()
