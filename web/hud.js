// The HUD: the selected vehicle's state and plates as tables, its last STATUSTEXTs, and the
// answer to the page's last request. Depends on common.js.
import { $, DEG, fmt } from './common.js';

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

// Shows state `s` (the page's flattened state); `live` adds what a trace does not record.
export function showHud(s, live) {
  const rows = [['time', fmt(s.t, 2, ' s')]];
  if (live) {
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

// Shows the last 8 of `texts` (the `text` messages), newest first.
export function showTexts(texts) {
  $('texts').innerHTML = texts.slice(-8).reverse()
    .map((t) => `<li class="${t.severity}">[${t.sysid}] ${escapeHtml(t.text)}</li>`).join('');
}

function escapeHtml(s) {
  return s.replace(/[&<>"']/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' }[c]));
}

export function showAnswer(text, bad) {
  $('answer').textContent = text;
  $('answer').className = bad ? 'row bad' : 'row';
}
