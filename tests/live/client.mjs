// A Foxglove WebSocket client (the protocol Foxglove itself speaks): connects to the live view,
// subscribes to /live/scene and /live/metrics, decodes every message (protobuf SceneUpdate with
// the schema the server advertises, JSON metrics) and prints a JSON summary.
//   node client.mjs ws://127.0.0.1:8765 SECONDS
// It tries to connect until SECONDS have passed, and prints when the server closes the connection
// (the run is over) or at SECONDS, whichever comes first: a slow start-up costs no data.
import wsProtocol from "@foxglove/ws-protocol";
import protobuf from "protobufjs";
import descriptor from "protobufjs/ext/descriptor/index.js";
import WebSocket from "ws";

const { FoxgloveClient } = wsProtocol;

const [url, seconds] = [process.argv[2], Number(process.argv[3] ?? 10)];
const wanted = new Set(["/live/scene", "/live/metrics"]);
const out = { connected: false, channels: {}, scene: 0, metrics: 0, rod_points: [], target_points: [], p_err: [],
              m_c_len: [], errors: [], last: {} };
const subs = new Map();
const deadline = Date.now() + seconds * 1000;

function connect() {
  // foxglove-sdk servers speak the protocol as "foxglove.sdk.v1" (0.30 accepts only that name);
  // @foxglove/ws-protocol 0.8.0 names it "foxglove.websocket.v1": offer both, the server picks.
  const ws = new WebSocket(url, ["foxglove.sdk.v1", FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
  const client = new FoxgloveClient({ ws });
  client.on("open", () => { out.connected = true; });
  client.on("error", () => {});
  ws.on("close", () => {
    if (out.connected) finish();
    else if (Date.now() < deadline) setTimeout(connect, 200);
  });
  ws.on("open", () => { out.subprotocol = ws.protocol; });
  client.on("advertise", (channels) => {
    for (const ch of channels) {
      if (!wanted.has(ch.topic)) continue;
      out.channels[ch.topic] = { encoding: ch.encoding, schemaName: ch.schemaName, schemaEncoding: ch.schemaEncoding };
      let decode;
      if (ch.encoding === "protobuf") {
        const fds = descriptor.FileDescriptorSet.decode(Buffer.from(ch.schema, "base64"));
        const type = protobuf.Root.fromDescriptor(fds).lookupType(ch.schemaName);
        decode = (bytes) => type.toObject(type.decode(bytes), { defaults: true });
      } else {
        decode = (bytes) => JSON.parse(new TextDecoder().decode(bytes));
      }
      subs.set(client.subscribe(ch.id), { topic: ch.topic, decode });
    }
  });
  client.on("message", ({ subscriptionId, data }) => {
    const sub = subs.get(subscriptionId);
    if (!sub) return;
    try {
      const msg = sub.decode(new Uint8Array(data.buffer, data.byteOffset, data.byteLength));
      if (sub.topic === "/live/scene") {
        out.scene += 1;
        for (const e of msg.entities) {
          (e.id === "rod" ? out.rod_points : out.target_points).push(e.lines[0].points.length);
          const ts = e.timestamp ?? {};   // google.protobuf.Timestamp: seconds, nanos
          out.last[e.id] = { t: Number(ts.seconds ?? 0) + 1e-9 * Number(ts.nanos ?? 0),
                             yz: e.lines[0].points.map((q) => [q.y, q.z]), rgba: e.lines[0].color };
        }
      } else {
        out.metrics += 1;
        out.p_err.push(msg.p_err);
        out.m_c_len.push(msg.m_c.length);
      }
    } catch (err) {
      out.errors.push(String(err));
    }
  });
  return client;
}

function finish() {
  const pick = (a) => [a.length, a.slice(0, 3), a.slice(-3)];
  console.log(JSON.stringify({ ...out, rod_points: pick(out.rod_points), target_points: pick(out.target_points),
                               p_err: pick(out.p_err), m_c_len: pick(out.m_c_len) }));
  process.exit(0);
}

connect();
setTimeout(finish, seconds * 1000);
