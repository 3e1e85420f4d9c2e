#!/usr/bin/env python3
"""A Foxglove WebSocket client that knows nothing of hubwatch: it speaks the protocol with the
`websockets` package (subprotocol `foxglove.sdk.v1`), reads the server's advertisements, subscribes
to the topics asked for, and decodes every message with the ROS 2 CDR decoder of
`mcap-ros2-support` from the schema the server advertised.

    foxglove_client.py ws://127.0.0.1:PORT SECONDS TOPIC...

Prints JSON lines: {"event": "advertised", "channels": [...]} once every topic asked for is
advertised, {"event": "subscribed"} after subscribing, then {"topic", "log_time", "fields"} per
message for SECONDS, then {"event": "done", "counts": {topic: n}}. Used by tests/foxglove.rs."""

import asyncio
import json
import struct
import sys

from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
from websockets.asyncio.client import connect

OP_MESSAGE_DATA = 0x01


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


def out(obj):
    print(json.dumps(obj), flush=True)


async def main(url, seconds, topics):
    factory = DecoderFactory()
    channels = {}  # topic -> advertised channel
    decoders = {}  # subscription id -> (topic, decoder)
    counts = {t: 0 for t in topics}
    async with connect(url, subprotocols=["foxglove.sdk.v1"], max_size=None) as ws:
        if ws.subprotocol != "foxglove.sdk.v1":
            raise SystemExit(f"server chose subprotocol {ws.subprotocol!r}")
        while not all(t in channels for t in topics):
            msg = await asyncio.wait_for(ws.recv(), 20)
            if isinstance(msg, str):
                m = json.loads(msg)
                if m.get("op") == "advertise":
                    for c in m["channels"]:
                        channels[c["topic"]] = c
        out({"event": "advertised", "channels": [
            {k: c.get(k) for k in ("topic", "encoding", "schemaName", "schemaEncoding", "schema")}
            for c in channels.values()]})
        subs = []
        for i, t in enumerate(topics, start=1):
            c = channels[t]
            schema = Schema(id=i, name=c["schemaName"], encoding=c["schemaEncoding"],
                            data=c["schema"].encode())
            decoder = factory.decoder_for(c["encoding"], schema)
            if decoder is None:
                raise SystemExit(f"no decoder for {t}: {c['encoding']} / {c['schemaEncoding']}")
            decoders[i] = (t, decoder)
            subs.append({"id": i, "channelId": c["id"]})
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
        out({"event": "subscribed"})
        loop = asyncio.get_running_loop()
        end = loop.time() + seconds
        while (left := end - loop.time()) > 0:
            try:
                msg = await asyncio.wait_for(ws.recv(), left)
            except asyncio.TimeoutError:
                break
            if isinstance(msg, str) or msg[0] != OP_MESSAGE_DATA:
                continue
            sub_id, log_time = struct.unpack_from("<IQ", msg, 1)
            topic, decoder = decoders[sub_id]
            counts[topic] += 1
            out({"topic": topic, "log_time": log_time, "fields": plain(decoder(msg[13:]))})
        await ws.send(json.dumps({"op": "unsubscribe", "subscriptionIds": list(decoders)}))
    out({"event": "done", "counts": counts})


if __name__ == "__main__":
    asyncio.run(main(sys.argv[1], float(sys.argv[2]), sys.argv[3:]))
