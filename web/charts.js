// The charts of the last 20 s: attitude with its setpoints, the plates with theirs, the four
// motor thrusts. Depends on common.js and uPlot (a global, loaded by index.html).
import { $, DEG } from './common.js';

export const CHART_WINDOW_S = 20;
// The charts are redrawn at most this often, ms.
const DRAW_EVERY_MS = 100;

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

export class Charts {
  constructor() {
    this.charts = {
      attitude: chart($('chart-attitude'), 'attitude (°)', [
        ['roll', '#f66'], ['pitch', '#6f6'], ['yaw', '#69f'],
        ['roll sp', '#f66', [4, 4]], ['pitch sp', '#6f6', [4, 4]], ['yaw sp', '#69f', [4, 4]]]),
      plates: chart($('chart-plates'), 'plates (m)', [
        ['EP1', '#4c6'], ['EP2', '#48e'], ['EP1 sp', '#4c6', [4, 4]], ['EP2 sp', '#48e', [4, 4]]]),
      thrust: chart($('chart-thrust'), 'motor thrust (N)', [
        ['1', '#f84'], ['2', '#fd4'], ['3', '#4df'], ['4', '#d8f']]),
    };
    this.drawnAt = 0;
    window.addEventListener('resize', () => this.resize());
    this.resize();
  }

  resize() {
    const w = Math.max(200, Math.floor(($('charts').clientWidth - 24) / 3));
    Object.values(this.charts).forEach((c) => c.plot.setSize({ width: w, height: 130 }));
  }

  // Adds state `s` (the page's flattened state); a time before the last starts them anew.
  push(s) {
    const push = (c, values) => {
      const x = c.data[0];
      if (x.length && s.t < x[x.length - 1]) c.data.forEach((a) => { a.length = 0; });
      x.push(s.t);
      values.forEach((v, i) => c.data[i + 1].push(v));
      while (x.length && x[0] < s.t - CHART_WINDOW_S) c.data.forEach((a) => a.shift());
    };
    const deg = (v) => (v === null || v === undefined || !Number.isFinite(v) ? null : v * DEG);
    push(this.charts.attitude, [deg(s.roll), deg(s.pitch), deg(s.yaw), deg(s.roll_sp), deg(s.pitch_sp), deg(s.yaw_sp)]);
    push(this.charts.plates, [s.ep1, s.ep2, s.ep1_sp, s.ep2_sp]);
    push(this.charts.thrust, s.thrust);
  }

  clear() {
    Object.values(this.charts).forEach((c) => c.data.forEach((a) => { a.length = 0; }));
  }

  // Redraws them if they were not within the last DRAW_EVERY_MS.
  draw() {
    const now = performance.now();
    if (now - this.drawnAt < DRAW_EVERY_MS) return;
    this.drawnAt = now;
    Object.values(this.charts).forEach((c) => c.plot.setData(c.data));
  }
}
