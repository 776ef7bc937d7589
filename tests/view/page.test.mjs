// The viewer's page in headless Chromium (Debian's package, driven by playwright-core) against
// `sensorclouds demo --view` through its scripted story:
//   - the page loads and the voxel, world, scene, safety and timing channels' messages arrive;
//   - while the person stands by the arm (STOP), the image area where the person is (the
//     median of the voxels above 30 °C near the server's ROI voxels, projected with the page's
//     camera) shows voxels in the temperature map's warm colours; coloured by count instead, that area changes;
//   - the banner shows every state the CLI printed, in its order, within half a second of data
//     time of each change.
// Screenshots land in SC_TEST_OUT (the README's picture is one).
import fs from "node:fs";
import path from "node:path";
import { exited, fail, modules, startCli } from "./cli_process.mjs";

const cli = process.argv[2];
if (!cli) fail("usage: page.test.mjs PATH/TO/sensorclouds");
const out = process.env.SC_TEST_OUT ?? ".";
const { chromium } = modules()("playwright-core");

// 20 s: the story ends at 14 s, and a software renderer may draw a second or two behind.
const run = await startCli(cli, ["demo", "--view", "127.0.0.1:0", "--duration", "20"]);
const browser = await chromium.launch({
  executablePath: process.env.SC_CHROMIUM ?? "/usr/bin/chromium",
  headless: true,
  args: ["--no-sandbox", "--disable-gpu", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
    "--disable-quic", "--no-first-run", "--disable-background-networking",
    "--disable-component-update", "--disable-sync"],  // playwright gives it a new, empty profile
});
const errors = [];
try {
  const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  page.on("pageerror", (e) => errors.push(`page error: ${e.message}`));
  await page.goto(run.url);

  // Frames arrive on every channel the page draws.
  await page.waitForFunction(() => {
    const f = window.sensorclouds?.state.frames ?? {};
    return ["/sensorclouds/voxels", "/sensorclouds/static_world", "/sensorclouds/scene",
      "/sensorclouds/safety", "/sensorclouds/timings", "/sensorclouds/health"].every((t) => f[t] > 0);
  }, null, { timeout: 30000 });
  const fields = await page.evaluate(() => window.sensorclouds.fields());
  for (const f of ["temperature", "count", "roi"]) if (!fields.includes(f)) errors.push(`no field ${f} to pick: ${fields}`);
  if (await page.locator("#field").inputValue() !== "temperature") errors.push("temperature is not the default field");

  // The person by the arm: STOP, with the person's voxels in the model.
  await page.waitForFunction(() => window.sensorclouds.state.banner === "STOP", null, { timeout: 30000 });
  await page.waitForTimeout(1500);
  // A cloud in which the thermal camera gave the person's voxels their temperature: at least
  // 150 voxels above 30 °C within 0.3 m of the ROI's median (a cloud from a cycle without the
  // thermal frame, or one whose thermal frame missed most of the person, is waited out). The
  // picture is then judged around the median of those warm voxels, where the colour must show.
  let warmNearPerson = { n: 0 };
  for (let tries = 0; ; tries++) {
    await page.evaluate(() => window.sensorclouds.freeze(true));
    await page.waitForTimeout(300);  // the last message drawn
    warmNearPerson = await page.evaluate(() => {
      const s = window.sensorclouds.state;
      if (!s.roi || !s.voxels || s.roi.count === 0) return { n: 0 };
      const median = (p, k) => {
        const v = [];
        for (let i = k; i < p.length; i += 3) v.push(p[i]);
        v.sort((a, b) => a - b);
        return v[Math.floor(v.length / 2)];
      };
      const roiAt = [0, 1, 2].map((k) => median(s.roi.positions, k));
      const t = s.voxels.fields.temperature?.values ?? [];
      const p = s.voxels.positions;
      const warm = [];
      for (let i = 0; i < t.length; i++) {
        const d = Math.hypot(p[3 * i] - roiAt[0], p[3 * i + 1] - roiAt[1], p[3 * i + 2] - roiAt[2]);
        if (d < 0.3 && t[i] > 30) warm.push(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
      }
      const n = warm.length / 3;
      return { n, roi: s.roi.count, at: n ? [0, 1, 2].map((k) => median(warm, k)) : null };
    });
    if (warmNearPerson.n >= 150) break;
    if (tries === 20) {
      throw new Error(`no cloud with the person's temperatures in 20 tries (the last: ` +
        `${warmNearPerson.n} warm voxels by ${warmNearPerson.roi ?? 0} ROI voxels); the CLI said:\n` +
        run.lines.join("\n"));
    }
    await page.evaluate(() => window.sensorclouds.freeze(false));
    await page.waitForTimeout(400);
  }
  const area = await page.evaluate(({ roi, at }) => ({ roi, at, px: window.sensorclouds.project(...at) }),
                                   warmNearPerson);
  if (area.roi < 50) errors.push(`only ${area.roi} ROI voxels while the monitor says STOP`);
  // The pixels of a box around the person, read back from the WebGL canvas.
  const pixels = (half) => page.evaluate(({ x, y, half }) => {
    window.sensorclouds.render();
    const gl = document.querySelector("#view canvas");
    const c = document.createElement("canvas");
    c.width = gl.width;
    c.height = gl.height;
    const ctx = c.getContext("2d");
    ctx.drawImage(gl, 0, 0);
    const r = window.devicePixelRatio;
    return Array.from(ctx.getImageData(Math.round((x - half) * r), Math.round((y - half) * r),
                                       Math.round(2 * half * r), Math.round(2 * half * r)).data);
  }, { x: area.px.x, y: area.px.y, half });
  // Warm: the thermal map above 30 °C (red through orange to pale yellow); background and the
  // world's grey are not.
  const warm = (d) => {
    let n = 0;
    for (let i = 0; i < d.length; i += 4) if (d[i] > 200 && d[i + 2] < 140 && d[i] - d[i + 2] > 100) n++;
    return n;
  };
  await page.screenshot({ path: path.join(out, "viewer-temperature.png") });
  const byTemperature = await pixels(22);
  await page.locator("#field").selectOption("count");
  await page.waitForTimeout(200);
  await page.screenshot({ path: path.join(out, "viewer-count.png") });
  const byCount = await pixels(22);
  let diff = 0;
  for (let i = 0; i < byTemperature.length; i += 4)
    for (let k = 0; k < 3; k++) diff += Math.abs(byTemperature[i + k] - byCount[i + k]);
  const meanDiff = diff / (byTemperature.length / 4 * 3);
  console.log(`person at ${area.at.map((v) => v.toFixed(2))} m -> pixel (${area.px.x.toFixed(0)}, ` +
    `${area.px.y.toFixed(0)}); warm pixels in its 44 x 44 box: ${warm(byTemperature)} by temperature, ` +
    `${warm(byCount)} by count; mean difference ${meanDiff.toFixed(1)} levels; ${warmNearPerson.n} ` +
    "voxels above 30 °C by the person");
  if (!area.px.visible) errors.push("the person is outside the camera's view");
  if (warm(byTemperature) < 40) errors.push(`only ${warm(byTemperature)} warm pixels where the person is`);
  if (warm(byCount) >= warm(byTemperature) / 2) errors.push("coloured by count, the person is as warm as by temperature");
  if (meanDiff < 10) errors.push(`switching the field changed the person's area by ${meanDiff.toFixed(1)} levels only`);
  await page.locator("#field").selectOption("temperature");
  await page.evaluate(() => window.sensorclouds.freeze(false));

  // The banner through the story, against the CLI's changes of state.
  const code = await exited(run.child);
  if (code !== 0) errors.push(`the demo exited with ${code}`);
  const printed = run.lines.map((l) => /^t\s+([\d.]+) s\s+(RUN|SLOW|STOP)/.exec(l)).filter(Boolean)
    .map((m) => ({ t: Number(m[1]), state: m[2] }));
  await page.waitForTimeout(500);
  let shown = await page.evaluate(() => window.sensorclouds.state.bannerHistory);
  const closes = await page.evaluate(() => window.sensorclouds.state.closes);
  if (closes.length) errors.push(`the connection closed: ${JSON.stringify(closes)}`);
  while (shown.length && printed.length && shown[0].state !== printed[0].state) shown = shown.slice(1);
  console.log(`CLI: ${printed.map((p) => `${p.state} ${p.t}`).join(", ")}`);
  console.log(`banner: ${shown.map((p) => `${p.state} ${p.t.toFixed(3)}`).join(", ")}`);
  if (printed.length < 5) errors.push(`the story printed ${printed.length} changes of state, expected 5`);
  if (shown.map((s) => s.state).join() !== printed.map((p) => p.state).join()) {
    errors.push("the banner's states are not the CLI's");
  } else {
    // The first state was there when the page connected; every later change within 0.5 s of
    // data time of the CLI's (captures are 10 a second, and may wait four cycles for a frame).
    if (!(shown[0].t >= printed[0].t && shown[0].t < printed[1].t))
      errors.push(`the page connected in ${shown[0].state} at ${shown[0].t}, outside its span`);
    printed.forEach((p, i) => {
      if (i > 0 && Math.abs(shown[i].t - p.t) > 0.5) errors.push(`banner ${p.state} at ${shown[i].t}, CLI at ${p.t}`);
    });
  }
} catch (e) {
  errors.push(`${e.message}`);
} finally {
  await browser.close();
  if (run.child.exitCode === null) run.child.kill("SIGKILL");
}
if (errors.length) fail([...errors, "the viewer's log:", ...run.logs].join("\n"));
fs.writeFileSync(path.join(out, "viewer-page.ok"), "ok\n");
console.log("page: frames arrive, the person is warm by temperature, the field switch shows, the banner follows");
