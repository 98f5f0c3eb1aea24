// Watch a live flight with the Foxglove WebSocket protocol's own client (@foxglove/ws-protocol):
//   node watch.js URL TOPIC [TOPIC...]
// Subscribes to each TOPIC as it is advertised and prints one JSON line a message:
// {"topic", "logTimeNs" (a decimal string: a uint64), "data" (base64)}, then exits when the
// server closes the connection. The ws package is the WebSocket (Node 20 has none of its own);
// it offers both names of the protocol, foxglove.websocket.v1 (the library's) and
// foxglove.sdk.v1 (the only one the Foxglove SDK's server accepts).
"use strict";
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const WebSocket = require("ws");

const [url, ...topics] = process.argv.slice(2);
const wanted = new Set(topics);
const deadline = Date.now() + 120000;

function connect() {
  const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL, "foxglove.sdk.v1"]);
  ws.binaryType = "arraybuffer";
  ws.on("error", () => {});            // a refused connection: retried below until the server is up
  ws.on("unexpected-response", () => {});
  const client = new FoxgloveClient({ ws });
  const byId = new Map();
  let opened = false;
  client.on("open", () => {
    opened = true;
    process.stderr.write(`subprotocol ${ws.protocol}\n`);
  });
  client.on("advertise", (channels) => {
    for (const channel of channels) {
      if (wanted.has(channel.topic)) {
        byId.set(client.subscribe(channel.id), channel.topic);
      }
    }
  });
  client.on("message", ({ subscriptionId, timestamp, data }) => {
    const bytes = Buffer.from(data.buffer, data.byteOffset, data.byteLength);
    process.stdout.write(JSON.stringify({ topic: byId.get(subscriptionId),
      logTimeNs: timestamp.toString(), data: bytes.toString("base64") }) + "\n");
  });
  client.on("close", () => {
    if (!opened && Date.now() < deadline) {
      setTimeout(connect, 50);
    } else {
      process.exit(opened ? 0 : 2);
    }
  });
}
connect();
