// Reads a recording of `hcm demo --record` back with @mcap/core (the MCAP reference implementation in
// TypeScript), both through the summary's indexes (as Foxglove seeks) and as a stream (every CRC checked),
// and checks every channel the recording promises, its schema, and its messages against that schema.
//   HCM_RECORDING=run.mcap node --test tests/viewer/mcap_readback.test.mjs
import { test } from "node:test";
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { createRequire } from "node:module";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

const viewerDir = join(dirname(fileURLToPath(import.meta.url)), "..", "..", "viewer");
const require = createRequire(join(viewerDir, "package.json"));
const { McapIndexedReader, McapStreamReader } = require("@mcap/core");
const foxglove = require("@foxglove/schemas/jsonschema");
const { decompress } = require("fzstd");
const decompressHandlers = { zstd: (data, size) => decompress(data, new Uint8Array(Number(size))) };

const path = process.env.HCM_RECORDING;
if (!path) throw new Error("set HCM_RECORDING to the recording to read");
const bytes = new Uint8Array(readFileSync(path));

// Topic → schema name every demo recording carries (the default cell has two cameras: bin, tray).
const kExpected = {
  "/robot_description": "hcm.RobotDescription",
  "/joint_states": "foxglove.JointStates",
  "/tf": "foxglove.FrameTransforms",
  "/tcp": "foxglove.PoseInFrame",
  "/area_state": "hcm.AreaState",
  "/cell": "foxglove.SceneUpdate",
  "/monitoring_areas": "foxglove.SceneUpdate",
  "/planned_path": "foxglove.SceneUpdate",
  "/people": "foxglove.SceneUpdate",
  "/obstacles": "foxglove.SceneUpdate",
  "/parts": "foxglove.SceneUpdate",
  "/detections": "foxglove.SceneUpdate",
  "/ws_points": "foxglove.PointCloud",
  "/work_commands": "hcm.WorkCommand",
  "/work_results": "hcm.WorkResult",
  "/log": "foxglove.Log",
};
const kCameraChannels = { depth: "foxglove.RawImage", calibration: "foxglove.CameraCalibration", detections: "foxglove.ImageAnnotations" };

// A small JSON-schema check of what Foxglove's schemas use: types, properties (no unknown field), items,
// oneOf of constants (enums). Returns the first problem or null.
function Check(schema, value, where) {
  if (schema.oneOf) {
    return schema.oneOf.some((s) => s.const === value) ? null : `${where}: ${JSON.stringify(value)} is none of ${schema.title}`;
  }
  const type = schema.type;
  const is = { object: (v) => v !== null && typeof v === "object" && !Array.isArray(v), array: Array.isArray,
    number: (v) => typeof v === "number", integer: Number.isInteger, string: (v) => typeof v === "string",
    boolean: (v) => typeof v === "boolean" };
  if (type && !is[type](value)) return `${where}: expected ${type}, got ${JSON.stringify(value).slice(0, 60)}`;
  if (type === "object" && schema.properties) {
    for (const [k, v] of Object.entries(value)) {
      if (!schema.properties[k]) return `${where}: unknown field '${k}'`;
      const problem = Check(schema.properties[k], v, `${where}.${k}`);
      if (problem) return problem;
    }
  }
  if (type === "array" && schema.items) {
    for (let i = 0; i < value.length; ++i) {
      const problem = Check(schema.items, value[i], `${where}[${i}]`);
      if (problem) return problem;
    }
  }
  return null;
}

function StreamRead() {
  const reader = new McapStreamReader({ validateCrcs: true, decompressHandlers });
  reader.append(bytes);
  const out = { schemas: new Map(), channels: new Map(), messages: [], footer: null, dataEnd: null };
  let r;
  while ((r = reader.nextRecord()) !== undefined) {
    if (r.type === "Schema") out.schemas.set(r.id, r);
    else if (r.type === "Channel") out.channels.set(r.id, r);
    else if (r.type === "Message") out.messages.push(r);
    else if (r.type === "Footer") out.footer = r;
    else if (r.type === "DataEnd") out.dataEnd = r;
  }
  assert.ok(reader.done(), "the stream reader ends on a complete file");
  return out;
}

async function IndexedReader() {
  const readable = {
    size: async () => BigInt(bytes.length),
    read: async (offset, length) => bytes.subarray(Number(offset), Number(offset + length)),
  };
  return McapIndexedReader.Initialize({ readable, decompressHandlers });
}

test("the indexed reader finds every channel with its schema, and Foxglove's schemas as published", async () => {
  const reader = await IndexedReader();
  const byTopic = new Map([...reader.channelsById.values()].map((c) => [c.topic, c]));
  const expected = { ...kExpected };
  for (const camera of ["bin_camera", "tray_camera"])
    for (const [kind, schema] of Object.entries(kCameraChannels)) expected[`/camera/${camera}/${kind}`] = schema;
  for (const [topic, schemaName] of Object.entries(expected)) {
    const channel = byTopic.get(topic);
    assert.ok(channel, `channel ${topic} (have: ${[...byTopic.keys()].join(", ")})`);
    assert.equal(channel.messageEncoding, "json", topic);
    const schema = reader.schemasById.get(channel.schemaId);
    assert.equal(schema.name, schemaName, topic);
    assert.equal(schema.encoding, "jsonschema", topic);
    if (schemaName.startsWith("foxglove.")) {
      assert.deepEqual(JSON.parse(new TextDecoder().decode(schema.data)), foxglove[schemaName.slice(9)],
                       `${topic}: the schema is @foxglove/schemas' ${schemaName}`);
    }
  }
  const stats = reader.statistics;
  assert.ok(stats && stats.messageCount > 1000n, "statistics count the messages");
  for (const [topic, channel] of byTopic) {
    const n = stats.channelMessageCounts.get(channel.id) ?? 0n;
    assert.ok(n > 0n, `${topic} has messages`);
  }
  assert.ok(reader.chunkIndexes.length >= 1, "chunk indexes for seeking");
});

test("seeking through the indexes gives exactly the stream's messages of that window", async () => {
  const stream = StreamRead();
  const reader = await IndexedReader();
  const times = stream.messages.map((m) => m.logTime).sort((a, b) => (a < b ? -1 : a > b ? 1 : 0));
  const start = times[Math.floor(times.length * 0.4)], end = times[Math.floor(times.length * 0.6)];
  let indexed = 0;
  for await (const m of reader.readMessages({ startTime: start, endTime: end })) {
    assert.ok(m.logTime >= start && m.logTime <= end);
    ++indexed;
  }
  const streamed = stream.messages.filter((m) => m.logTime >= start && m.logTime <= end).length;
  assert.equal(indexed, streamed);
  assert.ok(stream.footer.summaryStart > 0n && stream.footer.summaryCrc !== 0, "footer with the summary's CRC");
});

test("every message parses as JSON and fits its schema", () => {
  const stream = StreamRead();
  const decoder = new TextDecoder();
  const counts = new Map();
  for (const m of stream.messages) {
    const channel = stream.channels.get(m.channelId);
    const schema = JSON.parse(decoder.decode(stream.schemas.get(channel.schemaId).data));
    const value = JSON.parse(decoder.decode(m.data));
    const problem = Check(schema, value, channel.topic);
    assert.equal(problem, null);
    counts.set(channel.topic, (counts.get(channel.topic) ?? 0) + 1);
  }
  const commands = counts.get("/work_commands"), results = counts.get("/work_results");
  assert.equal(commands, results, "one work result per work command");
  const depth = counts.get("/camera/bin_camera/depth");
  assert.ok(depth >= commands, "a depth image of the bin for every command");
});
