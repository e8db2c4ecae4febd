// The charts over time: the belief heatmap (canvas: |Φ| rows can be thousands),
// and line charts with an optional band, the 2-D belief, the plans' phases and
// latency (SVG: few elements, crisp at any size).

import { el, clear, ticks, fmt } from "./svg.js";

// Colour of a mass in [0, 1]: a perceptually ordered ramp (dark blue → yellow).
const RAMP = [
  [13, 8, 135],
  [126, 3, 168],
  [204, 71, 120],
  [248, 149, 64],
  [240, 249, 33],
];

function colour(t) {
  const x = Math.min(Math.max(t, 0), 1) * (RAMP.length - 1);
  const i = Math.min(Math.floor(x), RAMP.length - 2);
  const f = x - i;
  return RAMP[i].map((c, k) => Math.round(c + f * (RAMP[i + 1][k] - c)));
}

// Hypotheses × time: one column per belief in `columns`, hypothesis 0 at the
// bottom; each column scaled by its own largest mass, so a spread belief stays
// visible. Models are separated by a line and named.
export function heatmap(canvas, layout, columns, steps) {
  const { ctx, W, H } = fit(canvas, 260);
  const left = 64;
  const right = 8;
  const top = 6;
  const bottom = 22;
  const w = W - left - right;
  const h = H - top - bottom;
  ctx.clearRect(0, 0, W, H);
  const rows = layout.hypotheses.length;
  const n = columns.length;
  canvas.dataset.columns = String(n);
  canvas.dataset.rows = String(rows);
  if (n === 0 || rows === 0) return;
  const image = new ImageData(n, rows);
  columns.forEach((belief, c) => {
    let max = 0;
    for (const b of belief) max = Math.max(max, b);
    for (let r = 0; r < rows; r++) {
      const [R, G, B] = colour(max > 0 ? belief[r] / max : 0);
      const o = ((rows - 1 - r) * n + c) * 4;
      image.data[o] = R;
      image.data[o + 1] = G;
      image.data[o + 2] = B;
      image.data[o + 3] = 255;
    }
  });
  const off = new OffscreenCanvas(n, rows);
  off.getContext("2d").putImageData(image, 0, 0);
  ctx.imageSmoothingEnabled = false;
  ctx.drawImage(off, left, top, w, h);
  ctx.fillStyle = "#222";
  ctx.font = "11px system-ui, sans-serif";
  ctx.textAlign = "right";
  // Model blocks and, for one parameter, its range per block.
  const models = layout.models;
  const per = rows / models.length;
  models.forEach((model, m) => {
    const y0 = top + h - (m + 1) * per * (h / rows);
    const y1 = top + h - m * per * (h / rows);
    if (m > 0) {
      ctx.fillStyle = "#fff";
      ctx.fillRect(left, y1 - 1, w, 2);
      ctx.fillStyle = "#222";
    }
    const axis = layout.axes[0];
    ctx.fillText(fmt(axis.values[axis.values.length - 1], 1), left - 4, y0 + 10);
    ctx.fillText(fmt(axis.values[0], 1), left - 4, y1 - 2);
    if (models.length > 1) ctx.fillText(model, left - 4, (y0 + y1) / 2 + 4);
  });
  ctx.textAlign = "left";
  ctx.fillText(`step ${steps[0]}`, left, H - 6);
  ctx.textAlign = "right";
  ctx.fillText(`step ${steps[n - 1]}`, W - right, H - 6);
}

// The 2-D belief now: rows the first parameter (up), columns the second.
export function joint(canvas, layout, belief) {
  const { ctx, W, H } = fit(canvas, 300);
  const left = 48;
  const bottom = 34;
  const w = W - left - 8;
  const h = H - bottom - 8;
  ctx.clearRect(0, 0, W, H);
  const grid = layout.joint(belief);
  const rows = grid.length;
  const cols = grid[0].length;
  let max = 0;
  grid.forEach((row) => row.forEach((m) => (max = Math.max(max, m))));
  const image = new ImageData(cols, rows);
  grid.forEach((row, r) =>
    row.forEach((m, c) => {
      const [R, G, B] = colour(max > 0 ? m / max : 0);
      const o = ((rows - 1 - r) * cols + c) * 4;
      image.data.set([R, G, B, 255], o);
    }),
  );
  const off = new OffscreenCanvas(cols, rows);
  off.getContext("2d").putImageData(image, 0, 0);
  ctx.imageSmoothingEnabled = false;
  ctx.drawImage(off, left, 8, w, h);
  const [a, b] = layout.axes;
  ctx.fillStyle = "#222";
  ctx.font = "11px system-ui, sans-serif";
  ctx.textAlign = "left";
  ctx.fillText(fmt(b.values[0], 1), left, 8 + h + 14);
  ctx.textAlign = "right";
  ctx.fillText(fmt(b.values[b.values.length - 1], 1), left + w, 8 + h + 14);
  ctx.textAlign = "center";
  ctx.fillText(b.name, left + w / 2, H - 4);
  ctx.textAlign = "right";
  ctx.fillText(fmt(a.values[a.values.length - 1], 1), left - 4, 18);
  ctx.fillText(fmt(a.values[0], 1), left - 4, 8 + h);
  ctx.save();
  ctx.translate(12, 8 + h / 2);
  ctx.rotate(-Math.PI / 2);
  ctx.textAlign = "center";
  ctx.fillText(a.name, 0, 0);
  ctx.restore();
}

const HEIGHT = 180;
const PAD = { left: 52, right: 10, top: 24, bottom: 36 };

// Drawing units are CSS pixels of the element's current width, so text keeps its
// size on any screen.
function widthOf(node, fallback) {
  return Math.max(240, Math.round(node.getBoundingClientRect().width || fallback));
}

// Sizes a canvas to its displayed width (and the screen's pixel ratio) and returns
// its context in CSS pixels.
function fit(canvas, height) {
  const ratio = window.devicePixelRatio || 1;
  const width = widthOf(canvas, canvas.width);
  if (canvas.width !== Math.round(width * ratio)) canvas.width = Math.round(width * ratio);
  if (canvas.height !== Math.round(height * ratio)) canvas.height = Math.round(height * ratio);
  const ctx = canvas.getContext("2d");
  ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
  return { ctx, W: width, H: height };
}

// Lines over x (`x` an array of numbers) with an optional shaded band; each series
// `{name, values, cls}` (null values leave a gap). Returns the scales for extras.
export function lines(svg, { x, series, band = null, yMin = null, yMax = null, yLabel = "" }) {
  const WIDTH = widthOf(svg, 640);
  clear(svg);
  svg.setAttribute("viewBox", `0 0 ${WIDTH} ${HEIGHT}`);
  const all = series.flatMap((s) => s.values).concat(band ? band.lo.concat(band.hi) : []);
  const finite = all.filter((v) => v !== null && Number.isFinite(v));
  let lo = yMin ?? (finite.length ? Math.min(...finite) : 0);
  let hi = yMax ?? (finite.length ? Math.max(...finite) : 1);
  if (!(hi > lo)) hi = lo + 1;
  const x0 = x.length ? x[0] : 0;
  const x1 = x.length > 1 ? x[x.length - 1] : x0 + 1;
  const sx = (v) => PAD.left + ((v - x0) / (x1 - x0 || 1)) * (WIDTH - PAD.left - PAD.right);
  const sy = (v) => HEIGHT - PAD.bottom - ((v - lo) / (hi - lo)) * (HEIGHT - PAD.top - PAD.bottom);
  axes(svg, { WIDTH, x0, x1, lo, hi, sx, sy, yLabel });
  if (band && x.length) {
    const upper = x.map((v, i) => `${sx(v)},${sy(band.hi[i])}`);
    const lower = x.map((v, i) => `${sx(v)},${sy(band.lo[i])}`).reverse();
    el("polygon", { class: "band", points: upper.concat(lower).join(" ") }, svg);
  }
  series.forEach((s, k) => {
    if (s.dots) {
      s.values.forEach((v, i) => {
        if (v !== null && Number.isFinite(v)) {
          el("circle", { class: `dot ${s.cls || `s${k}`}`, cx: sx(x[i]), cy: sy(v), r: 3 }, svg);
        }
      });
      return;
    }
    // The newest value as a dot, so that a single step is visible too.
    const lastIndex = s.values.findLastIndex((v) => v !== null && Number.isFinite(v));
    if (lastIndex >= 0) {
      el("circle", { class: `dot ${s.cls || `s${k}`}`, cx: sx(x[lastIndex]), cy: sy(s.values[lastIndex]), r: 2.5 }, svg);
    }
    let run = [];
    const flush = () => {
      if (run.length) el("polyline", { class: `line ${s.cls || `s${k}`}`, points: run.join(" ") }, svg);
      run = [];
    };
    s.values.forEach((v, i) => {
      if (v === null || !Number.isFinite(v)) flush();
      else run.push(`${sx(x[i])},${sy(v)}`);
    });
    flush();
  });
  legend(svg, series);
  return { sx, sy };
}

function axes(svg, { WIDTH, x0, x1, lo, hi, sx, sy, yLabel }) {
  const g = el("g", { class: "axes" }, svg);
  el("line", { x1: PAD.left, y1: sy(lo), x2: WIDTH - PAD.right, y2: sy(lo) }, g);
  el("line", { x1: PAD.left, y1: sy(lo), x2: PAD.left, y2: sy(hi) }, g);
  for (const t of ticks(lo, hi, 4)) {
    el("line", { class: "grid", x1: PAD.left, y1: sy(t), x2: WIDTH - PAD.right, y2: sy(t) }, g);
    el("text", { x: PAD.left - 4, y: sy(t) + 4, "text-anchor": "end" }, g, fmt(t, Number.isInteger(t) ? 0 : 2));
  }
  // Steps are whole numbers.
  for (const t of ticks(x0, x1, 6)) {
    if (t < x0 || t > x1 || !Number.isInteger(t)) continue;
    el("text", { x: sx(t), y: HEIGHT - PAD.bottom + 14, "text-anchor": "middle" }, g, String(t));
  }
  el("text", { x: WIDTH - PAD.right, y: HEIGHT - 4, "text-anchor": "end" }, g, "step");
  if (yLabel) el("text", { x: 4, y: 11 }, g, yLabel);
}

function legend(svg, series) {
  let x = PAD.left;
  for (const [k, s] of series.entries()) {
    const g = el("g", { class: "legend" }, svg);
    el("rect", { class: `swatch ${s.cls || `s${k}`}`, x, y: HEIGHT - 12, width: 14, height: 4 }, g);
    el("text", { x: x + 18, y: HEIGHT - 7 }, g, s.name);
    x += 26 + 7 * s.name.length;
  }
}

// The plans: a strip of phases (one cell per plan, coloured by mode) over the
// latency of each plan, ms.
export function plans(svg, items) {
  const x = items.map((p) => p.step);
  const probe = items.map((p) => (p.mode === "probe" ? p.micros / 1000 : null));
  const influence = items.map((p) => (p.mode === "influence" ? p.micros / 1000 : null));
  const { sx } = lines(svg, {
    x,
    series: [
      { name: "probe latency", values: probe, cls: "probe", dots: true },
      { name: "influence latency", values: influence, cls: "influence", dots: true },
    ],
    yMin: 0,
    yLabel: "ms",
  });
  items.forEach((p, i) => {
    const next = i + 1 < items.length ? sx(items[i + 1].step) : sx(p.step) + 4;
    el("rect", {
      class: `phase ${p.mode}`,
      "data-mode": p.mode,
      x: sx(p.step),
      y: 0,
      width: Math.max(next - sx(p.step), 2),
      height: 6,
    }, svg);
  });
}
