// What every module of the page uses: an element by its id, degrees per radian, and a number
// as the page shows it. Depends on nothing.

export const $ = (id) => document.getElementById(id);

export const DEG = 180 / Math.PI;

// `v` to `d` decimals with its unit, or a dash when there is no number.
export const fmt = (v, d = 2, unit = '') => (v === null || v === undefined || !Number.isFinite(v) ? '—' : v.toFixed(d) + unit);
