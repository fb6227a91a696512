// The replay page of `hcm view` in headless Chromium (Debian's, driven by puppeteer-core): it loads the
// demo's recording without console errors, the scrubber moves the arm, and at a moment the worker is in the
// danger area the screenshot shows that area highlighted (checked on the screenshot's pixels).
//   HCM_BIN=build/bin/hcm HCM_RECORDING=run.mcap HCM_CHROMIUM=/usr/bin/chromium node --test browser.test.mjs
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { spawn } from "node:child_process";
import { mkdirSync, writeFileSync } from "node:fs";
import { createRequire } from "node:module";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

const viewerDir = join(dirname(fileURLToPath(import.meta.url)), "..", "..", "viewer");
const require = createRequire(join(viewerDir, "package.json"));
const puppeteer = require("puppeteer-core");
const { PNG } = require("pngjs");

const shots = process.env.HCM_SCREENSHOT_DIR;
const kShot = { captureBeyondViewport: false, optimizeForSpeed: true };
let server, browser, page, url;
const problems = [];

// Starts `hcm view` on a free loopback port and resolves with its address.
function StartServer() {
  return new Promise((resolve, reject) => {
    server = spawn(process.env.HCM_BIN, ["view", process.env.HCM_RECORDING, "--port", "0"], { stdio: ["ignore", "pipe", "inherit"] });
    let out = "";
    const timer = setTimeout(() => reject(new Error(`hcm view printed no address: ${out}`)), 10000);
    server.stdout.on("data", (d) => {
      out += d;
      const m = out.match(/http:\/\/127\.0\.0\.1:\d+\//);
      if (m) { clearTimeout(timer); resolve(m[0]); }
    });
    server.on("exit", (code) => reject(new Error(`hcm view exited (${code}): ${out}`)));
  });
}

before(async () => {
  url = await StartServer();
  browser = await puppeteer.launch({
    executablePath: process.env.HCM_CHROMIUM,
    headless: true,
    args: ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--window-size=1200,760"],
  });
  page = await browser.newPage();
  await page.setViewport({ width: 1200, height: 760 });
  page.on("console", (m) => { if (m.type() === "error") problems.push(`console: ${m.text()}`); });
  page.on("pageerror", (e) => problems.push(`page error: ${e.message}`));
  page.on("requestfailed", (r) => problems.push(`request failed: ${r.url()}`));
  await page.goto(`${url}?antialias=0`, { waitUntil: "load" });
  await page.waitForFunction(() => window.hcmViewer && (window.hcmViewer.ready || window.hcmViewer.error), { timeout: 60000 });
});

after(async () => {
  if (browser) await browser.close();
  if (server) server.kill("SIGTERM");
});

test("the page loads the recording without console errors", async () => {
  const error = await page.evaluate(() => window.hcmViewer.error);
  assert.equal(error, null);
  assert.deepEqual(problems, []);
  const rows = await page.$$eval("#commands tbody tr", (trs) => trs.length);
  assert.ok(rows >= 1, "the command table lists the commands");
  const caption = await page.$eval("#depth-caption", (e) => e.textContent);
  assert.match(caption, /detections/, "the first command's depth image with its detections");
  if (shots) {
    mkdirSync(shots, { recursive: true });
    writeFileSync(join(shots, "viewer-start.png"), await page.screenshot(kShot));
  }
});

test("the scrubber moves the arm", async () => {
  const box = await (await page.$("#scrubber")).boundingBox();
  const tcpAt = async (fraction) => {
    await page.mouse.click(box.x + 8 + fraction * (box.width - 16), box.y + box.height / 2);
    return page.evaluate(() => window.hcmViewer.state());
  };
  const a = await tcpAt(0.05), b = await tcpAt(0.5), c = await tcpAt(0.95);
  assert.ok(a.t < b.t && b.t < c.t, `the scrubber sets the time (${a.t}, ${b.t}, ${c.t})`);
  const moved = (p, q) => Math.hypot(p.tcp.x - q.tcp.x, p.tcp.y - q.tcp.y, p.tcp.z - q.tcp.z);
  assert.ok(Math.max(moved(a, b), moved(b, c), moved(a, c)) > 0.05,
            `the arm's tool moves with the scrubber (${JSON.stringify([a.tcp, b.tcp, c.tcp])})`);
  assert.deepEqual(problems, []);
});

test("with the worker in the danger area, the danger area is highlighted on the screenshot", async () => {
  const times = await page.evaluate(() => window.hcmViewer.timesIn("danger", true));
  assert.ok(times.length > 0, "the recording has a moment in the danger category with the worker in the cell");
  const t = times[Math.floor(times.length / 2)];
  const state = await page.evaluate((t) => { window.hcmViewer.setTime(t); return window.hcmViewer.state(); }, t);
  assert.equal(state.category, "danger");
  const danger = state.highlighted.filter((h) => h.category === "danger");
  assert.ok(danger.length > 0, `a danger area is highlighted (${JSON.stringify(state.highlighted)})`);
  // The share of red pixels around the highlighted box's centre on the screen at `time`.
  const Red = async (time, keep) => {
    await page.evaluate((t) => window.hcmViewer.setTime(t), time);
    const png = await page.screenshot(kShot);
    if (shots && keep) writeFileSync(join(shots, keep), png);
    const shot = PNG.sync.read(png);
    const p = await page.evaluate((c) => window.hcmViewer.project(c), danger[0].center);
    let red = 0, n = 0;
    for (let dy = -20; dy <= 20; dy += 4)
      for (let dx = -20; dx <= 20; dx += 4) {
        const x = Math.round(p.x + dx), y = Math.round(p.y + dy);
        if (x < 0 || y < 0 || x >= shot.width || y >= shot.height) continue;
        const i = 4 * (y * shot.width + x);
        const [r, g, b] = [shot.data[i], shot.data[i + 1], shot.data[i + 2]];
        red += r > 150 && r > 1.6 * g && r > 1.6 * b ? 1 : 0;
        ++n;
      }
    return red / Math.max(1, n);
  };
  const inDanger = await Red(t, "viewer-danger.png");
  const safeTimes = await page.evaluate(() => window.hcmViewer.timesIn("safe"));
  const calm = safeTimes.length ? await Red(safeTimes[Math.floor(safeTimes.length / 2)]) : 0;
  assert.ok(inDanger > 0.3, `red around the danger area's centre: ${inDanger}`);
  assert.ok(inDanger > calm + 0.2, `more red than in a safe moment (${inDanger} vs ${calm})`);
  assert.deepEqual(problems, []);
});
