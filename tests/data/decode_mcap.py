#!/usr/bin/env python3
"""Decode every message of an MCAP recording with the independent decoders (`mcap` and
`mcap-ros2-support` from PyPI), knowing nothing of hubwatch, and print one JSON line per
message: {"topic", "schema", "schema_encoding", "message_encoding", "log_time",
"publish_time", "fields"}. Used by tests/interop.rs to compare with `hubwatch echo --json`."""

import json
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def plain(v):
    """A decoded ROS 2 message (or list, or bytes) as plain JSON values."""
    if isinstance(v, (bytes, bytearray)):
        return list(v)
    if isinstance(v, (list, tuple)):
        return [plain(x) for x in v]
    slots = getattr(v, "__slots__", None)
    if slots:
        return {k: plain(getattr(v, k)) for k in slots}
    return v


with open(sys.argv[1], "rb") as f:
    reader = make_reader(f, decoder_factories=[DecoderFactory()])
    for schema, channel, message, decoded in reader.iter_decoded_messages():
        print(json.dumps({
            "topic": channel.topic,
            "schema": schema.name,
            "schema_encoding": schema.encoding,
            "message_encoding": channel.message_encoding,
            "log_time": message.log_time,
            "publish_time": message.publish_time,
            "fields": plain(decoded),
        }))
