// The page: one WebSocket to svquad, its messages handed to the scene, the HUD, the charts, the
// controls and the replay, and the frame loop. What it shows of the selected vehicle is kept
// in `window.svquad.state` too, so that scripts (and the tests) read what the page read.
// Depends on every other module of the page; none depends on it.
import { $ } from './common.js';
import { Charts } from './charts.js';
import { fillVehicles, hideControls, setPlateTravel, setReadOnly, showModes, wireControls } from './controls.js';
import { liveState, readSnapshot, selectedDetail } from './feed.js';
import { showAnswer, showHud, showTexts } from './hud.js';
import { Replay, showTimeline, wireTimeline } from './replay.js';
import { Scene } from './scene.js';

// The HUD is rewritten at most this often, ms: each change makes the browser paint it anew.
const HUD_EVERY_MS = 100;
// The STATUSTEXTs kept.
const TEXTS_KEPT = 200;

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
  mayCommand: true,      // false: the view asks for a token this page did not show
};
window.svquad = page;

const scene = new Scene($('scene'));
page.scene = scene;
const charts = new Charts();
let socket = null;
let nextId = 1;

// ----- Live -----
let airframeOf = -1;
let hudAt = 0;
function onSnapshot(message) {
  page.snapshots += 1;
  const snap = readSnapshot(message);
  page.selected = snap.selected;
  const d = selectedDetail(snap);
  page.lastDetail = d || null;
  if (d && airframeOf !== d.index) {
    airframeOf = d.index;
    scene.setAirframe({ arm_length_m: d.arm_length_m, plate_travel_m: d.plate_travel_m });
    setPlateTravel(d.plate_travel_m);
    scene.clearTrail();
  }
  scene.update(snap.poses, page.selected, d);
  const s = liveState(snap);
  if (!s) return;
  page.state = s;
  charts.push(s);
  const needsKey = s.signing_required && !page.controlWhenSigned;
  const readOnly = needsKey || !page.mayCommand;
  if (readOnly !== page.readOnly) {
    page.readOnly = readOnly;
    setReadOnly(readOnly);
    if (!page.mayCommand) showAnswer('read-only: this view needs its token to command (open the address svquad printed at start, with its ?token=)', true);
    else if (readOnly) showAnswer('read-only: the vehicle requires signed MAVLink (start svquad with --web-control to command it from here)', true);
  }
  const now = performance.now();
  if (now - hudAt < HUD_EVERY_MS) return;
  hudAt = now;
  showHud(s, page.mode === 'live');
  showModes(s);
}

function send(req) {
  if (!socket || socket.readyState !== WebSocket.OPEN) {
    showAnswer('not connected', true);
    return null;
  }
  req.id = nextId++;
  socket.send(JSON.stringify(req));
  return req.id;
}
page.send = send;

// ----- Replay -----
function loadReplay(m) {
  page.replay = new Replay(m, {
    scene,
    charts,
    show: (s) => {
      page.state = s;
      showHud(s, page.mode === 'live');
    },
  });
  page.replay.seek(page.replay.t[0]);
}
page.seek = (t) => { page.replay.pause(); return page.replay.seek(t); };
page.play = () => page.replay.play();
page.pause = () => page.replay.pause();

// ----- The socket -----
function onMessage(m) {
  switch (m.type) {
    case 'hello':
      page.mode = m.mode;
      page.vehicles = m.vehicles || 1;
      page.controlWhenSigned = !!m.control_when_signed;
      // An older svquad sends no may_command: it needed no token.
      page.mayCommand = m.may_command !== false;
      if (m.mode === 'replay') {
        hideControls();
        showTimeline();
      } else {
        fillVehicles(page.vehicles);
      }
      break;
    case 'snapshot': onSnapshot(m); break;
    case 'replay': loadReplay(m); break;
    case 'text':
      page.texts.push(m);
      if (page.texts.length > TEXTS_KEPT) page.texts.shift();
      showTexts(page.texts);
      break;
    case 'ack':
      page.answers.push(m);
      if (m.op !== 'select') {
        const bad = !['ACCEPTED', 'IN_PROGRESS', 'SENT'].includes(m.result);
        showAnswer(`${m.op}: ${m.result}${m.reason ? ' — ' + m.reason : ''}`, bad);
      }
      break;
    case 'error':
      page.answers.push(m);
      showAnswer(m.error, true);
      break;
    default:
      break;
  }
}

// The control token the page was opened with (`?token=…`, as svquad prints its address),
// passed on to the socket: beyond loopback with --web-control, only a page that shows it
// commands.
const TOKEN = new URLSearchParams(location.search).get('token');

function connect() {
  const query = TOKEN ? `?token=${encodeURIComponent(TOKEN)}` : '';
  socket = new WebSocket(`ws://${location.host}/ws${query}`);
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

wireControls({
  send,
  scene,
  clickable: () => page.mode === 'live',
  originNed: () => (page.lastDetail ? page.lastDetail.origin_ned : [0, 0, 0]),
  onSelect: () => {
    airframeOf = -1;
    charts.clear();
  },
});
wireTimeline(() => page.replay);

// ----- The frame loop -----
let frames = 0, fpsFrom = performance.now(), lastFrame = performance.now();
function frame(now) {
  const dt = (now - lastFrame) / 1000;
  lastFrame = now;
  if (page.replay) page.replay.advance(dt);
  charts.draw();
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
