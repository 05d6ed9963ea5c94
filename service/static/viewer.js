// The caging viewer: edit or draw an object, upload it to the API, watch the job, see the strongest cages
// drawn by GET /v1/objects/{id}/render.svg and every cage listed page by page (GET .../maximal-cages and
// .../minimal-cages, pieces=false), click to place finger 1 and see GET /v1/objects/{id}/caging-region,
// hover to read d⁺ / d⁻ from POST /v1/objects/{id}/query. No build step; talks to the real API only.
// Nothing fetches all cages: the picture holds the strongest few, the list a page at a time.
"use strict";

(() => {
  const SVGNS = "http://www.w3.org/2000/svg";
  const POLL_MS = 250;
  const HOVER_MS = 60;
  const CAGE_PAGE = 100; // cages per page of the list
  const LEGEND_PX = 270; // room for the picture's legend (render.svg adds 250 px to the plot's width)
  const $ = (id) => document.getElementById(id);

  const state = {
    examples: [],
    polygons: [], // the object being edited: list of [[x, y], ...]
    holes: null, // per polygon its hole rings (null: none), as in {"polygons", "holes"}
    objectId: null, // set once the analysis is ready and the picture is the server's
    drawing: null, // vertices of the polygon being drawn, or null
    drawView: null, // the view fixed while drawing
    u: null,
    regionSeq: 0,
    hoverSeq: 0,
    hoverTimer: null,
    pollSeq: 0,
    cageSeq: 0, // bumped when the object changes: pages of an older object are dropped
  };

  // --- the API ---------------------------------------------------------------------------------------

  const api = window.cagingApi; // static/api.js

  const postJSON = (path, body) =>
    api(path, { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });

  // --- object editing --------------------------------------------------------------------------------

  function parseObject() {
    const text = $("object-json").value.trim();
    if (!text) return { polygons: [], finger_radius: Number($("finger-radius").value) || 0 };
    const data = JSON.parse(text);
    const polygons = Array.isArray(data) ? data : data.polygons;
    if (!Array.isArray(polygons)) throw new Error('expected a list of polygons or {"polygons": [...]}');
    for (const [i, p] of polygons.entries()) {
      if (!Array.isArray(p) || !p.every((q) => Array.isArray(q) && q.length === 2 && q.every(Number.isFinite))) {
        throw new Error(`polygon ${i}: expected a list of [x, y] pairs of numbers`);
      }
    }
    if (!Array.isArray(data) && data.finger_radius !== undefined) $("finger-radius").value = data.finger_radius;
    const holes = !Array.isArray(data) && Array.isArray(data.holes) ? data.holes : null; // the server validates
    return { polygons, ...(holes ? { holes } : {}), finger_radius: Number($("finger-radius").value) || 0 };
  }

  function writeObject() {
    const rows = state.polygons.map((p) => "  " + JSON.stringify(p));
    const text = "[\n" + rows.join(",\n") + "\n]";
    $("object-json").value = state.holes ? `{"polygons": ${text},\n"holes": ${JSON.stringify(state.holes)}}` : text;
  }

  function objectEdited() {
    try {
      const parsed = parseObject();
      state.polygons = parsed.polygons;
      state.holes = parsed.holes || null;
      $("object-error").textContent = "";
    } catch (e) {
      $("object-error").textContent = e.message;
      return;
    }
    resetAnalysis();
    drawPreview();
  }

  function resetAnalysis() {
    state.objectId = null;
    state.u = null;
    state.pollSeq++;
    state.cageSeq++;
    $("job").hidden = true;
    $("cage-list").textContent = "";
    $("region-info").textContent = "";
    $("readout").textContent = "";
  }

  // --- pictures --------------------------------------------------------------------------------------

  function svgEl(name, attrs = {}, parent = null) {
    const el = document.createElementNS(SVGNS, name);
    for (const [k, v] of Object.entries(attrs)) el.setAttribute(k, v);
    if (parent) parent.appendChild(el);
    return el;
  }

  function ringPath(ring) {
    return "M" + ring.map(([x, y]) => `${x} ${y}`).join("L") + "Z";
  }

  function viewFor(points, size) {
    let [x0, y0, x1, y1] = [0, 0, 10, 10];
    if (points.length) {
      x0 = Math.min(...points.map((p) => p[0]));
      x1 = Math.max(...points.map((p) => p[0]));
      y0 = Math.min(...points.map((p) => p[1]));
      y1 = Math.max(...points.map((p) => p[1]));
    }
    const ext = Math.max(x1 - x0, y1 - y0) || 1;
    const s = (size - 32) / (1.3 * ext);
    return { s, tx: size / 2 - ((x0 + x1) / 2) * s, ty: size / 2 + ((y0 + y1) / 2) * s, size };
  }

  // A client-side picture of the object being edited (same layout as the server's: a y-up world group).
  function drawPreview() {
    const size = 720;
    const view = state.drawView || viewFor(state.polygons.flat(), size);
    const svg = svgEl("svg", { width: size, height: size, viewBox: `0 0 ${size} ${size}`, class: "preview",
      "data-scale": view.s });
    svgEl("rect", { x: 0, y: 0, width: size, height: size, fill: "#ffffff" }, svg);
    const world = svgEl("g", { class: "world", transform: `matrix(${view.s} 0 0 ${-view.s} ${view.tx} ${view.ty})` }, svg);
    const obj = svgEl("g", { id: "object", class: "object" }, world);
    state.polygons.forEach((p, i) =>
      svgEl("path", { class: "polygon", d: ringPath(p) + ((state.holes && state.holes[i]) || []).map(ringPath).join(""),
        "data-polygon": i, "fill-rule": "evenodd", fill: "#9aa3ad", stroke: "#4a525a",
        "stroke-width": 1.2, "vector-effect": "non-scaling-stroke" }, obj));
    if (state.drawing && state.drawing.length) {
      const pts = state.drawing.map(([x, y]) => `${x},${y}`).join(" ");
      svgEl("polyline", { class: "draft", points: pts, "vector-effect": "non-scaling-stroke" }, world);
      for (const [x, y] of state.drawing) svgEl("circle", { class: "draft-vertex", cx: x, cy: y, r: 3.5 / view.s }, world);
    }
    if (!state.polygons.length && !state.drawing) {
      const t = svgEl("text", { x: size / 2, y: size / 2, "text-anchor": "middle", fill: "#868e96" }, svg);
      t.textContent = "Load an example, paste polygons, or draw one";
    }
    mountPicture(svg);
  }

  function mountPicture(svg) {
    const host = $("picture");
    host.replaceChildren(svg);
    const world = svg.querySelector("g.world");
    const regionLayer = svgEl("g", { id: "viewer-region" });
    world.insertBefore(regionLayer, world.querySelector("#object"));
    svgEl("g", { id: "viewer-overlay" }, world);
    svg.addEventListener("click", onClick);
    svg.addEventListener("mousemove", onMove);
    svg.addEventListener("mouseleave", () => clearHover());
    document.dispatchEvent(new CustomEvent("caging:picture", { detail: { svg, objectId: state.objectId } })); // paths.js
  }

  function worldPoint(event) {
    const svg = $("picture").querySelector("svg");
    const world = svg && svg.querySelector("g.world");
    if (!world) return null;
    const pt = svg.createSVGPoint();
    pt.x = event.clientX;
    pt.y = event.clientY;
    const p = pt.matrixTransform(world.getScreenCTM().inverse());
    return [p.x, p.y];
  }

  function pxPerUnit() {
    const svg = $("picture").querySelector("svg");
    return Number(svg && svg.getAttribute("data-scale")) || 1;
  }

  // --- drawing ---------------------------------------------------------------------------------------

  function toggleDraw() {
    if (state.drawing) return finishPolygon();
    resetAnalysis();
    state.drawing = [];
    state.drawView = viewFor(state.polygons.flat(), 720);
    $("draw").classList.add("active");
    $("draw").textContent = "Finish polygon";
    drawPreview();
  }

  function finishPolygon() {
    const pts = state.drawing || [];
    state.drawing = null;
    state.drawView = null;
    $("draw").classList.remove("active");
    $("draw").textContent = "Draw polygon";
    if (pts.length >= 3) {
      state.polygons.push(pts);
      if (state.holes) state.holes.push([]);
      writeObject();
    } else if (pts.length) {
      $("object-error").textContent = "a polygon needs at least 3 vertices";
    }
    drawPreview();
  }

  function addVertex(p) {
    const d = state.drawing;
    const round = (x) => Number(x.toPrecision(6));
    if (d.length >= 3) {
      const s = pxPerUnit();
      if (Math.hypot(p[0] - d[0][0], p[1] - d[0][1]) * s < 8) return finishPolygon();
    }
    d.push([round(p[0]), round(p[1])]);
    drawPreview();
  }

  // --- analysis --------------------------------------------------------------------------------------

  async function upload() {
    let obj;
    try {
      if (state.drawing) finishPolygon();
      obj = parseObject();
      if (!obj.polygons.length) throw new Error("nothing to analyze: load, paste or draw a polygon first");
    } catch (e) {
      $("object-error").textContent = e.message;
      return;
    }
    $("object-error").textContent = "";
    resetAnalysis();
    const seq = ++state.pollSeq;
    $("job").hidden = false;
    setJob(0, "uploading", "uploading…");
    let id;
    try {
      const body = await (await postJSON("/v1/objects", obj)).json();
      id = body.object_id;
    } catch (e) {
      setJob(0, "failed", `upload failed: ${e.message}`);
      return;
    }
    for (;;) {
      if (seq !== state.pollSeq) return; // superseded
      let st;
      try {
        st = await (await api(`/v1/objects/${id}`)).json();
      } catch (e) {
        setJob(0, "failed", `status failed: ${e.message}`);
        return;
      }
      if (st.status === "ready") break; // "ready" is set once the picture is shown
      const stage = st.stage ? ` (${st.stage})` : "";
      setJob(st.progress, st.status, `${st.status}${stage}`);
      if (st.status === "failed") {
        setJob(st.progress, "failed", `failed: ${st.error || "unknown error"}`);
        return;
      }
      await new Promise((r) => setTimeout(r, POLL_MS));
    }
    await showAnalysis(id);
  }

  // status: uploading, queued, running, drawing, ready (the picture is shown) or failed
  function setJob(fraction, status, text) {
    $("progress").value = fraction;
    const el = $("job-status");
    el.textContent = text;
    el.classList.toggle("error", status === "failed");
    el.dataset.status = status;
  }

  // The server's picture of object ``id`` with the strongest ``#top`` cages of each kind, mounted.
  async function drawPicture(id) {
    // the width is the longer side of the plot: fit it to the stage both ways (plus the legend)
    const stage = $("stage");
    const width = Math.round(Math.max(400, Math.min(1600, stage.clientWidth - LEGEND_PX, stage.clientHeight - 24)));
    const top = $("top").value;
    const text = await (await api(`/v1/objects/${id}/render.svg?width=${width}&top=${top}`)).text();
    const doc = new DOMParser().parseFromString(text, "image/svg+xml");
    const svg = document.importNode(doc.documentElement, true);
    mountPicture(svg);
    return svg;
  }

  async function showAnalysis(id) {
    setJob(1, "drawing", "analysed: drawing the cages…");
    state.objectId = id; // before the picture is mounted: its "caging:picture" event names the object
    let svg;
    try {
      svg = await drawPicture(id);
    } catch (e) {
      setJob(1, "failed", `picture failed: ${e.message}`);
      return;
    }
    let totals;
    try {
      totals = await listCages(id);
    } catch (e) {
      setJob(1, "failed", `cage list failed: ${e.message}`);
      return;
    }
    const shown = (kind) => Number(svg.getAttribute(`data-${kind}-shown`) || 0);
    setJob(1, "ready", `ready: ${totals.maximal} maximal, ${totals.minimal} minimal cages` +
      (shown("maximal") < totals.maximal || shown("minimal") < totals.minimal
        ? ` (the ${svg.getAttribute("data-top")} strongest of each drawn)` : ""));
  }

  // Another number of cages drawn: the picture again (and the region of finger 1, if placed), the list kept.
  async function changeTop() {
    const id = state.objectId;
    if (!id) return;
    try {
      await drawPicture(id);
    } catch (e) {
      setJob(1, "failed", `picture failed: ${e.message}`);
      return;
    }
    if (id !== state.objectId) return;
    for (const row of $("cage-list").querySelectorAll(".cage-rows div")) {
      row.classList.toggle("drawn", !!drawnCage(row.className.split(" ")[0], row.dataset.cageId));
    }
    if (state.u) placeU(state.u);
  }

  const drawnCage = (kind, id) => $("picture").querySelector(`#${kind}-cage-${id}`);

  // --- the cage list: a page at a time from the API ---------------------------------------------------

  const KINDS = [["maximal", "d_plus", "d⁺"], ["minimal", "d_minus", "d⁻"]];

  // One block per kind (its total, its rows, a button for the next page); resolves to the totals.
  async function listCages(id) {
    const seq = state.cageSeq;
    const list = $("cage-list");
    list.textContent = "";
    const blocks = KINDS.map(([kind, key, sym]) => {
      const block = document.createElement("div");
      block.className = "cage-kind";
      block.dataset.kind = kind;
      const head = document.createElement("div");
      head.className = "cage-head";
      const rows = document.createElement("div");
      rows.className = "cage-rows";
      const more = document.createElement("button");
      more.type = "button";
      more.className = "cage-more";
      more.hidden = true;
      block.append(head, rows, more);
      list.appendChild(block);
      return { kind, key, sym, block, head, rows, more, cursor: null, total: 0, loaded: 0 };
    });
    for (const b of blocks) {
      b.more.addEventListener("click", () => cagePage(id, b, seq).catch((e) => {
        b.head.textContent = `${b.kind} cages: ${e.message}`;
      }));
    }
    await Promise.all(blocks.map((b) => cagePage(id, b, seq)));
    return Object.fromEntries(blocks.map((b) => [b.kind, b.total]));
  }

  async function cagePage(id, b, seq) {
    const params = new URLSearchParams({ limit: CAGE_PAGE, pieces: "false" });
    if (b.cursor) params.set("cursor", b.cursor);
    b.more.disabled = true;
    const page = await (await api(`/v1/objects/${id}/${b.kind}-cages?${params}`)).json();
    if (seq !== state.cageSeq) return; // another object since
    const frag = document.createDocumentFragment();
    for (const c of page.cages) frag.appendChild(cageRow(b, c));
    b.rows.appendChild(frag);
    b.total = page.total;
    b.loaded += page.cages.length;
    b.cursor = page.next_cursor;
    b.block.dataset.total = page.total;
    b.block.dataset.loaded = b.loaded;
    b.head.textContent = `${b.kind} cages: ${page.total}` + (page.total ? ` (${b.loaded} listed, strongest first)` : "");
    b.more.hidden = !page.has_more;
    b.more.disabled = false;
    b.more.textContent = `Show ${Math.min(CAGE_PAGE, page.total - b.loaded)} more ${b.kind} cages`;
  }

  // A row of the list; hovering it highlights the cage's grasp (drawn by the overlay when the picture does
  // not show that cage).
  function cageRow(b, c) {
    const row = document.createElement("div");
    row.className = b.kind;
    row.dataset.cageId = c.cage_id;
    if (drawnCage(b.kind, c.cage_id)) row.classList.add("drawn");
    const [u, v] = [c.grasp.u, c.grasp.v].map((p) => p.map(fmt).join(", "));
    row.textContent = `${c.cage_id}: ${b.sym} = ${fmt(c[b.key])}, margin ${fmt(c.margin)}, grasp (${u}) – (${v})`;
    row.addEventListener("mouseenter", () => {
      const drawn = drawnCage(b.kind, c.cage_id);
      if (drawn) return drawn.classList.add("highlight");
      const overlay = $("viewer-overlay");
      if (!overlay) return;
      const g = svgEl("g", { class: `cage-hover ${b.kind}-hover`, "data-cage-id": c.cage_id }, overlay);
      const [p, q] = [c.grasp.u, c.grasp.v];
      svgEl("line", { x1: p[0], y1: p[1], x2: q[0], y2: q[1], "vector-effect": "non-scaling-stroke" }, g);
      for (const [x, y] of [p, q]) svgEl("circle", { cx: x, cy: y, r: 4 / pxPerUnit() }, g);
    });
    row.addEventListener("mouseleave", () => {
      const drawn = drawnCage(b.kind, c.cage_id);
      if (drawn) drawn.classList.remove("highlight");
      const overlay = $("viewer-overlay");
      if (overlay) overlay.querySelectorAll(".cage-hover").forEach((el) => el.remove());
    });
    return row;
  }

  // --- the caging region of finger 2 ----------------------------------------------------------------

  async function placeU(u) {
    state.u = u;
    const seq = ++state.regionSeq;
    const layer = $("viewer-region");
    layer.classList.add("region-loading");
    $("region-info").textContent = `finger 1 at (${fmt(u[0])}, ${fmt(u[1])}): computing…`;
    $("region-info").dataset.state = "loading";
    const res = $("resolution").value;
    let region;
    try {
      const r = await api(`/v1/objects/${state.objectId}/caging-region?u=${u[0]},${u[1]}&resolution=${res}&raster=false`);
      region = await r.json();
    } catch (e) {
      if (seq === state.regionSeq) {
        state.u = null;
        layer.classList.remove("region-loading");
        layer.replaceChildren();
        $("viewer-overlay").replaceChildren();
        $("region-info").textContent = `finger 1 at (${fmt(u[0])}, ${fmt(u[1])}): ${e.message}`;
        $("region-info").dataset.state = "error";
      }
      return;
    }
    if (seq !== state.regionSeq) return;
    drawRegion(region);
  }

  function drawRegion(region) {
    const layer = $("viewer-region");
    layer.classList.remove("region-loading");
    layer.replaceChildren();
    const exact = region.exact_squeeze !== null && region.exact_squeeze !== undefined;
    const squeeze = exact ? region.exact_squeeze : region.squeeze;
    for (const [kind, pieces, key, sym] of [["squeeze", squeeze, "d_plus", "d⁺"], ["stretch", region.stretch, "d_minus", "d⁻"]]) {
      for (const p of pieces) {
        const d = p.polygons.map((poly) => poly.map(ringPath).join("")).join("");
        const path = svgEl("path", { class: `region ${kind}-region`, d, "fill-rule": "evenodd",
          "data-value": p[key] }, layer);
        svgEl("title", {}, path).textContent = `${kind}-caged with u: ${sym} = ${fmt(p[key])}`;
      }
    }
    const overlay = $("viewer-overlay");
    overlay.querySelectorAll(".first-finger").forEach((el) => el.remove());
    svgEl("circle", { class: "first-finger", id: "finger-u", cx: region.u[0], cy: region.u[1], r: 6 / pxPerUnit() }, overlay);
    $("picture").querySelector("svg").classList.add("has-region");
    const c = region.counts;
    const g = region.grid;
    $("region-info").textContent =
      `finger 1 at (${fmt(region.u[0])}, ${fmt(region.u[1])})\n` +
      `squeeze region: ${squeeze.length} part(s)${exact ? " (exact)" : " (raster)"}, ${c.squeeze_caged} raster points\n` +
      `stretch region: ${region.stretch.length} part(s), ${c.stretch_caged} raster points\n` +
      `raster ${g.nx}×${g.ny}, cell ${fmt(g.cell)}`;
    $("region-info").dataset.state = "ready";
  }

  // --- hover: exact d⁺ / d⁻ for (u, v) ---------------------------------------------------------------

  function clearHover() {
    clearTimeout(state.hoverTimer);
    state.hoverSeq++;
    const overlay = $("viewer-overlay");
    if (overlay) overlay.querySelectorAll(".hover-finger").forEach((el) => el.remove());
  }

  function onMove(event) {
    const p = worldPoint(event);
    if (!p) return;
    if (!state.objectId || !state.u) {
      $("readout").textContent = `(${fmt(p[0])}, ${fmt(p[1])})`;
      return;
    }
    clearTimeout(state.hoverTimer);
    state.hoverTimer = setTimeout(() => hover(p), HOVER_MS);
  }

  async function hover(v) {
    const seq = ++state.hoverSeq;
    const u = state.u;
    let r;
    try {
      const body = await (await postJSON(`/v1/objects/${state.objectId}/queries`, { configurations: [[u, v]] })).json();
      r = body.results[0];
    } catch (e) {
      if (seq === state.hoverSeq) $("readout").textContent = `query failed: ${e.message}`;
      return;
    }
    if (seq !== state.hoverSeq) return;
    const overlay = $("viewer-overlay");
    overlay.querySelectorAll(".hover-finger").forEach((el) => el.remove());
    svgEl("line", { class: "hover-finger", x1: u[0], y1: u[1], x2: v[0], y2: v[1], "stroke-dasharray": "3 3",
      "vector-effect": "non-scaling-stroke" }, overlay);
    svgEl("circle", { class: "hover-finger", cx: v[0], cy: v[1], r: 4 / pxPerUnit(), "vector-effect": "non-scaling-stroke" }, overlay);
    const verdict = r.in_collision ? "in collision" : r.trapped ? "trapped (a finger in a hole): squeeze- and stretch-caged"
      : [r.squeeze_caged ? "squeeze-caged" : "", r.stretch_caged ? "stretch-caged" : ""].filter(Boolean).join(", ") || "not caged";
    $("readout").textContent =
      `v = (${fmt(v[0])}, ${fmt(v[1])})   w = ${fmt(r.separation)}\n` +
      `d⁺ = ${fmt(r.d_plus)}   d⁻ = ${fmt(r.d_minus)}\n${verdict}`;
    Object.assign($("readout").dataset, { v: `${v[0]},${v[1]}`, dPlus: r.d_plus ?? "", dMinus: r.d_minus ?? "" });
  }

  // --- events ----------------------------------------------------------------------------------------

  function onClick(event) {
    const p = worldPoint(event);
    if (!p) return;
    if (state.drawing) addVertex(p);
    else if (state.objectId) placeU(p);
  }

  function fmt(x) {
    if (x === null || x === undefined) return "—";
    if (!Number.isFinite(x)) return x > 0 ? "∞" : String(x);
    return Number(x.toPrecision(5)).toString();
  }

  async function loadExamples() {
    try {
      state.examples = await (await fetch("static/examples.json")).json();
    } catch (_) {
      state.examples = [];
    }
    const sel = $("example");
    for (const [i, ex] of state.examples.entries()) {
      const opt = document.createElement("option");
      opt.value = i;
      opt.textContent = ex.label;
      sel.appendChild(opt);
    }
  }

  function loadExample() {
    const ex = state.examples[Number($("example").value)];
    if (!ex) return;
    state.polygons = ex.polygons.map((p) => p.map((q) => q.slice()));
    state.holes = ex.holes ? ex.holes.map((rs) => rs.map((r) => r.map((q) => q.slice()))) : null;
    writeObject();
    objectEdited();
  }

  function init() {
    const saved = window.localStorage.getItem("caging-api-key");
    if (saved) $("api-key").value = saved;
    $("api-key").addEventListener("change", () => window.localStorage.setItem("caging-api-key", $("api-key").value));
    $("load-example").addEventListener("click", loadExample);
    $("object-json").addEventListener("input", objectEdited);
    $("finger-radius").addEventListener("input", () => {
      resetAnalysis();
      drawPreview();
    });
    $("draw").addEventListener("click", toggleDraw);
    $("clear").addEventListener("click", () => {
      state.polygons = [];
      state.holes = null;
      state.drawing = null;
      $("object-json").value = "";
      objectEdited();
    });
    $("upload").addEventListener("click", upload);
    $("resolution").addEventListener("change", () => state.objectId && state.u && placeU(state.u));
    $("top").addEventListener("change", changeTop);
    document.addEventListener("keydown", (e) => {
      if (!state.drawing || e.target === $("object-json")) return;
      if (e.key === "Enter") finishPolygon();
      if (e.key === "Escape") {
        state.drawing = [];
        finishPolygon();
      }
    });
    drawPreview();
    loadExamples();
  }

  init();
})();
