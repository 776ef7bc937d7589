// Foxglove's own client library (npm @foxglove/ws-protocol) against `sensorclouds demo --view`:
// it subscribes to every channel the server advertises and checks each message against the
// JSON schema advertised with its channel (ajv), until every channel delivered messages.
//
//   SC_WEB_MODULES=build/.../web/node_modules node tests/view/foxglove_channels.test.mjs CLI
import { exited, fail, modules, startCli } from "./cli_process.mjs";

const cli = process.argv[2];
if (!cli) fail("usage: foxglove_channels.test.mjs PATH/TO/sensorclouds");
const require = modules();
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const WebSocket = require("ws");
const Ajv = require("ajv");

const expected = ["/sensorclouds/voxels", "/sensorclouds/roi", "/sensorclouds/static_world",
  "/sensorclouds/scene", "/tf", "/sensorclouds/safety", "/sensorclouds/timings",
  "/sensorclouds/health"];
const wanted = (topic) => (topic === "/sensorclouds/static_world" ? 1 : 5);

const run = await startCli(cli, ["demo", "--view", "127.0.0.1:0", "--duration", "40"]);
const started = Date.now();
const ajv = new Ajv({ strict: false, allErrors: true });
const client = new FoxgloveClient({
  ws: new WebSocket(`ws://127.0.0.1:${run.port}/`, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]),
});
const subscriptions = new Map();  // id -> {topic, validate, count}
const subscriptionsSchema = new Map();  // topic -> schema text
const errors = [];
let serverInfo = null;
const done = new Promise((resolve) => {
  client.on("serverInfo", (info) => { serverInfo = info; });
  client.on("advertise", (channels) => {
    for (const c of channels) {
      if (c.encoding !== "json" || c.schemaEncoding !== "jsonschema") {
        errors.push(`${c.topic}: encoding ${c.encoding}/${c.schemaEncoding}, expected json/jsonschema`);
        continue;
      }
      let validate;
      try {
        validate = ajv.compile(JSON.parse(c.schema));
      } catch (e) {
        errors.push(`${c.topic}: its schema ${c.schemaName} does not compile: ${e.message}`);
        continue;
      }
      subscriptions.set(client.subscribe(c.id), { topic: c.topic, schema: c.schemaName, validate, count: 0 });
      subscriptionsSchema.set(c.topic, c.schema);
    }
    const missing = expected.filter((t) => ![...subscriptions.values()].some((s) => s.topic === t));
    if (missing.length) errors.push(`not advertised: ${missing.join(", ")}`);
  });
  client.on("message", ({ subscriptionId, data }) => {
    const s = subscriptions.get(subscriptionId);
    if (!s) return errors.push(`a message for subscription ${subscriptionId}, which it never made`);
    let msg;
    try {
      msg = JSON.parse(new TextDecoder().decode(data));
    } catch (e) {
      return errors.push(`${s.topic}: not JSON: ${e.message}`);
    }
    if (!s.validate(msg)) {
      errors.push(`${s.topic}: does not match ${s.schema}: ${ajv.errorsText(s.validate.errors)}`);
    }
    if (s.count === 0) {
      // The check can fail: without one of its required properties, the message must not pass.
      const schema = JSON.parse(subscriptionsSchema.get(s.topic));
      for (const key of schema.required ?? []) {
        const broken = { ...msg };
        delete broken[key];
        if (s.validate(broken)) errors.push(`${s.topic}: passes its schema without "${key}"`);
      }
      if ((schema.required ?? []).length === 0) errors.push(`${s.topic}: its schema requires nothing`);
    }
    if (s.schema === "foxglove.PointCloud") {
      const bytes = Buffer.from(msg.data, "base64");
      if (msg.point_stride <= 0 || bytes.length % msg.point_stride !== 0)
        errors.push(`${s.topic}: ${bytes.length} data bytes are not whole points of ${msg.point_stride}`);
      for (const f of msg.fields) {
        const size = f.type === 1 ? 1 : 4;
        if (f.offset + size > msg.point_stride) errors.push(`${s.topic}: field ${f.name} beyond the stride`);
      }
    }
    s.count++;
    if ([...subscriptions.values()].every((x) => x.count >= wanted(x.topic))) resolve();
  });
  client.on("error", (e) => errors.push(`client error: ${e.message ?? e}`));
});
let timer;
const timeout = new Promise((_, reject) => { timer = setTimeout(() => reject(new Error("timeout")), 45000); });
try {
  await Promise.race([done, timeout]);
  clearTimeout(timer);
} catch {
  const counts = [...subscriptions.values()].map((s) => `${s.topic} ${s.count}`).join(", ");
  errors.push(`not every channel delivered in 45 s: ${counts}`);
}
client.close();
console.log(`every channel delivered after ${((Date.now() - started) / 1000).toFixed(1)} s`);
run.child.kill("SIGINT");
const code = await exited(run.child);
if (!serverInfo || serverInfo.name !== "sensorclouds") errors.push("no serverInfo from sensorclouds");
if (code !== 0) errors.push(`the demo exited with ${code} after SIGINT`);
if (errors.length) fail(errors.slice(0, 20).join("\n"));
console.log([...subscriptions.values()].map((s) => `${s.topic} (${s.schema}): ${s.count} messages, all valid`).join("\n"));
