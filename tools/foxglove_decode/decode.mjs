// Decode every message of MCAP files the way Foxglove does for `ros2msg` schemas:
// @mcap/core reads the file (zstd chunks through @foxglove/wasm-zstd), @foxglove/rosmsg parses
// each schema (ros2: true), @foxglove/rosmsg2-serialization's MessageReader decodes the CDR.
// Usage: node decode.mjs FILE.mcap [...]; prints {"file": {"topic": count}} as JSON; exits 1
// naming the file, topic and error of the first schema or message it cannot decode.
import { readFileSync } from "node:fs";
import { McapStreamReader } from "@mcap/core";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import zstd from "@foxglove/wasm-zstd";

await zstd.isLoaded;
const decompressHandlers = {
  zstd: (buffer, decompressedSize) => zstd.decompress(buffer, Number(decompressedSize)),
};

function decodeFile(path) {
  const reader = new McapStreamReader({ decompressHandlers, validateCrcs: true });
  reader.append(readFileSync(path));
  const schemas = new Map();
  const channels = new Map();
  const counts = {};
  for (let record; (record = reader.nextRecord()); ) {
    if (record.type === "Schema") {
      schemas.set(record.id, record);
    } else if (record.type === "Channel" && !channels.has(record.id)) {
      // (the summary section repeats the schemas and channels)
      const schema = schemas.get(record.schemaId);
      if (schema === undefined || schema.encoding !== "ros2msg") {
        throw new Error(`${path}: topic ${record.topic}: schema ${record.schemaId} is not ros2msg`);
      }
      let definitions;
      try {
        definitions = parse(new TextDecoder().decode(schema.data), { ros2: true });
      } catch (err) {
        throw new Error(`${path}: topic ${record.topic}: schema ${schema.name}: ${err.message}`);
      }
      channels.set(record.id, { topic: record.topic, reader: new MessageReader(definitions) });
      counts[record.topic] = 0;
    } else if (record.type === "Message") {
      const channel = channels.get(record.channelId);
      try {
        channel.reader.readMessage(record.data);
      } catch (err) {
        throw new Error(`${path}: topic ${channel.topic}: message ${counts[channel.topic]}: ` +
                        err.message);
      }
      counts[channel.topic] += 1;
    }
  }
  if (!reader.done()) {
    throw new Error(`${path}: the file ends inside a record`);
  }
  return counts;
}

const out = {};
try {
  for (const path of process.argv.slice(2)) {
    out[path] = decodeFile(path);
  }
} catch (err) {
  console.error(err.message);
  process.exit(1);
}
console.log(JSON.stringify(out));
