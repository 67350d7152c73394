// The replay of a recorded run: its trace by column, the timeline (play, pause, speed, scrub)
// and the page's state at any time in it. Depends on common.js and charts.js (the window the
// charts show); the scene, the charts and what shows a state are handed to `Replay`.
import { $, fmt } from './common.js';
import { CHART_WINDOW_S } from './charts.js';

// A seek this many rows past the last one starts the trail and the charts anew.
const JUMP_ROWS = 1000;
// At most this many rows are charted when the charts are filled anew.
const REFILL_ROWS = 2000;

export class Replay {
  // `m` is the `replay` message; `show(s)` shows a state in the HUD and keeps it as the page's.
  constructor(m, { scene, charts, show }) {
    this.scene = scene;
    this.charts = charts;
    this.show = show;
    this.data = m.data;
    this.t = m.data.t_s || [];
    this.index = 0;
    this.time = 0;
    this.playing = true;
    this.speed = 1;
    this.title = m.title;
    scene.setAirframe({ arm_length_m: m.arm_length_m, plate_travel_m: m.plate_travel_m });
    const t = this.t;
    $('scrub').min = t[0];
    $('scrub').max = t[t.length - 1];
    $('scrub').step = t.length > 1 ? t[1] - t[0] : 0.01;
    document.title = `svquad — replay of ${m.title}`;
  }

  get end() {
    return this.t[this.t.length - 1];
  }

  // The row at or just before time `t` (the rows are in time order).
  rowAt(t) {
    const ts = this.t;
    let lo = 0, hi = ts.length - 1;
    if (t <= ts[0]) return 0;
    if (t >= ts[hi]) return hi;
    while (hi - lo > 1) {
      const mid = (lo + hi) >> 1;
      if (ts[mid] <= t + 1e-9) lo = mid; else hi = mid;
    }
    return lo;
  }

  // Row `i` as the page's flattened state (the live page makes the same from a snapshot).
  stateAt(i) {
    const d = this.data;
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

  // Shows the run at time `t` and returns the state there.
  seek(t) {
    const i = this.rowAt(t);
    const jumped = i < this.index || i - this.index > JUMP_ROWS;
    this.index = i;
    this.time = t;
    const s = this.stateAt(i);
    if (jumped) {
      this.scene.clearTrail();
      // The charts show the window before the new time.
      this.charts.clear();
      const from = this.rowAt(t - CHART_WINDOW_S);
      const every = Math.max(1, Math.floor((i - from) / REFILL_ROWS));
      for (let k = from; k < i; k += every) this.charts.push(this.stateAt(k));
    }
    this.charts.push(s);
    this.scene.updateFromTrace(s);
    this.show(s);
    $('scrub').value = s.t;
    $('clock').textContent = `${fmt(s.t, 2)} s / ${fmt(this.end, 2)} s`;
    return s;
  }

  play() {
    this.playing = true;
    $('play').textContent = 'Pause';
  }

  pause() {
    this.playing = false;
    $('play').textContent = 'Play';
  }

  // Plays on by `dt` wall seconds, at its speed, pausing at the end.
  advance(dt) {
    if (!this.playing) return;
    if (this.time >= this.end) this.pause();
    else this.seek(Math.min(this.end, this.time + dt * this.speed));
  }
}

// Wires the timeline's play button, speed and scrub to `replay()`, the replay loaded (if any).
export function wireTimeline(replay) {
  const act = (f) => () => { const r = replay(); if (r) f(r); };
  $('play').addEventListener('click', act((r) => (r.playing ? r.pause() : r.play())));
  $('speed').addEventListener('change', act((r) => { r.speed = Number($('speed').value); }));
  $('scrub').addEventListener('input', act((r) => { r.pause(); r.seek(Number($('scrub').value)); }));
}

// A replay shows the timeline.
export function showTimeline() {
  $('timeline').hidden = false;
}
