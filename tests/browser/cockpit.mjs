// Drives the cockpit in a real headless Chromium over the DevTools protocol (no npm
// package: Node's own WebSocket and fetch). Usage:
//   node --experimental-websocket cockpit.mjs CHROMIUM VIEW_URL SCREENSHOT.png CHECKS [WAIT_S [BACK_S]]
// CHECKS: "live" (walls within 5 s, a click sets a goal the robot reaches, a held key
// drives it, the Localization / Mapping Mode toggles switch the mode, Mapping Mode after
// a confirmation, Save writes the map), "replay" (walls within 5 s, the time slider
// shows the past and Live follows the run again) or "shot" (walls within 5 s, then a
// screenshot only, WAIT_S later; with BACK_S, the time slider moved BACK_S s back first).
// Prints one line per check; exits non-zero on the first that fails.
import { spawn } from "node:child_process";
import { mkdtempSync, writeFileSync, readFileSync, existsSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";

const [chromium, url, shot, checks = "live", waitS = "0", backS] = process.argv.slice(2);
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const profile = mkdtempSync(join(tmpdir(), "botlab-chromium-"));
const browser = spawn(chromium, [
  "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
  "--disable-background-networking", "--disable-component-update", "--disable-sync",
  `--user-data-dir=${profile}`, "--remote-debugging-port=0", "--window-size=1280,800",
  "about:blank",
], { stdio: ["ignore", "ignore", "pipe"] });
let browserLog = "";
browser.stderr.on("data", (d) => { browserLog += d; });

// Chromium may still be writing its profile as it dies: the removal is best effort.
async function quit(code) {
  browser.kill("SIGKILL");
  await new Promise((r) => (browser.exitCode !== null || browser.signalCode !== null ? r() : browser.on("exit", r)));
  try { rmSync(profile, { recursive: true, force: true }); } catch { /* left in tmp */ }
  process.exit(code);
}
function fail(msg) {
  console.log(`FAIL ${msg}`);
  return quit(1);
}
async function until(what, timeoutMs, fn) {
  const t0 = Date.now();
  for (;;) {
    const v = await fn();
    if (v) return v;
    if (Date.now() - t0 > timeoutMs) return await fail(`${what} (waited ${timeoutMs} ms)`);
    await sleep(100);
  }
}

// The DevTools port, from the profile's DevToolsActivePort file.
const portFile = join(profile, "DevToolsActivePort");
await until("Chromium's DevTools port", 30000, () => existsSync(portFile) && readFileSync(portFile, "utf8").includes("\n"));
const port = readFileSync(portFile, "utf8").split("\n")[0];
const targets = await until("a page target", 10000, async () => {
  try { const t = await (await fetch(`http://127.0.0.1:${port}/json/list`)).json(); return t.find((x) => x.type === "page"); } catch { return null; }
});
const cdp = new WebSocket(targets.webSocketDebuggerUrl);
await new Promise((r, j) => { cdp.onopen = r; cdp.onerror = () => j(new Error("CDP socket")); });
let nextId = 1;
const waiting = new Map();
let dialogs = 0;
cdp.onmessage = (e) => {
  const m = JSON.parse(e.data);
  if (m.id && waiting.has(m.id)) { waiting.get(m.id)(m); waiting.delete(m.id); }
  // The page's confirm() (Mapping Mode, Reset Map): accepted, as a user would.
  if (m.method === "Page.javascriptDialogOpening") {
    dialogs++;
    cdp.send(JSON.stringify({ id: nextId++, method: "Page.handleJavaScriptDialog", params: { accept: true } }));
  }
};
function call(method, params = {}) {
  const id = nextId++;
  cdp.send(JSON.stringify({ id, method, params }));
  return new Promise((r) => waiting.set(id, (m) => (m.error ? fail(`${method}: ${m.error.message}`) : r(m.result))));
}
async function evaluate(expr) {
  const r = await call("Runtime.evaluate", { expression: expr, returnByValue: true, awaitPromise: true });
  if (r.exceptionDetails) return await fail(`page error in ${expr}: ${r.exceptionDetails.text}`);
  return r.result.value;
}
async function status() {
  const u = new URL(url);
  return (await fetch(`${u.origin}/api/status`)).json();
}
async function key(type, k, code, vk) {
  await call("Input.dispatchKeyEvent", { type, key: k, code, windowsVirtualKeyCode: vk });
}

await call("Page.enable");
await call("Emulation.setDeviceMetricsOverride", { width: 1280, height: 800, deviceScaleFactor: 1, mobile: false });
await call("Page.navigate", { url });
const t0 = Date.now();
await until("the page loads", 10000, () => evaluate("typeof window.botlab === 'object'"));
console.log("ok page loaded");
const dark = await until("walls on the map canvas within 5 s", 5000, async () => {
  const n = await evaluate("window.botlab.darkPixels()");
  return n > 500 ? n : 0;
});
console.log(`ok walls on the canvas after ${Date.now() - t0} ms (${dark} dark pixels)`);

if (checks === "live") {
  // A click on the map at (0.5, 0.5) m: a goal the robot must reach.
  const goal = [0.5, 0.5];
  // The controls are enabled once the first status says the source can be steered; a
  // click before that is ignored by the page (seen once in CI, 87 ms after load).
  await until("the controls are enabled", 5000, () =>
    evaluate("!document.getElementById('clickgoal').disabled"));
  const [sx, sy] = await evaluate(`window.botlab.toScreen(${goal[0]}, ${goal[1]})`);
  for (const type of ["mousePressed", "mouseReleased"]) {
    await call("Input.dispatchMouseEvent", { type, x: sx, y: sy, button: "left", clickCount: 1 });
  }
  await until("the click sets the goal", 10000, async () => {
    const s = await status();
    return s.goal && Math.hypot(s.goal[0] - goal[0], s.goal[1] - goal[1]) < 0.05;
  });
  console.log("ok the click set a goal");
  const reached = await until("the robot reaches the goal", 90000, async () => {
    const s = await status();
    const p = s.true_pose;
    return Math.hypot(p.x - goal[0], p.y - goal[1]) < 0.1 && s.mission === "Completed" ? s : null;
  });
  console.log(`ok the robot reached the goal at t = ${reached.time_s.toFixed(1)} s`);

  // Drive Mode: hold the up arrow; the robot drives forward, and stops once released.
  await evaluate("document.getElementById('drive').click()");
  const before = (await status()).true_pose;
  await key("rawKeyDown", "ArrowUp", "ArrowUp", 38);
  const driving = await until("a held key drives the robot", 30000, async () => {
    const s = await status();
    return s.teleop && Math.hypot(s.true_pose.x - before.x, s.true_pose.y - before.y) > 0.15 ? s : null;
  });
  await key("keyUp", "ArrowUp", "ArrowUp", 38);
  const moved = Math.hypot(driving.true_pose.x - before.x, driving.true_pose.y - before.y);
  console.log(`ok the held key drove the robot ${moved.toFixed(2)} m`);
  await until("the robot stops after the key is released", 20000, async () => !(await status()).teleop);
  console.log("ok the drive command expired after the release");

  // Localization Mode, then Mapping Mode (it asks first), then Save.
  await evaluate("document.getElementById('localization').click()");
  await until("Localization Mode", 10000, async () => (await status()).mode === "Localization");
  await until("the toggle shows it", 5000, () => evaluate("document.getElementById('localization').classList.contains('on')"));
  console.log("ok Localization Mode");
  await evaluate("document.getElementById('mapping').click()");
  await until("Mapping Mode (SLAM)", 10000, async () => (await status()).mode === "Slam");
  if (dialogs < 1) await fail("Mapping Mode did not ask first");
  console.log(`ok Mapping Mode after ${dialogs} confirmation`);
  await evaluate("document.getElementById('save').click()");
  const said = await until("Save answers where", 10000, () =>
    evaluate("(t => t.includes('map saved in') && t)(document.getElementById('reply').textContent)"));
  console.log(`ok Save: ${said}`);
}

if (checks === "replay") {
  // The slider follows the replay; moved back, it shows the past; Live follows again.
  await until("the time slider is shown", 5000, () => evaluate("!document.getElementById('timebox').classList.contains('hidden')"));
  const span = "(s => parseFloat(s.max) - parseFloat(s.min))(document.getElementById('slider'))";
  const t1 = await until("3 s of replay seen", 30000, () => evaluate(`(v => v > 3 && v)(${span})`));
  const back = (await evaluate("parseFloat(document.getElementById('slider').min)")) + 1.0;
  await evaluate(`(s => { s.value = ${back}; s.dispatchEvent(new Event("input")); })(document.getElementById('slider'))`);
  if ((await evaluate("window.botlab.S.following")) !== false) await fail("the slider did not leave Live");
  // The status panel is redrawn at the next animation frame.
  await until("the status says it shows the past", 5000, () =>
    evaluate("document.getElementById('status').textContent.includes('the past')"));
  await sleep(1500);
  const still = await evaluate("parseFloat(document.getElementById('slider').value)");
  if (Math.abs(still - back) > 0.11) await fail(`the slider moved on its own to ${still} s`);
  const grown = await evaluate(span);
  if (!(grown > t1)) await fail(`the slider's range did not grow with the replay (${t1} s, then ${grown} s)`);
  console.log(`ok the slider shows 1 s of ${grown.toFixed(1)} s while the replay goes on`);
  await call("Page.captureScreenshot", { format: "png" }).then((png) => writeFileSync(shot.replace(/\.png$/, "_past.png"), Buffer.from(png.data, "base64")));
  await evaluate("document.getElementById('live').click()");
  await until("Live follows the replay again", 5000, () => evaluate(
    "window.botlab.S.following && parseFloat(document.getElementById('slider').value) >= parseFloat(document.getElementById('slider').max) - 1e-9"));
  console.log("ok Live follows the replay again");
}

await sleep(parseFloat(waitS) * 1000);
if (backS !== undefined) {
  await evaluate(`(s => { s.value = parseFloat(s.max) - ${parseFloat(backS)}; s.dispatchEvent(new Event("input")); })(document.getElementById('slider'))`);
  await sleep(300);
}
const png = await call("Page.captureScreenshot", { format: "png" });
writeFileSync(shot, Buffer.from(png.data, "base64"));
console.log(`ok screenshot ${shot}`);
cdp.close();
await quit(0);
