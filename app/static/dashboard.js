// The monitoring dashboard: networks, a plan of the stations coloured by state, the time
// series of one station, the network's centroid displacement, the alerts. Plain SVG, no
// library; everything comes from the /v1 API of this service. Refreshes every 30 s.
// body[data-check] says "ok: ..." once every chart is drawn, or "error: ..." (used by
// tools/screenshot_dashboard.py).
"use strict";

const COLOURS = {ok: "#2a7", moved: "#37c", warning: "#e90", alarm: "#d33", no_data: "#999",
  training: "#98a", no_model: "#555"};
const SVG = "http://www.w3.org/2000/svg";
const K95 = 2.4477; // 95 % of a 2-D normal: sqrt(chi2_2(0.95))
const REFRESH_MS = 30000;
const cache = {stations: {}};
window.__errors = [];
window.addEventListener("error", e => window.__errors.push(String(e.message || e)), true);

const $ = id => document.getElementById(id);

function apiKey() {
  const typed = $("key").value;
  if (typed) localStorage.setItem("geodesy-key", typed);
  return typed || localStorage.getItem("geodesy-key") || "";
}

async function api(path) {
  const key = apiKey();
  const response = await fetch(path, {headers: key ? {"X-API-Key": key} : {}});
  if (!response.ok) throw new Error(`${path}: HTTP ${response.status}`);
  return response.json();
}

function el(tag, attrs, parent, text) {
  const node = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, v);
  if (text !== undefined) node.textContent = text;
  if (parent) parent.appendChild(node);
  return node;
}

function clear(svg) { while (svg.firstChild) svg.removeChild(svg.firstChild); }

// Plan coordinates (m) about the centroid: local East/North for ECEF input (spherical
// latitude and longitude of the centroid: enough for a picture), x/y otherwise.
function planCoordinates(xyz, axes) {
  const c = [0, 1, 2].map(k => xyz.reduce((s, p) => s + p[k], 0) / xyz.length);
  if (axes === "xyz") return xyz.map(p => [p[0] - c[0], p[1] - c[1]]);
  const lon = Math.atan2(c[1], c[0]);
  const lat = Math.atan2(c[2], Math.hypot(c[0], c[1]));
  const e = [-Math.sin(lon), Math.cos(lon), 0];
  const n = [-Math.sin(lat) * Math.cos(lon), -Math.sin(lat) * Math.sin(lon), Math.cos(lat)];
  return xyz.map(p => {
    const d = [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
    return [d[0] * e[0] + d[1] * e[1] + d[2] * e[2], d[0] * n[0] + d[1] * n[1] + d[2] * n[2]];
  });
}

function niceStep(x) {
  const decade = Math.pow(10, Math.floor(Math.log10(x)));
  return [1, 2, 5, 10].map(f => f * decade).find(s => s >= x) || 10 * decade;
}

function drawPlan(status, positions) {
  const svg = $("plan");
  clear(svg);
  const W = 520, H = 420, M = 40;
  const known = status.stations.filter(s => positions[s.id]);
  if (!known.length) { el("text", {x: M, y: H / 2}, svg, "no station positions"); return 0; }
  const ids = known.map(s => s.id);
  const pts = planCoordinates(ids.map(id => positions[id]), status.axes);
  const xs = pts.map(p => p[0]), ys = pts.map(p => p[1]);
  const span = Math.max(Math.max(...xs) - Math.min(...xs), Math.max(...ys) - Math.min(...ys), 1);
  const scale = Math.min(W, H - 30) / span * 0.8; // px per m
  const cx = (Math.max(...xs) + Math.min(...xs)) / 2, cy = (Math.max(...ys) + Math.min(...ys)) / 2;
  const px = p => [W / 2 + (p[0] - cx) * scale, (H - 30) / 2 - (p[1] - cy) * scale + 10];
  const largest = Math.max(1e-3, ...known.map(s => s.displacement_enu_mm[0] === null ? 0 :
    Math.hypot(s.displacement_enu_mm[0], s.displacement_enu_mm[1])));
  const mmToPx = niceStep(0.12 * span * scale / largest) / 1; // drawn px per mm
  known.forEach((s, k) => {
    const [x, y] = px(pts[k]);
    const colour = COLOURS[s.state];
    const g = el("g", {class: "station", "data-id": s.id, "data-state": s.state}, svg);
    if (s.displacement_enu_mm[0] !== null) {
      const [de, dn] = s.displacement_enu_mm;
      const [se, sn] = s.sigma_enu_mm;
      const tx = x + de * mmToPx, ty = y - dn * mmToPx;
      el("line", {x1: x, y1: y, x2: tx, y2: ty, stroke: colour, "stroke-width": 2}, g);
      el("ellipse", {cx: tx, cy: ty, rx: Math.max(1, K95 * se * mmToPx),
        ry: Math.max(1, K95 * sn * mmToPx), fill: "none", stroke: colour}, g);
    }
    el("circle", {cx: x, cy: y, r: 5, fill: colour}, g);
    el("text", {x: x + 7, y: y - 7, "font-size": 11}, g, s.id);
    g.addEventListener("click", () => { $("station").value = s.id; drawStation(); });
  });
  const bar = niceStep(40 / mmToPx); // a scale bar of about 40 px
  el("line", {x1: M, y1: H - 12, x2: M + bar * mmToPx, y2: H - 12, stroke: "#222",
    "stroke-width": 3}, svg);
  el("text", {x: M + bar * mmToPx + 6, y: H - 8, "font-size": 11}, svg, `${bar} mm`);
  return known.length;
}

// Small multiples: panels [{label, t: [...], y: [...], s: [...], levels: [..]}] against time.
function drawPanels(svg, panels, height) {
  clear(svg);
  const W = 520, M = {l: 52, r: 10, t: 8, b: 22};
  const ph = (height - M.b) / panels.length;
  const t = panels[0].t;
  if (!t.length) { el("text", {x: M.l, y: height / 2}, svg, "no epochs yet"); return 0; }
  const t0 = Math.min(...t), t1 = Math.max(...t) + 1e-9;
  const X = v => M.l + (v - t0) / (t1 - t0) * (W - M.l - M.r);
  let drawn = 0;
  panels.forEach((p, k) => {
    const top = k * ph + M.t, bottom = (k + 1) * ph - 4;
    const lo = Math.min(...p.y.map((v, i) => v - p.s[i]), ...p.levels.map(v => -v), 0);
    const hi = Math.max(...p.y.map((v, i) => v + p.s[i]), ...p.levels, 0);
    const pad = 0.05 * (hi - lo || 1);
    const Y = v => bottom - (v - lo + pad) / (hi - lo + 2 * pad) * (bottom - top);
    el("rect", {x: M.l, y: top, width: W - M.l - M.r, height: bottom - top, fill: "#fcfcfc",
      stroke: "#ddd"}, svg);
    const band = p.t.map((v, i) => `${X(v)},${Y(p.y[i] + p.s[i])}`).concat(
      p.t.map((v, i) => `${X(v)},${Y(p.y[i] - p.s[i])}`).reverse());
    el("polygon", {points: band.join(" "), fill: "#9bd", opacity: 0.5}, svg);
    el("path", {class: "line", d: "M" + p.t.map((v, i) => `${X(v)},${Y(p.y[i])}`).join("L"),
      fill: "none", stroke: "#236", "stroke-width": 1.5}, svg);
    p.levels.forEach((level, j) => [level, -level].forEach(v => el("line", {x1: M.l,
      x2: W - M.r, y1: Y(v), y2: Y(v), stroke: j ? COLOURS.alarm : COLOURS.warning,
      "stroke-dasharray": "4 3"}, svg)));
    el("line", {x1: M.l, x2: W - M.r, y1: Y(0), y2: Y(0), stroke: "#aaa"}, svg);
    el("text", {x: 4, y: (top + bottom) / 2, "font-size": 11}, svg, p.label);
    el("text", {x: M.l - 4, y: top + 10, "font-size": 9, "text-anchor": "end"}, svg, hi.toFixed(1));
    el("text", {x: M.l - 4, y: bottom, "font-size": 9, "text-anchor": "end"}, svg, lo.toFixed(1));
    drawn += 1;
  });
  el("text", {x: M.l, y: height - 4, "font-size": 10}, svg, t0.toFixed(3));
  el("text", {x: W - M.r, y: height - 4, "font-size": 10, "text-anchor": "end"}, svg,
    `${t1.toFixed(3)} (decimal year)`);
  return drawn;
}

async function drawStation() {
  const net = $("network").value, station = $("station").value;
  if (!net || !station) return 0;
  const series = await api(`/v1/networks/${net}/timeseries?station=${encodeURIComponent(station)}`);
  const info = cache.info;
  const names = series.axes === "xyz" ? ["x", "y", "z"] : ["E", "N", "U"];
  const t = series.points.map(p => p.epoch);
  $("series-title").textContent = `Time series of ${station} (mm from its reference)`;
  return drawPanels($("series"), names.map((name, k) => ({
    label: `${name} [mm]`, t,
    y: series.points.map(p => p.displacement_enu_mm[k]),
    s: series.points.map(p => p.sigma_enu_mm[k]),
    levels: k < 2 ? [info.thresholds.horizontal_mm.warning, info.thresholds.horizontal_mm.alarm]
      : [info.thresholds.vertical_mm.warning, info.thresholds.vertical_mm.alarm],
  })), 420);
}

function drawParameters(params) {
  const t = params.points.map(p => p.epoch);
  return drawPanels($("parameters"), ["dX", "dY", "dZ"].map((name, k) => ({
    label: `${name} [mm]`, t,
    y: params.points.map(p => 1e3 * p.centroid_displacement_m[k]),
    s: params.points.map(p => 1e3 * p.centroid_sigma_m[k]),
    levels: [],
  })), 300);
}

function fillAlerts(alerts) {
  const body = $("alerts").querySelector("tbody");
  body.innerHTML = "";
  alerts.slice(-50).reverse().forEach(a => {
    const row = body.insertRow();
    const d = a.displacement_enu_mm;
    [a.epoch.toFixed(4), a.station, a.previous_state, a.state,
      Math.hypot(d[0], d[1]).toFixed(1), d[2].toFixed(1), a.delivery].forEach((v, k) => {
      const cell = row.insertCell();
      cell.textContent = v;
      if (k === 3) cell.className = a.state;
    });
  });
}

function fillSelect(select, values, labels) {
  const keep = select.value;
  select.innerHTML = "";
  values.forEach((v, k) => select.add(new Option(labels[k], v)));
  if (values.includes(keep)) select.value = keep;
}

async function refresh() {
  try {
    const networks = await api("/v1/networks");
    fillSelect($("network"), networks.map(n => n.id), networks.map(n => n.name));
    if (!networks.length) {
      $("summary").textContent = "No network yet: POST /v1/networks, then its epochs.";
      document.body.dataset.check = "ok: no network";
      return;
    }
    const net = $("network").value;
    cache.info = networks.find(n => n.id === net);
    const [status, alerts, params] = await Promise.all([
      api(`/v1/networks/${net}/status`), api(`/v1/networks/${net}/alerts`),
      api(`/v1/networks/${net}/parameters`)]);
    const ref = cache.info.reference_dataset;
    if (ref && !cache.stations[ref]) {
      const listed = await api(`/v1/datasets/${ref}/stations?limit=10000`);
      cache.stations[ref] = Object.fromEntries(listed.stations.map(s => [s.id, s.xyz_m]));
    }
    const counts = {};
    status.stations.forEach(s => { counts[s.state] = (counts[s.state] || 0) + 1; });
    const model = status.reference.model;
    const reference = model === "epoch" ? `reference epoch ${status.reference_epoch?.toFixed(4) ?? "-"}`
      : `reference: ${model}` + (status.reference.training_end == null ? ""
        : ` (training to ${status.reference.training_end.toFixed(4)})`);
    $("summary").textContent = `${cache.info.name}: ${reference}, ` +
      `latest ${status.latest_epoch?.toFixed(4) ?? "-"}, ${cache.info.epochs} epochs; ` +
      Object.entries(counts).map(([k, v]) => `${v} ${k}`).join(", ");
    const order = ["alarm", "warning", "moved", "ok", "training", "no_model", "no_data"];
    const stations = [...status.stations].sort((a, b) =>
      order.indexOf(a.state) - order.indexOf(b.state) || a.id.localeCompare(b.id));
    fillSelect($("station"), stations.map(s => s.id), stations.map(s => `${s.id} (${s.state})`));
    const plan = drawPlan(status, ref ? cache.stations[ref] : {});
    const series = await drawStation();
    const parameters = drawParameters(params);
    fillAlerts(alerts);
    $("updated").textContent = "updated " + new Date().toLocaleTimeString();
    document.body.dataset.check = window.__errors.length ? `error: ${window.__errors.join("; ")}`
      : `ok: ${plan} stations, ${series} series panels, ${parameters} parameter panels, ` +
        `${alerts.length} alerts`;
  } catch (err) {
    $("summary").textContent = String(err.message || err);
    document.body.dataset.check = `error: ${err.message || err}`;
  }
}

$("network").addEventListener("change", refresh);
$("station").addEventListener("change", drawStation);
$("key").addEventListener("change", refresh);
window.addEventListener("load", () => { refresh(); setInterval(refresh, REFRESH_MS); });
