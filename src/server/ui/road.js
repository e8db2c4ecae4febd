// The road: lanes, every vehicle of the latest state to scale along the road
// (length and position in metres; lanes drawn wider than to scale so that they
// can be read), and the last plan's predicted robot and human paths.

import { el, clear, ticks } from "./svg.js";

const LANE = 34;
const TOP = 18;
const AXIS = 26;
// Metres shown around the robot, the human and their predicted paths.
const MARGIN = 40;
const MIN_SPAN = 120;
// Most lanes drawn (a state has few; docs/ui.md).
const MAX_LANES = 12;

// `state` the latest TrafficState; `plan` the last plan event or null (its
// `state` is the start of its `predicted` states).
export function road(svg, state, plan) {
  // Drawing units are the element's CSS pixels, so labels keep their size.
  const WIDTH = Math.max(320, Math.round(svg.getBoundingClientRect().width || 1000));
  clear(svg);
  const vehicles = state?.vehicles ?? [];
  const focus = vehicles.filter((v) => v.role !== "background");
  const paths = plan ? pathsOf(plan) : {};
  const rows = laneRows(vehicles, paths);
  const laneCount = rows.length;
  const height = TOP + laneCount * LANE + AXIS;
  svg.setAttribute("viewBox", `0 0 ${WIDTH} ${height}`);

  // The window: the robot and the human (and their predicted positions).
  const xs = focus.flatMap((v) => [v.x, v.x - (v.length ?? 5)]);
  for (const path of Object.values(paths)) path.forEach((p) => xs.push(p.x));
  let x0 = xs.length ? Math.min(...xs) - MARGIN : 0;
  let x1 = xs.length ? Math.max(...xs) + MARGIN : MIN_SPAN;
  if (x1 - x0 < MIN_SPAN) {
    const mid = (x0 + x1) / 2;
    x0 = mid - MIN_SPAN / 2;
    x1 = mid + MIN_SPAN / 2;
  }
  const sx = (x) => ((x - x0) / (x1 - x0)) * WIDTH;
  // Highest lane index at the top; a lane not drawn has no row.
  const rowOf = new Map(rows.map((lane, i) => [lane, laneCount - 1 - i]));
  const laneTop = (lane) => TOP + rowOf.get(lane) * LANE;
  const laneMid = (lane) => laneTop(lane) + LANE / 2;

  const lanesG = el("g", { class: "lanes" }, svg);
  rows.forEach((lane, i) => {
    el("rect", { class: "lane", "data-lane": lane, x: 0, y: laneTop(lane), width: WIDTH, height: LANE }, lanesG);
    el("text", { class: "lane-label", x: 4, y: laneTop(lane) + 11 }, lanesG, `lane ${lane}`);
    if (i < laneCount - 1) el("line", { class: "lane-mark", x1: 0, y1: laneTop(lane), x2: WIDTH, y2: laneTop(lane) }, lanesG);
  });
  el("line", { class: "edge", x1: 0, y1: TOP, x2: WIDTH, y2: TOP }, lanesG);
  el("line", { class: "edge", x1: 0, y1: TOP + laneCount * LANE, x2: WIDTH, y2: TOP + laneCount * LANE }, lanesG);

  const axis = el("g", { class: "axes" }, svg);
  const base = TOP + laneCount * LANE;
  for (const t of ticks(x0, x1, 8)) {
    el("line", { x1: sx(t), y1: base, x2: sx(t), y2: base + 4 }, axis);
    el("text", { x: sx(t), y: base + 16, "text-anchor": "middle" }, axis, `${t} m`);
  }

  for (const [role, path] of Object.entries(paths)) {
    if (path.length < 2 || !path.every((p) => rowOf.has(p.lane))) continue;
    const points = path.map((p) => `${sx(p.x)},${laneMid(p.lane)}`).join(" ");
    el("polyline", { class: `predicted ${role}`, "data-role": role, points }, svg);
    path.slice(1).forEach((p) => el("circle", { class: `stage ${role}`, cx: sx(p.x), cy: laneMid(p.lane), r: 3 }, svg));
  }

  let hidden = 0;
  for (const v of vehicles) {
    const length = v.length ?? 5;
    const left = sx(v.x - length);
    const right = sx(v.x);
    if (right < 0 || left > WIDTH || !rowOf.has(v.lane)) {
      hidden += 1;
      continue;
    }
    const g = el("g", { class: `vehicle ${v.role}`, "data-role": v.role, "data-id": v.id }, svg);
    el("rect", { x: left, y: laneMid(v.lane) - 7, width: Math.max(right - left, 2), height: 14, rx: 2 }, g);
    if (v.role !== "background") {
      el("text", { x: (left + right) / 2, y: laneMid(v.lane) - 10, "text-anchor": "middle" }, g, `${v.id} ${v.v.toFixed(1)} m/s`);
    }
  }
  return { hidden, shown: vehicles.length - hidden };
}

// The lanes drawn, lowest first: only those a vehicle or a predicted path is in,
// at most MAX_LANES (the robot's and the human's first, then the nearest to the
// robot's), whatever the numbers: the page draws what it is sent and must not let a
// lane of 10^8 make 10^8 rows.
function laneRows(vehicles, paths) {
  const present = new Set();
  const focus = [];
  for (const v of vehicles) {
    if (!Number.isSafeInteger(v.lane)) continue;
    present.add(v.lane);
    if (v.role !== "background") focus.push(v.lane);
  }
  for (const path of Object.values(paths)) {
    for (const p of path) {
      if (Number.isSafeInteger(p.lane)) {
        present.add(p.lane);
        focus.push(p.lane);
      }
    }
  }
  if (present.size === 0) return [0];
  const centre = focus.length ? focus[0] : [...present].reduce((a, b) => Math.min(a, b));
  const kept = new Set(focus.slice(0, MAX_LANES));
  const others = [...present].filter((lane) => !kept.has(lane));
  others.sort((a, b) => Math.abs(a - centre) - Math.abs(b - centre) || a - b);
  for (const lane of others) {
    if (kept.size >= MAX_LANES) break;
    kept.add(lane);
  }
  return [...kept].sort((a, b) => a - b);
}

// The predicted path of the robot and of the human: the plan's start state, then
// each stage's.
function pathsOf(plan) {
  const paths = { robot: [], human: [] };
  for (const state of [plan.state, ...(plan.predicted ?? [])]) {
    for (const v of state?.vehicles ?? []) {
      if (v.role in paths) paths[v.role].push({ x: v.x, lane: v.lane });
    }
  }
  return paths;
}
