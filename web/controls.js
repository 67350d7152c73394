// The controls: the vehicle list, the command buttons, the flight and plate modes, the plate
// sliders, follow, and go-to-where-I-click; each becomes a request to the view. Depends on
// common.js; the socket, the scene and the page's state are handed to `wireControls`.
import { $ } from './common.js';

const MODES = ['MANUAL', 'STABILIZED', 'ACRO', 'ALTCTL', 'POSCTL', 'ORBIT', 'OFFBOARD',
  'AUTO.TAKEOFF', 'AUTO.LOITER', 'AUTO.MISSION', 'AUTO.RTL', 'AUTO.LAND', 'AUTO.READY'];
// A plate slider being dragged sends at most one request this often, ms.
const SLIDE_EVERY_MS = 50;

// Wires the controls: `send(request)` sends one to the view; `scene` is the 3D scene;
// `clickable()` says whether a click on the ground is a goto now; `originNed()` is where the
// selected vehicle's local frame starts in the view's frame; `onSelect()` runs when another
// vehicle is picked.
export function wireControls({ send, scene, clickable, originNed, onSelect }) {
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
    onSelect();
  });
  for (const id of ['ep1', 'ep2']) {
    const slider = $(id);
    const show = () => { $(`${id}-out`).textContent = `${Number(slider.value).toFixed(3)} m`; };
    let last = 0;
    slider.addEventListener('input', () => {
      show();
      const now = performance.now();
      if (now - last > SLIDE_EVERY_MS) {
        last = now;
        send({ op: 'plates', [`${id}_m`]: Number(slider.value) });
      }
    });
    slider.addEventListener('change', () => { show(); send({ op: 'plates', [`${id}_m`]: Number(slider.value) }); });
  }
  $('follow').addEventListener('change', () => { scene.follow = $('follow').checked; });
  scene.renderer.domElement.addEventListener('click', (ev) => {
    if (!$('goto-click').checked || !clickable()) return;
    const g = scene.groundAt(ev.clientX, ev.clientY);
    // The scene is in the view's frame; a goto is in the vehicle's own local frame.
    const o = originNed();
    if (g) send({ op: 'goto', n_m: g.n - o[0], e_m: g.e - o[1] });
  });
}

// Lists vehicles 0…n-1 to pick from.
export function fillVehicles(n) {
  const sel = $('vehicle');
  if (sel.options.length === n) return;
  sel.innerHTML = '';
  for (let i = 0; i < n; i++) sel.add(new Option(`#${i}`, String(i)));
}

// The plate sliders span the selected vehicle's travel, m.
export function setPlateTravel(travel) {
  for (const id of ['ep1', 'ep2']) {
    $(id).min = -travel;
    $(id).max = travel;
  }
}

// Greys out every control but the vehicle list, or enables them again.
export function setReadOnly(readOnly) {
  document.querySelectorAll('#controls button, #controls input, #mode, #plate-mode')
    .forEach((el) => { el.disabled = readOnly; });
  $('vehicle').disabled = false;
}

// The mode lists show state `s`'s modes, unless one is being picked from.
export function showModes(s) {
  if (document.activeElement !== $('mode')) $('mode').value = s.mode;
  if (document.activeElement !== $('plate-mode')) $('plate-mode').value = s.plate_mode;
}

// A replay has no controls: the timeline takes their place.
export function hideControls() {
  $('controls').hidden = true;
}
