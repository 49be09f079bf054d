// Reads a rig log with Foxglove's own libraries, as a viewer or a program in another language
// would: @mcap/core (the indexed reader, and the stream reader for the file order), the zstd
// decompressor of @mcap/support, protobufjs for the protobuf topics (from the schema's
// FileDescriptorSet), ajv for the JSON topics (against their JSON schemas). Prints a JSON
// summary on stdout; every problem is listed in "errors".
import { open, readFile } from "node:fs/promises";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { FileHandleReadable } from "@mcap/nodejs";
import { loadDecompressHandlers } from "@mcap/support";
import protobuf from "protobufjs";
import descriptor from "protobufjs/ext/descriptor/index.js";
import Ajv from "ajv";

const path = process.argv[2];
const decompressHandlers = await loadDecompressHandlers();
const errors = [];
const ajv = new Ajv({ strict: false, allErrors: true });
const text = new TextDecoder();

function decoderFor(channel, schema) {
  if (channel.messageEncoding === "protobuf") {
    if (schema.encoding !== "protobuf") throw new Error(`${channel.topic}: schema ${schema.encoding}`);
    const root = protobuf.Root.fromDescriptor(descriptor.FileDescriptorSet.decode(schema.data));
    const type = root.lookupType(schema.name);
    return (data) => type.toObject(type.decode(data), { longs: Number, defaults: true });
  }
  if (channel.messageEncoding === "json") {
    if (schema.encoding !== "jsonschema") throw new Error(`${channel.topic}: schema ${schema.encoding}`);
    const validate = ajv.compile(JSON.parse(text.decode(schema.data)));
    return (data) => {
      const value = JSON.parse(text.decode(data));
      if (!validate(value)) throw new Error(ajv.errorsText(validate.errors));
      return value;
    };
  }
  throw new Error(`${channel.topic}: message encoding ${channel.messageEncoding} has no schema`);
}

// 1. the indexed reader: every message decoded against its schema
const handle = await open(path, "r");
const reader = await McapIndexedReader.Initialize({
  readable: new FileHandleReadable(handle), decompressHandlers,
});
const decoders = new Map();
for (const [id, channel] of reader.channelsById) {
  try {
    decoders.set(id, decoderFor(channel, reader.schemasById.get(channel.schemaId)));
  } catch (e) {
    errors.push(String(e));
  }
}
const topics = {};
for await (const msg of reader.readMessages()) {
  const channel = reader.channelsById.get(msg.channelId);
  const t = (topics[channel.topic] ??= {
    count: 0, schema: reader.schemasById.get(channel.schemaId)?.name ?? "", first: null,
  });
  t.count += 1;
  try {
    const value = decoders.get(msg.channelId)(msg.data);
    t.first ??= value;
  } catch (e) {
    if (errors.length < 20) errors.push(`${channel.topic} message ${t.count}: ${e}`);
  }
}
await handle.close();

// 2. the stream reader: log times in file order, per topic and across the file
const stream = new McapStreamReader({ decompressHandlers });
stream.append(await readFile(path));
const names = new Map();
let last = -1n;
const lastPerTopic = new Map();
let fileOrderMessages = 0;
for (let rec; (rec = stream.nextRecord()); ) {
  if (rec.type === "Channel") names.set(rec.id, rec.topic);
  if (rec.type !== "Message") continue;
  fileOrderMessages += 1;
  const topic = names.get(rec.channelId);
  if (rec.logTime < last && errors.length < 20) errors.push(`log time goes back at ${topic}`);
  if (rec.logTime < (lastPerTopic.get(topic) ?? -1n) && errors.length < 20) {
    errors.push(`log time goes back within ${topic}`);
  }
  last = rec.logTime;
  lastPerTopic.set(topic, rec.logTime);
}
console.log(JSON.stringify({ topics, fileOrderMessages, errors }));
