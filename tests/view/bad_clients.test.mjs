// Misbehaving viewers against `sensorclouds demo --view`: garbage text, a binary frame, unknown
// operations, a message far beyond the size limit, a client that stops reading, and more clients
// than the server takes. Each is ignored, disconnected or refused; a well-behaved client keeps
// getting the monitor's state cycle after cycle, and the demo ends normally.
import net from "node:net";
import { exited, fail, modules, startCli } from "./cli_process.mjs";

const cli = process.argv[2];
if (!cli) fail("usage: bad_clients.test.mjs PATH/TO/sensorclouds");
const require = modules();
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const WebSocket = require("ws");

const run = await startCli(cli, ["demo", "--view", "127.0.0.1:0", "--duration", "14",
  "--view-clients", "4"]);
const url = `ws://127.0.0.1:${run.port}/`;
const errors = [];
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const open = (protocols = [FoxgloveClient.SUPPORTED_SUBPROTOCOL]) => new Promise((resolve) => {
  const ws = new WebSocket(url, protocols);
  ws.on("open", () => resolve({ ws, ok: true }));
  ws.on("unexpected-response", (_req, res) => resolve({ ws, ok: false, status: res.statusCode }));
  ws.on("error", () => resolve({ ws, ok: false, status: -1 }));
});

// The good client: the state's cycle numbers.
const good = new FoxgloveClient({ ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]) });
const cycles = [];
let safetySub = -1;
good.on("advertise", (channels) => {
  const c = channels.find((x) => x.topic === "/sensorclouds/safety");
  safetySub = good.subscribe(c.id);
});
good.on("message", ({ subscriptionId, data }) => {
  if (subscriptionId === safetySub) cycles.push(JSON.parse(new TextDecoder().decode(data)).cycle);
});
await sleep(1500);
const before = cycles.length;
const firstCycle = cycles[cycles.length - 1];

// Garbage and unknown operations: ignored, the connection stays.
const g = await open();
const statuses = [];
g.ws.on("message", (data, binary) => { if (!binary) statuses.push(JSON.parse(data.toString()).op); });
for (const m of ["not json", "{}", '{"op":"advertise","channels":[]}', '{"op":"callService"}',
  '{"op":"subscribe","subscriptions":[{"id":"x","channelId":0}]}', '{"op":"unsubscribe","subscriptionIds":[9]}'])
  g.ws.send(m);
g.ws.send(Buffer.from([2, 0, 0, 0, 1, 2, 3]));  // a client message frame: not taken
// A huge message: disconnected with 1009.
const h = await open();
const hugeClosed = new Promise((r) => h.ws.on("close", (code) => r(code)));
h.ws.send("x".repeat(4 << 20));
// A client that subscribes to every channel and never reads again: a raw socket (a WebSocket
// library would resume reading on its own), its handshake and one masked text frame by hand.
const stalled = await new Promise((resolve, reject) => {
  const sock = net.connect(run.port, "127.0.0.1", () => {
    sock.write("GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n" +
      "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n" +
      `Sec-WebSocket-Protocol: ${FoxgloveClient.SUPPORTED_SUBPROTOCOL}\r\n\r\n`);
  });
  let head = "";
  sock.on("data", (chunk) => {
    head += chunk.toString("latin1");
    if (!head.includes("\r\n\r\n")) return;
    sock.removeAllListeners("data");
    sock.pause();  // from here on nothing is read
    if (!head.startsWith("HTTP/1.1 101")) return reject(new Error(head.split("\r\n")[0]));
    const text = Buffer.from(JSON.stringify({ op: "subscribe",
      subscriptions: [0, 1, 2, 3, 4, 5, 6, 7].map((c) => ({ id: c + 1, channelId: c })) }));
    const mask = Buffer.from([1, 2, 3, 4]);
    const frame = Buffer.concat([Buffer.from([0x81, 0x80 | 126, text.length >> 8, text.length & 255]),
      mask, Buffer.from(text.map((b, i) => b ^ mask[i % 4]))]);
    sock.write(frame);
    resolve(sock);
  });
  sock.on("error", reject);
});
const hugeCode = await Promise.race([hugeClosed, sleep(5000).then(() => "open")]);
// 1009 (too big) when the close frame gets through; 1006 when the socket closes under the
// rest of the 4 MiB still being sent.
if (hugeCode !== 1009 && hugeCode !== 1006) errors.push(`a 4 MiB message: connection ${hugeCode}, expected it closed`);
await sleep(1000);
if (g.ws.readyState !== WebSocket.OPEN) errors.push("the garbage client was disconnected; it should be ignored");
if (!statuses.includes("status")) errors.push("no status message told the garbage client what was ignored");
// Beyond the limit (4: good, garbage, stalled, and one more) and without the subprotocol.
const extra = [];
for (let i = 0; i < 3; i++) extra.push(await open());
const refused = extra.filter((e) => !e.ok);
if (refused.length !== 2 || refused.some((e) => e.status !== 503))
  errors.push(`beyond 4 clients: ${JSON.stringify(extra.map((e) => e.ok ? "accepted" : e.status))}, expected one accepted and 503 twice`);
const noProtocol = await open([]);
if (noProtocol.ok || noProtocol.status !== 400) errors.push(`without the subprotocol: ${noProtocol.status}, expected 400`);

// The cycle went on: the good client got the state throughout, in order.
await sleep(3000);
const after = cycles.length - before;
const advanced = cycles[cycles.length - 1] - firstCycle;
if (after < 10 || advanced < 100)
  errors.push(`over the misbehaviour the good client got ${after} states, ${advanced} cycles on`);
for (let i = 1; i < cycles.length; i++) if (cycles[i] <= cycles[i - 1]) { errors.push("cycles went backwards"); break; }
const code = await exited(run.child);
if (code !== 0) errors.push(`the demo exited with ${code}`);
const summary = run.lines.find((l) => l.startsWith("viewer:") && l.includes("captures sent")) ?? "";
console.log(summary);
const m = /(\d+) frames dropped for slow clients, (\d+) clients refused, (\d+) client messages ignored/.exec(summary);
if (!m) errors.push(`no viewer summary: ${summary}`);
else {
  if (Number(m[1]) === 0) errors.push("the stalled client lost no frames");
  if (Number(m[2]) < 3) errors.push(`${m[2]} clients refused, expected 3`);
  if (Number(m[3]) < 7) errors.push(`${m[3]} messages ignored, expected 7`);
}
for (const c of [g, h, ...extra, noProtocol]) c.ws.terminate();
stalled.destroy();
good.close();
if (errors.length) fail([...errors, ...run.logs].join("\n"));
console.log(`misbehaving clients ignored, refused or disconnected; the good client got ${after} states meanwhile; ${summary}`);
