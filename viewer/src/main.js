// hcm's replay page: reads an MCAP recording of `hcm demo --record` (served by `hcm view` as
// /recording.mcap) and replays it: the arm from its URDF, the cell, parts, people, obstacles, monitoring
// areas coloured by category (the areas of the effective category highlighted), the planned TCP path; a
// timeline (category, override, TCP speed with the warning cap, command boundaries) under a scrubber; the
// command table; the depth image of a command's capture with its detections.
//
// window.hcmViewer exposes the state for tests (tests/viewer/browser.test.mjs).
import * as THREE from "three";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";
import URDFLoader from "urdf-loader";
import { McapStreamReader } from "@mcap/core";
import { decompress as ZstdDecompress } from "fzstd";

// The chunk decompressors of the recordings (hcm writes zstd).
const kDecompressHandlers = { zstd: (data, size) => ZstdDecompress(data, new Uint8Array(Number(size))) };

const kCategoryNames = ["safe", "caution", "warning", "danger"];
const kCategoryColors = [0x33b34d, 0xf2d91a, 0xff8c00, 0xe61919];
const kCategoryCss = ["#33b34d", "#e0c000", "#ff8c00", "#e61919"];

// ---------------------------------------------------------------------------------------------------------
// The recording: every message by topic, in time order (seconds).

async function LoadRecording(url) {
  const response = await fetch(url);
  if (!response.ok) throw new Error(`cannot load ${url}: HTTP ${response.status}`);
  const bytes = new Uint8Array(await response.arrayBuffer());
  const reader = new McapStreamReader({ decompressHandlers: kDecompressHandlers });
  reader.append(bytes);
  const channels = new Map();
  const topics = new Map();
  const decoder = new TextDecoder();
  let record;
  while ((record = reader.nextRecord()) !== undefined) {
    if (record.type === "Channel") channels.set(record.id, record);
    if (record.type !== "Message") continue;
    const channel = channels.get(record.channelId);
    if (!channel) throw new Error(`message on unknown channel ${record.channelId}`);
    const t = Number(record.logTime) / 1e9;
    if (!topics.has(channel.topic)) topics.set(channel.topic, []);
    topics.get(channel.topic).push({ t, msg: JSON.parse(decoder.decode(record.data)) });
  }
  if (!reader.done()) throw new Error("the recording ends inside a record (truncated file?)");
  for (const list of topics.values()) list.sort((a, b) => a.t - b.t);
  return topics;
}

// The last message at or before t (undefined when none).
function At(list, t) {
  if (!list || list.length === 0 || list[0].t > t) return undefined;
  let lo = 0, hi = list.length - 1;
  while (lo < hi) {
    const mid = (lo + hi + 1) >> 1;
    if (list[mid].t <= t) lo = mid; else hi = mid - 1;
  }
  return list[lo];
}

// ---------------------------------------------------------------------------------------------------------
// The 3-D scene (z up, the recording's world frame).

function V(p) { return new THREE.Vector3(p.x, p.y, p.z); }
function Q(q) { return new THREE.Quaternion(q.x, q.y, q.z, q.w); }
function ColorOf(c) { return new THREE.Color(c.r, c.g, c.b); }

function Material(color, opacity = 1) {
  return new THREE.MeshLambertMaterial({ color, transparent: opacity < 1, opacity, depthWrite: opacity >= 1 });
}

// A foxglove.SceneUpdate's entities as three.js objects (cubes, cylinders, spheres, arrows, lines).
function SceneEntities(update, style = () => ({})) {
  const group = new THREE.Group();
  for (const entity of update.entities || []) {
    const extra = style(entity);
    for (const c of entity.cubes || []) {
      const m = new THREE.Mesh(new THREE.BoxGeometry(c.size.x, c.size.y, c.size.z),
        Material(extra.color ?? ColorOf(c.color), extra.opacity ?? c.color.a));
      m.position.copy(V(c.pose.position)); m.quaternion.copy(Q(c.pose.orientation));
      m.userData = { entity: entity.id, category: extra.category };
      if (extra.edges) {
        const edges = new THREE.LineSegments(new THREE.EdgesGeometry(m.geometry), new THREE.LineBasicMaterial({ color: extra.edges }));
        m.add(edges);
      }
      group.add(m);
    }
    for (const c of entity.cylinders || []) {
      const m = new THREE.Mesh(new THREE.CylinderGeometry(c.size.x / 2, c.size.x / 2, c.size.z, 20), Material(ColorOf(c.color), c.color.a));
      // three.js cylinders stand along y; Foxglove's along z.
      m.geometry.rotateX(Math.PI / 2);
      m.position.copy(V(c.pose.position)); m.quaternion.copy(Q(c.pose.orientation));
      group.add(m);
    }
    for (const s of entity.spheres || []) {
      const m = new THREE.Mesh(new THREE.SphereGeometry(s.size.x / 2, 12, 8), Material(ColorOf(s.color), s.color.a));
      m.position.copy(V(s.pose.position));
      group.add(m);
    }
    for (const a of entity.arrows || []) {
      const dir = new THREE.Vector3(1, 0, 0).applyQuaternion(Q(a.pose.orientation));
      group.add(new THREE.ArrowHelper(dir, V(a.pose.position), a.shaft_length + a.head_length, ColorOf(a.color), a.head_length, a.head_diameter));
    }
    for (const l of entity.lines || []) {
      const geometry = new THREE.BufferGeometry().setFromPoints(l.points.map(V));
      group.add(new THREE.Line(geometry, new THREE.LineBasicMaterial({ color: ColorOf(l.color) })));
    }
  }
  return group;
}

// <capsule radius length> collision elements (hcm's robots use them; urdf-loader reads only URDF's own
// shapes): a capsule along the element's z axis in its link's frame.
function AddCapsules(robot, urdfText) {
  const xml = new DOMParser().parseFromString(urdfText, "text/xml");
  for (const link of xml.querySelectorAll("robot > link")) {
    const target = robot.links[link.getAttribute("name")];
    if (!target) continue;
    for (const collision of link.querySelectorAll("collision")) {
      const capsule = collision.querySelector("geometry > capsule");
      if (!capsule) continue;
      const radius = Number(capsule.getAttribute("radius")), length = Number(capsule.getAttribute("length"));
      const geometry = new THREE.CapsuleGeometry(radius, length, 4, 16);
      geometry.rotateX(Math.PI / 2);  // three.js capsules stand along y
      const mesh = new THREE.Mesh(geometry);
      const origin = collision.querySelector("origin");
      const xyz = (origin?.getAttribute("xyz") || "0 0 0").trim().split(/\s+/).map(Number);
      const rpy = (origin?.getAttribute("rpy") || "0 0 0").trim().split(/\s+/).map(Number);
      mesh.position.set(xyz[0], xyz[1], xyz[2]);
      mesh.rotation.copy(new THREE.Euler(rpy[0], rpy[1], rpy[2], "ZYX"));
      target.add(mesh);
    }
  }
}

class Scene3D {
  constructor(element) {
    this.element = element;
    // ?antialias=0: without multisampling (for software rendering, e.g. headless Chromium's SwiftShader).
    const antialias = new URLSearchParams(location.search).get("antialias") !== "0";
    this.renderer = new THREE.WebGLRenderer({ antialias, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(1);
    element.appendChild(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0xdde3e8);
    this.camera = new THREE.PerspectiveCamera(45, 1, 0.02, 50);
    this.camera.up.set(0, 0, 1);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x666666, 2.2));
    const sun = new THREE.DirectionalLight(0xffffff, 1.6);
    sun.position.set(1.5, -2, 4);
    this.scene.add(sun);
    const grid = new THREE.GridHelper(4, 40, 0x999999, 0xbbbbbb);
    grid.rotateX(Math.PI / 2);
    this.scene.add(grid);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.layers = {};
    new ResizeObserver(() => this.Resize()).observe(element);
    this.Resize();
  }
  Resize() {
    const w = this.element.clientWidth, h = this.element.clientHeight;
    this.renderer.setSize(w, h);
    this.camera.aspect = w / Math.max(1, h);
    this.camera.updateProjectionMatrix();
    this.Render();
  }
  // Replaces the objects of one layer (a topic) unless the message is the one already shown.
  SetLayer(name, entry, build) {
    const current = this.layers[name];
    if (current && current.entry === entry && !build.always) return;
    if (current) this.scene.remove(current.object);
    if (!entry) { delete this.layers[name]; return; }
    const object = build(entry.msg);
    this.scene.add(object);
    this.layers[name] = { entry, object };
  }
  LookAt(center, distance) {
    this.controls.target.copy(center);
    this.camera.position.copy(center.clone().add(new THREE.Vector3(distance * 0.9, -distance * 1.1, distance * 0.95)));
    this.controls.update();
  }
  Render() { this.renderer.render(this.scene, this.camera); }
  // A world point's pixel in the canvas (for tests).
  Project(p) {
    const v = new THREE.Vector3(p.x, p.y, p.z).project(this.camera);
    const r = this.renderer.domElement.getBoundingClientRect();
    return { x: r.left + (v.x + 1) / 2 * r.width, y: r.top + (1 - v.y) / 2 * r.height, visible: Math.abs(v.z) < 1 };
  }
}

// ---------------------------------------------------------------------------------------------------------
// The timeline: category band, override and TCP speed curves, the warning cap, command boundaries.

class Timeline {
  constructor(canvas, topics, duration, t0) {
    this.canvas = canvas;
    this.states = topics.get("/area_state") || [];
    this.commands = topics.get("/work_commands") || [];
    this.results = topics.get("/work_results") || [];
    this.t0 = t0;
    this.duration = duration;
    this.cap = this.states.length ? this.states[0].msg.warning_tcp_speed_cap : -1;
    this.maxSpeed = Math.max(0.3, ...this.states.map((s) => s.msg.tcp_speed)) * 1.1;
  }
  X(t, w) { return 60 + (t - this.t0) / Math.max(1e-9, this.duration) * (w - 70); }
  Draw(now) {
    const c = this.canvas, ctx = c.getContext("2d");
    c.width = c.clientWidth; c.height = c.clientHeight;
    const w = c.width, h = c.height;
    ctx.clearRect(0, 0, w, h);
    ctx.font = "11px sans-serif";
    const band = { y: 4, h: 18 }, plot = { y: 30, h: h - 48 };
    ctx.fillStyle = "#333";
    ctx.fillText("category", 2, band.y + 13);
    for (let i = 0; i + 1 < this.states.length; ++i) {
      const s = this.states[i];
      ctx.fillStyle = kCategoryCss[s.msg.category];
      ctx.fillRect(this.X(s.t, w), band.y, Math.max(1, this.X(this.states[i + 1].t, w) - this.X(s.t, w)), band.h);
    }
    const Y = (v, max) => plot.y + plot.h - v / max * plot.h;
    ctx.strokeStyle = "#bbb"; ctx.strokeRect(60, plot.y, w - 70, plot.h);
    const Curve = (key, max, color) => {
      ctx.strokeStyle = color; ctx.beginPath();
      this.states.forEach((s, i) => { const x = this.X(s.t, w), y = Y(s.msg[key], max); i ? ctx.lineTo(x, y) : ctx.moveTo(x, y); });
      ctx.stroke();
    };
    Curve("override", 1, "#2060d0");
    Curve("tcp_speed", this.maxSpeed, "#109040");
    if (this.cap > 0) {
      const y = Y(this.cap, this.maxSpeed);
      ctx.strokeStyle = "#d02020"; ctx.setLineDash([6, 4]);
      ctx.beginPath(); ctx.moveTo(60, y); ctx.lineTo(w - 10, y); ctx.stroke(); ctx.setLineDash([]);
      ctx.fillStyle = "#d02020";
      ctx.fillText(`warning TCP cap ${this.cap.toFixed(2)} m/s`, w - 170, y - 3);
    }
    ctx.fillStyle = "#2060d0"; ctx.fillText("override k (0..1)", 2, plot.y + 12);
    ctx.fillStyle = "#109040"; ctx.fillText(`TCP speed (0..${this.maxSpeed.toFixed(2)} m/s)`, 2, plot.y + 26);
    ctx.strokeStyle = "#777";
    for (const cmd of this.commands) {
      const x = this.X(cmd.t, w);
      ctx.beginPath(); ctx.moveTo(x, plot.y); ctx.lineTo(x, plot.y + plot.h); ctx.stroke();
      const result = this.results.find((r) => r.msg.commandId === cmd.msg.commandId);
      ctx.fillStyle = result && !result.msg.success ? "#b00" : "#333";
      ctx.fillText(`#${cmd.msg.commandId}`, x + 2, plot.y + plot.h + 12);
    }
    const x = this.X(now, w);
    ctx.strokeStyle = "#000"; ctx.lineWidth = 2;
    ctx.beginPath(); ctx.moveTo(x, 0); ctx.lineTo(x, h); ctx.stroke(); ctx.lineWidth = 1;
  }
}

// ---------------------------------------------------------------------------------------------------------
// The page.

class Viewer {
  constructor(topics) {
    this.topics = topics;
    let t0 = Infinity, t1 = -Infinity;
    for (const list of topics.values()) if (list.length) { t0 = Math.min(t0, list[0].t); t1 = Math.max(t1, list[list.length - 1].t); }
    this.t0 = t0; this.t1 = t1; this.t = t0;
    this.scene = new Scene3D(document.getElementById("scene"));
    this.timeline = new Timeline(document.getElementById("timeline"), topics, t1 - t0, t0);
    this.scrubber = document.getElementById("scrubber");
    this.LoadRobot();
    this.BuildCommandTable();
    this.scrubber.addEventListener("input", () => this.SetTime(this.t0 + this.scrubber.value / 1000 * (this.t1 - this.t0)));
    document.getElementById("play").addEventListener("click", () => this.TogglePlay());
    new ResizeObserver(() => this.timeline.Draw(this.t)).observe(document.getElementById("timeline"));
    this.FrameCell();
    this.SetTime(t0);
  }

  LoadRobot() {
    const description = At(this.topics.get("/robot_description"), Infinity);
    if (!description) throw new Error("the recording has no /robot_description");
    const loader = new URDFLoader();
    loader.parseCollision = true;
    loader.parseVisual = true;
    this.robot = loader.parse(description.msg.urdf);
    AddCapsules(this.robot, description.msg.urdf);
    this.robot.traverse((o) => { if (o.isMesh) o.material = Material(0x3c4655); });
    const base = description.msg.X_world_base;
    this.robotRoot = new THREE.Group();
    this.robotRoot.position.copy(V(base.position));
    this.robotRoot.quaternion.copy(Q(base.orientation));
    this.robotRoot.add(this.robot);
    this.scene.scene.add(this.robotRoot);
    this.tcpLink = description.msg.tcp_link;
  }

  FrameCell() {
    const cell = At(this.topics.get("/cell"), Infinity);
    const box = new THREE.Box3();
    if (cell) box.setFromObject(SceneEntities(cell.msg));
    box.expandByObject(this.robotRoot);
    const center = box.getCenter(new THREE.Vector3()), size = box.getSize(new THREE.Vector3());
    this.scene.LookAt(center, Math.max(size.x, size.y, 0.8) * 1.05);
  }

  BuildCommandTable() {
    const body = document.querySelector("#commands tbody");
    const results = this.topics.get("/work_results") || [];
    for (const cmd of this.topics.get("/work_commands") || []) {
      const r = results.find((x) => x.msg.commandId === cmd.msg.commandId);
      const tr = document.createElement("tr");
      tr.className = "cmd";
      tr.dataset.command = cmd.msg.commandId;
      const errors = r ? (r.msg.errors || []).map((e) => `[${e.subsystemId}] ${e.message}`).join("; ") : "no result";
      const cells = [cmd.msg.commandId, cmd.msg.workpieceTypeId, r ? (r.msg.success ? "success" : "failed") : "—",
        r ? r.msg.cycleTime.toFixed(2) : "", r ? r.msg.replans : "", errors];
      cells.forEach((text, i) => {
        const td = document.createElement("td");
        td.textContent = text;
        if (i === 2) td.className = r && r.msg.success ? "ok" : "fail";
        tr.appendChild(td);
      });
      tr.addEventListener("click", () => this.SelectCommand(cmd.msg.commandId));
      body.appendChild(tr);
    }
  }

  // Jumps to a command's start and shows its depth image with the detections.
  SelectCommand(id) {
    const cmd = (this.topics.get("/work_commands") || []).find((c) => c.msg.commandId === id);
    if (!cmd) return;
    for (const tr of document.querySelectorAll("tr.cmd")) tr.classList.toggle("selected", Number(tr.dataset.command) === id);
    const next = (this.topics.get("/work_commands") || []).find((c) => c.t > cmd.t);
    const end = next ? next.t : Infinity;
    const depthTopic = [...this.topics.keys()].find((k) => k.endsWith("/depth"));
    const capture = (this.topics.get(depthTopic) || []).find((m) => m.t >= cmd.t && m.t < end);
    const annotations = (this.topics.get(depthTopic.replace("/depth", "/detections")) || []).find((m) => m.t >= cmd.t && m.t < end);
    this.DrawDepth(capture, annotations, `command #${id}: ${depthTopic}`);
    this.SetTime(cmd.t);
  }

  DrawDepth(capture, annotations, title) {
    const canvas = document.getElementById("depth"), ctx = canvas.getContext("2d");
    document.getElementById("depth-title").textContent = `Depth image (${title})`;
    if (!capture) { ctx.clearRect(0, 0, canvas.width, canvas.height); document.getElementById("depth-caption").textContent = "no capture in this command"; return; }
    const { width, height, data } = capture.msg;
    canvas.width = width; canvas.height = height;
    const raw = Uint8Array.from(atob(data), (ch) => ch.charCodeAt(0));
    const depth = new Uint16Array(raw.buffer, 0, width * height);
    let lo = Infinity, hi = 0;
    for (const d of depth) if (d > 0) { lo = Math.min(lo, d); hi = Math.max(hi, d); }
    const image = ctx.createImageData(width, height);
    for (let i = 0; i < depth.length; ++i) {
      const v = depth[i] ? 255 - Math.round((depth[i] - lo) / Math.max(1, hi - lo) * 220) : 0;
      image.data[4 * i] = image.data[4 * i + 1] = image.data[4 * i + 2] = v; image.data[4 * i + 3] = 255;
    }
    ctx.putImageData(image, 0, 0);
    const circles = annotations ? annotations.msg.circles : [];
    for (const c of circles) {
      ctx.strokeStyle = `rgb(${c.outline_color.r * 255},${c.outline_color.g * 255},${c.outline_color.b * 255})`;
      ctx.lineWidth = 2; ctx.beginPath(); ctx.arc(c.position.x, c.position.y, c.diameter / 2, 0, 2 * Math.PI); ctx.stroke();
    }
    ctx.font = "14px sans-serif";
    for (const tx of annotations ? annotations.msg.texts : []) {
      ctx.fillStyle = "rgba(0,0,0,.6)"; ctx.fillRect(tx.position.x, tx.position.y - 13, ctx.measureText(tx.text).width + 4, 16);
      ctx.fillStyle = "#fff"; ctx.fillText(tx.text, tx.position.x + 2, tx.position.y);
    }
    document.getElementById("depth-caption").textContent =
      `${width}×${height}, depth ${lo} .. ${hi} mm; ${circles.length} detections (green: with a grasp pose, red: without)`;
  }

  TogglePlay() {
    if (this.playing) { this.playing = false; return; }
    this.playing = true;
    let last = performance.now();
    const step = (now) => {
      if (!this.playing) return;
      this.SetTime(Math.min(this.t1, this.t + (now - last) / 1000));
      last = now;
      if (this.t < this.t1) requestAnimationFrame(step); else this.playing = false;
    };
    requestAnimationFrame(step);
  }

  // Shows the recording at time t (s).
  SetTime(t) {
    this.t = Math.max(this.t0, Math.min(this.t1, t));
    this.scrubber.value = Math.round((this.t - this.t0) / Math.max(1e-9, this.t1 - this.t0) * 1000);
    const joints = At(this.topics.get("/joint_states"), this.t);
    if (joints) for (const j of joints.msg.joints) this.robot.setJointValue(j.name, j.position);
    const state = At(this.topics.get("/area_state"), this.t);
    this.category = state ? state.msg.category : 0;
    const s = this.scene;
    s.SetLayer("cell", At(this.topics.get("/cell"), this.t), (m) => SceneEntities(m));
    for (const topic of ["/parts", "/people", "/obstacles", "/planned_path", "/detections"])
      s.SetLayer(topic, At(this.topics.get(topic), this.t), (m) => SceneEntities(m));
    // Areas: coloured by category; those of the effective category (when not safe) highlighted.
    const areas = At(this.topics.get("/monitoring_areas"), this.t);
    const highlightKey = `${areas ? areas.t : -1}/${this.category}`;
    if (this.areaKey !== highlightKey) {
      this.areaKey = highlightKey;
      s.SetLayer("/monitoring_areas", undefined, () => null);
      s.SetLayer("/monitoring_areas", areas, (m) => SceneEntities(m, (entity) => {
        const name = (entity.metadata || []).find((kv) => kv.key === "category")?.value;
        const category = kCategoryNames.indexOf(name);
        const active = this.category > 0 && category === this.category;
        return { category, color: new THREE.Color(kCategoryColors[Math.max(0, category)]), opacity: active ? 0.55 : 0.12, edges: active ? 0x000000 : undefined };
      }));
    }
    s.Render();
    this.timeline.Draw(this.t);
    const k = state ? state.msg.override : 1;
    document.getElementById("overlay").textContent =
      `t = ${this.t.toFixed(2)} s   category ${kCategoryNames[this.category]}   override ${k.toFixed(2)}   TCP ${(state ? state.msg.tcp_speed : 0).toFixed(3)} m/s   command #${state ? state.msg.command_id : "—"}`;
    document.getElementById("time").textContent = `${(this.t - this.t0).toFixed(2)} / ${(this.t1 - this.t0).toFixed(2)} s`;
  }

  // For tests: the TCP link's world position, the effective category, the highlighted areas (world boxes).
  State() {
    this.robot.updateMatrixWorld(true);
    const tip = this.robot.links[this.tcpLink] || Object.values(this.robot.links).pop();
    const p = new THREE.Vector3().setFromMatrixPosition(tip.matrixWorld);
    const highlighted = [];
    const layer = this.scene.layers["/monitoring_areas"];
    if (layer) layer.object.traverse((o) => {
      if (o.isMesh && o.material.opacity > 0.5) highlighted.push({ center: o.position.clone(), category: kCategoryNames[o.userData.category] });
    });
    return { t: this.t, tcp: { x: p.x, y: p.y, z: p.z }, category: kCategoryNames[this.category], highlighted };
  }
}

async function Main() {
  const api = { ready: false, error: null };
  window.hcmViewer = api;
  try {
    const marks = (window.hcmMarks = { start: performance.now() });
    const topics = await LoadRecording("recording.mcap");
    marks.loaded = performance.now();
    const viewer = new Viewer(topics);
    marks.shown = performance.now();
    Object.assign(api, {
      ready: true,
      t0: viewer.t0, t1: viewer.t1,
      topics: [...topics.keys()],
      setTime: (t) => viewer.SetTime(t),
      selectCommand: (id) => viewer.SelectCommand(id),
      state: () => viewer.State(),
      project: (p) => viewer.scene.Project(p),
      // Times at which the effective category was `name` (and, with withPerson, someone was in the cell).
      timesIn: (name, withPerson = false) => (topics.get("/area_state") || [])
        .filter((s) => s.msg.category_name === name)
        .filter((s) => !withPerson || (At(topics.get("/people"), s.t)?.msg.entities || []).length > 0)
        .map((s) => s.t),
    });
    const first = (topics.get("/work_commands") || [])[0];
    if (first) viewer.SelectCommand(first.msg.commandId);
  } catch (e) {
    api.error = String(e && e.stack || e);
    document.getElementById("error").textContent = api.error;
    console.error(e);
  }
}

Main();
