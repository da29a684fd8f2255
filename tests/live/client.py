"""An independent Foxglove WebSocket client, written from the protocol's specification
(github.com/foxglove/ws-protocol, docs/spec.md), not from the server's code.

Usage: client.py URL TOPIC[,TOPIC...] OUT.json [--stop-after N]

Connects with the `foxglove.websocket.v1` subprotocol, waits for the server's serverInfo and
advertisements, subscribes to the named topics once all are advertised, and collects every
message data frame (opcode 1) and time frame (opcode 2) until the server closes the
connection (or N messages arrived, when --stop-after is given: then it stops reading, to
play a viewer on a slow link that falls behind (a 16 KiB receive buffer), and exits after
15 s without closing, past the end of the test's flight). Protobuf messages are decoded with the advertised schema (a base64 FileDescriptorSet); JSON messages are parsed.
Writes OUT.json: per topic, [log_time_ns, hex of the payload, decoded fields] triples; the
serverInfo; the advertised channels; the count of time frames and the newest time.
"""
import base64
import json
import socket
import struct
import sys
import time

from google.protobuf import descriptor_pb2, descriptor_pool, json_format, message_factory
from urllib.parse import urlparse

from websockets.sync.client import connect


def message_class(schema_b64, name):
    fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(schema_b64))
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    desc = pool.FindMessageTypeByName(name)
    if hasattr(message_factory, "GetMessageClass"):
        return message_factory.GetMessageClass(desc)
    return message_factory.MessageFactory(pool).GetPrototype(desc)


def main():
    url, topics, out = sys.argv[1], sys.argv[2].split(","), sys.argv[3]
    stop_after = int(sys.argv[5]) if len(sys.argv) > 5 and sys.argv[4] == "--stop-after" else None
    deadline = time.time() + 60
    while True:  # the server may not be listening yet
        try:
            sock = None
            if stop_after is not None:
                # A viewer on a slow link: a small receive buffer, so that once it stops
                # reading the server's side fills up within seconds, not after megabytes.
                u = urlparse(url)
                sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 16384)
                sock.connect((u.hostname, u.port))
            ws = connect(url, sock=sock, subprotocols=["foxglove.websocket.v1"], max_size=None,
                         open_timeout=10, max_queue=4)
            break
        except OSError:
            if time.time() > deadline:
                raise
            time.sleep(0.1)
    assert ws.subprotocol == "foxglove.websocket.v1", ws.subprotocol
    info, channels, subs, decoders = None, {}, {}, {}
    got = {t: [] for t in topics}
    times, newest = 0, 0
    try:
        while True:
            m = ws.recv()
            if isinstance(m, str):
                j = json.loads(m)
                if j["op"] == "serverInfo":
                    info = j
                elif j["op"] == "advertise":
                    for c in j["channels"]:
                        channels[c["topic"]] = c
                    if not subs and all(t in channels for t in topics):
                        req = []
                        for i, t in enumerate(topics):
                            c = channels[t]
                            subs[i] = t
                            req.append({"id": i, "channelId": c["id"]})
                            if c["encoding"] == "protobuf":
                                decoders[t] = message_class(c["schema"], c["schemaName"])
                        ws.send(json.dumps({"op": "subscribe", "subscriptions": req}))
                continue
            op = m[0]
            if op == 1:
                sub, ts = struct.unpack_from("<IQ", m, 1)
                payload = m[13:]
                t = subs[sub]
                if t in decoders:
                    d = json_format.MessageToDict(
                        decoders[t].FromString(payload), preserving_proto_field_name=True)
                else:
                    d = json.loads(payload)
                got[t].append([ts, payload.hex(), d])
                if stop_after is not None and sum(len(v) for v in got.values()) >= stop_after:
                    time.sleep(15)
                    break
            elif op == 2:
                (newest,) = struct.unpack_from("<Q", m, 1)
                times += 1
    except Exception as e:  # the server closed the connection: the flight is over
        if "ConnectionClosed" not in type(e).__name__:
            raise
    json.dump({"server_info": info, "channels": channels, "messages": got,
               "time_frames": times, "newest_time_ns": newest}, open(out, "w"))


main()
