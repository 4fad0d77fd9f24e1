"""``zencbf recover BROKEN.mcap -o FIXED.mcap``: rewrite what is readable into a complete file.

A recorder that was killed leaves a file without index or summary, possibly with a torn
last chunk. This command reads it record by record (see :mod:`tools.log.mcap_read`) and writes
every readable schema, channel, message, metadata record and attachment, unchanged and in
the same order, into a new file with chunk and message indexes, statistics and summary, so
seeking readers (``mcap info``, Foxglove, rosbags) open it.
"""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import dataclass, field

from mcap.records import Attachment, Channel, Message, Metadata, Schema
from mcap.writer import CompressionType, Writer

from tools.log.mcap_read import LogReader, McapLogError
from tools.log.recorder import DEFAULT_CHUNK_SIZE


@dataclass
class RecoverResult:
    """What :func:`recover` copied: counts, and the reader's problems (one sentence each)."""

    messages: int = 0
    channels: int = 0
    schemas: int = 0
    metadata: int = 0
    attachments: int = 0
    source_complete: bool = False
    problems: list[str] = field(default_factory=list)


def recover(
    src: str | os.PathLike[str],
    dst: str | os.PathLike[str],
    *,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
) -> RecoverResult:
    """Copy every readable record of ``src`` into a new, complete, indexed MCAP ``dst``.

    Raises :class:`tools.log.mcap_read.McapLogError` if ``src`` is not MCAP or is empty, and
    ValueError if ``dst`` is ``src``.
    """
    if os.path.exists(dst) and os.path.samefile(src, dst):
        raise ValueError(f"output {os.fspath(dst)!r} is the input; choose another -o path")
    reader = LogReader(src)
    result = RecoverResult()
    schema_ids: dict[int, int] = {0: 0}
    channel_ids: dict[int, int] = {}
    tmp = os.fspath(dst) + ".part"
    with open(tmp, "wb") as f:
        writer = Writer(f, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        started = False
        for rec in reader.records():
            if not started:
                header = reader.header
                writer.start(
                    profile=header.profile if header else "ros2",
                    library=(header.library if header else "") + " (zencbf recover)",
                )
                started = True
            if isinstance(rec, Schema):
                schema_ids[rec.id] = writer.register_schema(rec.name, rec.encoding, rec.data)
                result.schemas += 1
            elif isinstance(rec, Channel):
                if rec.schema_id not in schema_ids:
                    continue  # its schema is lost; the reader has said so
                channel_ids[rec.id] = writer.register_channel(
                    rec.topic, rec.message_encoding, schema_ids[rec.schema_id], rec.metadata
                )
                result.channels += 1
            elif isinstance(rec, Message):
                channel_id = channel_ids.get(rec.channel_id)
                if channel_id is None:
                    continue
                writer.add_message(
                    channel_id, rec.log_time, rec.data, rec.publish_time, rec.sequence
                )
                result.messages += 1
            elif isinstance(rec, Metadata):
                writer.add_metadata(rec.name, rec.metadata)
                result.metadata += 1
            elif isinstance(rec, Attachment):
                writer.add_attachment(
                    rec.create_time, rec.log_time, rec.name, rec.media_type, rec.data
                )
                result.attachments += 1
        if not started:
            writer.start(profile="ros2", library="zencbf recover")
        writer.finish()
    os.replace(tmp, dst)
    result.source_complete = reader.complete
    result.problems = list(reader.problems)
    return result


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("input", metavar="BROKEN.mcap", help="the damaged or unfinished log")
    parser.add_argument("-o", "--output", required=True, metavar="FIXED.mcap", help="new file")


def main(args: argparse.Namespace) -> int:
    try:
        result = recover(args.input, args.output)
    except (McapLogError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    for problem in result.problems:
        print(f"note: {problem}", file=sys.stderr)
    state = "complete" if result.source_complete else "unfinished"
    print(
        f"recovered {result.messages} messages on {result.channels} channels "
        f"({result.schemas} schemas, {result.metadata} metadata records) "
        f"from the {state} file {args.input} into {args.output}"
    )
    return 0
