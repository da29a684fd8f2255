#!/usr/bin/env node
// Validates every foxglove.* message of a GHV flight log with readers independent of the
// recorder: npm `@mcap/core` reads the file (indexed reader, `fzstd` for the zstd chunks) and
// `ajv` validates each JSON message against the reference schemas of `@foxglove/schemas`:
// every field of the schemas Foxglove Studio 1.48 bundles (`@foxglove/schemas@1.2.0`) is
// required, and any other field must be one the current schemas declare
// (`@foxglove/schemas@2.1.0`, installed as `foxglove-schemas-current`), with its type; nothing
// else is allowed, so a missing, misspelled or mistyped field fails. Also checks what the
// schemas cannot say: the time stamps inside the messages are the message's log time, publish
// time is log time, the transforms chain map -> base_link -> mrc -> the three surfaces with
// unit quaternions, and the log declares its log-time convention.
//
//   node tests/foxglove/validate_foxglove.mjs RUN.mcap
//   node tests/foxglove/validate_foxglove.mjs --dump-schemas DIR   (the merged schemas, for
//        validate_foxglove.py)
//
// Prints one JSON line ({"ok": true, "counts": {...}}); exit 1 on the first invalid message.
import fs from "node:fs";
import path from "node:path";
import { fileURLToPath } from "node:url";

import { createRequire } from "node:module";

import { McapIndexedReader } from "@mcap/core";
import Ajv from "ajv";
import { decompress } from "fzstd";

const HERE = path.dirname(fileURLToPath(import.meta.url));
const REF = path.join(HERE, "node_modules", "@foxglove", "schemas", "schemas", "jsonschema");
const CURRENT = createRequire(import.meta.url)("foxglove-schemas-current/jsonschema");

/**
 * The schema to validate against: the current schema's fields and types, the fields of the
 * 1.48 schema (`old`) required (every field of an object 1.48 does not know, when present),
 * nothing undeclared.
 */
function merge(old, cur) {
  const s = { ...cur };
  if (cur.type === "object" && cur.properties) {
    const oldProps = old?.properties;
    s.properties = Object.fromEntries(Object.entries(cur.properties).map(([k, v]) => [k, merge(oldProps?.[k], v)]));
    s.required = Object.keys(oldProps ?? cur.properties);
    for (const k of s.required) if (!(k in s.properties)) throw new Error(`${cur.title}: ${k} of 1.2.0 is gone from the current schema`);
    s.additionalProperties = false;
  }
  if (cur.type === "array" && cur.items) s.items = merge(old?.items, cur.items);
  return s;
}

function schemaFor(name) {
  const short = name.replace(/^foxglove\./, "");
  const ref = path.join(REF, `${short}.json`);
  if (!fs.existsSync(ref) || !CURRENT[short]) return undefined;
  return merge(JSON.parse(fs.readFileSync(ref, "utf8")), CURRENT[short]);
}

if (process.argv[2] === "--dump-schemas") {
  const dir = process.argv[3];
  fs.mkdirSync(dir, { recursive: true });
  for (const name of ["FrameTransforms", "LocationFix", "Log", "SceneUpdate"]) {
    fs.writeFileSync(path.join(dir, `foxglove.${name}.json`), JSON.stringify(schemaFor(`foxglove.${name}`), null, 1));
  }
  process.exit(0);
}

function fail(msg) {
  console.log(JSON.stringify({ ok: false, error: msg }));
  process.exit(1);
}

const file = process.argv[2];
if (!file || !fs.existsSync(file)) {
  console.error("usage: node tests/foxglove/validate_foxglove.mjs RUN.mcap");
  process.exit(2);
}
const fd = fs.openSync(file, "r");
const size = BigInt(fs.fstatSync(fd).size);
const readable = {
  size: async () => size,
  read: async (offset, length) => {
    const buf = Buffer.alloc(Number(length));
    fs.readSync(fd, buf, 0, Number(length), Number(offset));
    return new Uint8Array(buf.buffer, buf.byteOffset, buf.byteLength);
  },
};
const reader = await McapIndexedReader.Initialize({
  readable,
  decompressHandlers: { zstd: (data, size) => decompress(data, new Uint8Array(Number(size))) },
});
const records = [];
for await (const m of reader.readMetadata({ name: "ghv.log_time" })) records.push(m);
const convention = records[0];
if (!convention || convention.metadata.get("convention") !== "epoch+sim") {
  fail("no ghv.log_time metadata record declaring the epoch+sim convention");
}
const epochNs = BigInt(convention.metadata.get("epoch_ns"));

const ajv = new Ajv({ allErrors: false, strict: false });
const validators = new Map();
function validator(name) {
  if (!validators.has(name)) {
    const schema = schemaFor(name);
    if (!schema) fail(`${name}: no reference schema in @foxglove/schemas`);
    validators.set(name, ajv.compile(schema));
  }
  return validators.get(name);
}

const ns = (t) => BigInt(t.sec) * 1000000000n + BigInt(t.nsec);
const counts = {};
let first;
const decoder = new TextDecoder();
for await (const m of reader.readMessages()) {
  const ch = reader.channelsById.get(m.channelId);
  const schema = reader.schemasById.get(ch.schemaId);
  first ??= m.logTime;
  if (m.publishTime !== m.logTime) fail(`${ch.topic}: publish time ${m.publishTime} differs from log time ${m.logTime}`);
  if (m.logTime < epochNs) fail(`${ch.topic}: log time ${m.logTime} before the epoch ${epochNs}`);
  if (!schema?.name.startsWith("foxglove.")) continue;
  if (ch.messageEncoding !== "json" || schema.encoding !== "jsonschema") fail(`${ch.topic}: ${ch.messageEncoding}/${schema.encoding}, expected json/jsonschema`);
  const obj = JSON.parse(decoder.decode(m.data));
  const v = validator(schema.name);
  if (!v(obj)) fail(`${ch.topic} at ${m.logTime}: not a valid ${schema.name}: ${ajv.errorsText(v.errors)}`);
  const stamps = [];
  if (schema.name === "foxglove.FrameTransforms") {
    const tf = obj.transforms;
    const pairs = tf.map((t) => `${t.parent_frame_id}>${t.child_frame_id}`).join(",");
    if (pairs !== "map>base_link,base_link>mrc,mrc>left_elevon,mrc>right_elevon,mrc>rudder") fail(`${ch.topic}: frames ${pairs}`);
    for (const t of tf) {
      const q = t.rotation;
      if (Math.abs(q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2 - 1) > 1e-9) fail(`${ch.topic}: quaternion of ${t.child_frame_id} not unit`);
      stamps.push(t.timestamp);
    }
  } else if (schema.name === "foxglove.SceneUpdate") {
    for (const e of obj.entities) stamps.push(e.timestamp);
  } else {
    stamps.push(obj.timestamp);
  }
  for (const s of stamps) {
    if (ns(s) !== m.logTime) fail(`${ch.topic}: time stamp ${ns(s)} is not the log time ${m.logTime}`);
  }
  counts[ch.topic] = (counts[ch.topic] ?? 0) + 1;
}
if (first !== epochNs) fail(`the first message is at ${first}, not at the epoch ${epochNs}`);
if (!counts["/tf"] || !counts["/vehicle_model"] || !counts["/location"]) fail(`missing foxglove channels: ${JSON.stringify(counts)}`);
console.log(JSON.stringify({ ok: true, reader: "@mcap/core + ajv + @foxglove/schemas", epoch_ns: String(epochNs), counts }));
