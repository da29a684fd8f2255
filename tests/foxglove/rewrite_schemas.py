#!/usr/bin/env python3
"""Copies an MCAP log with some JSON schema records replaced, every message kept.

    python3 tests/foxglove/rewrite_schemas.py --in OLD.mcap --schemas DIR --out NEW.mcap

DIR holds `<schema name>.json` files (for example the recorder's current schemas, written by
`GHV_DUMP_SCHEMAS=DIR cargo test -p recorder --test foxglove_schemas`). A `jsonschema` schema
record whose name has a file in DIR gets that file's bytes as its data; every other schema, every
channel (topic, encodings, metadata) and every message (log time, publish time, sequence, data) is
copied unchanged, in file order. It proves a schema fix on an old log without re-running a flight.
Needs PyPI `mcap` and `zstandard`.
"""

import argparse
import os
import sys

from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--in", dest="src", required=True)
    ap.add_argument("--schemas", required=True)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()

    replaced = []
    with open(a.src, "rb") as f, open(a.out, "wb") as g:
        reader = make_reader(f)
        header = reader.get_header()
        w = Writer(g, compression=CompressionType.ZSTD)
        w.start(profile=header.profile, library=header.library)
        schema_ids = {}
        channel_ids = {}
        count = 0
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if schema is not None and schema.id not in schema_ids:
                data = schema.data
                path = os.path.join(a.schemas, schema.name + ".json")
                if schema.encoding == "jsonschema" and os.path.exists(path):
                    with open(path, "rb") as s:
                        data = s.read()
                    replaced.append(schema.name)
                schema_ids[schema.id] = w.register_schema(schema.name, schema.encoding, data)
            if channel.id not in channel_ids:
                channel_ids[channel.id] = w.register_channel(
                    channel.topic,
                    channel.message_encoding,
                    schema_ids[schema.id] if schema is not None else 0,
                    dict(channel.metadata),
                )
            w.add_message(
                channel_ids[channel.id],
                log_time=message.log_time,
                data=message.data,
                publish_time=message.publish_time,
                sequence=message.sequence,
            )
            count += 1
        for m in reader.iter_metadata():
            w.add_metadata(m.name, dict(m.metadata))
        w.finish()
    print(f"{a.out}: {count} messages, schemas replaced: {', '.join(sorted(replaced)) or 'none'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
