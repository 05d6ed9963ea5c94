// Paths in the caging viewer: click waypoints to draw a motion of both fingers and see, from the exact check of
// POST /v1/objects/{id}/paths, where it stays caged and where it breaks. Waypoints are clicked in pairs
// (finger 1 at u, then finger 2 at v); between consecutive waypoints both fingers move linearly together.
// The part of the path that stays in the start's cage is drawn as caged, the rest as broken from the first
// violation on (its point is marked, its reason and the least margin are listed). A module of its own beside
// viewer.js: it learns the object and its picture from the "caging:picture" event viewer.js dispatches.
"use strict";

(() => {
  const SVGNS = "http://www.w3.org/2000/svg";
  const $ = (id) => document.getElementById(id);
  const state = { objectId: null, svg: null, drawing: false, points: [], seq: 0 };

  function svgEl(name, attrs, parent) {
    const el = document.createElementNS(SVGNS, name);
    for (const [k, v] of Object.entries(attrs)) el.setAttribute(k, String(v));
    if (parent) parent.appendChild(el);
    return el;
  }

  function worldPoint(event) {
    const world = state.svg && state.svg.querySelector("g.world");
    if (!world) return null;
    const pt = state.svg.createSVGPoint();
    pt.x = event.clientX;
    pt.y = event.clientY;
    const p = pt.matrixTransform(world.getScreenCTM().inverse());
    return [p.x, p.y];
  }

  function pxPerUnit() {
    return Number(state.svg && state.svg.getAttribute("data-scale")) || 1;
  }

  function fmt(x) {
    return x === null || x === undefined ? "—" : Number(x.toPrecision(4)).toString();
  }

  /** The waypoints [[u, v], ...] of the clicked points (a trailing u without its v is left out). */
  function waypoints() {
    const out = [];
    for (let i = 0; i + 1 < state.points.length; i += 2) out.push([state.points[i], state.points[i + 1]]);
    return out;
  }

  function layer() {
    const world = state.svg && state.svg.querySelector("g.world");
    if (!world) return null;
    let g = world.querySelector("#viewer-path");
    if (!g) g = svgEl("g", { id: "viewer-path" }, world);
    return g;
  }

  const lerp = (a, b, t) => [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];

  /** Draw both fingers' tracks; with a verdict, caged up to its first violation and broken after it. */
  function draw(verdict) {
    const g = layer();
    if (!g) return;
    g.replaceChildren();
    const w = 2.5 / pxPerUnit();
    const W = waypoints();
    const broken = verdict && verdict.first_violation;
    const stop = broken ? [broken.segment, broken.t] : [Infinity, 0];
    for (let f = 0; f < 2; f++) {
      for (let k = 0; k + 1 < W.length; k++) {
        const a = W[k][f];
        const b = W[k + 1][f];
        const pieces =
          !verdict ? [["path-pending", a, b]]
          : k < stop[0] ? [["path-caged", a, b]]
          : k > stop[0] ? [["path-broken", a, b]]
          : [["path-caged", a, lerp(a, b, stop[1])], ["path-broken", lerp(a, b, stop[1]), b]];
        for (const [cls, p, q] of pieces) {
          svgEl("line", { class: cls, "data-finger": f + 1, "data-segment": k, x1: p[0], y1: p[1], x2: q[0], y2: q[1],
                          "stroke-width": w }, g);
        }
      }
    }
    state.points.forEach((p, i) => {
      svgEl("circle", { class: `path-waypoint finger-${(i % 2) + 1}`, cx: p[0], cy: p[1], r: 2 * w }, g);
    });
    if (broken) {
      for (const p of [broken.u, broken.v]) {
        svgEl("circle", { class: "path-violation", cx: p[0], cy: p[1], r: 3.5 * w, "stroke-width": w }, g);
      }
    }
  }

  function info(text, data) {
    const el = $("path-info");
    el.textContent = text;
    for (const k of Object.keys(el.dataset)) delete el.dataset[k];
    Object.assign(el.dataset, data);
  }

  async function check() {
    const W = waypoints();
    if (!state.objectId || W.length === 0) return;
    const problem = $("path-problem").value;
    const seq = ++state.seq;
    info("checking…", { state: "loading" });
    const headers = { "Content-Type": "application/json", Accept: "application/json" };
    let body;
    try {
      const r = await window.cagingApi(`/v1/objects/${state.objectId}/paths`, {
        method: "POST", headers, body: JSON.stringify({ paths: [W] }),
      }); // static/api.js
      body = await r.json();
    } catch (e) {
      if (seq === state.seq) info(`path check failed: ${e.message}`, { state: "error" });
      return;
    }
    if (seq !== state.seq) return;
    const result = body.results[0];
    const v = result[problem];
    draw(v);
    const cage = problem === "squeeze" ? v.maximal_cage_id : v.minimal_cage_id;
    const fv = v.first_violation;
    const text = v.caged_throughout
      ? `caged throughout in ${problem} cage ${cage}; least margin ${fmt(v.min_margin)}`
        + (v.min_margin_at ? ` (segment ${v.min_margin_at.segment}, t = ${fmt(v.min_margin_at.t)})` : "")
      : `breaks at segment ${fv.segment}, t = ${fmt(fv.t)}: ${fv.reason}`
        + (cage !== null ? ` (left ${problem} cage ${cage}; margin before ${fmt(v.min_margin)})` : "");
    info(`${text}${result.collision_free ? "" : " · the motion collides"}`, {
      state: "ready",
      caged: String(v.caged_throughout),
      collisionFree: String(result.collision_free),
      segment: fv ? String(fv.segment) : "",
      reason: fv ? fv.reason : "",
    });
  }

  function setDrawing(on) {
    state.drawing = on;
    $("path-draw").textContent = on ? "Stop drawing" : "Draw path";
    $("path-draw").setAttribute("aria-pressed", String(on));
  }

  function clear() {
    state.points = [];
    state.seq++;
    draw(null);
    info("", {});
  }

  function onClick(event) {
    if (!state.drawing || !state.objectId) return;
    const p = worldPoint(event);
    if (!p) return;
    event.stopPropagation(); // in path mode a click is a waypoint, not finger 1 of the caging region
    state.points.push(p);
    draw(null);
    if (state.points.length % 2 === 0) check();
    else info(`waypoint ${state.points.length >> 1}: now click finger 2 (v)`, { state: "waiting" });
  }

  function init() {
    $("path-draw").addEventListener("click", () => setDrawing(!state.drawing));
    $("path-clear").addEventListener("click", clear);
    $("path-problem").addEventListener("change", check);
    $("picture").addEventListener("click", onClick, true); // capture: before the viewer's own click
    document.addEventListener("caging:picture", (e) => {
      state.svg = e.detail.svg;
      if (state.objectId !== e.detail.objectId) state.points = [];
      state.objectId = e.detail.objectId;
      $("path-draw").disabled = !state.objectId;
      if (!state.objectId) setDrawing(false);
      draw(null);
      if (state.points.length >= 2) check();
    });
  }

  init();
})();
