// The live page: one websocket, one buffer per signal, uPlot charts redrawn on each update.
// window.dashboard holds what the page measured (updates, their rate, frame-to-screen latency),
// so a test or a user's console can read it.
"use strict";

const CFG = window.CONFIG;
const CORNERS = ["fl", "fr", "rl", "rr"];
const COLORS = {fl: "#1f77b4", fr: "#ff7f0e", rl: "#2ca02c", rr: "#d62728"};
const STATE_COLORS = {INIT: "#c9ced8", ACTIVE: "#4caf6a", DEGRADED: "#f0a030", FAILSAFE: "#e0442c"};
const buffers = {};          // signal -> {t: [], v: []}
let tNow = 0;                // seconds since the first frame, from the server
let last = null;             // the last update (for the timeline and counters)
let drawPending = false;
const stats = {updates: 0, draws: 0, latencies: [], drawMs: [], arrivals: [], points: {}, faultsSeen: [], state: null,
               connected: false, rateHz: 0, latencyP50Ms: null, latencyP99Ms: null};
window.dashboard = stats;

const unitOf = Object.fromEntries(CFG.signals.map(s => [s.name, s.unit]));
document.getElementById("bus").textContent = `bus: ${CFG.bus} · DBC cycle ${CFG.rate_hz} Hz · ${CFG.bitrate / 1000} kbit/s · window ${CFG.window_s} s`;

function buffer(name) { return buffers[name] || (buffers[name] = {t: [], v: []}); }

function trim(b) {
  const from = tNow - CFG.window_s - 1;
  let k = 0;
  while (k < b.t.length && b.t[k] < from) k++;
  if (k > 0) { b.t.splice(0, k); b.v.splice(0, k); }
}

// ------------------------------------------------------------------ plots
const plots = [];  // {u, series: [names], el}

function makePlot(el, defs, height) {
  const width = Math.max(200, el.clientWidth || 400);
  const opts = {
    width, height,
    scales: {x: {time: false, range: () => [Math.max(0, tNow - CFG.window_s), Math.max(tNow, 1)]},
             y: {range: (u, lo, hi) => lo == null ? [-1, 1] : (hi - lo < 1e-9 ? [lo - 1, hi + 1] : uPlot.rangeNum(lo, hi, 0.1, true))}},
    series: [{label: "t [s]", value: (u, v) => v == null ? "-" : v.toFixed(2)},
             // One-pixel solid lines only: without a GPU the browser strokes a wider or dashed line of a noisy
             // signal three to four times slower (measured: 1.6 px lines made the page take a whole core).
             ...defs.map(d => ({label: d.label, stroke: d.color, width: 1, spanGaps: true,
                                value: (u, v) => v == null ? "-" : v.toFixed(3)}))],
    axes: [{label: "t [s]", size: 32}, {size: 50}],
    legend: {live: true},
    cursor: {drag: {x: false, y: false}},
  };
  const u = new uPlot(opts, [[], ...defs.map(() => [])], el);
  const p = {u, names: defs.map(d => d.name), el, id: el.id || defs[0].name};
  plots.push(p);
  return p;
}

// About one point per pixel: the minimum and maximum of each two-pixel bucket, in time order, so peaks survive.
function decimate(t, v, maxPts) {
  if (t.length <= maxPts) return [t, v];
  const per = t.length / (maxPts / 2), ot = [], ov = [];
  for (let b = 0; b * per < t.length; b++) {
    const lo = Math.floor(b * per), hi = Math.min(t.length, Math.floor((b + 1) * per));
    let iMin = lo, iMax = lo;
    for (let i = lo + 1; i < hi; i++) { if (v[i] < v[iMin]) iMin = i; if (v[i] > v[iMax]) iMax = i; }
    const [a, c] = iMin < iMax ? [iMin, iMax] : [iMax, iMin];
    ot.push(t[a]); ov.push(v[a]);
    if (c !== a) { ot.push(t[c]); ov.push(v[c]); }
  }
  return [ot, ov];
}

function plotData(names, widthPx) {
  const maxPts = Math.max(100, widthPx);
  const tables = names.map(n => { const b = buffer(n); return decimate(b.t, b.v, maxPts); });
  const nonEmpty = tables.filter(t => t[0].length);
  if (!nonEmpty.length) return [[], ...names.map(() => [])];
  return uPlot.join(tables.map(t => t[0].length ? t : [[tNow], [null]]));
}

function buildFixedPlots() {
  const quad = document.getElementById("vs-plots");
  for (const c of CORNERS) {
    const el = document.createElement("div");
    el.id = `vs-${c}`;
    quad.appendChild(el);
    makePlot(el, [{name: `est_zu_dot_${c}`, label: `estimate ${c}`, color: COLORS[c]},
                  {name: `zu_dot_${c}`, label: `truth ${c}`, color: "#222"}], 170);
  }
  makePlot(document.getElementById("current-plot"),
           [...CORNERS.map(c => ({name: `current_${c}`, label: `cmd ${c}`, color: COLORS[c]})),
            ...CORNERS.map(c => ({name: `applied_current_${c}`, label: `applied ${c}`, color: `${COLORS[c]}66`}))], 230);
  makePlot(document.getElementById("body-plot"),
           [{name: "accel_z", label: "accel_z (IMU)", color: "#b0b0b0"},
            {name: "az_cog", label: "az_cog (truth)", color: "#6a3d9a"}], 230);
}

// --------------------------------------------------------------- chooser
const select = document.getElementById("signal-select");
const signalPlots = document.getElementById("signal-plots");
let chosenPlots = [];

function fillChooser() {
  const byMessage = {};
  for (const s of CFG.signals) (byMessage[s.message] = byMessage[s.message] || []).push(s);
  const wanted = new URLSearchParams(location.search).get("signals");
  const chosen = new Set(wanted ? wanted.split(",") : ["vehicle_speed", "steer_wheel_angle"]);
  for (const [m, sigs] of Object.entries(byMessage)) {
    const g = document.createElement("optgroup");
    g.label = m;
    for (const s of sigs) {
      const o = document.createElement("option");
      o.value = s.name;
      o.textContent = s.unit ? `${s.name} [${s.unit}]` : s.name;
      o.selected = chosen.has(s.name);
      g.appendChild(o);
    }
    select.appendChild(g);
  }
  select.addEventListener("change", rebuildChosen);
  rebuildChosen();
}

function rebuildChosen() {
  for (const p of chosenPlots) { p.u.destroy(); plots.splice(plots.indexOf(p), 1); }
  signalPlots.innerHTML = "";
  chosenPlots = [];
  for (const o of select.selectedOptions) {
    const el = document.createElement("div");
    el.id = `sig-${o.value}`;
    signalPlots.appendChild(el);
    chosenPlots.push(makePlot(el, [{name: o.value, label: o.textContent, color: "#1f77b4"}], 130));
  }
  scheduleDraw();
}

// --------------------------------------------------------------- timeline
const canvas = document.getElementById("timeline");

function drawTimeline() {
  const rows = ["state", ...Object.keys(last ? last.faults : {})];
  const dpr = window.devicePixelRatio || 1;
  const w = canvas.clientWidth, rowH = 16, labelW = 130, h = rows.length * rowH + 18;
  if (canvas.width !== w * dpr || canvas.height !== h * dpr) {  // a resize reallocates and relayouts: only when needed
    canvas.width = w * dpr; canvas.height = h * dpr; canvas.style.height = `${h}px`;
  }
  const g = canvas.getContext("2d");
  g.setTransform(dpr, 0, 0, dpr, 0, 0);
  g.clearRect(0, 0, w, h);
  g.font = "11px system-ui, sans-serif";
  const t0 = Math.max(0, tNow - CFG.window_s), span = Math.max(tNow - t0, 1);
  const x = t => labelW + (w - labelW - 4) * (t - t0) / span;
  rows.forEach((r, i) => {
    const y = i * rowH;
    g.fillStyle = "#6b7486";
    g.fillText(r === "state" ? "ECU state" : r, 2, y + 12);
    g.fillStyle = "#f0f1f4";
    g.fillRect(labelW, y + 2, w - labelW - 4, rowH - 4);
    const segs = r === "state" ? (last ? last.state : []) : last.faults[r];
    for (const [a, b, v] of segs) {
      if (b < t0) continue;
      g.fillStyle = r === "state" ? (STATE_COLORS[v] || "#888") : "#e0442c";
      g.fillRect(x(Math.max(a, t0)), y + 2, Math.max(2, x(b) - x(Math.max(a, t0))), rowH - 4);
    }
  });
  g.fillStyle = "#6b7486";
  for (let k = Math.ceil(t0); k <= tNow; k += Math.max(1, Math.round(span / 10))) g.fillText(`${k} s`, x(k) - 8, h - 3);
}

// ---------------------------------------------------------------- header
function fmt(x, d = 3) { return x == null ? "-" : x.toFixed(d); }

// Writes to the DOM only what changed: every write invalidates the page's layout, and on a machine
// without a GPU each relayout and repaint costs the browser CPU that the bench's processes need.
const shown = new Map();
function setText(id, text) {
  if (shown.get(id) === text) return;
  shown.set(id, text);
  document.getElementById(id).textContent = text;
}
function setHtml(id, html) {
  if (shown.get(id) === html) return;
  shown.set(id, html);
  document.getElementById(id).innerHTML = html;
}

function drawHeader() {
  const c = last.counters;
  const state = last.state.length ? last.state[last.state.length - 1][2] : "-";
  setText("ecu-state", state);
  const st = document.getElementById("ecu-state");
  if (st.className !== `v state-${state}`) st.className = `v state-${state}`;
  stats.state = state;
  const src = last.comfort.source === "az_cog" ? "" : (last.comfort.source ? " (IMU)" : "");
  setText("rms-az", last.comfort.rms == null ? "-" : `${fmt(last.comfort.rms)} m/s²${src}`);
  setText("a-w", last.comfort.a_w == null ? "-" : `${fmt(last.comfort.a_w)} m/s²`);
  setText("frames", c.frames.toLocaleString());
  setText("bus-load", `${(100 * c.bus_load).toFixed(1)} %`);
  const inv = Object.values(c.invalid).reduce((a, b) => a + b, 0);
  setText("invalid", `${inv} / ${c.error_frames}`);
  const title = JSON.stringify(c.invalid);
  if (shown.get("invalid-title") !== title) { shown.set("invalid-title", title); document.getElementById("invalid").title = title; }
  setText("perf", `${stats.rateHz.toFixed(1)} Hz, p50 ${fmt(stats.latencyP50Ms, 0)} ms, p99 ${fmt(stats.latencyP99Ms, 0)} ms`);
  const seen = Object.entries(last.fault_cycles);
  stats.faultsSeen = seen.map(([k]) => k);
  setHtml("faults", seen.length
    ? "fault flags seen (cycles): " + seen.map(([k, n]) => `<span class="flag">${k} ${n}</span>`).join("")
    : "no fault flag seen");
  drawMessageTable(c.per_message);
}

const messageCells = new Map();  // message -> its count cell, so an update rewrites numbers, not the table
function drawMessageTable(perMessage) {
  const tbody = document.querySelector("#messages tbody");
  for (const [m, n] of Object.entries(perMessage).sort()) {
    let cell = messageCells.get(m);
    if (!cell) {
      const row = tbody.insertRow();
      row.insertCell().textContent = m;
      cell = row.insertCell();
      messageCells.set(m, cell);
    }
    const text = String(n);
    if (cell.textContent !== text) cell.textContent = text;
  }
}

// ------------------------------------------------------------------ loop
function percentile(xs, q) {
  if (!xs.length) return null;
  const s = [...xs].sort((a, b) => a - b);
  return s[Math.min(s.length - 1, Math.floor(q * s.length))];
}

function scheduleDraw() {
  if (drawPending) return;
  drawPending = true;
  requestAnimationFrame(draw);
}

function draw() {
  drawPending = false;
  if (!last) return;
  const t0 = performance.now();
  for (const p of plots) {
    const data = plotData(p.names, p.u.bbox.width / (window.devicePixelRatio || 1));
    p.u.setData(data);
    stats.points[p.id] = data[0].length;
  }
  drawTimeline();
  drawHeader();
  stats.draws++;
  stats.drawMs.push(performance.now() - t0);
  if (stats.drawMs.length > 400) stats.drawMs.shift();
  if (last.frame_wall_ms > 0) {
    stats.latencies.push(Date.now() - last.frame_wall_ms);
    if (stats.latencies.length > 400) stats.latencies.shift();
    stats.latencyP50Ms = percentile(stats.latencies, 0.5);
    stats.latencyP99Ms = percentile(stats.latencies, 0.99);
  }
}

function onUpdate(msg) {
  tNow = msg.t;
  for (const [name, [t, v]] of Object.entries(msg.series)) {
    const b = buffer(name);
    for (let i = 0; i < t.length; i++) { b.t.push(t[i]); b.v.push(v[i]); }
    trim(b);
  }
  last = msg;
  stats.updates++;
  const now = performance.now();
  stats.arrivals.push(now);
  while (stats.arrivals.length && stats.arrivals[0] < now - 2000) stats.arrivals.shift();
  stats.rateHz = stats.arrivals.length / 2;
  scheduleDraw();
}

function connect() {
  const ws = new WebSocket(`ws://${location.host}/ws`);
  const conn = document.getElementById("conn");
  ws.onopen = () => { conn.textContent = "live"; conn.className = "v on"; stats.connected = true; };
  ws.onclose = () => {
    conn.textContent = "reconnecting"; conn.className = "v off"; stats.connected = false;
    setTimeout(connect, 1000);
  };
  ws.onmessage = ev => onUpdate(JSON.parse(ev.data));
}

window.addEventListener("resize", () => {
  for (const p of plots) p.u.setSize({width: Math.max(200, p.el.clientWidth), height: p.u.height});
  scheduleDraw();
});

buildFixedPlots();
fillChooser();
connect();
