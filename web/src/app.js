// SPDX-License-Identifier: GPL-3.0-or-later
// app.js - the flexrig web page: an EventSource on api/stream, a sliding
// store of the last 60 s of tick records, and five uPlot charts redrawn at
// most once per animation frame.  Bundled by esbuild at build time
// (make), embedded in the flexrig binary; nothing is fetched at run time.
import uPlot from 'uplot';
import 'uplot/dist/uPlot.min.css';
import './app.css';

const MAX_WINDOW_S = 60;
const SILENT_MS = 2000; // no record for this long while connected: say so

// Columns of the store: x first, then what the plots draw.  The model's
// columns and the observer error ('model') exist only while an experiment
// runs: otherwise they are null, drawn as a gap, never as a 0 nobody computed.
const MODEL = new Set(['model_theta1_rad', 'model_theta2_rad', 'model_defl1_mm', 'model_defl2_mm',
  'err_theta1_mrad', 'err_theta2_mrad', 'err_defl1_mm', 'err_defl2_mm']);
const hasModel = (r) => r.state === 'running' || r.state === 'stopping';
const COLS = [
	// seconds into the latest experiment (before the first: since the page's
	// first record); idle records before a start are at negative times
	[ 'time_s', (r, T) => (r.loop_tick - state.origin) * T ],
	[ 'theta1_rad', (r) => r.theta_rad[0] ],
	[ 'model_theta1_rad', (r) => r.model_theta_rad[0] ],
	[ 'theta2_rad', (r) => r.theta_rad[1] ],
	[ 'model_theta2_rad', (r) => r.model_theta_rad[1] ],
	[ 'defl1_mm', (r) => r.defl_m[0] * 1e3 ],
	[ 'model_defl1_mm', (r) => r.model_defl_m[0] * 1e3 ],
	[ 'defl2_mm', (r) => r.defl_m[1] * 1e3 ],
	[ 'model_defl2_mm', (r) => r.model_defl_m[1] * 1e3 ],
	[ 'cmd1_V', (r) => r.cmd_V[0] ],
	[ 'cmd2_V', (r) => r.cmd_V[1] ],
	[ 'err_theta1_mrad', (r) => r.err_theta_rad[0] * 1e3 ],
	[ 'err_theta2_mrad', (r) => r.err_theta_rad[1] * 1e3 ],
	[ 'err_defl1_mm', (r) => r.err_defl_m[0] * 1e3 ],
	[ 'err_defl2_mm', (r) => r.err_defl_m[1] * 1e3 ],
	// the Kalman filter's (null without estimator.type kalman)
	[ 'est_tip1_rad', (r) => (r.est_tip_rad ? r.est_tip_rad[0] : null) ],
	[ 'est_tip2_rad', (r) => (r.est_tip_rad ? r.est_tip_rad[1] : null) ],
	[ 'innov_theta1_mrad', (r) => (r.innov_theta_rad ? r.innov_theta_rad[0] * 1e3 : null) ],
	[ 'innov_theta2_mrad', (r) => (r.innov_theta_rad ? r.innov_theta_rad[1] * 1e3 : null) ],
];
const col = Object.fromEntries(COLS.map(([name], i) => [name, i]));
// Columns that may hold null (a gap): the model's and the estimator's.
const NULLABLE =
    new Set([...MODEL, 'est_tip1_rad', 'est_tip2_rad', 'innov_theta1_mrad', 'innov_theta2_mrad' ]);

// Link 1 blue, link 2 red; the rig solid and dark, the model dashed and light.
const RIG1 = '#1f5fbf', MODEL1 = '#6fa8ff', RIG2 = '#c0392b', MODEL2 = '#ff8c7a';
const PLOTS = [
  {
    id: 'angles', title: 'Hub angles', unit: 'rad',
    series: [
      { c: 'theta1_rad', label: 'θ1 rig', stroke: RIG1 },
      { c: 'model_theta1_rad', label: 'θ1 model', stroke: MODEL1, dash: [7, 4] },
      { c: 'theta2_rad', label: 'θ2 rig', stroke: RIG2 },
      { c: 'model_theta2_rad', label: 'θ2 model', stroke: MODEL2, dash: [7, 4] },
    ],
  },
  {
    id: 'defl', title: 'Gauge deflections', unit: 'mm',
    series: [
      { c: 'defl1_mm', label: 'link 1 rig', stroke: RIG1 },
      { c: 'model_defl1_mm', label: 'link 1 model', stroke: MODEL1, dash: [7, 4] },
      { c: 'defl2_mm', label: 'link 2 rig', stroke: RIG2 },
      { c: 'model_defl2_mm', label: 'link 2 model', stroke: MODEL2, dash: [7, 4] },
    ],
  },
  {
    id: 'dac', title: 'DAC commands', unit: 'V',
    series: [
      { c: 'cmd1_V', label: 'motor 1', stroke: RIG1 },
      { c: 'cmd2_V', label: 'motor 2', stroke: RIG2 },
    ],
  },
  {
    id: 'err', title: 'Observer error, rig − model', unit: 'mrad', unit2: 'mm',
    series: [
      { c: 'err_theta1_mrad', label: 'θ1 (mrad)', stroke: RIG1 },
      { c: 'err_theta2_mrad', label: 'θ2 (mrad)', stroke: RIG2 },
      { c: 'err_defl1_mm', label: 'link 1 (mm)', stroke: MODEL1, dash: [7, 4], scale: 'y2' },
      { c: 'err_defl2_mm', label: 'link 2 (mm)', stroke: MODEL2, dash: [7, 4], scale: 'y2' },
    ],
  },
  {
    id: 'est', title: 'Kalman estimate: tip angles, innovation', unit: 'rad', unit2: 'mrad',
    series: [
      { c: 'est_tip1_rad', label: 'tip 1 (rad)', stroke: RIG1 },
      { c: 'est_tip2_rad', label: 'tip 2 (rad)', stroke: RIG2 },
      { c: 'innov_theta1_mrad', label: 'innovation θ1 (mrad)', stroke: MODEL1, dash: [7, 4], scale: 'y2' },
      { c: 'innov_theta2_mrad', label: 'innovation θ2 (mrad)', stroke: MODEL2, dash: [7, 4], scale: 'y2' },
    ],
  },
];

// Column-wise ring that never wraps: capacity 2n, the newest n slid back
// to the front when full, so every window is a zero-copy subarray (the
// model's columns are plain arrays, to hold null: a copy of the window).
class Store {
  constructor(n) {
    this.n = n;
    this.cap = 2 * n;
    this.cols = COLS.map(([ name ]) => (NULLABLE.has(name) ? new Array(this.cap).fill(null)
							   : new Float64Array(this.cap)));
    this.len = 0;
  }
  push(vals) {
    if (this.len === this.cap) {
      for (const c of this.cols) c.copyWithin(0, this.cap - this.n, this.cap);
      this.len = this.n;
    }
    for (let i = 0; i < vals.length; i++) this.cols[i][this.len] = vals[i];
    this.len++;
  }
  clear() { this.len = 0; }
  lastX() { return this.len ? this.cols[0][this.len - 1] : NaN; }
  // first index with x >= t
  lowerBound(t) {
    const x = this.cols[0];
    let lo = 0, hi = this.len;
    while (lo < hi) {
      const mid = (lo + hi) >> 1;
      if (x[mid] < t) lo = mid + 1; else hi = mid;
    }
    return lo;
  }
  view(i0, i1) { return this.cols.map((c) => (c.subarray ? c.subarray(i0, i1) : c.slice(i0, i1))); }
  copy() {
    const s = new Store(this.n);
    s.cols = this.cols.map((c) => c.slice(0, this.len));
    s.len = this.len;
    s.cap = this.len;
    return s;
  }
}

const $ = (id) => document.getElementById(id);
const state = {
	period : 0.01,
	windowS : 10,
	store : null,
	snapshot : null, // the store as it was when paused
	paused : false,
	dirty : false,
	lastTick : -1,
	origin : -1, // the loop tick at time 0: the latest experiment's tick 0
	lost : 0,    // loop ticks this page never got
	webLost : 0, // of those, dropped by flexrig web for this page
	webUp : false,
	daemon : null, // the last "daemon" event
	status : null,
	hello : null,
	lastRecAt : 0,
	records : 0,
	shown : null, // the columns on screen
	view : {xmin : 0, xmax : 10},
};
const perf = { frames: 0, renders: 0, renderMs: 0, renderMsMax: 0, draws: 0, drawMs: 0, since: performance.now() };

function ensureStore() {
  const n = Math.ceil(MAX_WINDOW_S / state.period) + 1;
  if (!state.store || state.store.n !== n) state.store = new Store(n);
}

// ---- plots ----

const plots = [];

// The plots fill the window below the header, each at least 150 px.
function plotSize() {
  const main = $('plots');
  const pad = parseFloat(getComputedStyle(main).paddingLeft) + parseFloat(getComputedStyle(main).paddingRight);
  const width = Math.max(320, Math.floor(main.clientWidth - pad));
  const top = main.getBoundingClientRect().top + window.scrollY;
  const shown = PLOTS.filter((d) => !($('plot-' + d.id) || {}).hidden).length || 1;
  const each = (window.innerHeight - top - 12) / shown - 30; // its title row
  return { width, height: Math.max(150, Math.min(360, Math.floor(each))) };
}

// uPlot draws in a microtask after setData: time the draws themselves.
const drawHooks = {
  drawClear: [(u) => { u.flexrigT0 = performance.now(); }],
  draw: [(u) => { perf.drawMs += performance.now() - u.flexrigT0; perf.draws++; }],
};

// A y range about the data; a flat trace (commands at 0 V) gets one about
// its value in its own unit, not uPlot's 0 to 100.
function yRange(u, min, max)
{
	if (min == null || max == null || !Number.isFinite(min) || !Number.isFinite(max))
		return [ -1, 1 ];
	if (min === max) {
		const d = Math.abs(min) * 0.1 || 1;
		return [ min - d, max + d ];
	}
	return uPlot.rangeNum(min, max, 0.1, true);
}

// The Kalman panel is shown only while what it draws exists (estimator.type kalman).
function showEstimate(cols)
{
	const est = cols[col.est_tip1_rad];
	let any = false;
	for (let i = 0; i < est.length && !any; i++)
		any = est[i] != null && Number.isFinite(est[i]);
	const box = $('plot-est');
	if (box && box.hidden === any) {
		box.hidden = !any;
		const s = plotSize();
		for (const p of plots)
			p.u.setSize(s);
	}
}

function makePlots() {
  const size = plotSize();
  PLOTS.forEach((def, k) => {
    const box = document.createElement('section');
    box.className = 'plot';
    box.id = 'plot-' + def.id;
    const head = document.createElement('div');
    head.className = 'head';
    const h = document.createElement('h2');
    h.innerHTML = `${def.title} <span>(${def.unit}${def.unit2 ? ', ' + def.unit2 : ''})</span>`;
    head.appendChild(h);
    box.appendChild(head);
    $('plots').appendChild(box);
    if (def.id === 'est')
	    box.hidden = true; // until an estimate arrives
    const last = k === PLOTS.length - 1;
    const axes = [
	    last ? {label : 'time into the experiment (s)', labelSize : 18, size : 30}
		 : {size : 30},
	    {scale : 'y', label : def.unit, labelSize : 18, size : 56, space : 22},
	    // every plot has a right-hand axis, so that their time axes line up
	    def.unit2 ? {
		    scale : 'y2',
		    side : 1,
		    label : def.unit2,
		    labelSize : 18,
		    size : 56,
		    space : 22,
		    grid : {show : false}
	    }
		      : {
				scale : 'y',
				side : 1,
				size : 56 + 18,
				grid : {show : false},
				ticks : {show : false},
				values : (u, v) => v.map(() => '')
			},
    ];
    const scales = {
	    x : {time : false, range : () => [state.view.xmin, state.view.xmax]},
	    y : {auto : true, range : yRange},
    };
    if (def.unit2)
	    scales.y2 = {auto : true, range : yRange};
    const opts = {
      ...size,
      scales,
      axes,
      series: [
        { label: 't (s)', value: (u, v) => (v == null ? '–' : v.toFixed(2)) },
        ...def.series.map((s) => ({
          label: s.label, stroke: s.stroke, width: 1.5, dash: s.dash, scale: s.scale || 'y',
          points: { show: false },
          value: (u, v) => (v == null ? '–' : v.toPrecision(4)),
        })),
      ],
      cursor: { sync: { key: 'flexrig' }, drag: { x: false, y: false } },
      legend: { live: true, mount: (u, el) => head.appendChild(el) },
      hooks: drawHooks,
    };
    const u = new uPlot(opts, [[], ...def.series.map(() => [])], box);
    plots.push({ def, u, cols: def.series.map((s) => col[s.c]) });
  });
  new ResizeObserver(() => {
    const s = plotSize();
    for (const p of plots) p.u.setSize(s);
  }).observe($('plots'));
}

function render() {
  const src = state.paused ? state.snapshot : state.store;
  if (!src) return;
  const t0 = performance.now();
  // a strip chart: it fills from its oldest record, then scrolls
  const last = src.len ? src.lastX() : 0;
  const first = src.len ? src.cols[0][0] : 0;
  const xmax = Math.max(last, first + state.windowS);
  const xmin = xmax - state.windowS;
  state.view = { xmin, xmax };
  const cols = src.view(src.lowerBound(xmin), src.len);
  state.shown = cols;
  showEstimate(cols);
  for (const p of plots) p.u.setData([cols[0], ...p.cols.map((c) => cols[c])]);
  const ms = performance.now() - t0;
  perf.renders++;
  perf.renderMs += ms;
  perf.renderMsMax = Math.max(perf.renderMsMax, ms);
}

function frame() {
  requestAnimationFrame(frame);
  perf.frames++;
  if (state.dirty) {
    state.dirty = false;
    render();
  }
  checkSilence();
}

// ---- the stream ----

function onRecord(data) {
  const r = JSON.parse(data);
  if (r.loop_tick <= state.lastTick) {
    // the same daemon never goes back: a new one that we were not told about
    if (state.lastTick - r.loop_tick > 2) clearTraces();
    else return;
  }
  if (state.lastTick >= 0 && r.loop_tick > state.lastTick + 1) state.lost += r.loop_tick - state.lastTick - 1;
  state.lastTick = r.loop_tick;
  ensureStore();
  newOrigin(r);
  const vals = new Array(COLS.length);
  const model = hasModel(r);
  for (let i = 0; i < COLS.length; i++)
    vals[i] = model || !MODEL.has(COLS[i][0]) ? COLS[i][1](r, state.period) : null;
  state.store.push(vals);
  state.records++;
  state.lastRecAt = performance.now();
  if (!state.paused) state.dirty = true;
}

// Time 0 is the latest experiment's tick 0: a new experiment moves it, and
// the times of the records kept move with it.
function newOrigin(r)
{
	const running = hasModel(r) && Number.isInteger(r.tick);
	const origin = running ? r.loop_tick - r.tick : state.origin;
	if (state.origin < 0)
		state.origin = origin >= 0 ? origin : r.loop_tick;
	else if (running && origin !== state.origin) {
		const dx = (origin - state.origin) * state.period, x = state.store.cols[0];
		for (let i = 0; i < state.store.len; i++)
			x[i] -= dx;
		state.origin = origin;
	}
}

function clearTraces() {
  if (state.store) state.store.clear();
  state.lastTick = -1;
  state.origin = -1;
  state.dirty = true;
}

function onDaemon(d) {
  const was = state.daemon;
  state.daemon = d;
  // a daemon that came back is a new loop: its ticks start again at 0
  if (d.connected && was && !was.connected) clearTraces();
  updateBanner();
  if (!d.connected) showDisconnected();
}

function fmtInt(v) { return v == null ? '–' : String(v); }

function onStatus(s) {
  state.status = s;
  if (s.period_s > 0 && s.period_s !== state.period) {
    state.period = s.period_s;
    state.store = null;
    clearTraces();
  }
  const st = $('st-state');
  st.textContent = s.state;
  st.className = s.state === 'tripped' ? 'bad' : s.state === 'running' ? 'running' : '';
  const e = s.experiment;
  $('st-exp').textContent = e ? `${e.name} (tick ${e.tick} of ${e.ticks}, ${(e.tick * s.period_s).toFixed(2)} s)` : 'none';
  $('st-tick').textContent = fmtInt(s.loop_tick);
  $('st-p99').textContent = s.latency_ns ? `${(s.latency_ns.p99 / 1000).toFixed(1)} µs` : '–';
  const ov = $('st-overruns');
  ov.textContent = fmtInt(s.overruns);
  ov.className = s.overruns > 0 ? 'bad' : '';
  const trip = s.state === 'tripped' ? s.trip_reason || 'tripped' : '';
  $('st-trip-field').hidden = !trip;
  $('st-trip').textContent = trip;
  $('st-trip').className = 'bad';
  const le = s.last_experiment;
  $('st-last').textContent = le ? `last: ${le.name}: ${le.end_reason}` : '';
  $('st-lost').textContent = String(state.lost);
  updateConn();
}

function onHello(h) {
  state.hello = h;
  const c = h.control || {};
  $('control').hidden = !c.enabled;
  if (c.enabled) {
    const sel = $('exp-select');
    sel.replaceChildren(...(c.experiments || []).map((n) => new Option(n, n)));
    sel.hidden = !(c.experiments || []).length;
    $('start').hidden = sel.hidden;
    for (const id of ['start', 'stop', 'exp-select']) {
      $(id).disabled = !c.allowed;
      $(id).title = c.allowed ? '' : c.why;
    }
    $('control-msg').textContent = c.allowed ? '' : c.why;
  }
}

function showDisconnected() {
  $('st-state').textContent = 'disconnected';
  $('st-state').className = 'bad';
  $('st-exp').textContent = '–';
}

function checkSilence() {
  const d = state.daemon;
  const silent = d && d.connected && state.webUp && state.records > 0 &&
    performance.now() - state.lastRecAt > SILENT_MS;
  if (silent !== state.silent) {
    state.silent = silent;
    updateBanner();
  }
}

function updateConn() {
  const pill = $('conn');
  let text, cls, web, daemon;
  if (!state.webUp) {
    [text, cls, web, daemon] = ['no web', 'gone', 'down', 'unknown'];
  } else if (!state.daemon || !state.daemon.connected) {
    [text, cls, web, daemon] = ['no daemon', 'gone', 'up', 'gone'];
  } else if (state.paused) {
    [text, cls, web, daemon] = ['paused', 'paused', 'up', 'connected'];
  } else {
    [text, cls, web, daemon] = ['live', 'live', 'up', 'connected'];
  }
  pill.textContent = text;
  pill.className = 'pill ' + cls;
  document.body.dataset.web = web;
  document.body.dataset.daemon = daemon;
}

function updateBanner() {
  const b = $('banner');
  let msg = '', warn = false;
  if (!state.webUp) {
    msg = `flexrig web at ${location.host} does not answer: it stopped, or the network is down. Reconnecting every second…`;
  } else if (state.daemon && !state.daemon.connected) {
    const why = state.daemon.error && state.daemon.error !== 'connecting' ? ` (${state.daemon.error})` : '';
    msg = `flexrigd is not running${why}. flexrig web tries again every half second; the traces resume when it is back.`;
  } else if (state.daemon && !state.daemon.answering) {
    msg = `flexrigd is connected but sends nothing: ${state.daemon.error || 'no telemetry'}`;
    warn = true;
  } else if (state.silent) {
    msg = 'no telemetry from flexrigd for over 2 s';
    warn = true;
  }
  b.hidden = !msg;
  b.textContent = msg;
  b.className = warn ? 'warn' : '';
  updateConn();
}

let es = null;
function connect() {
  es = new EventSource('api/stream');
  es.addEventListener('hello', (e) => onHello(JSON.parse(e.data)));
  es.addEventListener('daemon', (e) => onDaemon(JSON.parse(e.data)));
  es.addEventListener('status', (e) => onStatus(JSON.parse(e.data)));
  es.addEventListener('rec', (e) => onRecord(e.data));
  es.addEventListener('lost', (e) => {
    const l = JSON.parse(e.data);
    state.webLost = l.total;
  });
  es.onopen = () => {
    // the server replays what it still has: start the traces from that
    state.webUp = true;
    state.daemon = null;
    clearTraces();
    updateBanner();
  };
  es.onerror = () => {
    state.webUp = false;
    updateBanner();
    showDisconnected();
    // EventSource retries by itself unless the server refused outright
    if (es.readyState === EventSource.CLOSED) setTimeout(connect, 1000);
  };
}

// ---- tools ----

function setPaused(p) {
  state.paused = p;
  if (p) state.snapshot = state.store ? state.store.copy() : null;
  else state.snapshot = null;
  $('pause').textContent = p ? 'Resume' : 'Pause';
  state.dirty = true;
  updateConn();
}

function stamp() {
  const d = new Date(), z = (n) => String(n).padStart(2, '0');
  return `${d.getFullYear()}${z(d.getMonth() + 1)}${z(d.getDate())}-${z(d.getHours())}${z(d.getMinutes())}${z(d.getSeconds())}`;
}

function download(blob, name) {
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.appendChild(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 10000);
}

function statusLine() {
  const s = state.status;
  if (!s) return 'flexrig';
  const e = s.experiment ? ` ${s.experiment.name} tick ${s.experiment.tick}/${s.experiment.ticks}` : '';
  return `flexrig: ${s.state}${e}, loop tick ${s.loop_tick}, p99 ${(s.latency_ns.p99 / 1000).toFixed(1)} us, overruns ${s.overruns}`;
}

function exportCsv() {
  const cols = state.shown;
  if (!cols) return;
  const lines = [COLS.map(([n]) => n).join(',')];
  for (let i = 0; i < cols[0].length; i++) {
    const row = new Array(cols.length);
    for (let k = 0; k < cols.length; k++)
      row[k] = k === 0 ? cols[0][i].toFixed(4) : cols[k][i] == null ? '' : String(cols[k][i]);
    lines.push(row.join(','));
  }
  download(new Blob([lines.join('\n') + '\n'], { type: 'text/csv' }), `flexrig-${stamp()}.csv`);
}

function exportPng() {
  const dpr = window.devicePixelRatio || 1;
  const head = Math.round(30 * dpr), title = Math.round(26 * dpr);
  const canvases = plots.map((p) => p.u.ctx.canvas);
  const w = Math.max(...canvases.map((c) => c.width));
  const h = head + canvases.reduce((a, c) => a + title + c.height, 0);
  const out = document.createElement('canvas');
  out.width = w;
  out.height = h;
  const g = out.getContext('2d');
  g.fillStyle = '#fff';
  g.fillRect(0, 0, w, h);
  g.fillStyle = '#1d2330';
  g.font = `${Math.round(14 * dpr)}px sans-serif`;
  g.textBaseline = 'middle';
  g.fillText(`${statusLine()}  (${new Date().toISOString()})`, 8 * dpr, head / 2);
  let y = head;
  plots.forEach((p, i) => {
    g.fillStyle = '#1d2330';
    g.font = `600 ${Math.round(13 * dpr)}px sans-serif`;
    g.fillText(p.def.title, 8 * dpr, y + title / 2);
    let x = 8 * dpr + g.measureText(p.def.title).width + 20 * dpr;
    g.font = `${Math.round(12 * dpr)}px sans-serif`;
    for (const s of p.def.series) {
      g.strokeStyle = s.stroke;
      g.lineWidth = 2 * dpr;
      g.setLineDash((s.dash || []).map((d) => d * dpr));
      g.beginPath();
      g.moveTo(x, y + title / 2);
      g.lineTo(x + 24 * dpr, y + title / 2);
      g.stroke();
      g.setLineDash([]);
      g.fillText(s.label, x + 30 * dpr, y + title / 2);
      x += 40 * dpr + g.measureText(s.label).width;
    }
    g.drawImage(canvases[i], 0, y + title);
    y += title + canvases[i].height;
  });
  out.toBlob((b) => download(b, `flexrig-${stamp()}.png`), 'image/png');
}

async function command(path, body) {
  const msg = $('control-msg');
  msg.textContent = '…';
  try {
    const r = await fetch(path, {
      method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body || {}),
    });
    const j = await r.json();
    msg.textContent = j.ok ? (j.experiment ? `started ${j.experiment}` : 'stopping') : j.error;
  } catch (e) {
    msg.textContent = `flexrig web did not answer: ${e.message}`;
  }
}

// ---- start ----

function init() {
  const saved = Number(localStorage.getItem('flexrig.window'));
  if ([2, 5, 10, 20, 30, 60].includes(saved)) {
    state.windowS = saved;
    $('win').value = String(saved);
  }
  $('win').addEventListener('change', () => {
    state.windowS = Number($('win').value);
    localStorage.setItem('flexrig.window', String(state.windowS));
    state.dirty = true;
  });
  $('pause').addEventListener('click', () => setPaused(!state.paused));
  $('csv').addEventListener('click', exportCsv);
  $('png').addEventListener('click', exportPng);
  $('start').addEventListener('click', () => command('api/start', { experiment: $('exp-select').value }));
  $('stop').addEventListener('click', () => command('api/stop'));
  ensureStore();
  makePlots();
  updateBanner();
  connect();
  requestAnimationFrame(frame);
}

// For tests and the curious: what is drawn, and how fast.
window.flexrig = {
  state,
  plots,
  perf() {
    const s = (performance.now() - perf.since) / 1000;
    return {
      seconds: s, fps: perf.frames / s, renders_per_s: perf.renders / s,
      render_ms_mean: perf.renders ? perf.renderMs / perf.renders : 0, render_ms_max: perf.renderMsMax,
      // one frame's drawing of all the plots, in ms
      draw_ms_per_frame: perf.renders ? perf.drawMs / perf.renders : 0, draws: perf.draws,
      records: state.records, lost: state.lost, web_lost: state.webLost,
    };
  },
  resetPerf() { Object.assign(perf, { frames: 0, renders: 0, renderMs: 0, renderMsMax: 0, draws: 0, drawMs: 0, since: performance.now() }); },
};

init();
