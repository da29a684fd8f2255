"""Independent check of a recorded GHV log with the PyPI `mcap` reader.

Usage: check_mcap.py LOG.mcap EXPECTED_COUNTS.json
Every message must decode with its channel's schema (protobuf via mcap-protobuf-support,
JSON via json), the well-known channels must carry the exact foxglove.* schema names and
valid fields in the REP-103/105 frames (map -> base_link -> mrc -> surfaces), every log time
must be the epoch of the ghv.log_time metadata plus the message's simulated time, and the
per-topic counts must equal the expected ones. Prints a JSON report.
"""
import json
import sys

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

WELL_KNOWN = {
    "/tf": "foxglove.FrameTransforms",
    "/location": "foxglove.LocationFix",
    "/log": "foxglove.Log",
    "/vehicle_model": "foxglove.SceneUpdate",
    "/vehicle_trail": "foxglove.SceneUpdate",
}


def fail(msg):
    print(json.dumps({"ok": False, "error": msg}))
    sys.exit(1)


def check_stamp(t, where):
    if not (isinstance(t, dict) and isinstance(t.get("sec"), int) and isinstance(t.get("nsec"), int)
            and 0 <= t["nsec"] < 1_000_000_000):
        fail(f"{where}: bad timestamp {t!r}")


def main():
    path, expected_path = sys.argv[1], sys.argv[2]
    expected = json.load(open(expected_path))
    counts, schemas, first_state = {}, {}, None
    proto = DecoderFactory()
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is None or summary.statistics is None:
            fail("file has no summary/statistics section")
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        conv = meta.get("ghv.log_time", {})
        if conv.get("convention") != "epoch+sim":
            fail(f"no ghv.log_time record with the epoch+sim convention: {conv}")
        epoch = int(conv["epoch_ns"])
        for schema, channel, message in reader.iter_messages():
            topic = channel.topic
            counts[topic] = counts.get(topic, 0) + 1
            schemas[topic] = schema.name
            if channel.message_encoding == "protobuf":
                dec = proto.decoder_for("protobuf", schema)
                if dec is None:
                    fail(f"{topic}: no protobuf decoder for schema {schema.name}")
                obj = dec(message.data)
                if topic == "/plant_state":
                    if first_state is None:
                        first_state = obj
                    for field in ("mach", "alt_ft", "weight_lb", "seq", "sim_time_ns"):
                        if not hasattr(obj, field):
                            fail(f"{topic}: decoded message lacks {field}")
                    if epoch + obj.sim_time_ns != message.log_time or message.publish_time != message.log_time:
                        fail(f"{topic}: log time {message.log_time} is not the epoch {epoch} + the simulation time {obj.sim_time_ns}")
            elif channel.message_encoding == "json":
                obj = json.loads(message.data)
                name = schema.name
                if topic in WELL_KNOWN and name != WELL_KNOWN[topic]:
                    fail(f"{topic}: schema {name}, expected {WELL_KNOWN[topic]}")
                if name == "foxglove.FrameTransforms":
                    pairs = [(t["parent_frame_id"], t["child_frame_id"]) for t in obj["transforms"]]
                    want = [("map", "base_link"), ("base_link", "mrc"), ("mrc", "left_elevon"),
                            ("mrc", "right_elevon"), ("mrc", "rudder")]
                    if pairs != want:
                        fail(f"{topic}: frames {pairs}, expected {want}")
                    for tf in obj["transforms"]:
                        check_stamp(tf["timestamp"], topic)
                        q = tf["rotation"]
                        if abs(sum(q[k] ** 2 for k in "xyzw") - 1.0) > 1e-9:
                            fail(f"{topic}: rotation not a unit quaternion {tf}")
                elif name == "foxglove.LocationFix":
                    check_stamp(obj["timestamp"], topic)
                    if not (-90 <= obj["latitude"] <= 90 and -180 <= obj["longitude"] <= 180):
                        fail(f"{topic}: bad fix {obj}")
                    if len(obj["position_covariance"]) != 9:
                        fail(f"{topic}: covariance must have 9 entries")
                elif name == "foxglove.Log":
                    check_stamp(obj["timestamp"], topic)
                    if obj["level"] not in (1, 2, 3, 4, 5) or not isinstance(obj["message"], str):
                        fail(f"{topic}: bad log line {obj}")
                elif name == "foxglove.SceneUpdate" and topic == "/vehicle_trail":
                    e = obj["entities"][0]
                    if e["frame_id"] != "map" or e["lines"][0]["type"] != 0 or not e["lines"][0]["points"]:
                        fail(f"{topic}: the trail is not a line strip in map")
                elif name == "foxglove.SceneUpdate":
                    frames = [e["frame_id"] for e in obj["entities"]]
                    if frames != ["mrc", "left_elevon", "right_elevon", "rudder"]:
                        fail(f"{topic}: vehicle entities in {frames}")
                    for e in obj["entities"]:
                        t = e["triangles"][0]
                        if not t["points"] or len(t["indices"]) % 3 or max(t["indices"]) >= len(t["points"]):
                            fail(f"{topic}: {e['id']} is not an indexed triangle list")
            else:
                fail(f"{topic}: unexpected encoding {channel.message_encoding}")
    for topic, n in expected.items():
        if counts.get(topic, 0) != n:
            fail(f"{topic}: {counts.get(topic, 0)} messages in the file, {n} published")
    stat_total = summary.statistics.message_count
    if stat_total != sum(counts.values()):
        fail(f"summary counts {stat_total} messages, the file holds {sum(counts.values())}")
    print(json.dumps({"ok": True, "counts": counts, "schemas": schemas}))


main()
