#!/usr/bin/env python3
"""Audits the JSON schemas embedded in an MCAP log (or in a folder of `<name>.json` files).

    python3 tests/foxglove/audit_schemas.py (--mcap RUN.mcap | --dir DIR)

For every `jsonschema` schema: (1) the checks of Foxglove's JSON-schema parser (1.48 and
Lichtblick: objects need `properties`, arrays need `items` with a supported type, fields a
supported type or a oneOf of numeric constants); (2) for `foxglove.*` names, a comparison with
the reference schema of `@foxglove/schemas` (node_modules of this folder): every declared field
exists there with a compatible type, and the reference's fields the log's schema leaves out are
listed (informational). Exit 1 on any parser problem or type mismatch. Needs PyPI `mcap` for --mcap.
"""

import argparse
import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REF = os.path.join(HERE, "node_modules", "@foxglove", "schemas", "schemas", "jsonschema")


def parser_problems(s, path, out):
    if s.get("type") != "object":
        out.append(f"{path}: expected \"type\": \"object\"")
        return
    if not isinstance(s.get("properties"), dict):
        out.append(f"{path}: object without \"properties\"")
        return
    for name, f in s["properties"].items():
        here = f"{path}.{name}"
        if "oneOf" in f:
            if not all(isinstance(a.get("const"), (int, float)) for a in f["oneOf"]):
                out.append(f"{here}: oneOf alternatives must have number values")
            continue
        t = f.get("type")
        if t in ("boolean", "number", "integer"):
            continue
        if t == "string":
            if f.get("contentEncoding") not in (None, "base64"):
                out.append(f"{here}: unsupported contentEncoding")
        elif t == "object":
            parser_problems(f, here, out)
        elif t == "array":
            items = f.get("items")
            if not isinstance(items, dict):
                out.append(f"{here}: array without \"items\" (Foxglove: Cannot read properties of undefined (reading 'type'))")
                continue
            it = items.get("type")
            if it == "object":
                parser_problems(items, here + "[]", out)
            elif it not in ("boolean", "number", "integer", "string"):
                out.append(f"{here}[]: unsupported array item type {it!r}")
        else:
            out.append(f"{here}: unsupported type {t!r}")


def kind(f):
    if "oneOf" in f or f.get("type") in ("integer", "number"):
        return "number"
    return f.get("type")


def compare(s, ref, path, bad, info):
    props, rprops = s.get("properties", {}), ref.get("properties", {})
    for name, f in props.items():
        here = f"{path}.{name}"
        r = rprops.get(name)
        if r is None:
            info.append(f"{here}: not in the reference schema (extra field)")
            continue
        if kind(f) != kind(r):
            bad.append(f"{here}: type {kind(f)} but the reference has {kind(r)}")
            continue
        if f.get("type") == "object":
            compare(f, r, here, bad, info)
        elif f.get("type") == "array" and isinstance(f.get("items"), dict) and isinstance(r.get("items"), dict):
            fi, ri = f["items"], r["items"]
            if kind(fi) != kind(ri):
                bad.append(f"{here}[]: item type {kind(fi)} but the reference has {kind(ri)}")
            elif fi.get("type") == "object":
                compare(fi, ri, here + "[]", bad, info)
    for name in rprops:
        if name not in props:
            info.append(f"{path}.{name}: in the reference, not declared here")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--mcap")
    g.add_argument("--dir")
    a = ap.parse_args()
    schemas = []
    if a.mcap:
        from mcap.reader import make_reader

        with open(a.mcap, "rb") as f:
            summary = make_reader(f).get_summary()
        for sc in summary.schemas.values():
            if sc.encoding == "jsonschema":
                schemas.append((sc.name, json.loads(sc.data)))
    else:
        for fn in sorted(os.listdir(a.dir)):
            if fn.endswith(".json"):
                with open(os.path.join(a.dir, fn)) as f:
                    schemas.append((fn[:-5], json.load(f)))
    failed = 0
    for name, s in sorted(schemas):
        probs, bad, info = [], [], []
        parser_problems(s, name, probs)
        ref_file = os.path.join(REF, name.split(".", 1)[1] + ".json") if name.startswith("foxglove.") else None
        if ref_file and os.path.exists(ref_file):
            with open(ref_file) as f:
                compare(s, json.load(f), name, bad, info)
        for p in probs + bad:
            print(f"FAIL {p}")
        for p in info:
            print(f"info {p}")
        failed += len(probs) + len(bad)
        print(f"{'ok  ' if not probs and not bad else 'FAIL'} {name}: {len(probs)} parser problems, {len(bad)} type mismatches")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
