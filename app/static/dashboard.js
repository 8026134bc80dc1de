// The monitoring dashboard: a network's stations on a map coloured by state, one
// station's position with its expected trajectory and prediction band, its deviation
// against the levels, the network's centroid displacement, the alerts. Charts are uPlot,
// the map Leaflet (both vendored under /static/vendor: nothing is fetched from outside
// this service unless the operator configures a tile URL). Everything comes from the /v1
// API. Refreshes every 30 s. body[data-check] holds a JSON summary of what was drawn
// (charts with their point and tick counts, the sentences shown, script errors), read by
// the browser tests and tools/screenshot_dashboard.py.
"use strict";

const COLOURS = {ok: "#2a7", moved: "#37c", warning: "#e90", alarm: "#d33", no_data: "#999",
  training: "#98a", no_model: "#555"};
const COMPONENT_COLOURS = ["#1f5fa8", "#b8470b", "#2b7a3b"];
const STATE_ORDER = ["alarm", "warning", "moved", "ok", "training", "no_model", "no_data"];
const K95_1D = 1.96; // 95 % of a normal
const REFRESH_MS = 30000;

const view = {charts: [], info: null, config: null, map: null, mapLayer: null, mapKey: null,
  syncing: false, check: {}};
window.__errors = [];
window.addEventListener("error", e => window.__errors.push(String(e.message || e)), true);
window.addEventListener("unhandledrejection", e => window.__errors.push(String(e.reason)));

const $ = id => document.getElementById(id);

// ---- the API ------------------------------------------------------------------------

function apiKey() {
  const typed = $("key").value;
  if (typed) localStorage.setItem("geodesy-key", typed);
  return typed || localStorage.getItem("geodesy-key") || "";
}

// A failed request as a sentence: the problem's title and detail (RFC 9457), not a code.
async function api(path, what) {
  const key = apiKey();
  const response = await fetch(path, {headers: key ? {"X-API-Key": key} : {}});
  if (response.ok) return response.json();
  let detail = `HTTP ${response.status}`;
  try {
    const problem = await response.json();
    detail = [problem.title, problem.detail].filter(Boolean).join(": ") || detail;
  } catch (_) { /* not a problem document */ }
  const hint = response.status === 401 ? " Enter the service's API key above." : "";
  throw new Error(`Could not read ${what}: ${detail}.${hint}`);
}

// ---- time ---------------------------------------------------------------------------

// Decimal year -> Unix seconds (the year's own length, as the library's decimal_year).
function yearToSeconds(y) {
  const year = Math.floor(y);
  const start = Date.UTC(year, 0, 1), end = Date.UTC(year + 1, 0, 1);
  return (start + (y - year) * (end - start)) / 1000;
}

// A tick's date, as precise as the ticks' spacing (s) asks.
function dateText(s, spacing) {
  const iso = new Date(s * 1000).toISOString();
  if (spacing >= 360 * 86400) return iso.slice(0, 4);
  if (spacing >= 27 * 86400) return iso.slice(0, 7);
  return iso.slice(0, 10);
}

const yearText = y => (y == null ? "-" : new Date(yearToSeconds(y) * 1000).toISOString().slice(0, 10));

// ---- charts -------------------------------------------------------------------------

function destroyCharts() {
  view.charts.forEach(c => c.destroy());
  view.charts = [];
}

// Zooming one chart in time zooms them all (once they are drawn: each starts on its data).
function syncScale(u, key) {
  const {min, max} = u.scales.x;
  if (key !== "x" || view.syncing || !view.drawn || min == null || max == null) return;
  view.syncing = true;
  view.charts.forEach(c => { if (c !== u) c.setScale("x", {min, max}); });
  view.syncing = false;
}

function wheelZoom(factor = 0.8) {
  return {hooks: {ready: u => u.over.addEventListener("wheel", e => {
    e.preventDefault();
    const x = u.posToVal(u.cursor.left ?? u.over.clientWidth / 2, "x");
    const {min, max} = u.scales.x;
    const f = e.deltaY < 0 ? factor : 1 / factor;
    u.setScale("x", {min: x - (x - min) * f, max: x + (max - x) * f});
  }, {passive: false})}};
}

// A time range that is never empty: one epoch gets a month on either side (uPlot gives
// a single point a range of its own choosing).
function timeRange(u, min, max) {
  if (min == null) return [0, 1];
  const t = u.data[0];
  if (t.length && t[t.length - 1] - t[0] < 86400) return [t[0] - 30 * 86400, t[0] + 30 * 86400];
  return [min, max];
}

// The y range of the data, the levels and zero, padded.
function valueRange(levels) {
  return (u, min, max) => {
    const lo = Math.min(min ?? 0, 0, ...levels), hi = Math.max(max ?? 0, 0, ...levels);
    const pad = 0.08 * (hi - lo || 1);
    return [lo - pad, hi + pad];
  };
}

function drawTraining(u, window) {
  if (!window) return;
  const {left, top, width, height} = u.bbox;
  const x0 = Math.max(left, u.valToPos(window[0], "x", true));
  const x1 = Math.min(left + width, u.valToPos(window[1], "x", true));
  if (x1 <= x0) return;
  const ctx = u.ctx;
  ctx.save();
  ctx.fillStyle = "rgba(152,136,170,0.16)";
  ctx.fillRect(x0, top, x1 - x0, height);
  ctx.fillStyle = "#76688a";
  ctx.font = `${11 * devicePixelRatio}px sans-serif`;
  ctx.textBaseline = "top";
  if (x1 - x0 > 60 * devicePixelRatio) ctx.fillText("training", x0 + 4, top + 3);
  ctx.restore();
}

// Dashed level lines, each with its name and value.
function drawLevels(u, levels) {
  const {left, top, width, height} = u.bbox;
  const ctx = u.ctx;
  ctx.save();
  ctx.font = `${10 * devicePixelRatio}px sans-serif`;
  ctx.textAlign = "right";
  ctx.textBaseline = "bottom";
  ctx.setLineDash([5 * devicePixelRatio, 4 * devicePixelRatio]);
  levels.forEach(({value, name}) => {
    const y = u.valToPos(value, "y", true);
    if (y < top || y > top + height) return;
    ctx.strokeStyle = ctx.fillStyle = COLOURS[name];
    ctx.beginPath();
    ctx.moveTo(left, y);
    ctx.lineTo(left + width, y);
    ctx.stroke();
    ctx.fillText(`${name} ${Math.abs(value)} mm`, left + width - 4, y - 2);
  });
  ctx.restore();
}

// A strip along the bottom of the plot: each epoch's held state.
function drawStates(u, t, states) {
  const {left, top, width, height} = u.bbox;
  const ctx = u.ctx, h = 5 * devicePixelRatio, w = Math.max(1, 2 * devicePixelRatio);
  ctx.save();
  t.forEach((v, i) => {
    const x = u.valToPos(v, "x", true);
    if (x < left || x > left + width) return;
    ctx.fillStyle = COLOURS[states[i]] || "#999";
    ctx.fillRect(x - w / 2, top + height - h, w, h);
  });
  ctx.restore();
}

// One chart: {id, title, data: [t, ...series], series: [{label, stroke, points, dash}],
// bands, levels: [{value, name}], training: [t0, t1] (s), states (per data point), unit}.
function chart(parent, spec) {
  const box = document.createElement("div");
  box.className = "chart";
  box.dataset.chart = spec.id;
  const title = document.createElement("p");
  title.className = "chart-title";
  title.textContent = spec.title;
  box.append(title);
  parent.append(box);
  const ticks = {x: 0, y: 0};
  const levels = spec.levels || [];
  const u = new uPlot({
    width: Math.max(240, parent.clientWidth - 4),
    height: spec.height || 170,
    scales: {x: {time: true, range: timeRange}, y: {range: valueRange(levels.map(l => l.value))}},
    axes: [
      {values: (u, splits) => {
        ticks.x = splits.length;
        const spacing = splits.length > 1 ? splits[1] - splits[0] : 86400;
        return splits.map(s => dateText(s, spacing));
      }},
      {label: spec.unit, size: 56, space: 22, values: (u, splits) => {
        ticks.y = splits.length;
        const step = splits.length > 1 ? Math.abs(splits[1] - splits[0]) : 1;
        const digits = step >= 1 ? 0 : Math.min(3, Math.ceil(-Math.log10(step)));
        return splits.map(v => v.toFixed(digits));
      }},
    ],
    series: [
      {label: "date", value: (u, v) => (v == null ? "-" : new Date(v * 1000).toISOString().slice(0, 10))},
      ...spec.series.map(s => ({
        label: s.label, stroke: s.stroke, width: s.width ?? 1.5, dash: s.dash,
        fill: s.fill, spanGaps: true,
        paths: s.points ? () => null : undefined,
        points: s.points ? {show: true, size: 4, fill: s.stroke, stroke: s.stroke} : {show: false},
        value: (u, v) => (v == null ? "-" : `${v.toFixed(1)} mm`),
      })),
    ],
    bands: spec.bands,
    legend: {live: true},
    cursor: {sync: {key: "geodesy"}, drag: {x: true, y: false}},
    hooks: {
      drawClear: [u => drawTraining(u, spec.training)],
      draw: [u => drawLevels(u, levels), u => spec.states && drawStates(u, spec.data[0], spec.states)],
      setScale: [syncScale],
    },
    plugins: [wheelZoom()],
  }, spec.data, box);
  u.__check = {id: spec.id, ticks, points: spec.data[1].filter(v => v != null).length};
  view.charts.push(u);
  return u;
}

function note(id, text) {
  $(id).textContent = text || "";
  if (text) view.check.sentences.push(text);
}

// ---- the map ------------------------------------------------------------------------

function niceStep(x) {
  const decade = Math.pow(10, Math.floor(Math.log10(x)));
  return [1, 2, 5, 10].map(f => f * decade).find(s => s >= x) || 10 * decade;
}

const DisplacementScale = L.Control.extend({
  options: {position: "bottomright"},
  onAdd() {
    this._box = L.DomUtil.create("div", "displacement-scale");
    return this._box;
  },
  update(map, exaggeration) {
    // ground metres per screen pixel at the map's centre
    const size = map.getSize(), y = size.y / 2;
    const a = map.containerPointToLatLng([0, y]), b = map.containerPointToLatLng([100, y]);
    const perPixel = map.distance(a, b) / 100;
    const mm = niceStep((60 * perPixel / exaggeration) * 1000);
    const px = (mm / 1000) * exaggeration / perPixel;
    this._box.innerHTML = `<span>displacement ${mm} mm</span><div style="width:${px.toFixed(0)}px"></div>`;
  },
});

function mapOf(geographic) {
  const key = geographic ? "geo" : "plan";
  if (view.map && view.mapKey === key) return view.map;
  if (view.map) view.map.remove();
  const map = L.map("map", {crs: geographic ? L.CRS.EPSG3857 : L.CRS.Simple, zoomSnap: 0.25,
    attributionControl: Boolean(geographic && view.config.tile_url)});
  view.tiles = 0;
  if (geographic && view.config.tile_url) {
    L.tileLayer(view.config.tile_url, {attribution: view.config.tile_attribution, maxZoom: 19})
      .on("tileload", () => { view.tiles += 1; })
      .addTo(map);
  }
  L.control.scale({imperial: false, maxWidth: 140}).addTo(map);
  map.displacementScale = new DisplacementScale().addTo(map);
  view.mapLayer = L.layerGroup().addTo(map);
  view.map = map;
  view.mapKey = key;
  view.mapFitted = null;
  return map;
}

function drawMap(status, networkId) {
  const placed = status.stations.filter(s => s.plan_m);
  if (!placed.length) {
    $("map").hidden = true;
    note("map-note", "No station positions yet: they come with the reference (the first epoch, the fitted model or the velocity file).");
    return 0;
  }
  $("map").hidden = false;
  $("map-note").textContent = "";
  const geographic = placed.every(s => s.lat_deg != null);
  const map = mapOf(geographic);
  map.invalidateSize();
  const at = s => (geographic ? [s.lat_deg, s.lon_deg] : [s.plan_m[1], s.plan_m[0]]);
  const xs = placed.map(s => s.plan_m[0]), ys = placed.map(s => s.plan_m[1]);
  const span = Math.max(Math.max(...xs) - Math.min(...xs), Math.max(...ys) - Math.min(...ys), 200);
  const moved = placed.filter(s => s.displacement_enu_mm[0] != null);
  const largest = Math.max(0.5, ...moved.map(s => Math.hypot(s.displacement_enu_mm[0], s.displacement_enu_mm[1])));
  const exaggeration = niceStep(0.12 * span / (largest / 1000)); // an arrow's metres per metre
  // a displacement (m, East and North) as a point of the map, exaggerated
  const ahead = (s, de, dn) => {
    const [lat, lon] = at(s);
    if (!geographic) return [lat + dn * exaggeration, lon + de * exaggeration];
    const m = 111320;
    return [lat + dn * exaggeration / m, lon + de * exaggeration / (m * Math.cos(lat * Math.PI / 180))];
  };
  view.mapLayer.clearLayers();
  placed.forEach(s => {
    const colour = COLOURS[s.state] || "#999";
    const d = s.displacement_enu_mm;
    if (d[0] != null) {
      const tip = ahead(s, d[0] / 1000, d[1] / 1000);
      L.polyline([at(s), tip], {color: colour, weight: 3}).addTo(view.mapLayer);
      const r = K95_1D * Math.max(s.sigma_enu_mm[0], s.sigma_enu_mm[1]) / 1000 * exaggeration;
      L.circle(tip, {radius: r, color: colour, weight: 1, fill: false}).addTo(view.mapLayer);
    }
    const text = d[0] == null ? `${s.id}: ${s.state}` :
      `${s.id}: ${s.state}; dH ${Math.hypot(d[0], d[1]).toFixed(1)} mm, dU ${d[2].toFixed(1)} mm`;
    L.circleMarker(at(s), {radius: 7, color: "#fff", weight: 1.5, fillColor: colour, fillOpacity: 1})
      .bindTooltip(text, {direction: "top"})
      .on("click", () => { $("station").value = s.id; drawStation(); })
      .addTo(view.mapLayer);
  });
  if (view.mapFitted !== networkId) {
    const bounds = L.latLngBounds(placed.map(at));
    if (placed.length === 1) map.setView(at(placed[0]), geographic ? 14 : 0);
    else map.fitBounds(bounds.pad(0.25));
    view.mapFitted = networkId;
  }
  const rescale = () => map.displacementScale.update(map, exaggeration);
  if (view.rescale) map.off("zoomend", view.rescale);
  view.rescale = rescale;
  map.on("zoomend", rescale);
  rescale();
  $("map-note").textContent = ` arrows: displacement, exaggerated (bar at the bottom right); ` +
    `circles: 95 %; ${geographic && view.config.tile_url ? "" : "no base map (the operator can set GEODESY_TILE_URL)"}`;
  return placed.length;
}

// ---- the panels ---------------------------------------------------------------------

function trainingWindow(status) {
  const r = status.reference;
  return r.training_start == null ? null : [yearToSeconds(r.training_start), yearToSeconds(r.training_end)];
}

const MODEL_WORDS = {epoch: "the reference epoch", mean: "its mean over the training window",
  trajectory: "its trajectory fitted on the training window", velocities: "the supplied position and velocity"};

async function drawStation() {
  const net = $("network").value, station = $("station").value;
  view.charts.filter(c => c.__group === "station").forEach(c => c.destroy());
  view.charts = view.charts.filter(c => c.__group !== "station");
  $("series").innerHTML = "";
  $("deviation").innerHTML = "";
  const status = view.status;
  if (!net || !station || !status) return 0;
  const entry = status.stations.find(s => s.id === station);
  $("series-title").textContent = `Station ${station}`;
  if (entry && entry.state === "no_model") {
    note("series-note", `${station} has no model: ${entry.reason}. It is shown, never alarmed.`);
    note("deviation-note", "");
    return 0;
  }
  const series = await api(`/v1/networks/${net}/timeseries?station=${encodeURIComponent(station)}`,
    `the series of ${station}`);
  const points = series.points;
  if (!points.length) {
    note("series-note", `No analysed epoch of ${station} yet.`);
    return 0;
  }
  const names = series.axes === "xyz" ? ["x", "y", "z"] : ["East", "North", "Up"];
  const t = points.map(p => yearToSeconds(p.epoch));
  const training = trainingWindow(status);
  const expected = series.expected;
  const model = expected ? expected.model : status.reference.model;
  note("series-note", `Points: the station's position in the network's datum (its expected ` +
    `position plus its deviation), mm from where it is expected at ${yearText(points[0].epoch)}. ` +
    `Line: where it is expected (${MODEL_WORDS[model] || model}); band: 95 % of that expectation.` +
    (training ? " Shaded: the training window, where the prediction also follows the fitted " +
      "correlated noise of the data." : "") +
    (points.length < 3 ? ` Only ${points.length} epoch${points.length > 1 ? "s" : ""} so far.` : ""));
  let drawn = 0;
  names.forEach((name, k) => {
    const own = [t, points.map(p => (p.position_enu_mm ? p.position_enu_mm[k] : p.displacement_enu_mm[k]))];
    let data = own, extra = [], bands;
    if (expected) {
      const te = expected.epochs.map(yearToSeconds);
      const centre = expected.offset_enu_mm.map(v => v[k]);
      const up = centre.map((v, i) => v + K95_1D * expected.sigma_enu_mm[i][k]);
      const down = centre.map((v, i) => v - K95_1D * expected.sigma_enu_mm[i][k]);
      data = uPlot.join([own, [te, centre, up, down]]);
      extra = [
        {label: "expected", stroke: "#333", width: 1.2},
        {label: "95 % high", stroke: "rgba(80,110,160,0.35)", width: 0.5},
        {label: "95 % low", stroke: "rgba(80,110,160,0.35)", width: 0.5},
      ];
      bands = [{series: [3, 4], fill: "rgba(80,110,160,0.16)"}];
    }
    const u = chart($("series"), {
      id: `position-${name}`, title: `${name} [mm]`, data, bands, training, unit: "mm",
      series: [{label: `${name} position`, stroke: COMPONENT_COLOURS[k], points: true}, ...extra],
    });
    u.__group = "station";
    drawn += 1;
  });
  const th = view.info.thresholds;
  const horizontal = points.map(p => Math.hypot(p.displacement_enu_mm[0], p.displacement_enu_mm[1]));
  const vertical = points.map(p => p.displacement_enu_mm[2]);
  const states = points.map(p => p.state);
  note("deviation-note", `The deviation decides the state: horizontal ${names[0]}/${names[1]} ` +
    `and vertical ${names[2]} against the levels, after the similarity of the stable stations; ` +
    `the strip at the bottom is each epoch's held state.`);
  [
    {id: "deviation-horizontal", title: "horizontal |dH| [mm]", values: horizontal,
      levels: [{value: th.horizontal_mm.warning, name: "warning"}, {value: th.horizontal_mm.alarm, name: "alarm"}]},
    {id: "deviation-vertical", title: `vertical d${names[2] === "Up" ? "U" : "z"} [mm]`, values: vertical,
      levels: [th.vertical_mm.warning, -th.vertical_mm.warning].map(v => ({value: v, name: "warning"}))
        .concat([th.vertical_mm.alarm, -th.vertical_mm.alarm].map(v => ({value: v, name: "alarm"})))},
  ].forEach(spec => {
    const u = chart($("deviation"), {
      id: spec.id, title: spec.title, data: [t, spec.values], levels: spec.levels, training,
      states, unit: "mm", height: 150,
      series: [{label: spec.title.split(" [")[0], stroke: "#333", points: true}],
    });
    u.__group = "station";
    drawn += 1;
  });
  return drawn;
}

function drawParameters(params) {
  view.charts.filter(c => c.__group === "parameters").forEach(c => c.destroy());
  view.charts = view.charts.filter(c => c.__group !== "parameters");
  $("parameters").innerHTML = "";
  if (!params.points.length) {
    note("parameters-note", "No analysed epoch yet: the network's motion comes with the first analysis.");
    return 0;
  }
  note("parameters-note", "The similarity between each epoch and its reference moves the " +
    "network's centroid by this much (ECEF X, Y, Z); its 95 % band is shaded.");
  const t = params.points.map(p => yearToSeconds(p.epoch));
  const columns = [t], series = [];
  ["dX", "dY", "dZ"].forEach((name, k) => {
    columns.push(params.points.map(p => 1e3 * p.centroid_displacement_m[k]));
    series.push({label: name, stroke: COMPONENT_COLOURS[k], points: params.points.length < 60});
  });
  const u = chart($("parameters"), {id: "parameters", title: "centroid displacement [mm]",
    data: columns, series, unit: "mm", height: 200});
  u.__group = "parameters";
  return 1;
}

function fillAlerts(alerts) {
  const body = $("alerts").querySelector("tbody");
  body.innerHTML = "";
  $("alerts").hidden = !alerts.length;
  note("alerts-note", alerts.length ? (alerts.length > 100 ? `The latest 100 of ${alerts.length} alerts.` : "") :
    "No alert: no station has changed its state since monitoring began.");
  alerts.slice(-100).reverse().forEach(a => {
    const row = body.insertRow();
    const d = a.displacement_enu_mm;
    [a.epoch.toFixed(4), a.run_start_epoch == null ? "" : a.run_start_epoch.toFixed(4), a.station,
      a.previous_state, a.state, Math.hypot(d[0], d[1]).toFixed(1), d[2].toFixed(1), a.delivery]
      .forEach((v, k) => {
        const cell = row.insertCell();
        cell.textContent = v;
        if (k === 3 || k === 4) cell.className = v;
      });
  });
}

function fillSelect(select, values, labels, wanted) {
  const keep = wanted || select.value;
  select.innerHTML = "";
  values.forEach((v, k) => select.add(new Option(labels[k], v)));
  if (values.includes(keep)) select.value = keep;
}

// What the network is waiting for, when nothing can be drawn yet.
function waiting(info, status) {
  const r = status.reference;
  if (info.epochs === 0) {
    return `No epoch yet: ingest epochs with POST /v1/networks/${info.id}/epochs or ` +
      `"geodesy monitor ingest ${info.name} FILES".`;
  }
  if ((r.model === "mean" || r.model === "trajectory") && r.fitted_epoch == null) {
    return `Training: ${info.epochs} epoch${info.epochs > 1 ? "s" : ""} stored. The ${r.model} of ` +
      `each station is fitted on ${yearText(r.training_start)} to ${yearText(r.training_end)} ` +
      `when the first epoch after the window arrives; until then nothing is analysed.`;
  }
  if (r.model === "epoch" && info.epochs === 1) {
    return `Only the reference epoch (${status.reference_epoch?.toFixed(4)}) so far: the first ` +
      `analysis comes with the next epoch.`;
  }
  return null;
}

function summaryText(info, status) {
  const r = status.reference;
  const reference = r.model === "epoch" ? `reference epoch ${status.reference_epoch?.toFixed(4) ?? "not yet"}`
    : r.model === "velocities" ? "reference: the supplied positions and velocities"
      : `reference: each station's ${r.model}, trained on ${yearText(r.training_start)} to ` +
        `${yearText(r.training_end)}` + (r.refit_every_days ? `, refitted every ${r.refit_every_days} days` : "");
  const counts = {};
  status.stations.forEach(s => { counts[s.state] = (counts[s.state] || 0) + 1; });
  const states = STATE_ORDER.filter(k => counts[k]).map(k => `${counts[k]} ${k.replace("_", " ")}`);
  return `${info.name}: ${reference}; ${info.epochs} epoch${info.epochs === 1 ? "" : "s"}` +
    (status.latest_epoch == null ? "" : `, latest ${yearText(status.latest_epoch)}`) +
    (states.length ? `; ${states.join(", ")}` : "") + ".";
}

function finishCheck(counts) {
  view.drawn = true;
  const errors = window.__errors.slice();
  const charts = view.charts.map(u => ({id: u.__check.id, points: u.__check.points,
    xticks: u.__check.ticks.x, yticks: u.__check.ticks.y,
    x_range_s: [u.scales.x.min, u.scales.x.max], y_range_mm: [u.scales.y.min, u.scales.y.max],
    width_px: u.width}));
  view.check = {...view.check, ...counts, charts, errors, tiles: view.tiles || 0,
    status: errors.length ? "error" : "ok"};
  document.body.dataset.check = JSON.stringify(view.check);
}

async function refresh() {
  view.check = {sentences: [], width: window.innerWidth};
  view.drawn = false;
  $("message").hidden = true;
  let counts = {};
  try {
    if (!view.config) view.config = await api("/dashboard/config.json", "the dashboard's settings");
    const networks = await api("/v1/networks", "the networks");
    const wanted = new URLSearchParams(location.search);
    fillSelect($("network"), networks.map(n => n.id), networks.map(n => n.name), wanted.get("network"));
    if (!networks.length) {
      destroyCharts();
      note("summary", "No network yet: create one with POST /v1/networks or \"geodesy monitor init NAME\".");
      ["stations-section", "station-section", "deviation-section", "parameters-section", "alerts-section"]
        .forEach(id => { if (id !== "stations-section") $(id).hidden = true; });
      $("map").hidden = true;
      return;
    }
    const net = $("network").value;
    const info = view.info = networks.find(n => n.id === net);
    const [status, alerts, params] = await Promise.all([
      api(`/v1/networks/${net}/status`, "the network's status"),
      api(`/v1/networks/${net}/alerts`, "the alerts"),
      api(`/v1/networks/${net}/parameters`, "the network's parameters")]);
    view.status = status;
    $("summary").textContent = summaryText(info, status);
    const stations = [...status.stations].sort((a, b) =>
      STATE_ORDER.indexOf(a.state) - STATE_ORDER.indexOf(b.state) || a.id.localeCompare(b.id));
    fillSelect($("station"), stations.map(s => s.id), stations.map(s => `${s.id} (${s.state.replace("_", " ")})`),
      wanted.get("station"));
    const reason = waiting(info, status);
    ["station-section", "deviation-section", "parameters-section", "alerts-section"]
      .forEach(id => { $(id).hidden = false; });
    if (reason) {
      note("series-note", reason);
      $("series").innerHTML = $("deviation").innerHTML = "";
    }
    counts.map = drawMap(status, net);
    counts.station = reason ? 0 : await drawStation();
    counts.parameters = drawParameters(params);
    fillAlerts(alerts);
    $("updated").textContent = "updated " + new Date().toLocaleTimeString();
  } catch (err) {
    $("message").textContent = String(err.message || err);
    $("message").hidden = false;
    view.check.sentences.push(String(err.message || err));
    view.check.apiError = String(err.message || err);
  } finally {
    // uPlot draws on the next frame: read the ticks after it
    requestAnimationFrame(() => setTimeout(() => finishCheck(counts), 0));
  }
}

let resizing = null;
window.addEventListener("resize", () => {
  clearTimeout(resizing);
  resizing = setTimeout(() => view.charts.forEach(u => {
    const parent = u.root.parentElement.parentElement;
    u.setSize({width: Math.max(240, parent.clientWidth - 4), height: u.height});
  }), 150);
});
$("network").addEventListener("change", () => { view.mapFitted = null; refresh(); });
$("station").addEventListener("change", async () => {
  view.drawn = false;
  view.check.sentences = [];
  await drawStation();
  requestAnimationFrame(() => setTimeout(() => finishCheck({}), 0));
});
$("key").addEventListener("change", refresh);
window.addEventListener("load", () => { refresh(); setInterval(refresh, REFRESH_MS); });
