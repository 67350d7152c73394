// The page: one WebSocket to svquad, the HUD, the controls, the charts and the replay
// timeline. What it shows of the selected vehicle is kept in `window.svquad.state` too, so
// that scripts (and the tests) read what the page read.
import { Scene } from './scene.js';

const $ = (id) => document.getElementById(id);
const CHART_WINDOW_S = 20;
const DEG = 180 / Math.PI;

const page = {
  mode: null,            // 'live' or 'replay'
  connected: false,
  vehicles: 0,
  selected: 0,
  state: null,           // the selected vehicle, flattened
  snapshots: 0,
  texts: [],
  answers: [],
  fps: 0,
  replay: null,
  readOnly: null,
};
window.svquad = page;

const scene = new Scene($('scene'));
page.scene = scene;
let socket = null;
let nextId = 1;

// ----- Charts -----
function chart(el, title, series, range) {
  const opts = {
    title, width: 300, height: 130, legend: { live: false },
    scales: { x: { time: false }, y: range ? { range } : {} },
    axes: [{ stroke: '#aaa', grid: { stroke: '#333' } }, { stroke: '#aaa', grid: { stroke: '#333' }, size: 44 }],
    series: [{}].concat(series.map(([label, stroke, dash]) => ({ label, stroke, width: 1.5, dash }))),
  };
  const data = [[]].concat(series.map(() => []));
  return { plot: inSoftware(() => new uPlot(opts, data, el)), data };
}
// uPlot's 2D canvases, asked for with `willReadFrequently`, stay in software: a small chart
// redrawn ten times a second costs the CPU little there, while on a browser's GPU path without
// a GPU (SwiftShader) the three charts cost more than the whole 3D scene.
function inSoftware(make) {
  const proto = HTMLCanvasElement.prototype;
  const getContext = proto.getContext;
  proto.getContext = function (type, attrs) {
    return getContext.call(this, type, type === '2d' ? { ...attrs, willReadFrequently: true } : attrs);
  };
  try {
    return make();
  } finally {
    proto.getContext = getContext;
  }
}
const charts = {
  attitude: chart($('chart-attitude'), 'attitude (°)', [
    ['roll', '#f66'], ['pitch', '#6f6'], ['yaw', '#69f'],
    ['roll sp', '#f66', [4, 4]], ['pitch sp', '#6f6', [4, 4]], ['yaw sp', '#69f', [4, 4]]]),
  plates: chart($('chart-plates'), 'plates (m)', [
    ['EP1', '#4c6'], ['EP2', '#48e'], ['EP1 sp', '#4c6', [4, 4]], ['EP2 sp', '#48e', [4, 4]]]),
  thrust: chart($('chart-thrust'), 'motor thrust (N)', [
    ['1', '#f84'], ['2', '#fd4'], ['3', '#4df'], ['4', '#d8f']]),
};
function resizeCharts() {
  const w = Math.max(200, Math.floor(($('charts').clientWidth - 24) / 3));
  Object.values(charts).forEach((c) => c.plot.setSize({ width: w, height: 130 }));
}
window.addEventListener('resize', resizeCharts);
resizeCharts();

function chartPush(s) {
  const push = (c, values) => {
    const x = c.data[0];
    if (x.length && s.t < x[x.length - 1]) c.data.forEach((a) => { a.length = 0; });
    x.push(s.t);
    values.forEach((v, i) => c.data[i + 1].push(v));
    while (x.length && x[0] < s.t - CHART_WINDOW_S) c.data.forEach((a) => a.shift());
  };
  const deg = (v) => (v === null || v === undefined || !Number.isFinite(v) ? null : v * DEG);
  push(charts.attitude, [deg(s.roll), deg(s.pitch), deg(s.yaw), deg(s.roll_sp), deg(s.pitch_sp), deg(s.yaw_sp)]);
  push(charts.plates, [s.ep1, s.ep2, s.ep1_sp, s.ep2_sp]);
  push(charts.thrust, s.thrust);
}
let chartsDrawnAt = 0;
function chartsDraw() {
  const now = performance.now();
  if (now - chartsDrawnAt < 100) return;
  chartsDrawnAt = now;
  Object.values(charts).forEach((c) => c.plot.setData(c.data));
}

// ----- HUD -----
const fmt = (v, d = 2, unit = '') => (v === null || v === undefined || !Number.isFinite(v) ? '—' : v.toFixed(d) + unit);
// Rewrites only the cells whose text changed: each change is painted anew, and a whole table
// rewritten ten times a second is a large part of a software-drawn page's frame.
function table(el, rows) {
  const keys = rows.map(([k]) => k).join('\n');
  if (el.dataset.keys !== keys) {
    el.dataset.keys = keys;
    el.innerHTML = rows.map(([k]) => `<tr><td>${k}</td><td></td></tr>`).join('');
  }
  rows.forEach(([, value], i) => {
    const v = String(value);
    const cell = el.rows[i].cells[1];
    if (cell.dataset.v !== v) {
      cell.dataset.v = v;
      cell.innerHTML = v;
    }
  });
}
function hud(s) {
  const rows = [['time', fmt(s.t, 2, ' s')]];
  if (page.mode === 'live') {
    rows.push(['mode', s.mode], ['armed', s.armed ? '<span class="good">armed</span>' : 'disarmed'],
      ['landed', s.landed], ['battery', `${fmt(s.battery * 100, 0, ' %')} (${fmt(s.battery_v, 2, ' V')})`],
      ['failsafe', s.failsafe ? '<span class="bad">active</span>' : 'none']);
  }
  rows.push(['altitude', fmt(s.alt, 2, ' m')], ['speed', fmt(s.speed, 2, ' m/s')],
    ['roll / pitch', `${fmt(s.roll * DEG, 1)}° / ${fmt(s.pitch * DEG, 1)}°`],
    ['yaw', fmt(s.yaw * DEG, 1, '°')]);
  table($('hud-table'), rows);
  const p = [['EP1', `${fmt(s.ep1, 3)} → ${fmt(s.ep1_sp, 3)} m`], ['EP2', `${fmt(s.ep2, 3)} → ${fmt(s.ep2_sp, 3)} m`],
    ['COM x, y', `${fmt(s.com_x * 1000, 1)}, ${fmt(s.com_y * 1000, 1)} mm`]];
  if (s.plate_mode) p.splice(2, 0, ['mode', s.plate_mode]);
  if (s.inertia) p.push(['Ixx Iyy Izz', s.inertia.map((v) => v.toFixed(4)).join(' ') + ' kg·m²']);
  table($('plates-table'), p);
}
function showTexts() {
  $('texts').innerHTML = page.texts.slice(-8).reverse()
    .map((t) => `<li class="${t.severity}">[${t.sysid}] ${escapeHtml(t.text)}</li>`).join('');
}
function escapeHtml(s) {
  return s.replace(/[&<>"']/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' }[c]));
}
function answer(text, bad) {
  $('answer').textContent = text;
  $('answer').className = bad ? 'row bad' : 'row';
}

// ----- Live -----
function flatten(snap) {
  const p = snap.poses[page.selected];
  const d = snap.details.find((x) => x.index === page.selected);
  if (!p || !d) return null;
  const [n, e, dd] = p.ned;
  return {
    t: snap.t_s, n, e, d: dd, alt: d.alt_m,
    speed: Math.hypot(d.vel_ned[0], d.vel_ned[1], d.vel_ned[2]),
    roll: d.rpy[0], pitch: d.rpy[1], yaw: d.rpy[2],
    roll_sp: d.rpy_sp[0], pitch_sp: d.rpy_sp[1], yaw_sp: d.rpy_sp[2],
    ep1: d.plates[0], ep2: d.plates[1], ep1_sp: d.plates_sp[0], ep2_sp: d.plates_sp[1],
    plate_mode: d.plate_mode, com_x: d.com_xy[0], com_y: d.com_xy[1], inertia: d.inertia,
    thrust: p.thrust, mode: d.mode, armed: d.armed, landed: d.landed, battery: d.battery,
    battery_v: d.battery_v, failsafe: d.failsafe, signing_required: d.signing_required,
    sysid: d.sysid,
  };
}

let airframeOf = -1;
function onSnapshot(snap) {
  page.snapshots += 1;
  page.selected = snap.selected;
  const d = snap.details.find((x) => x.index === page.selected);
  page.lastDetail = d || null;
  if (d && airframeOf !== d.index) {
    airframeOf = d.index;
    scene.setAirframe({ arm_length_m: d.arm_length_m, plate_travel_m: d.plate_travel_m });
    for (const id of ['ep1', 'ep2']) {
      $(id).min = -d.plate_travel_m;
      $(id).max = d.plate_travel_m;
    }
    scene.clearTrail();
  }
  scene.update(snap.poses, page.selected, d);
  const s = flatten(snap);
  if (!s) return;
  page.state = s;
  chartPush(s);
  const readOnly = s.signing_required && !page.controlWhenSigned;
  if (readOnly !== page.readOnly) {
    page.readOnly = readOnly;
    document.querySelectorAll('#controls button, #controls input, #mode, #plate-mode')
      .forEach((el) => { el.disabled = readOnly; });
    $('vehicle').disabled = false;
    if (readOnly) answer('read-only: the vehicle requires signed MAVLink (start svquad with --web-control to command it from here)', true);
  }
  // The page's text changes ten times a second: each change makes the browser paint it anew.
  const now = performance.now();
  if (now - hudAt < 100) return;
  hudAt = now;
  hud(s);
  if (document.activeElement !== $('mode')) $('mode').value = s.mode;
  if (document.activeElement !== $('plate-mode')) $('plate-mode').value = s.plate_mode;
}
let hudAt = 0;

function send(req) {
  if (!socket || socket.readyState !== WebSocket.OPEN) {
    answer('not connected', true);
    return null;
  }
  req.id = nextId++;
  socket.send(JSON.stringify(req));
  return req.id;
}
page.send = send;

function onMessage(m) {
  switch (m.type) {
    case 'hello':
      page.mode = m.mode;
      page.vehicles = m.vehicles || 1;
      page.controlWhenSigned = !!m.control_when_signed;
      if (m.mode === 'replay') startReplayUi();
      else fillVehicles(page.vehicles);
      break;
    case 'snapshot': onSnapshot(m); break;
    case 'replay': loadReplay(m); break;
    case 'text':
      page.texts.push(m);
      if (page.texts.length > 200) page.texts.shift();
      showTexts();
      break;
    case 'ack':
      page.answers.push(m);
      if (m.op !== 'select') {
        const bad = !['ACCEPTED', 'IN_PROGRESS', 'SENT'].includes(m.result);
        answer(`${m.op}: ${m.result}${m.reason ? ' — ' + m.reason : ''}`, bad);
      }
      break;
    case 'error':
      page.answers.push(m);
      answer(m.error, true);
      break;
    default:
      break;
  }
}

function connect() {
  socket = new WebSocket(`ws://${location.host}/ws`);
  socket.onopen = () => {
    page.connected = true;
    $('link-state').textContent = 'connected';
    $('link-state').className = 'good';
  };
  socket.onclose = () => {
    page.connected = false;
    $('link-state').textContent = 'disconnected — retrying';
    $('link-state').className = 'bad';
    setTimeout(connect, 1000);
  };
  socket.onmessage = (ev) => onMessage(JSON.parse(ev.data));
}

function fillVehicles(n) {
  const sel = $('vehicle');
  if (sel.options.length === n) return;
  sel.innerHTML = '';
  for (let i = 0; i < n; i++) sel.add(new Option(`#${i}`, String(i)));
}

const MODES = ['MANUAL', 'STABILIZED', 'ACRO', 'ALTCTL', 'POSCTL', 'ORBIT', 'OFFBOARD',
  'AUTO.TAKEOFF', 'AUTO.LOITER', 'AUTO.MISSION', 'AUTO.RTL', 'AUTO.LAND', 'AUTO.READY'];
MODES.forEach((m) => $('mode').add(new Option(m, m)));

document.querySelectorAll('#controls button[data-op]').forEach((b) => {
  b.addEventListener('click', () => {
    const op = b.dataset.op;
    const req = { op };
    if (op === 'takeoff') req.alt_m = Number($('takeoff-alt').value);
    send(req);
  });
});
$('mode').addEventListener('change', () => send({ op: 'mode', mode: $('mode').value }));
$('plate-mode').addEventListener('change', () => send({ op: 'plate_mode', mode: $('plate-mode').value }));
$('vehicle').addEventListener('change', () => {
  send({ op: 'select', vehicle: Number($('vehicle').value) });
  airframeOf = -1;
  Object.values(charts).forEach((c) => c.data.forEach((a) => { a.length = 0; }));
});
for (const id of ['ep1', 'ep2']) {
  const slider = $(id);
  const show = () => { $(`${id}-out`).textContent = `${Number(slider.value).toFixed(3)} m`; };
  let last = 0;
  slider.addEventListener('input', () => {
    show();
    const now = performance.now();
    if (now - last > 50) {
      last = now;
      send({ op: 'plates', [`${id}_m`]: Number(slider.value) });
    }
  });
  slider.addEventListener('change', () => { show(); send({ op: 'plates', [`${id}_m`]: Number(slider.value) }); });
}
$('follow').addEventListener('change', () => { scene.follow = $('follow').checked; });
scene.renderer.domElement.addEventListener('click', (ev) => {
  if (!$('goto-click').checked || page.mode !== 'live') return;
  const g = scene.groundAt(ev.clientX, ev.clientY);
  // The scene is in the view's frame; a goto is in the vehicle's own local frame.
  const o = page.lastDetail ? page.lastDetail.origin_ned : [0, 0, 0];
  if (g) send({ op: 'goto', n_m: g.n - o[0], e_m: g.e - o[1] });
});

// ----- Replay -----
function startReplayUi() {
  $('controls').hidden = true;
  $('timeline').hidden = false;
}

function loadReplay(m) {
  const d = m.data;
  const col = (name) => d[name] || [];
  page.replay = { data: d, t: col('t_s'), index: 0, time: 0, playing: true, speed: 1, title: m.title };
  scene.setAirframe({ arm_length_m: m.arm_length_m, plate_travel_m: m.plate_travel_m });
  const t = page.replay.t;
  $('scrub').min = t[0];
  $('scrub').max = t[t.length - 1];
  $('scrub').step = t.length > 1 ? t[1] - t[0] : 0.01;
  document.title = `svquad — replay of ${m.title}`;
  seek(t[0]);
}

// The row at or just before time `t` (the rows are in time order).
function rowAt(t) {
  const ts = page.replay.t;
  let lo = 0, hi = ts.length - 1;
  if (t <= ts[0]) return 0;
  if (t >= ts[hi]) return hi;
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (ts[mid] <= t + 1e-9) lo = mid; else hi = mid;
  }
  return lo;
}

function replayState(i) {
  const d = page.replay.data;
  const v = (name) => (d[name] ? d[name][i] : null);
  const num = (name) => { const x = v(name); return x === null ? NaN : x; };
  return {
    t: num('t_s'), n: num('n_m'), e: num('e_m'), d: num('d_m'), alt: num('alt_m'),
    speed: Math.hypot(num('vn_mps'), num('ve_mps'), num('vd_mps')),
    roll: num('roll_rad'), pitch: num('pitch_rad'), yaw: num('yaw_rad'),
    roll_sp: num('roll_sp_rad'), pitch_sp: num('pitch_sp_rad'), yaw_sp: num('yaw_sp_rad'),
    ep1: num('ep1_m'), ep2: num('ep2_m'), ep1_sp: num('ep1_sp_m'), ep2_sp: num('ep2_sp_m'),
    com_x: num('com_x_m'), com_y: num('com_y_m'),
    thrust: [num('t1_n'), num('t2_n'), num('t3_n'), num('t4_n')],
    n_sp: num('n_sp_m'), e_sp: num('e_sp_m'), alt_sp: num('alt_sp_m'),
  };
}

function seek(t) {
  const r = page.replay;
  const i = rowAt(t);
  const jumped = i < r.index || i - r.index > 1000;
  r.index = i;
  r.time = t;
  const s = replayState(i);
  page.state = s;
  if (jumped) {
    scene.clearTrail();
    // The charts show the window before the new time.
    Object.values(charts).forEach((c) => c.data.forEach((a) => { a.length = 0; }));
    const from = rowAt(t - CHART_WINDOW_S);
    const every = Math.max(1, Math.floor((i - from) / 2000));
    for (let k = from; k < i; k += every) chartPush(replayState(k));
  }
  chartPush(s);
  scene.updateFromTrace(s);
  hud(s);
  $('scrub').value = s.t;
  $('clock').textContent = `${fmt(s.t, 2)} s / ${fmt(r.t[r.t.length - 1], 2)} s`;
  return s;
}
page.seek = (t) => { page.replay.playing = false; $('play').textContent = 'Play'; return seek(t); };
page.play = () => { page.replay.playing = true; $('play').textContent = 'Pause'; };
page.pause = () => { page.replay.playing = false; $('play').textContent = 'Play'; };

$('play').addEventListener('click', () => (page.replay.playing ? page.pause() : page.play()));
$('speed').addEventListener('change', () => { page.replay.speed = Number($('speed').value); });
$('scrub').addEventListener('input', () => page.seek(Number($('scrub').value)));

// ----- The frame loop -----
let frames = 0, fpsFrom = performance.now(), lastFrame = performance.now();
function frame(now) {
  const dt = (now - lastFrame) / 1000;
  lastFrame = now;
  const r = page.replay;
  if (r && r.playing) {
    const end = r.t[r.t.length - 1];
    if (r.time >= end) page.pause();
    else seek(Math.min(end, r.time + dt * r.speed));
  }
  chartsDraw();
  scene.render();
  frames += 1;
  if (now - fpsFrom >= 1000) {
    page.fps = (frames * 1000) / (now - fpsFrom);
    $('fps').textContent = `${page.fps.toFixed(0)} fps`;
    frames = 0;
    fpsFrom = now;
  }
  requestAnimationFrame(frame);
}
requestAnimationFrame(frame);
connect();
