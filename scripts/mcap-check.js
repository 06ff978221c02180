// A check of MCAP recordings in the spirit of `mcap doctor`, with @mcap/core, the
// TypeScript MCAP library the Foxglove app reads files with (for when the Go `mcap`
// CLI is not at hand). It reads every record in file order with CRCs validated
// (schemas before channels, channels before messages, each message inside its chunk's
// time range, every JSON payload and JSON Schema parsing, a chunk index per chunk,
// statistics agreeing with the records), then reads every message through the index as
// a viewer opens a file. Exit status 0: no problems; 1: problems, listed; 2: unreadable.
//
//   npm install --prefix DIR @mcap/core @mcap/nodejs @mcap/support   # once, outside the repo
//   NODE_PATH=DIR/node_modules node scripts/mcap-check.js FILE.mcap
const { McapStreamReader, McapIndexedReader } = require("@mcap/core");
const { FileHandleReadable } = require("@mcap/nodejs");
const { loadDecompressHandlers } = require("@mcap/support");
const fs = require("fs");

function coreVersion() {
  const path = require("path");
  let dir = path.dirname(require.resolve("@mcap/core"));
  while (!(fs.existsSync(`${dir}/package.json`) && dir.endsWith("core"))) {
    if (path.dirname(dir) === dir) return "(version unknown)";
    dir = path.dirname(dir);
  }
  return JSON.parse(fs.readFileSync(`${dir}/package.json`)).version;
}

async function main(path) {
  const decompressHandlers = await loadDecompressHandlers();
  const problems = [], warnings = [];
  // 1. every record in file order, CRCs checked
  const stream = new McapStreamReader({ includeChunks: true, decompressHandlers, validateCrcs: true });
  stream.append(fs.readFileSync(path));
  const schemas = new Map(), channels = new Map(), perChannel = new Map();
  let messages = 0, chunks = 0, chunkIndexes = 0, stats = null, footer = false, inChunk = null;
  const compressions = new Set();
  let minT = null, maxT = null;
  for (let rec; (rec = stream.nextRecord()); ) {
    // a chunk's records (schemas, channels, messages) come right after it; any other
    // record ends it (message indexes follow a chunk when written, but may be left out)
    if (!["Message", "Chunk", "Schema", "Channel"].includes(rec.type)) inChunk = null;
    switch (rec.type) {
      case "Schema": schemas.set(rec.id, rec); break;
      case "Channel":
        if (rec.schemaId !== 0 && !schemas.has(rec.schemaId)) problems.push(`channel ${rec.topic}: schema ${rec.schemaId} not defined before it`);
        channels.set(rec.id, rec); break;
      case "Chunk":
        chunks++; compressions.add(rec.compression || "uncompressed");
        inChunk = { start: rec.messageStartTime, end: rec.messageEndTime, last: null }; break;
      case "Message": {
        messages++;
        const ch = channels.get(rec.channelId);
        if (!ch) { problems.push(`message on channel ${rec.channelId} before its channel`); break; }
        perChannel.set(rec.channelId, (perChannel.get(rec.channelId) || 0n) + 1n);
        const t = rec.logTime;
        if (minT === null || t < minT) minT = t;
        if (maxT === null || t > maxT) maxT = t;
        if (inChunk) {
          if (t < inChunk.start || t > inChunk.end) problems.push(`${ch.topic}: log time ${t} outside its chunk [${inChunk.start}, ${inChunk.end}]`);
          if (inChunk.last !== null && t < inChunk.last) warnings.push(`${ch.topic}: log time ${t} before the previous message's in its chunk`);
          inChunk.last = t;
        }
        if (ch.messageEncoding === "json") {
          try { JSON.parse(new TextDecoder().decode(rec.data)); } catch (e) { problems.push(`${ch.topic}: not JSON`); }
        }
        break;
      }
      case "ChunkIndex": chunkIndexes++; break;
      case "Statistics": stats = rec; break;
      case "Footer": footer = true; break;
    }
  }
  if (!stream.done()) problems.push("the file does not end with its footer and magic");
  if (!footer) problems.push("no footer");
  if (!stats) problems.push("no statistics"); else {
    const want = { messageCount: BigInt(messages), schemaCount: schemas.size, channelCount: channels.size, chunkCount: chunks };
    for (const [k, v] of Object.entries(want)) if (stats[k] !== v) problems.push(`statistics ${k} ${stats[k]} but ${v} in the file`);
    for (const [id, n] of perChannel) if (stats.channelMessageCounts.get(id) !== n) problems.push(`statistics: channel ${id} ${stats.channelMessageCounts.get(id)} messages but ${n}`);
    if (messages && (stats.messageStartTime !== minT || stats.messageEndTime !== maxT)) problems.push("statistics start/end time do not match the messages'");
  }
  if (chunkIndexes !== chunks) problems.push(`${chunks} chunks but ${chunkIndexes} chunk indexes`);
  for (const s of schemas.values()) {
    if (s.encoding === "jsonschema") { try { JSON.parse(new TextDecoder().decode(s.data)); } catch (e) { problems.push(`schema ${s.name}: not JSON`); } }
  }
  // 2. as a viewer opens it: the summary, then every message through the index
  const handle = await fs.promises.open(path, "r");
  let indexed = 0, reader = null;
  try {
    reader = await McapIndexedReader.Initialize({ readable: new FileHandleReadable(handle), decompressHandlers });
    for await (const _ of reader.readMessages({ validateCrcs: true })) indexed++;
    if (indexed !== messages) problems.push(`the index gives ${indexed} messages, the file holds ${messages}`);
  } catch (e) {
    problems.push(`no indexed read: ${e.message}`);
  }
  await handle.close();
  const size = fs.statSync(path).size;
  const version = coreVersion();
  console.log(`@mcap/core ${version}: ${path}: ${size} bytes`);
  console.log(`stream read, CRCs checked: ${messages} messages in ${chunks} chunks (${[...compressions].join(", ") || "none"}), ${channels.size} channels, ${schemas.size} JSON schemas`);
  console.log(`indexed read (as a viewer opens it): ${indexed} messages, ${reader ? reader.chunkIndexes.length : 0} chunk indexes, ${reader ? reader.channelsById.size : 0} channels`);
  for (const w of warnings.slice(0, 5)) console.log(`warning: ${w}`);
  if (warnings.length) console.log(`${warnings.length} warnings`);
  for (const p of problems.slice(0, 20)) console.log(`problem: ${p}`);
  console.log(problems.length ? `${problems.length} problems` : "no problems: CRCs, statistics, chunk times and indexes agree with the records");
  process.exitCode = problems.length ? 1 : 0;
}
main(process.argv[2]).catch((e) => { console.log(`error: ${e.message}`); process.exitCode = 2; });
