#!/usr/bin/env python3
"""Validates every foxglove.* message of a GHV flight log with readers independent of the
recorder: PyPI `mcap` reads the file and PyPI `jsonschema` validates each JSON message against
the reference schemas of npm `@foxglove/schemas` as `validate_foxglove.mjs --dump-schemas DIR`
writes them (every field of the 1.2.0 schemas Foxglove Studio 1.48 bundles required, any other
field one the current 2.1.0 schemas declare, with its type, nothing else). Also checks what the
schemas cannot say:
the time stamps inside the messages are the message's log time (epoch + simulated time, the
epoch declared in the log's ghv.log_time metadata), publish time equals log time, and the
transforms chain map -> base_link -> mrc -> the three surfaces with unit quaternions.

    node tests/foxglove/validate_foxglove.mjs --dump-schemas DIR
    python3 tests/foxglove/validate_foxglove.py RUN.mcap DIR

Prints one JSON line ({"ok": true, "counts": {...}}); exit 1 on the first invalid message.
"""
import json
import os
import sys

import jsonschema
from mcap.reader import make_reader

FRAMES = "map>base_link,base_link>mrc,mrc>left_elevon,mrc>right_elevon,mrc>rudder"


def fail(msg):
    print(json.dumps({"ok": False, "error": msg}))
    sys.exit(1)


def ns(t):
    return t["sec"] * 1_000_000_000 + t["nsec"]


def main():
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    path, schemas = sys.argv[1], sys.argv[2]
    validators, counts = {}, {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        conv = meta.get("ghv.log_time")
        if not conv or conv.get("convention") != "epoch+sim":
            fail("no ghv.log_time metadata record declaring the epoch+sim convention")
        epoch = int(conv["epoch_ns"])
        first = None
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            first = message.log_time if first is None else first
            if message.publish_time != message.log_time:
                fail(f"{channel.topic}: publish time {message.publish_time} is not the log time {message.log_time}")
            if message.log_time < epoch:
                fail(f"{channel.topic}: log time {message.log_time} before the epoch {epoch}")
            if schema is None or not schema.name.startswith("foxglove."):
                continue
            if channel.message_encoding != "json" or schema.encoding != "jsonschema":
                fail(f"{channel.topic}: {channel.message_encoding}/{schema.encoding}, expected json/jsonschema")
            if schema.name not in validators:
                ref = os.path.join(schemas, schema.name + ".json")
                if not os.path.exists(ref):
                    fail(f"{schema.name}: no reference schema in {schemas}")
                with open(ref) as r:
                    validators[schema.name] = jsonschema.Draft7Validator(json.load(r))
            obj = json.loads(message.data)
            err = next(iter(validators[schema.name].iter_errors(obj)), None)
            if err is not None:
                where = "/".join(str(p) for p in err.absolute_path)
                fail(f"{channel.topic} at {message.log_time}: not a valid {schema.name}: {where}: {err.message[:200]}")
            stamps = []
            if schema.name == "foxglove.FrameTransforms":
                pairs = ",".join(f"{t['parent_frame_id']}>{t['child_frame_id']}" for t in obj["transforms"])
                if pairs != FRAMES:
                    fail(f"{channel.topic}: frames {pairs}")
                for t in obj["transforms"]:
                    q = t["rotation"]
                    if abs(sum(q[k] ** 2 for k in "xyzw") - 1.0) > 1e-9:
                        fail(f"{channel.topic}: quaternion of {t['child_frame_id']} not unit")
                    stamps.append(t["timestamp"])
            elif schema.name == "foxglove.SceneUpdate":
                stamps += [e["timestamp"] for e in obj["entities"]]
            else:
                stamps.append(obj["timestamp"])
            for s in stamps:
                if ns(s) != message.log_time:
                    fail(f"{channel.topic}: time stamp {ns(s)} is not the log time {message.log_time}")
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    if first != epoch:
        fail(f"the first message is at {first}, not at the epoch {epoch}")
    if not all(counts.get(t) for t in ("/tf", "/vehicle_model", "/location")):
        fail(f"missing foxglove channels: {counts}")
    print(json.dumps({"ok": True, "reader": "PyPI mcap + jsonschema + @foxglove/schemas", "epoch_ns": epoch, "counts": counts}))


main()
