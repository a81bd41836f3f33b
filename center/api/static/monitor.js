// asyncscan web monitor: follows GET /events (server-sent events) and draws the mission live.
// Plain JavaScript, no build step, no external files. The server sends, several times a second, the
// mission now plus what changed since the previous frame (new events, new trail points); this page keeps
// the history (trails, finished tasks, triggers, the explored-area curve) and redraws.
"use strict";

const MODE_COLOR = { explorer: "#d62728", reconstructor: "#1f77b4", lost: "#9aa0a6" };
const KIND_MODE = { exploration: "explorer", turnaround: "explorer", reconstruction: "reconstructor" };
const TRAIL_HUES = ["#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f"];
const GRID_RGB = [[205, 209, 216], [255, 255, 255], [43, 48, 56]]; // unknown, free, occupied
const SVGNS = "http://www.w3.org/2000/svg";
const MAX_LOG = 200;

const st = {
  snap: null,
  robots: new Map(), // id -> {hue, trail: [[x, y]], done: Map(task id -> task)}
  grid: null, gridCanvas: null, gridVersion: -1, gridAt: 0, fetching: false,
  triggers: [], // planning_round events, newest last
  explored: [], // [mission time s, m2]
  frames: 0, pending: false,
};

const $ = (id) => document.getElementById(id);

function el(tag, attrs, parent) {
  const node = document.createElementNS(SVGNS, tag);
  for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, v);
  if (parent) parent.appendChild(node);
  return node;
}

function fmt(x, digits) { return x === null || x === undefined ? "—" : Number(x).toFixed(digits); }

function missionTime(t) {
  const s = st.snap;
  return s && s.started_at_s !== null ? Math.max(0, t - s.started_at_s) : t;
}

function clock(seconds) {
  const m = Math.floor(seconds / 60), s = Math.floor(seconds % 60);
  return `${m}:${String(s).padStart(2, "0")}`;
}

// ------------------------------------------------------------------ the stream
function connect() {
  const es = new EventSource("events");
  es.addEventListener("open", () => setConn("live", true));
  es.addEventListener("error", () => {
    const over = st.snap && ["finished", "aborted", "failed"].includes(st.snap.state);
    setConn(over ? "center closed (mission over)" : es.readyState === EventSource.CLOSED ? "closed" : "reconnecting…", false);
  });
  es.addEventListener("snapshot", (ev) => onSnapshot(JSON.parse(ev.data)));
}

function setConn(text, ok) {
  const c = $("conn");
  c.textContent = text;
  c.className = "conn " + (ok ? "ok" : "bad");
}

function robotRecord(id) {
  let rec = st.robots.get(id);
  if (!rec) {
    rec = { hue: TRAIL_HUES[st.robots.size % TRAIL_HUES.length], trail: [], done: new Map() };
    st.robots.set(id, rec);
  }
  return rec;
}

function onSnapshot(s) {
  st.snap = s;
  for (const r of s.robots) {
    const rec = robotRecord(r.id);
    if (r.trail_from === 0) {
      rec.trail = r.trail;
      rec.done = new Map(r.done.map((t) => [t.id, t]));
    } else {
      rec.trail.length = Math.min(rec.trail.length, r.trail_from);
      for (const p of r.trail) rec.trail.push(p);
    }
  }
  for (const e of s.events) onEvent(e);
  const last = st.explored[st.explored.length - 1];
  if (!last || s.mission_time_s > last[0]) st.explored.push([s.mission_time_s, s.explored_m2]);
  if (s.map_version !== st.gridVersion && !st.fetching && performance.now() - st.gridAt > 1500) fetchGrid();
  st.frames += 1;
  document.body.dataset.frames = String(st.frames);
  scheduleRender();
}

function onEvent(e) {
  if ((e.type === "task_done" || e.type === "task_failed") && e.robot) {
    robotRecord(e.robot).done.set(e.task, { id: e.task, kind: e.task_kind, x: e.x, y: e.y, failed: e.type === "task_failed" });
  }
  if (e.type === "planning_round") {
    st.triggers.push(e);
    if (st.triggers.length > 2000) st.triggers.shift();
    addTrigger(e);
  } else if (describe(e)) {
    addLog($("event-list"), e, describe(e), /lost|failed|aborted|rejected/.test(e.type) ? "warn" : "");
  }
}

function describe(e) {
  switch (e.type) {
    case "mode_switched": return `${e.robot} → ${e.mode}`;
    case "robot_joined": return `${e.robot} joined at (${fmt(e.x, 1)}, ${fmt(e.y, 1)})`;
    case "robot_lost": return `${e.robot} lost: ${e.reason}`;
    case "robot_back": return `${e.robot} is back`;
    case "task_failed": return `${e.robot} failed ${e.task_kind} task ${e.task}`;
    case "tasks_withdrawn": return `${e.robot}: ${e.tasks.length} task(s) withdrawn (${e.reason || "stale"})`;
    case "tasks_stolen": return `${e.robot} took ${e.tasks.length} task(s) from ${e.donor}`;
    case "idle_filled": return `${e.robot}, idle, got a view of object ${e.instance}`;
    case "mission_started": return "mission started";
    case "mission_paused": return "mission paused";
    case "mission_resumed": return "mission resumed";
    case "mission_finished": return `mission finished: ${e.reason}`;
    case "mission_aborted": return `mission aborted: ${e.reason}`;
    case "mission_failed": return `mission failed: ${e.reason}`;
    case "message_rejected": return `message rejected (${e.reason}) on ${e.key}`;
    default: return null;
  }
}

function addLog(list, e, text, cls) {
  const li = document.createElement("li");
  if (cls) li.className = cls;
  const t = document.createElement("span");
  t.className = "t";
  t.textContent = clock(missionTime(e.t));
  li.append(t, text);
  list.prepend(li);
  while (list.children.length > MAX_LOG) list.lastChild.remove();
}

function addTrigger(e) {
  const who = e.robots && e.robots.length ? e.robots.join(", ") : "—";
  const what = e.final_check ? "end check" : "triggered by";
  const text = `${what} ${who} → ${e.generated} new task(s), ${e.assigned} assigned, ` +
    `${e.frontiers} frontier(s), ${fmt(e.latency_ms, 0)} ms`;
  addLog($("trigger-list"), e, text, e.assigned ? "" : "final");
}

async function fetchGrid() {
  st.fetching = true;
  try {
    const g = await (await fetch("map/grid", { cache: "no-store" })).json();
    st.gridAt = performance.now();
    st.gridVersion = g.version;
    if (g.width > 0 && g.height > 0) {
      const cells = Uint8Array.from(atob(g.cells), (c) => c.charCodeAt(0));
      const canvas = document.createElement("canvas");
      canvas.width = g.width;
      canvas.height = g.height;
      const ctx = canvas.getContext("2d");
      const img = ctx.createImageData(g.width, g.height);
      for (let iy = 0; iy < g.height; iy++) {
        const row = (g.height - 1 - iy) * g.width; // grid row 0 is the lowest y: draw it at the bottom
        for (let ix = 0; ix < g.width; ix++) {
          const rgb = GRID_RGB[cells[iy * g.width + ix]] || GRID_RGB[0];
          const k = 4 * (row + ix);
          img.data[k] = rgb[0]; img.data[k + 1] = rgb[1]; img.data[k + 2] = rgb[2]; img.data[k + 3] = 255;
        }
      }
      ctx.putImageData(img, 0, 0);
      st.grid = g;
      st.gridCanvas = canvas;
    }
    scheduleRender();
  } catch (err) {
    st.gridAt = performance.now();
  } finally {
    st.fetching = false;
  }
}

// ------------------------------------------------------------------ drawing
function scheduleRender() {
  if (st.pending) return;
  st.pending = true;
  requestAnimationFrame(() => { st.pending = false; render(); });
}

function render() {
  if (!st.snap) return;
  renderHeader();
  renderMap();
  renderMetrics();
  renderRobots();
  renderGantt();
}

function renderHeader() {
  const s = st.snap;
  $("mission-id").textContent = s.mission_id;
  $("method").textContent = s.method;
  const badge = $("state");
  badge.textContent = s.state;
  badge.className = "badge " + s.state;
  $("tc-min").textContent = fmt(s.mission_time_s / 60, 2);
  $("sim-time").textContent = clock(s.mission_time_s);
  $("end-reason").textContent = s.end_reason ? `ended: ${s.end_reason}` : "";
}

function worldBounds() {
  const b = { x0: Infinity, x1: -Infinity, y0: Infinity, y1: -Infinity };
  const add = (x, y) => { b.x0 = Math.min(b.x0, x); b.x1 = Math.max(b.x1, x); b.y0 = Math.min(b.y0, y); b.y1 = Math.max(b.y1, y); };
  const g = st.grid;
  if (g) {
    add(g.origin_x, g.origin_y);
    add(g.origin_x + g.width * g.resolution, g.origin_y + g.height * g.resolution);
  }
  for (const r of st.snap.robots) add(r.x, r.y);
  if (!isFinite(b.x0)) return { x0: -5, x1: 5, y0: -5, y1: 5 };
  const pad = 0.5;
  return { x0: b.x0 - pad, x1: b.x1 + pad, y0: b.y0 - pad, y1: b.y1 + pad };
}

function view(W, H) {
  const b = worldBounds();
  const s = Math.min(W / Math.max(b.x1 - b.x0, 1), H / Math.max(b.y1 - b.y0, 1));
  const ox = (W - (b.x1 - b.x0) * s) / 2, oy = (H - (b.y1 - b.y0) * s) / 2;
  return { s, X: (x) => ox + (x - b.x0) * s, Y: (y) => oy + (b.y1 - y) * s };
}

function renderMap() {
  const box = $("map-box"), canvas = $("map-canvas"), overlay = $("overlay");
  const W = box.clientWidth, H = box.clientHeight, dpr = window.devicePixelRatio || 1;
  if (canvas.width !== Math.round(W * dpr) || canvas.height !== Math.round(H * dpr)) {
    canvas.width = Math.round(W * dpr);
    canvas.height = Math.round(H * dpr);
  }
  overlay.setAttribute("viewBox", `0 0 ${W} ${H}`);
  const v = view(W, H);
  const ctx = canvas.getContext("2d");
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.clearRect(0, 0, W, H);
  const g = st.grid;
  $("map-empty").style.display = g || st.snap.robots.length ? "none" : "flex";
  if (g && st.gridCanvas) {
    ctx.imageSmoothingEnabled = false;
    const x = v.X(g.origin_x), y = v.Y(g.origin_y + g.height * g.resolution);
    ctx.drawImage(st.gridCanvas, x, y, g.width * g.resolution * v.s, g.height * g.resolution * v.s);
  }
  drawOverlay(v);
}

function points(v, pts) { return pts.map((p) => `${v.X(p[0]).toFixed(1)},${v.Y(p[1]).toFixed(1)}`).join(" "); }

function plannedRoute(r) {
  // from the robot along the rest of its current task's route, then every queued task's route
  const pts = [[r.x, r.y]];
  r.queued.forEach((task, i) => {
    let route = task.route || [];
    if (i === 0 && route.length) {
      let best = 0, bestD = Infinity;
      route.forEach((p, k) => { const d = (p[0] - r.x) ** 2 + (p[1] - r.y) ** 2; if (d < bestD) { bestD = d; best = k; } });
      route = route.slice(best + 1);
    }
    for (const p of route) pts.push(p);
    pts.push([task.x, task.y]);
  });
  return pts;
}

function taskMarker(layer, v, task, cls, size) {
  const x = v.X(task.x), y = v.Y(task.y);
  const fill = cls.includes("done") ? null : MODE_COLOR[KIND_MODE[task.kind]] || "#555";
  let node;
  if (task.kind === "reconstruction") {
    node = el("rect", { x: x - size, y: y - size, width: 2 * size, height: 2 * size }, layer);
  } else if (task.kind === "exploration") {
    node = el("path", { d: `M${x} ${y - 1.2 * size} L${x + size} ${y + 0.8 * size} L${x - size} ${y + 0.8 * size} Z` }, layer);
  } else {
    node = el("circle", { cx: x, cy: y, r: size }, layer);
  }
  node.setAttribute("class", "task " + cls);
  if (fill) node.setAttribute("fill", fill);
  return node;
}

function drawOverlay(v) {
  const trails = $("trail-layer"), routes = $("route-layer"), tasks = $("task-layer"), robots = $("robot-layer");
  for (const layer of [trails, routes, tasks, robots]) layer.replaceChildren();
  for (const r of st.snap.robots) {
    const rec = robotRecord(r.id);
    if (rec.trail.length > 1) el("polyline", { class: "trail", stroke: rec.hue, points: points(v, rec.trail) }, trails);
    for (const t of rec.done.values()) {
      if (t.failed) {
        const x = v.X(t.x), y = v.Y(t.y);
        el("path", { class: "task failed", d: `M${x - 4} ${y - 4} L${x + 4} ${y + 4} M${x - 4} ${y + 4} L${x + 4} ${y - 4}` }, tasks);
      } else {
        taskMarker(tasks, v, t, "done", 3);
      }
    }
    if (r.queued.length) el("polyline", { class: "route", stroke: rec.hue, points: points(v, plannedRoute(r)) }, routes);
    r.queued.forEach((t, i) => taskMarker(tasks, v, t, i === 0 ? "queued current" : "queued", i === 0 ? 6 : 5));
  }
  for (const r of st.snap.robots) {
    const rec = robotRecord(r.id);
    const color = r.lost ? MODE_COLOR.lost : MODE_COLOR[r.mode] || "#555";
    const g = el("g", {
      class: "robot" + (r.lost ? " lost" : ""), "data-robot-id": r.id, "data-x": r.x.toFixed(3),
      "data-y": r.y.toFixed(3), "data-mode": r.mode, "data-state": r.state,
      transform: `translate(${v.X(r.x).toFixed(1)},${v.Y(r.y).toFixed(1)})`,
    }, robots);
    el("circle", { class: "body", r: 9, fill: color }, g);
    el("line", { class: "heading", x1: 0, y1: 0, x2: (15 * Math.cos(r.theta)).toFixed(1), y2: (-15 * Math.sin(r.theta)).toFixed(1) }, g);
    const label = el("text", { x: 12, y: -10, fill: rec.hue }, g);
    label.textContent = r.id;
    const title = el("title", {}, g);
    title.textContent = `${r.id}: ${r.mode}, ${r.state}, ${r.queued.length} queued`;
  }
}

function renderMetrics() {
  const s = st.snap;
  $("explored-m2").textContent = fmt(s.explored_m2, 1);
  $("explored-pct").textContent = s.explored_fraction === null ? "(no ground truth)" : `${fmt(100 * s.explored_fraction, 1)} % of the reachable floor`;
  $("tasks").textContent = `${s.tasks_done} / ${s.tasks_total}`;
  $("queued").textContent = String(s.robots.reduce((n, r) => n + Math.max(0, r.queued.length - 1), 0));
  $("dc-m").textContent = fmt(s.distance_m, 1);
  $("rounds").textContent = String(s.planning_rounds);
  $("latency").textContent = s.latency_ms_median === null ? "—" : `${fmt(s.latency_ms_median, 0)} ms`;
  $("messages").textContent = String(s.messages_received);
  $("rejected").textContent = String(s.messages_rejected);
  $("robot-count").textContent = String(s.robots.length);
  const n = (m) => s.robots.filter((r) => !r.lost && r.mode === m).length;
  $("mode-split").textContent = `${n("explorer")} E / ${n("reconstructor")} R`;
  drawExploredChart();
}

function drawExploredChart() {
  const c = $("explored-chart"), dpr = window.devicePixelRatio || 1;
  const W = c.clientWidth, H = c.clientHeight;
  c.width = Math.round(W * dpr); c.height = Math.round(H * dpr);
  const ctx = c.getContext("2d");
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.clearRect(0, 0, W, H);
  const pts = st.explored;
  if (pts.length < 2) return;
  const t1 = Math.max(pts[pts.length - 1][0], 1), a1 = Math.max(...pts.map((p) => p[1]), 1);
  ctx.beginPath();
  pts.forEach((p, i) => {
    const x = (p[0] / t1) * (W - 2) + 1, y = H - 2 - (p[1] / a1) * (H - 4);
    if (i === 0) ctx.moveTo(x, y); else ctx.lineTo(x, y);
  });
  ctx.strokeStyle = "#16a34a"; ctx.lineWidth = 1.8; ctx.stroke();
  ctx.lineTo(W - 1, H - 1); ctx.lineTo(1, H - 1); ctx.closePath();
  ctx.fillStyle = "rgba(22, 163, 74, 0.12)"; ctx.fill();
}

function renderRobots() {
  const body = $("robot-rows");
  body.replaceChildren();
  for (const r of st.snap.robots) {
    const rec = robotRecord(r.id);
    const tr = document.createElement("tr");
    const mode = r.lost ? "lost" : r.mode;
    tr.innerHTML = `<td><span class="hue" style="background:${rec.hue}"></span>${r.id}</td>` +
      `<td><span class="pill ${mode}">${mode}</span></td><td>${r.state}</td>` +
      `<td>${r.tasks_done}/${r.tasks_total}</td><td>${Math.max(0, r.queued.length - 1)}</td>` +
      `<td>${fmt(r.distance_m, 1)} m</td><td>${r.mode_switches}</td>`;
    body.appendChild(tr);
  }
}

function niceStep(span) {
  for (const step of [0.5, 1, 2, 5, 10, 15, 30, 60]) if (span / step <= 10) return step;
  return 120;
}

function renderGantt() {
  const s = st.snap, c = $("gantt"), dpr = window.devicePixelRatio || 1;
  const ids = s.robots.map((r) => r.id);
  const rowH = 20, top = 22, left = 44, right = 12;
  const W = c.clientWidth, H = top + Math.max(ids.length, 1) * rowH + 20;
  c.style.height = `${H}px`;
  c.width = Math.round(W * dpr); c.height = Math.round(H * dpr);
  const ctx = c.getContext("2d");
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.clearRect(0, 0, W, H);
  const t0 = s.started_at_s === null ? s.sim_time_s : s.started_at_s;
  const tEnd = t0 + s.mission_time_s;
  const span = Math.max(s.mission_time_s, 60);
  const X = (t) => left + ((t - t0) / span) * (W - left - right);
  ctx.font = "11px system-ui, sans-serif";
  ctx.textBaseline = "middle";
  // time axis, minutes
  const step = niceStep(span / 60);
  ctx.strokeStyle = "#e5e7eb"; ctx.fillStyle = "#6b7280";
  for (let m = 0; m * 60 <= span + 1e-6; m += step) {
    const x = X(t0 + m * 60);
    ctx.beginPath(); ctx.moveTo(x, top - 4); ctx.lineTo(x, H - 18); ctx.stroke();
    const label = `${m} min`;
    if (x + 2 + ctx.measureText(label).width <= W) ctx.fillText(label, x + 2, H - 9);
  }
  ids.forEach((id, i) => {
    const y = top + i * rowH;
    ctx.fillStyle = "#1f2328";
    ctx.fillText(id, 6, y + rowH / 2);
    const changes = s.modes[id] || [];
    changes.forEach(([t, mode], k) => {
      const a = Math.max(t, t0), b = k + 1 < changes.length ? changes[k + 1][0] : tEnd;
      if (b <= a) return;
      ctx.fillStyle = MODE_COLOR[mode] || "#555";
      ctx.fillRect(X(a), y + 3, Math.max(1, X(b) - X(a)), rowH - 6);
    });
  });
  // task-flow triggers
  for (const e of st.triggers) {
    if (e.t < t0 || e.final_check && !e.assigned) continue;
    const x = X(e.t);
    ctx.beginPath(); ctx.moveTo(x - 4, 4); ctx.lineTo(x + 4, 4); ctx.lineTo(x, 12); ctx.closePath();
    if (e.assigned) { ctx.fillStyle = "#111827"; ctx.fill(); } else { ctx.strokeStyle = "#6b7280"; ctx.stroke(); }
    ctx.strokeStyle = "rgba(17, 24, 39, 0.18)";
    ctx.beginPath(); ctx.moveTo(x, 13); ctx.lineTo(x, H - 18); ctx.stroke();
  }
}

window.addEventListener("resize", scheduleRender);
connect();
