// The cockpit page's script (served at /page.js, embedded in the binary like the page).
"use strict";
// Layers: [key, label, colour, on by default]. The colours are those of map.png.
const LAYERS = [
  ["map", "occupancy map", "#444", true],
  ["distances", "obstacle distances", "#38c", false],
  ["frontiers", "frontiers", "rgb(0,200,210)", true],
  ["rays", "lidar rays", "rgba(255,120,0,.8)", true],
  ["particles", "particles", "rgb(0,90,255)", true],
  ["truth", "true pose (sim; a log's reference)", "rgb(255,165,0)", true],
  ["odometry", "odometry", "rgb(230,0,0)", true],
  ["slam", "SLAM pose", "rgb(120,40,200)", true],
  ["path", "planned path", "rgb(0,150,0)", true],
  ["robot", "robot", "#111", true],
];
const on = {};
const colour = {};
const S = {  // what the page holds (the server's picture)
  geometry: null, cells: null, mapImg: null, distImg: null, frontImg: null,
  traces: { truth: [], odometry: [], slam: [] }, rays: null, particles: [], path: [],
  frontiers: [], status: null, recorded: false, quality: [], canControl: false, source: "",
  paced: false, userMoved: false, lastFit: 0,
  following: true, t0: 0,  // the time slider follows the run (false: the past); its start
};
const view = { cx: 0, cy: 0, scale: 80 };   // world centre, pixels per metre
const canvas = document.getElementById("map");
const ctx = canvas.getContext("2d");
let ws = null, dirty = true, sliderT = null;

for (const [k, label, c, def] of LAYERS) {
  on[k] = def; colour[k] = c;
  const l = document.createElement("label");
  l.innerHTML = `<input type="checkbox" ${def ? "checked" : ""}> <span class="sw" style="background:${c}"></span>${label}`;
  l.querySelector("input").onchange = (e) => { on[k] = e.target.checked; dirty = true; };
  document.getElementById("layers").appendChild(l);
}

function b64bytes(s) {
  const bin = atob(s); const out = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
  return out;
}
function cellGrey(v) {  // log odds, int8: > 0 occupied, < 0 free, 0 unknown
  if (v === 0) return 205;
  if (v > 0) return Math.max(0, 150 - v * 1.2);
  return Math.min(255, 225 - v * 0.25);
}
function setCell(img, i, v) {
  const g = S.geometry, x = i % g.width, y = i / g.width | 0;
  const p = ((g.height - 1 - y) * g.width + x) * 4;  // image row 0 is the map's top
  const c = cellGrey(v);
  img.data[p] = img.data[p + 1] = img.data[p + 2] = c; img.data[p + 3] = 255;
}
function newImage() {
  const g = S.geometry, c = document.createElement("canvas");
  c.width = g.width; c.height = g.height;
  return c;
}
function loadMap(m) {
  S.geometry = m.geometry;
  const bytes = b64bytes(m.cells);
  S.cells = new Int8Array(bytes.buffer);
  S.mapCanvas = newImage();
  S.mapData = S.mapCanvas.getContext("2d").createImageData(S.geometry.width, S.geometry.height);
  for (let i = 0; i < S.cells.length; i++) setCell(S.mapData, i, S.cells[i]);
  S.mapCanvas.getContext("2d").putImageData(S.mapData, 0, 0);
  autoFit(true);
}
// The view follows the map as it grows until the user pans or zooms (Fit map: again).
function autoFit(now) {
  if (S.userMoved || (!now && performance.now() - S.lastFit < 1000)) return;
  S.lastFit = performance.now(); fit();
}
function applyCells(flat) {
  if (!S.mapData) return;
  for (let k = 0; k + 1 < flat.length; k += 2) { S.cells[flat[k]] = flat[k + 1]; setCell(S.mapData, flat[k], flat[k + 1]); }
  S.mapCanvas.getContext("2d").putImageData(S.mapData, 0, 0);
  autoFit(false);
}
function loadDistances(b64) {
  if (!S.geometry) return;
  const d = b64bytes(b64), g = S.geometry;
  const c = newImage(), cx = c.getContext("2d"), img = cx.createImageData(g.width, g.height);
  for (let i = 0; i < d.length; i++) {
    const x = i % g.width, y = i / g.width | 0, p = ((g.height - 1 - y) * g.width + x) * 4;
    const m = d[i] * 0.02;  // metres (steps of 2 cm)
    const a = m <= 0 ? 0 : Math.max(0, 1 - m / 0.6);  // strongest next to walls
    img.data[p] = 40; img.data[p + 1] = 120; img.data[p + 2] = 220; img.data[p + 3] = a * 170;
  }
  cx.putImageData(img, 0, 0); S.distImg = c;
}
function loadFrontiers(cells) {
  S.frontiers = cells;
  if (!S.geometry) return;
  const g = S.geometry, c = newImage(), cx = c.getContext("2d");
  cx.fillStyle = colour.frontiers;
  for (const i of cells) cx.fillRect(i % g.width, g.height - 1 - (i / g.width | 0), 1, 1);
  S.frontImg = c;
}
function fit() {
  const g = S.geometry; if (!g) return;
  let x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
  for (let i = 0; i < S.cells.length; i++) if (S.cells[i] !== 0) {
    const x = i % g.width, y = i / g.width | 0;
    if (x < x0) x0 = x; if (x > x1) x1 = x; if (y < y0) y0 = y; if (y > y1) y1 = y;
  }
  if (x1 < x0) { x0 = 0; y0 = 0; x1 = g.width - 1; y1 = g.height - 1; }
  const m = g.meters_per_cell;
  const w = Math.max((x1 - x0 + 1) * m, 1), h = Math.max((y1 - y0 + 1) * m, 1);
  view.cx = g.origin_x + (x0 + x1 + 1) / 2 * m; view.cy = g.origin_y + (y0 + y1 + 1) / 2 * m;
  view.scale = Math.min(canvas.width / w, canvas.height / h) * 0.9;
  dirty = true;
}
function applyMessage(m) {
  if (m.kind === "hello") {
    S.canControl = m.can_control; S.source = m.source; S.paced = m.paced;
    document.getElementById("access").textContent = m.can_control ? "" : "(view only: no token)";
    timeline();
    return controlsEnabled();
  }
  if (m.kind === "reply") { document.getElementById("reply").textContent = (m.ok ? "" : "refused: ") + m.message; return; }
  if (m.kind === "full") {
    S.traces = { truth: [], odometry: [], slam: [] }; S.rays = null; S.particles = []; S.path = [];
    S.recorded = !!m.recorded; S.quality = m.quality || [];
  }
  if (m.status) S.status = m.status;
  if (m.map) loadMap(m.map);
  if (m.map_cells) applyCells(m.map_cells);
  if (m.traces) for (const k in m.traces) for (const v of m.traces[k]) S.traces[k].push(v);
  if (m.rays) S.rays = m.rays;
  if (m.particles) S.particles = m.particles;
  if (m.path) S.path = m.path;
  if (m.frontiers) loadFrontiers(m.frontiers);
  if (m.distances) loadDistances(m.distances);
  timeline();
  dirty = true;
}
function connect() {
  const proto = location.protocol === "https:" ? "wss:" : "ws:";
  ws = new WebSocket(`${proto}//${location.host}/ws${location.search}`);
  const conn = document.getElementById("conn");
  ws.onopen = () => { conn.textContent = "connected"; conn.className = "ok"; };
  ws.onclose = () => { conn.textContent = "disconnected (retrying)"; conn.className = "bad"; setTimeout(connect, 1000); };
  ws.onmessage = (e) => { try { applyMessage(JSON.parse(e.data)); } catch (err) { console.error(err); } };
}
function send(obj) {
  if (ws && ws.readyState === 1) ws.send(JSON.stringify(obj));
}
function controlsEnabled() {
  const drivable = S.canControl && (S.source === "sim" || S.source === "robot");
  for (const id of ["drive", "cancel", "clickgoal", "resetmap"]) document.getElementById(id).disabled = !drivable;
  // The mode toggles and Save act on the stack, whatever feeds it (not a recorded run).
  const live = S.canControl && ["sim", "replay", "robot"].includes(S.source);
  for (const id of ["localization", "mapping", "save"]) document.getElementById(id).disabled = !live;
  const paced = S.canControl && S.paced;
  for (const id of ["pause", "step", "speed"]) document.getElementById(id).disabled = !paced;
}

// --- drawing ---
function toScreen(x, y) { return [(x - view.cx) * view.scale + canvas.width / 2, canvas.height / 2 - (y - view.cy) * view.scale]; }
function toWorld(sx, sy) { return [(sx - canvas.width / 2) / view.scale + view.cx, (canvas.height / 2 - sy) / view.scale + view.cy]; }
function drawImageLayer(img) {
  const g = S.geometry, m = g.meters_per_cell;
  const [sx, sy] = toScreen(g.origin_x, g.origin_y + g.height * m);
  ctx.drawImage(img, sx, sy, g.width * m * view.scale, g.height * m * view.scale);
}
function polyline(flat, stride, c, width, tmax) {
  if (flat.length < 2 * stride) return;
  ctx.strokeStyle = c; ctx.lineWidth = width; ctx.beginPath();
  const o = stride === 3 ? 1 : 0;
  for (let k = 0; k + stride - 1 < flat.length; k += stride) {
    if (tmax !== undefined && stride === 3 && flat[k] > tmax) break;
    const [sx, sy] = toScreen(flat[k + o], flat[k + o + 1]);
    if (k === 0) ctx.moveTo(sx, sy); else ctx.lineTo(sx, sy);
  }
  ctx.stroke();
}
function poseAt(flat, t) {  // the last trace point at or before t, heading from the step
  let best = -1;
  for (let k = 0; k + 2 < flat.length; k += 3) { if (flat[k] <= t) best = k; else break; }
  if (best < 0) return null;
  const p = best >= 3 ? best - 3 : best;
  return { x: flat[best + 1], y: flat[best + 2], theta: Math.atan2(flat[best + 2] - flat[p + 2], flat[best + 1] - flat[p + 1]) };
}
function drawRobot(p, c) {
  const [sx, sy] = toScreen(p.x, p.y), r = Math.max(0.1 * view.scale, 4);
  ctx.strokeStyle = c; ctx.lineWidth = 2; ctx.beginPath(); ctx.arc(sx, sy, r, 0, 2 * Math.PI); ctx.stroke();
  ctx.beginPath(); ctx.moveTo(sx, sy); ctx.lineTo(sx + r * Math.cos(p.theta), sy - r * Math.sin(p.theta)); ctx.stroke();
}
function draw() {
  if (canvas.width !== canvas.clientWidth || canvas.height !== canvas.clientHeight) {
    canvas.width = canvas.clientWidth; canvas.height = canvas.clientHeight; dirty = true;
  }
  if (!dirty) return requestAnimationFrame(draw);
  dirty = false;
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  ctx.fillStyle = "#cdcdcd"; ctx.fillRect(0, 0, canvas.width, canvas.height);
  ctx.imageSmoothingEnabled = false;
  const then = past(), tmax = then ? sliderT : undefined;
  if (S.geometry) {
    if (on.map && S.mapCanvas) drawImageLayer(S.mapCanvas);
    if (on.distances && S.distImg) drawImageLayer(S.distImg);
    if (on.frontiers && S.frontImg) drawImageLayer(S.frontImg);
  }
  if (on.rays && S.rays && !then) {
    const [ox, oy] = toScreen(S.rays.origin[0], S.rays.origin[1]), e = S.rays.ends;
    ctx.strokeStyle = "rgba(255,120,0,.35)"; ctx.lineWidth = 1; ctx.beginPath();
    for (let k = 0; k + 2 < e.length; k += 3) { const [sx, sy] = toScreen(e[k], e[k + 1]); ctx.moveTo(ox, oy); ctx.lineTo(sx, sy); }
    ctx.stroke();
    ctx.fillStyle = "rgb(255,90,0)";
    for (let k = 0; k + 2 < e.length; k += 3) if (e[k + 2]) { const [sx, sy] = toScreen(e[k], e[k + 1]); ctx.fillRect(sx - 1.5, sy - 1.5, 3, 3); }
  }
  if (on.particles && !then) {
    ctx.fillStyle = colour.particles; const p = S.particles;
    for (let k = 0; k + 2 < p.length; k += 3) { const [sx, sy] = toScreen(p[k], p[k + 1]); ctx.fillRect(sx - 1, sy - 1, 2, 2); }
  }
  for (const k of ["truth", "odometry", "slam"]) if (on[k]) polyline(S.traces[k], 3, colour[k], 2, tmax);
  if (on.path && !then) polyline(S.path, 2, colour.path, 3);
  if (on.robot) {
    let p = null;
    if (then) p = poseAt(S.traces.slam, sliderT) || poseAt(S.traces.odometry, sliderT);
    else if (S.status) p = S.status.pose;
    if (p) drawRobot(p, "#111");
    const truth = then ? poseAt(S.traces.truth, sliderT) : S.status && S.status.true_pose;
    if (truth && on.truth) drawRobot(truth, colour.truth);
    const goal = S.status && S.status.goal;
    if (goal && !then) {
      const [gx, gy] = toScreen(goal[0], goal[1]);
      ctx.strokeStyle = colour.path; ctx.lineWidth = 3; ctx.beginPath();
      ctx.moveTo(gx - 7, gy - 7); ctx.lineTo(gx + 7, gy + 7); ctx.moveTo(gx + 7, gy - 7); ctx.lineTo(gx - 7, gy + 7); ctx.stroke();
    }
  }
  drawScale(); drawStatus();
  requestAnimationFrame(draw);
}
function drawScale() {
  const target = 120 / view.scale;  // metres in ~120 px
  const p = Math.pow(10, Math.floor(Math.log10(target)));
  const len = [1, 2, 5, 10].map((k) => k * p).filter((v) => v <= target).pop() || p;
  document.getElementById("scalebar").style.width = `${len * view.scale}px`;
  document.getElementById("scaletext").textContent = len >= 1 ? `${len} m` : `${Math.round(len * 100)} cm`;
}
function fmt(v) { return typeof v === "number" ? (Number.isInteger(v) ? v : v.toFixed(3)) : (v === null || v === undefined ? "-" : v); }
function drawStatus() {
  const s = S.status; if (!s) return;
  let rows = [
    ["source", s.source], ["time", `${fmt(s.time_s)} s (tick ${s.tick})`],
    ["pose", `${fmt(s.pose.x)}, ${fmt(s.pose.y)}, ${fmt(s.pose.theta)}`],
    ["mode", s.mode], ["localization", s.state], ["particles", s.particles], ["N_eff", fmt(s.neff)], ["fit", fmt(s.fit)],
    ["tick time", `${fmt(s.tick_ms)} ms`], ["overruns", s.overruns], ["exploration", fmt(s.exploration)],
    ["mission", `${s.mission} (${s.waypoints_left} left)`], ["plan", s.plan], ["drive mode", s.teleop ? "driving" : "-"],
    ["collisions", fmt(s.collisions)],
  ];
  if (s.links) rows.push(["board link", s.links.board_up === null ? "not heard of" : (s.links.board_up ? "up" : "DOWN")],
    ["lidar link", s.links.lidar_up === null ? "not heard of" : (s.links.lidar_up ? "up" : "DOWN")]);
  if (!S.recorded && !S.following) rows.unshift(["showing", `the past: ${(sliderT - S.t0).toFixed(1)} s in (Live follows)`]);
  document.getElementById("localization").classList.toggle("on", s.mode === "Localization");
  document.getElementById("mapping").classList.toggle("on", s.mode === "Slam");
  if (S.recorded) {
    rows = [["source", "recorded run"], ["time", `${fmt(sliderT)} s`]];
    const q = qualityAt(sliderT);
    if (q) rows.push(["localization", q.state], ["particles", q.particles], ["N_eff", fmt(q.neff)], ["fit", fmt(q.fit)]);
  }
  document.getElementById("status").innerHTML = rows.map(([k, v]) => `<tr><td>${k}</td><td>${v}</td></tr>`).join("");
}
function qualityAt(t) {
  let best = null;
  for (const q of S.quality) { if (q.t <= t) best = q; else break; }
  return best;
}
// The time slider (a replay, live or recorded): over the history the page received, it
// cuts the traces at t and puts the robot where the traces had it then. The map, rays,
// particles and path are only known as they are now: while showing the past, the map
// stays the current one and the others are hidden. Live returns to following the run.
function past() { return S.recorded || !S.following; }
function timeline() {
  const shown = S.recorded || S.source === "replay";
  document.getElementById("timebox").classList.toggle("hidden", !shown);
  document.getElementById("live").classList.toggle("hidden", S.recorded);
  if (!shown) return;
  // A log's times are its clock's (often since 1970): the slider spans first to last.
  let t0 = Infinity, t1 = -Infinity;
  for (const k in S.traces) {
    const tr = S.traces[k];
    if (tr.length) { t0 = Math.min(t0, tr[0]); t1 = Math.max(t1, tr[tr.length - 3]); }
  }
  if (t1 < t0) t0 = t1 = 0;
  const sl = document.getElementById("slider");
  sl.min = t0; sl.max = t1; S.t0 = t0;
  if (S.following || sliderT === null) sliderT = t1;
  sliderT = Math.min(Math.max(sliderT, t0), t1); sl.value = sliderT;
  document.getElementById("slidertext").textContent =
    `${(sliderT - t0).toFixed(1)} s of ${(t1 - t0).toFixed(1)} s${S.recorded ? "" : (S.following ? " (live)" : "")}`;
}
document.getElementById("slider").oninput = (e) => {
  sliderT = parseFloat(e.target.value); S.following = false;
  document.getElementById("live").classList.remove("on"); timeline(); dirty = true;
};
document.getElementById("live").onclick = (e) => { S.following = true; e.target.classList.add("on"); timeline(); dirty = true; };

// --- pan, zoom, click to set a goal ---
let drag = null;
canvas.addEventListener("mousedown", (e) => { drag = { x: e.offsetX, y: e.offsetY, cx: view.cx, cy: view.cy, moved: false }; });
canvas.addEventListener("mousemove", (e) => {
  if (!drag) return;
  const dx = e.offsetX - drag.x, dy = e.offsetY - drag.y;
  if (Math.abs(dx) + Math.abs(dy) > 4) drag.moved = true;
  if (drag.moved) { view.cx = drag.cx - dx / view.scale; view.cy = drag.cy + dy / view.scale; S.userMoved = true; dirty = true; }
});
canvas.addEventListener("mouseup", (e) => {
  if (drag && !drag.moved && document.getElementById("clickgoal").checked && !document.getElementById("clickgoal").disabled) {
    const [x, y] = toWorld(e.offsetX, e.offsetY);
    send({ type: "goal", x: Math.round(x * 1000) / 1000, y: Math.round(y * 1000) / 1000 });
    document.getElementById("reply").textContent = `goal (${x.toFixed(2)}, ${y.toFixed(2)}) sent`;
  }
  drag = null;
});
canvas.addEventListener("wheel", (e) => {
  e.preventDefault();
  const [wx, wy] = toWorld(e.offsetX, e.offsetY);
  view.scale *= Math.exp(-e.deltaY * 0.0015);
  view.scale = Math.min(Math.max(view.scale, 2), 2000);
  const [nx, ny] = toWorld(e.offsetX, e.offsetY);
  view.cx += wx - nx; view.cy += wy - ny; S.userMoved = true; dirty = true;
}, { passive: false });
document.getElementById("fit").onclick = () => { S.userMoved = false; fit(); };

// --- run and drive controls ---
let paused = false;
document.getElementById("pause").onclick = () => { paused = !paused; send({ type: "pause", paused }); document.getElementById("pause").textContent = paused ? "Resume" : "Pause"; };
document.getElementById("step").onclick = () => send({ type: "step" });
document.getElementById("speed").onchange = (e) => { const v = e.target.value; send({ type: "speed", speed: v === "max" ? "max" : parseFloat(v) }); };
document.getElementById("cancel").onclick = () => send({ type: "cancel" });
document.getElementById("localization").onclick = () => send({ type: "set_mode", mode: "localization" });
document.getElementById("mapping").onclick = () => {
  // SLAM updates the map from here on, overwriting it: ask first (as the MBot Web App).
  if (confirm("Switch to Mapping Mode? SLAM updates the map from here on and overwrites it (Save map keeps a copy).")) send({ type: "set_mode", mode: "slam" });
};
document.getElementById("save").onclick = () => send({ type: "save_map" });
document.getElementById("resetmap").onclick = () => {
  // The map built so far is lost: ask first (Download map keeps a copy).
  if (confirm("Reset the map? Everything mapped so far is forgotten.")) send({ type: "reset_map" });
};
let driving = false;
const held = new Set();
const KEYS = { w: [1, 0], arrowup: [1, 0], s: [-1, 0], arrowdown: [-1, 0], a: [0, 1], arrowleft: [0, 1], d: [0, -1], arrowright: [0, -1] };
document.getElementById("drive").onclick = (e) => { driving = !driving; e.target.classList.toggle("on", driving); e.target.blur(); held.clear(); };
function driveCommand() {
  let lin = 0, ang = 0;
  for (const k of held) { lin += KEYS[k][0]; ang += KEYS[k][1]; }
  return { type: "drive", linear: Math.max(-1, Math.min(1, lin)), angular: Math.max(-1, Math.min(1, ang)) };
}
window.addEventListener("keydown", (e) => {
  const k = e.key.toLowerCase();
  if (!driving || !(k in KEYS)) return;
  e.preventDefault();
  if (!held.has(k)) { held.add(k); send(driveCommand()); }
});
window.addEventListener("keyup", (e) => {
  const k = e.key.toLowerCase();
  if (!held.delete(k)) return;
  send(driveCommand());
});
// While keys are held the command is repeated: the robot stops 0.5 s after the last one.
setInterval(() => { if (driving && held.size) send(driveCommand()); }, 150);

// For tests and scripts: the page's state and a count of wall-like pixels on the canvas.
window.botlab = {
  S, view, toScreen,
  darkPixels() {
    const d = ctx.getImageData(0, 0, canvas.width, canvas.height).data; let n = 0;
    for (let i = 0; i < d.length; i += 4) if (d[i] < 90 && d[i + 1] < 90 && d[i + 2] < 90) n++;
    return n;
  },
};
connect();
requestAnimationFrame(draw);
