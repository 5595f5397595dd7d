"""Recover a bag whose recorder was killed hard (SIGKILL, power loss).

The MCAP file then lacks its summary and footer, and metadata.yaml was never written. Every chunk
the recorder flushed is complete on disk, so a streaming read keeps every record up to the last
whole chunk; the recovered messages are written into a new, complete bag.

    soft_arm_bag recover runs/paper/bag            -> runs/paper/bag_recovered
"""
from __future__ import annotations

import struct
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from rosbags.rosbag2.metadata import parse_qos

from .errors import BagNotFoundError, BagWriteError, write_error
from .writer import BagWriter


def read_records(mcap_path: Path):
    """(schemas, channels, messages) readable from a possibly truncated MCAP file."""
    schemas, channels, messages = {}, {}, []
    with open(mcap_path, "rb") as f:
        reader = StreamReader(f, skip_magic=False, emit_chunks=False, validate_crcs=True)
        try:
            for rec in reader.records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Message):
                    messages.append(rec)
        except (McapError, EOFError, struct.error, ValueError):
            pass  # the truncated tail: stop at the last complete record
    return schemas, channels, messages


def recover(bag: Path, out: Path | None = None):
    bag = Path(bag)
    files = sorted(bag.glob("*.mcap")) if bag.is_dir() else [bag]
    if not files or not files[0].exists():
        raise BagNotFoundError(f"no .mcap file in {bag}")
    out = Path(out) if out else bag.with_name(bag.name + "_recovered")
    try:
        return out, _copy(files, BagWriter(out))
    except OSError as e:
        import shutil

        if out.exists():
            shutil.rmtree(out, ignore_errors=True)   # no half-written bag left behind
        err = write_error(out, e)
        raise BagWriteError(f"{err}: nothing recovered there (the partial output was removed); write it to "
                            f"another disk with `soft_arm_bag recover {bag} --out <dir>`") from None


def _copy(files, bag: BagWriter) -> dict:
    with bag as writer:
        return _copy_into(files, writer)


def _copy_into(files, writer: BagWriter) -> dict:
    topics = {}
    for f in files:
        schemas, channels, messages = read_records(f)
        for cid, ch in channels.items():
            if ch.topic not in topics:
                qos_text = ch.metadata.get("offered_qos_profiles", "")
                qos = parse_qos(yaml.safe_load(qos_text) or []) if qos_text else []
                sch = schemas[ch.schema_id]
                writer.add_topic(ch.topic, sch.name, qos,   # the definition the messages were written with
                                 schema=sch.data.decode() if sch.encoding == "ros2msg" and sch.data else None)
                topics[ch.topic] = cid
        for m in messages:
            writer.write(channels[m.channel_id].topic, m.log_time, m.data)
    return writer.close()
