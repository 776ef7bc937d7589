// The SensorClouds viewer: a Foxglove WebSocket client (the server that served this page) drawing
// the cell with three.js: the voxels coloured by the field picked, the static world, the
// regions by state, the robot's links, the sensors' frusta, the monitor's state in a banner and
// the stage timings as a live plot.
import * as THREE from "three";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";
import { FoxgloveClient } from "@foxglove/ws-protocol";

const $ = (id) => document.getElementById(id);

// ---- colour maps ----------------------------------------------------------------------------
const maps = {
  // Cold to hot, as thermal cameras draw it: dark blue, purple, red, orange, pale yellow.
  thermal: [[0.0, [0.05, 0.05, 0.3]], [0.35, [0.5, 0.05, 0.6]], [0.6, [0.9, 0.1, 0.2]],
            [0.8, [1.0, 0.55, 0.0]], [1.0, [1.0, 1.0, 0.6]]],
  viridis: [[0.0, [0.27, 0.0, 0.33]], [0.25, [0.23, 0.32, 0.55]], [0.5, [0.13, 0.57, 0.55]],
            [0.75, [0.37, 0.79, 0.38]], [1.0, [0.99, 0.91, 0.14]]],
};
function sample(map, t) {
  if (!(t >= 0)) t = 0;
  if (t > 1) t = 1;
  for (let i = 1; i < map.length; i++) {
    const [t1, c1] = map[i];
    if (t <= t1) {
      const [t0, c0] = map[i - 1];
      const f = (t - t0) / (t1 - t0);
      return [c0[0] + f * (c1[0] - c0[0]), c0[1] + f * (c1[1] - c0[1]), c0[2] + f * (c1[2] - c0[2])];
    }
  }
  return map[map.length - 1][1];
}
const NO_VALUE = [0.32, 0.34, 0.38];
const MASK_OFF = [0.25, 0.3, 0.38];
const MASK_ON = [0.1, 0.95, 0.95];
// How each field is coloured: a fixed range where the quantity has one.
function scaleFor(name, type, values) {
  if (type === 1) return { kind: "mask", lo: 0, hi: 1 };
  if (name === "temperature") return { kind: "thermal", lo: 20, hi: 38, unit: "°C" };
  if (name.startsWith("occupancy")) return { kind: "viridis", lo: 0, hi: 1 };
  // Otherwise the 2nd to 98th percentile of what this message holds.
  const finite = values.filter((v) => Number.isFinite(v)).sort((a, b) => a - b);
  if (finite.length === 0) return { kind: "viridis", lo: 0, hi: 1 };
  const lo = finite[Math.floor(0.02 * (finite.length - 1))];
  let hi = finite[Math.floor(0.98 * (finite.length - 1))];
  if (!(hi > lo)) hi = lo + 1;
  return { kind: "viridis", lo, hi };
}

// ---- the scene --------------------------------------------------------------------------------
const container = $("view");
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio);
renderer.setSize(window.innerWidth, window.innerHeight);
renderer.setClearColor(0x15181d);
container.appendChild(renderer.domElement);
const scene = new THREE.Scene();
THREE.Object3D.DEFAULT_UP.set(0, 0, 1);
const camera = new THREE.PerspectiveCamera(50, window.innerWidth / window.innerHeight, 0.05, 100);
camera.up.set(0, 0, 1);
camera.position.set(4.6, -4.2, 3.6);
const controls = new OrbitControls(camera, renderer.domElement);
controls.target.set(0, 0, 0.7);
controls.update();
scene.add(new THREE.AmbientLight(0xffffff, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 1.4);
sun.position.set(3, -2, 6);
scene.add(sun);
const grid = new THREE.GridHelper(6, 12, 0x3a4350, 0x262c35);
grid.rotation.x = Math.PI / 2;
scene.add(grid);
scene.add(new THREE.AxesHelper(0.5));

function makePoints(size, opacity = 1) {
  const geometry = new THREE.BufferGeometry();
  const material = new THREE.PointsMaterial({ size, vertexColors: true, sizeAttenuation: true,
    transparent: opacity < 1, opacity });
  const points = new THREE.Points(geometry, material);
  points.frustumCulled = false;
  scene.add(points);
  return points;
}
const voxelPoints = makePoints(0.03);
const worldPoints = makePoints(0.022, 0.35);
const roiPoints = makePoints(0.034);
roiPoints.visible = false;
const sceneGroup = new THREE.Group();
scene.add(sceneGroup);

window.addEventListener("resize", () => {
  camera.aspect = window.innerWidth / window.innerHeight;
  camera.updateProjectionMatrix();
  renderer.setSize(window.innerWidth, window.innerHeight);
  dirty = true;
});

// ---- decoding ---------------------------------------------------------------------------------
const decoder = new TextDecoder();
function base64Bytes(text) {
  const bin = atob(text);
  const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  return bytes;
}
// A foxglove.PointCloud -> {count, positions: Float32Array, fields: {name: {type, values}}}.
function decodeCloud(msg) {
  const bytes = base64Bytes(msg.data);
  const stride = msg.point_stride;
  const count = stride > 0 ? Math.floor(bytes.length / stride) : 0;
  const view = new DataView(bytes.buffer);
  const positions = new Float32Array(3 * count);
  const fields = {};
  for (const f of msg.fields) {
    if (f.name === "x" || f.name === "y" || f.name === "z") continue;
    fields[f.name] = { type: f.type, values: new Float32Array(count) };
  }
  const off = Object.fromEntries(msg.fields.map((f) => [f.name, f]));
  for (let i = 0; i < count; i++) {
    const b = i * stride;
    positions[3 * i] = view.getFloat32(b + off.x.offset, true);
    positions[3 * i + 1] = view.getFloat32(b + off.y.offset, true);
    positions[3 * i + 2] = view.getFloat32(b + off.z.offset, true);
    for (const [name, f] of Object.entries(fields)) {
      const o = b + off[name].offset;
      f.values[i] = f.type === 1 ? view.getUint8(o) : view.getFloat32(o, true);
    }
  }
  return { count, positions, fields };
}

// ---- state the tests read -------------------------------------------------------------------
const state = {
  frames: {},          // messages per topic
  voxels: null,        // the last decoded voxel cloud
  roi: null,
  field: null,
  banner: "connecting",
  bannerHistory: [],   // every state the banner showed, in order
  frozen: false,
  timings: [],
  renders: 0,
  closes: [],          // every close of the connection: code, reason
  handleMs: {},        // per topic: the last message's decoding and drawing time
};
let dirty = true;
window.sensorclouds = {
  state,
  /// Stops taking new messages, so that a screenshot and the data agree.
  freeze(on = true) {
    state.frozen = on;
    if (on) pending.clear();
  },
  /// How many voxels of the cloud drawn have a finite value of the field.
  finite(field) {
    const f = state.voxels?.fields[field];
    return f ? f.values.filter((v) => Number.isFinite(v)).length : 0;
  },
  /// Pixel coordinates (CSS px from the page's top left) of a world point.
  project(x, y, z) {
    const v = new THREE.Vector3(x, y, z).project(camera);
    return { x: (v.x + 1) / 2 * window.innerWidth, y: (1 - v.y) / 2 * window.innerHeight,
             visible: v.z > -1 && v.z < 1 };
  },
  fields() { return state.voxels ? Object.keys(state.voxels.fields) : []; },
  render() { renderer.render(scene, camera); },
  /// Points the camera at `target` from `position` (world coordinates).
  look(position, target) {
    camera.position.set(...position);
    controls.target.set(...target);
    controls.update();
    dirty = true;
  },
};

// ---- voxels -------------------------------------------------------------------------------------
const fieldSelect = $("field");
function setPositions(points, cloud, colour) {
  const g = points.geometry;
  g.setAttribute("position", new THREE.BufferAttribute(cloud.positions, 3));
  const colours = new Float32Array(3 * cloud.count);
  for (let i = 0; i < cloud.count; i++) colours.set(colour(i), 3 * i);
  g.setAttribute("color", new THREE.BufferAttribute(colours, 3));
  g.computeBoundingSphere();
}
function colourVoxels() {
  const cloud = state.voxels;
  if (!cloud) return;
  const name = fieldSelect.value;
  state.field = name;
  const f = cloud.fields[name];
  if (!f) {
    setPositions(voxelPoints, cloud, () => NO_VALUE);
    return;
  }
  const s = scaleFor(name, f.type, Array.from(f.values));
  const map = maps[s.kind] ?? maps.viridis;
  setPositions(voxelPoints, cloud, (i) => {
    const v = f.values[i];
    if (s.kind === "mask") return v ? MASK_ON : MASK_OFF;
    if (!Number.isFinite(v)) return NO_VALUE;
    return sample(map, (v - s.lo) / (s.hi - s.lo));
  });
  const stops = s.kind === "mask" ? [[0, MASK_OFF], [1, MASK_ON]] : map;
  $("legend").style.background = `linear-gradient(to right, ${stops
    .map(([t, c]) => `rgb(${c.map((x) => Math.round(255 * x)).join(",")}) ${100 * t}%`).join(",")})`;
  const fmt = (v) => (Math.abs(v) >= 100 ? v.toFixed(0) : v.toPrecision(3));
  $("legend-lo").textContent = s.kind === "mask" ? "0" : fmt(s.lo);
  $("legend-hi").textContent = (s.kind === "mask" ? "1" : fmt(s.hi)) + (s.unit ?? "");
  $("legend-name").textContent = name;
}
fieldSelect.addEventListener("change", () => { colourVoxels(); dirty = true; });
function updateFieldChoices(cloud) {
  const names = Object.keys(cloud.fields);
  const have = Array.from(fieldSelect.options).map((o) => o.value);
  if (names.join() === have.join()) return;
  const keep = fieldSelect.value;
  fieldSelect.innerHTML = "";
  for (const n of names) fieldSelect.add(new Option(n, n));
  const preferred = names.includes(keep) ? keep : names.includes("temperature") ? "temperature" : names[0];
  if (preferred) fieldSelect.value = preferred;
}

// ---- scene updates (foxglove.SceneUpdate) -----------------------------------------------------
const unit = {
  cylinder: new THREE.CylinderGeometry(0.5, 0.5, 1, 32, 1).rotateX(Math.PI / 2),  // axis along z
  cube: new THREE.BoxGeometry(1, 1, 1),
  sphere: new THREE.SphereGeometry(0.5, 16, 12),
};
const materials = new Map();
function material(c, kind) {
  const key = `${kind}:${c.r},${c.g},${c.b},${c.a}`;
  let m = materials.get(key);
  if (!m) {
    const colour = new THREE.Color(c.r, c.g, c.b);
    m = kind === "line"
      ? new THREE.LineBasicMaterial({ color: colour, transparent: c.a < 1, opacity: c.a })
      : kind === "fill"
        ? new THREE.MeshBasicMaterial({ color: colour, transparent: true, opacity: c.a, depthWrite: false })
        : new THREE.MeshLambertMaterial({ color: colour, transparent: c.a < 1, opacity: c.a,
            depthWrite: c.a >= 1 });
    materials.set(key, m);
  }
  return m;
}
function placed(geometry, p, c) {
  const mesh = new THREE.Mesh(geometry, material(c, "mesh"));
  mesh.position.set(p.pose.position.x, p.pose.position.y, p.pose.position.z);
  const o = p.pose.orientation;
  mesh.quaternion.set(o.x, o.y, o.z, o.w);
  mesh.scale.set(p.size.x, p.size.y, p.size.z);
  return mesh;
}
// A region's outline: its edges as lines, and a faint one-sided fill only while violated
// (large translucent surfaces cost a software renderer most of its time).
const outline = {
  cylinder: new THREE.EdgesGeometry(new THREE.CylinderGeometry(0.5, 0.5, 1, 48, 1).rotateX(Math.PI / 2), 30),
  cube: new THREE.EdgesGeometry(new THREE.BoxGeometry(1, 1, 1)),
};
function regionShape(kind, p, violated) {
  const c = { ...p.color, a: 1 };
  const edges = new THREE.LineSegments(outline[kind], material(c, "line"));
  const mesh = placed(unit[kind], p, p.color);
  edges.position.copy(mesh.position);
  edges.quaternion.copy(mesh.quaternion);
  edges.scale.copy(mesh.scale);
  sceneGroup.add(edges);
  if (violated) {
    mesh.material = material({ ...p.color, a: 0.12 }, "fill");
    sceneGroup.add(mesh);
  }
}
function applyScene(update) {
  for (const child of sceneGroup.children.slice()) {
    sceneGroup.remove(child);
    if (child.isLineSegments && child.geometry !== outline.cylinder && child.geometry !== outline.cube)
      child.geometry.dispose();
  }
  for (const e of update.entities) {
    if (e.id.startsWith("region/")) {
      const violated = e.metadata.some((m) => m.key === "violated" && m.value === "true");
      for (const c of e.cylinders) regionShape("cylinder", c, violated);
      for (const c of e.cubes) regionShape("cube", c, violated);
      continue;
    }
    for (const c of e.cylinders) sceneGroup.add(placed(unit.cylinder, c, c.color));
    for (const c of e.cubes) sceneGroup.add(placed(unit.cube, c, c.color));
    for (const s of e.spheres) sceneGroup.add(placed(unit.sphere, s, s.color));
    for (const l of e.lines) {
      const g = new THREE.BufferGeometry().setFromPoints(l.points.map((p) => new THREE.Vector3(p.x, p.y, p.z)));
      sceneGroup.add(new THREE.LineSegments(g, material(l.color, "line")));
    }
  }
}

// ---- banner, health, timings plot --------------------------------------------------------------
function showSafety(s) {
  const banner = $("banner");
  banner.className = s.state;
  banner.querySelector(".state").textContent = s.state === "NONE" ? "no safety monitor" : s.state;
  banner.querySelector(".reason").textContent = s.reason;
  const t = s.timestamp.sec + s.timestamp.nsec * 1e-9;
  banner.querySelector(".meta").textContent = `t ${t.toFixed(2)} s · arm ${s.robot_speed_mps.toFixed(2)} m/s`;
  if (state.banner !== s.state) state.bannerHistory.push({ state: s.state, t, reason: s.reason });
  state.banner = s.state;
}
function showHealth(h) {
  const lines = h.devices.map((d) =>
    `${d.name.padEnd(8)} ${String(d.frames).padStart(6)} frames` +
    (d.safety_sensor ? (d.healthy ? "  ok" : d.masked ? "  MASKED" : "  FAULT") : ""));
  const v = h.viewer;
  lines.push(`voxels ${v.voxels_sent}/${v.voxels_active} shown · viewers ${v.clients}` +
             (v.dropped ? ` · ${v.dropped} frames dropped` : ""));
  $("health").textContent = lines.join("\n");
}
const plot = $("plot");
const series = [["cycle", "#f2f2f2"], ["insert", "#4fc3f7"], ["process", "#ffb74d"], ["aggregate", "#81c784"]];
function drawPlot() {
  const ctx = plot.getContext("2d");
  const w = plot.width, h = plot.height, pad = 18;
  ctx.clearRect(0, 0, w, h);
  const data = state.timings;
  const top = Math.max(1, ...data.map((d) => d.cycle / 1000)) * 1.15;
  ctx.strokeStyle = "#3a4350";
  ctx.fillStyle = "#aab4c0";
  ctx.font = "11px system-ui";
  for (const ms of [0, top / 2, top]) {
    const y = h - pad - (ms / top) * (h - 2 * pad);
    ctx.beginPath(); ctx.moveTo(30, y); ctx.lineTo(w - 4, y); ctx.stroke();
    ctx.fillText(`${ms.toFixed(1)}`, 2, y + 4);
  }
  ctx.fillText("stage times, ms (last 200 cycles sent)", 34, 12);
  series.forEach(([name, colour], k) => {
    ctx.strokeStyle = colour;
    ctx.beginPath();
    data.forEach((d, i) => {
      const x = 30 + (i / 199) * (w - 34);
      const y = h - pad - (d[name] / 1000 / top) * (h - 2 * pad);
      if (i === 0) ctx.moveTo(x, y); else ctx.lineTo(x, y);
    });
    ctx.stroke();
    ctx.fillStyle = colour;
    ctx.fillText(name, 34 + k * 66, h - 4);
  });
}

// ---- the connection ----------------------------------------------------------------------------
const handlers = {
  "/sensorclouds/voxels": (m) => {
    state.voxels = decodeCloud(m);
    updateFieldChoices(state.voxels);
    colourVoxels();
  },
  "/sensorclouds/static_world": (m) => {
    const cloud = decodeCloud(m);
    setPositions(worldPoints, cloud, () => [0.62, 0.66, 0.72]);
  },
  "/sensorclouds/roi": (m) => {
    state.roi = decodeCloud(m);
    setPositions(roiPoints, state.roi, () => [1.0, 0.2, 0.8]);
  },
  "/sensorclouds/scene": applyScene,
  "/sensorclouds/safety": showSafety,
  "/sensorclouds/health": showHealth,
  "/sensorclouds/timings": (m) => {
    state.timings.push(m.stage_us);
    if (state.timings.length > 200) state.timings.shift();
    drawPlot();
  },
};
// The big messages (clouds, the scene) are decoded once per frame drawn, only the newest of
// each: a page that draws slower than the server sends skips messages instead of lagging
// behind. The state, timings and health are taken as they come.
const deferred = new Set(["/sensorclouds/voxels", "/sensorclouds/roi", "/sensorclouds/scene",
  "/sensorclouds/static_world"]);
const pending = new Map();
function handle(topic, data) {
  const start = performance.now();
  handlers[topic](JSON.parse(decoder.decode(data)));
  state.handleMs[topic] = performance.now() - start;
  dirty = true;
}
function connect() {
  const url = `${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/`;
  const client = new FoxgloveClient({ ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]) });
  const topics = new Map();  // subscription id -> topic
  client.on("open", () => { $("connection").textContent = `connected to ${url}`; });
  client.on("serverInfo", (info) => { $("connection").textContent = `connected to ${info.name} at ${url}`; });
  client.on("advertise", (channels) => {
    for (const c of channels) {
      if (!handlers[c.topic] || c.encoding !== "json") continue;
      topics.set(client.subscribe(c.id), c.topic);
    }
  });
  client.on("message", ({ subscriptionId, data }) => {
    const topic = topics.get(subscriptionId);
    if (!topic || (state.frozen && topic !== "/sensorclouds/safety")) return;
    state.frames[topic] = (state.frames[topic] ?? 0) + 1;
    if (deferred.has(topic)) {
      pending.set(topic, data);  // decoded at the next frame drawn, if no newer one came
    } else {
      handle(topic, data);
    }
  });
  client.on("close", (event) => {
    state.closes.push({ code: event.code, reason: event.reason, at: performance.now() });
    $("connection").textContent = `disconnected (${event.code}${event.reason ? `: ${event.reason}` : ""}); retrying in 2 s`;
    $("banner").className = "NONE";
    $("banner").querySelector(".state").textContent = "no connection";
    state.banner = "disconnected";
    setTimeout(connect, 2000);
  });
}
$("show-world").addEventListener("change", (e) => { worldPoints.visible = e.target.checked; dirty = true; });
$("show-roi").addEventListener("change", (e) => { roiPoints.visible = e.target.checked; dirty = true; });
$("show-scene").addEventListener("change", (e) => { sceneGroup.visible = e.target.checked; dirty = true; });
connect();
// Rendered when something changed (a message, the camera), not at the display's rate: a cell
// with a few hundred thousand points costs a software renderer its CPU.
let interacted = false;
controls.addEventListener("change", () => { interacted = true; });
let lastDataDraw = 0;
renderer.setAnimationLoop((now) => {
  // New data is drawn ten times a second at most (the server's rate); the camera at once.
  const moved = controls.update() || interacted;
  if (!moved && now - lastDataDraw < 100) return;
  if (pending.size) {
    for (const [topic, data] of pending) handle(topic, data);
    pending.clear();
    lastDataDraw = now;
  }
  if (!dirty && !moved) return;
  dirty = false;
  interacted = false;
  const start = performance.now();
  renderer.render(scene, camera);
  state.renderMs = performance.now() - start;
  state.renders++;
});
