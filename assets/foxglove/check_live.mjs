// `botlab run --foxglove` against the reference client, @foxglove/ws-protocol (issue 24):
// connects with its subprotocol, subscribes to every advertised channel, decodes each
// message as JSON and checks the fields of its advertised schema, measures the rates
// of /scan and /pose/estimate, publishes a goal (a PoseStamped, as the 3D panel's
// "Publish pose") and a twist (as the Teleop panel) and sees the robot act, then,
// once botlab has stopped, compares the estimates received with slam.tum.
//
// Usage: node check_live.mjs URL OUT_DIR BOTLAB_PID
import protocol from "@foxglove/ws-protocol";
import WebSocket from "ws";
import fs from "node:fs";
import net from "node:net";
import path from "node:path";

const { FoxgloveClient } = protocol;

const [url, outDir, pid] = process.argv.slice(2);
const failures = [];
const ok = (cond, what) => {
  console.log(`${cond ? "ok" : "FAIL"} ${what}`);
  if (!cond) failures.push(what);
};
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// Waits for the server's port, then connects once.
async function portOpen() {
  const { hostname, port } = new URL(url);
  for (let i = 0; i < 150; i++) {
    const up = await new Promise((resolve) => {
      const s = net.createConnection({ host: hostname, port: Number(port) }, () => {
        s.end();
        resolve(true);
      });
      s.on("error", () => resolve(false));
    });
    if (up) return;
    await sleep(200);
  }
  throw new Error(`nothing listens on ${url}`);
}

await portOpen();
const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
const client = new FoxgloveClient({ ws });
const channels = new Map();
const bySub = new Map();
const heard = new Map(); // topic -> [{at, msg}]
let serverInfo = null;
client.on("serverInfo", (i) => (serverInfo = i));
client.on("advertise", (list) => {
  for (const c of list) {
    channels.set(c.id, c);
    bySub.set(client.subscribe(c.id), c);
  }
});
const undecoded = [];
client.on("message", ({ subscriptionId, data }) => {
  const c = bySub.get(subscriptionId);
  let msg;
  try {
    msg = JSON.parse(new TextDecoder().decode(data));
  } catch (e) {
    undecoded.push(`${c.topic}: ${e}`);
    return;
  }
  // Every property the advertised schema names must be there.
  const schema = JSON.parse(c.schema);
  const missing = Object.keys(schema.properties ?? {}).filter((k) => !(k in msg));
  if (missing.length) undecoded.push(`${c.topic}: missing ${missing}`);
  if (!heard.has(c.topic)) heard.set(c.topic, []);
  heard.get(c.topic).push({ at: performance.now() / 1000, msg });
});
await new Promise((resolve, reject) => {
  client.on("open", resolve);
  client.on("error", reject);
});
ok(ws.protocol === "foxglove.websocket.v1", `subprotocol ${ws.protocol}`);

await sleep(6000);
ok(serverInfo?.capabilities?.includes("clientPublish"), "serverInfo offers clientPublish");
ok(channels.size === 9, `${channels.size} channels advertised`);
for (const c of channels.values()) {
  ok(heard.has(c.topic) && heard.get(c.topic).length > 0, `${c.topic} (${c.schemaName}) decoded`);
}
ok(undecoded.length === 0, `every message decodes with its schema's fields (${undecoded.slice(0, 3)})`);
const rate = (topic) => {
  const v = heard.get(topic) ?? [];
  const recent = v.filter((m) => m.at > v[v.length - 1].at - 4.0);
  return (recent.length - 1) / (recent[recent.length - 1].at - recent[0].at);
};
for (const topic of ["/scan", "/pose/estimate"]) {
  const r = rate(topic);
  ok(Math.abs(r - 10) <= 1.0, `${topic} at ${r.toFixed(2)} Hz (10 Hz within 10 %)`);
}
const grid = heard.get("/map").at(-1).msg;
const cells = Buffer.from(grid.data, "base64").length;
ok(cells % grid.column_count === 0 && cells > 0, `/map ${grid.column_count} x ${cells / grid.column_count} cells`);

const pose = () => heard.get("/pose/estimate").at(-1).msg.pose.position;
// A goal, as the 3D panel's "Publish pose" sends it.
const goalChannel = client.advertise({ topic: "/goal", encoding: "json", schemaName: "geometry_msgs/msg/PoseStamped" });
const goal = { x: 0.5, y: 0.3 };
const enc = (o) => new TextEncoder().encode(JSON.stringify(o));
client.sendMessage(goalChannel, enc({ header: { frame_id: "map" }, pose: { position: { ...goal, z: 0 }, orientation: { x: 0, y: 0, z: 0, w: 1 } } }));
// Reached: the mission is over (the status says so) within 0.1 m of the goal.
const mission = () => heard.get("/status").at(-1).msg.mission;
await sleep(500);
for (let i = 0; i < 300 && mission().startsWith("Running"); i++) await sleep(100);
const p1 = pose();
const miss = Math.hypot(p1.x - goal.x, p1.y - goal.y);
ok(!mission().startsWith("Running") && miss < 0.1, `the published goal reached: (${p1.x.toFixed(3)}, ${p1.y.toFixed(3)}), ${miss.toFixed(3)} m off, mission ${mission()}`);
// Teleop: 2 s of twists at 10 Hz, then none.
const twistChannel = client.advertise({ topic: "/cmd_vel", encoding: "json", schemaName: "geometry_msgs/msg/Twist" });
const start = pose();
for (let i = 0; i < 20; i++) {
  client.sendMessage(twistChannel, enc({ linear: { x: -0.15, y: 0, z: 0 }, angular: { x: 0, y: 0, z: 0 } }));
  await sleep(100);
}
await sleep(600);
const stopped = pose();
await sleep(1000);
const later = pose();
const drove = Math.hypot(stopped.x - start.x, stopped.y - start.y);
const crept = Math.hypot(later.x - stopped.x, later.y - stopped.y);
ok(drove > 0.15, `teleop drove ${drove.toFixed(3)} m`);
ok(crept < 0.01, `then ${crept.toFixed(4)} m from 0.6 s after the last twist`);
client.close();

// Stop botlab and compare the estimates with slam.tum.
process.kill(Number(pid), "SIGINT");
for (let i = 0; i < 100 && !fs.existsSync(path.join(outDir, "metrics.json")); i++) await sleep(100);
await sleep(500);
const rows = new Map();
for (const line of fs.readFileSync(path.join(outDir, "slam.tum"), "utf8").split("\n")) {
  const f = line.trim().split(/\s+/).map(Number);
  if (f.length >= 3) rows.set(f[0].toFixed(6), f);
}
let matched = 0;
let worst = 0;
for (const { msg } of heard.get("/pose/estimate")) {
  const t = msg.timestamp.sec + msg.timestamp.nsec * 1e-9;
  const r = rows.get(t.toFixed(6));
  if (!r) continue;
  matched++;
  worst = Math.max(worst, Math.abs(r[1] - msg.pose.position.x), Math.abs(r[2] - msg.pose.position.y));
}
const n = heard.get("/pose/estimate").length;
ok(matched >= n - 2 && worst < 1e-3, `${matched} of ${n} estimates found in slam.tum at their times, within ${worst.toExponential(1)} m`);
console.log(failures.length ? `Foxglove live check: FAILED (${failures.length})` : "Foxglove live check: OK");
process.exit(failures.length ? 1 : 0);
