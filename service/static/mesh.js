// The 3D caging viewer: upload a mesh to the API, watch the job, show GET /v1/objects/{id}/scene.glb (the mesh and
// the strongest cages' grasps, labelled with d⁺ from the nodes' extras), click on the mesh (or a cage) to place
// finger 1 and show GET /v1/objects/{id}/caging-region (JSON: the exact region's cells and its mesh) as a
// translucent mesh. three.js is served by the service itself (static/vendor/three); no build step, no CDN.
import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";

const POLL_MS = 250;
const CLICK_PX = 4; // a pointer that moves farther between down and up is a drag (the orbit controls)
const OFFSET_REL = 2e-3; // finger 1 is placed this fraction of the mesh diagonal off the surface clicked
const FILE_TYPES = {
  stl: "model/stl", obj: "model/obj", ply: "model/x-ply", glb: "model/gltf-binary", gltf: "model/gltf+json",
  json: "application/json",
};
const $ = (id) => document.getElementById(id);

const state = {
  examples: [],
  body: null, // the upload: {data, type}
  objectId: null,
  diagonal: 1,
  cages: [], // {cage_id, d_plus, margin, separation, u, v, mid} from the scene's extras
  region: null,
  u: null,
  pollSeq: 0,
  regionSeq: 0,
};

// --- the API -------------------------------------------------------------------------------------------

const api = window.cagingApi; // static/api.js, a classic script run before this module

// --- the 3D stage --------------------------------------------------------------------------------------

const stage = $("stage3d");
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio || 1);
stage.insertBefore(renderer.domElement, $("labels"));
const scene = new THREE.Scene();
scene.background = new THREE.Color(0xf4f6f8);
const camera = new THREE.PerspectiveCamera(40, 1, 0.01, 1000);
camera.position.set(4, -6, 4);
camera.up.set(0, 0, 1);
const controls = new OrbitControls(camera, renderer.domElement);
scene.add(new THREE.HemisphereLight(0xffffff, 0x8090a0, 2.2));
const sun = new THREE.DirectionalLight(0xffffff, 1.4);
sun.position.set(3, -2, 5);
scene.add(sun);
const world = new THREE.Group(); // the server's scene
const overlay = new THREE.Group(); // finger 1 and the caging region
scene.add(world, overlay);
let objectMesh = null;

function resize() {
  const w = stage.clientWidth || 1;
  const h = stage.clientHeight || 1;
  renderer.setSize(w, h, false);
  camera.aspect = w / h;
  camera.updateProjectionMatrix();
}
window.addEventListener("resize", resize);
resize();

function frame() {
  controls.update();
  renderer.render(scene, camera);
  placeLabels();
  requestAnimationFrame(frame);
}
requestAnimationFrame(frame);

// Page coordinates of a world point (also used by the browser test to click on the mesh).
function project(p) {
  const v = new THREE.Vector3(p[0], p[1], p[2]).project(camera);
  const rect = renderer.domElement.getBoundingClientRect();
  return [rect.left + ((v.x + 1) / 2) * rect.width, rect.top + ((1 - v.y) / 2) * rect.height, v.z];
}

function placeLabels() {
  const rect = stage.getBoundingClientRect();
  for (const el of $("labels").children) {
    const c = state.cages[Number(el.dataset.index)];
    if (!c) continue;
    const [x, y, z] = project(c.mid);
    el.style.left = `${x - rect.left}px`;
    el.style.top = `${y - rect.top}px`;
    el.classList.toggle("behind", z > 1);
  }
}

function clearGroup(group) {
  for (const child of [...group.children]) {
    group.remove(child);
    child.traverse((o) => {
      if (o.geometry) o.geometry.dispose();
      if (o.material) o.material.dispose();
    });
  }
}

function fitCamera(box) {
  const centre = box.getCenter(new THREE.Vector3());
  const size = box.getSize(new THREE.Vector3()).length() || 1;
  state.diagonal = size;
  controls.target.copy(centre);
  camera.near = size / 100;
  camera.far = size * 100;
  camera.position.copy(centre).add(new THREE.Vector3(0.9, -1.3, 0.9).multiplyScalar(size));
  camera.updateProjectionMatrix();
  controls.update();
}

function sphere(p, radius, color) {
  const m = new THREE.Mesh(new THREE.SphereGeometry(radius, 16, 12), new THREE.MeshStandardMaterial({ color }));
  m.position.set(p[0], p[1], p[2]);
  return m;
}

// --- the mesh, the job and the scene ------------------------------------------------------------------

function setBody(data, type, note) {
  state.body = { data, type };
  $("mesh-note").textContent = note || "";
  $("object-error").textContent = "";
}

function fileType(name) {
  const ext = name.toLowerCase().split(".").pop();
  return FILE_TYPES[ext] || null;
}

async function loadExamples() {
  state.examples = await (await fetch("static/mesh-examples.json")).json();
  const select = $("example");
  for (const [i, ex] of state.examples.entries()) {
    const opt = document.createElement("option");
    opt.value = String(i);
    opt.textContent = ex.name;
    select.appendChild(opt);
  }
}

function loadExample() {
  const ex = state.examples[Number($("example").value)];
  if (!ex) return;
  const doc = { mesh: ex.mesh, finger_radius: ex.finger_radius };
  $("mesh-json").value = JSON.stringify(doc);
  setBody(JSON.stringify(doc), "application/json", `${ex.name}: ${ex.note}`);
}

async function loadFile() {
  const file = $("mesh-file").files[0];
  if (!file) return;
  const type = fileType(file.name);
  if (!type) {
    $("object-error").textContent = `${file.name}: not an .stl, .obj, .ply, .glb, .gltf or .json file`;
    return;
  }
  setBody(await file.arrayBuffer(), type, `${file.name} (${file.size} bytes)`);
}

function resetAnalysis() {
  state.objectId = null;
  state.cages = [];
  state.pollSeq++;
  clearGroup(world);
  clearGroup(overlay);
  objectMesh = null;
  $("labels").replaceChildren();
  $("cage-list").textContent = "";
  $("region-info").textContent = "";
  delete $("region-info").dataset.state;
}

async function upload() {
  let body = state.body;
  const text = $("mesh-json").value.trim();
  if (text && (!body || body.type === "application/json")) body = { data: text, type: "application/json" };
  if (!body) {
    $("object-error").textContent = "load an example, pick a file, or paste a mesh first";
    return;
  }
  resetAnalysis();
  const seq = state.pollSeq;
  $("job").hidden = false;
  setStatus("uploading", 0);
  try {
    const r = await api("/v1/objects", { method: "POST", headers: { "Content-Type": body.type }, body: body.data });
    const accepted = await r.json();
    await poll(accepted.object_id, seq);
  } catch (e) {
    setStatus("failed", 0, e.message);
  }
}

function setStatus(status, progress, text) {
  const el = $("job-status");
  el.dataset.status = status;
  el.textContent = text || status;
  $("progress").value = progress;
}

async function poll(objectId, seq) {
  while (seq === state.pollSeq) {
    const s = await (await api(`/v1/objects/${objectId}`)).json();
    if (s.status === "ready") {
      setStatus("ready", 1, `ready: ${s.n_faces} faces, ${s.counts.maximal_cages} maximal cages`);
      await showScene(objectId, s);
      return;
    }
    if (s.status === "failed") {
      setStatus("failed", s.progress, `failed: ${s.error}`);
      return;
    }
    setStatus(s.status, s.progress, `${s.status}: ${s.stage || ""} ${Math.round(100 * s.progress)}%`);
    await new Promise((resolve) => setTimeout(resolve, POLL_MS));
  }
}

async function showScene(objectId, status) {
  const top = Math.max(0, Math.min(100, Number($("top").value) || 0));
  const data = await (await api(`/v1/objects/${objectId}/scene.glb?top=${top}`)).arrayBuffer();
  const gltf = await new GLTFLoader().parseAsync(data, "");
  state.objectId = objectId;
  state.status = status;
  state.cages = [];
  const fingers = [];
  gltf.scene.traverse((o) => {
    if (o.userData.kind === "object") objectMesh = o;
    if (o.userData.kind === "grasp") {
      const d = o.userData;
      const mid = d.u.map((x, k) => (x + d.v[k]) / 2);
      state.cages.push({ ...d, mid });
      o.material = new THREE.LineBasicMaterial({ color: 0xe67814, depthTest: false });
      o.renderOrder = 3;
    }
    if (o.isPoints) fingers.push(o);
  });
  world.add(gltf.scene);
  if (objectMesh) {
    // translucent: grasps and regions often lie in pockets and between bodies
    objectMesh.material = new THREE.MeshStandardMaterial({
      color: 0xb8bcc8, roughness: 0.8, metalness: 0.0, transparent: true, opacity: 0.55, depthWrite: false,
      side: THREE.DoubleSide,
    });
    objectMesh.renderOrder = 1;
    fitCamera(new THREE.Box3().setFromObject(objectMesh));
  }
  const r = state.diagonal / 120;
  for (const c of state.cages) {
    world.add(sphere(c.u, r, 0xdc1e1e), sphere(c.v, r, 0x1e3cdc));
  }
  for (const p of fingers) p.visible = false; // drawn as spheres
  state.cages.sort((a, b) => a.cage_id - b.cage_id);
  drawCageList();
}

function drawCageList() {
  const list = $("cage-list");
  const labels = $("labels");
  list.replaceChildren();
  labels.replaceChildren();
  for (const [i, c] of state.cages.entries()) {
    const row = document.createElement("div");
    row.className = "maximal";
    row.dataset.cageId = c.cage_id;
    row.textContent = `#${c.cage_id}  d⁺ = ${c.d_plus.toFixed(4)}  margin ${c.margin.toFixed(4)}  w ${c.separation.toFixed(4)}`;
    row.addEventListener("click", () => placeFinger(c.u, row));
    list.appendChild(row);
    const label = document.createElement("div");
    label.className = "cage-label";
    label.dataset.index = i;
    label.dataset.cageId = c.cage_id;
    label.dataset.dPlus = c.d_plus;
    label.dataset.u = c.u.join(",");
    label.dataset.v = c.v.join(",");
    label.textContent = `d⁺ = ${c.d_plus.toFixed(4)}`;
    labels.appendChild(label);
  }
  const total = state.status ? state.status.counts.maximal_cages : state.cages.length;
  if (!state.cages.length) list.textContent = total ? "" : "no maximal cages";
  else if (total > state.cages.length) {
    const more = document.createElement("p");
    more.className = "hint";
    more.textContent = `the ${state.cages.length} strongest of ${total}`;
    list.appendChild(more);
  }
}

// --- finger 1 and the caging region -------------------------------------------------------------------

let down = null;
renderer.domElement.addEventListener("pointerdown", (e) => (down = [e.clientX, e.clientY]));
renderer.domElement.addEventListener("pointerup", (e) => {
  if (!down || Math.hypot(e.clientX - down[0], e.clientY - down[1]) > CLICK_PX) return;
  down = null;
  onClick(e);
});

function onClick(event) {
  if (!objectMesh || !state.objectId) return;
  const rect = renderer.domElement.getBoundingClientRect();
  const ndc = new THREE.Vector2(
    ((event.clientX - rect.left) / rect.width) * 2 - 1,
    -((event.clientY - rect.top) / rect.height) * 2 + 1,
  );
  const ray = new THREE.Raycaster();
  ray.setFromCamera(ndc, camera);
  const hit = ray.intersectObject(objectMesh, false)[0];
  if (!hit) return;
  const normal = hit.face.normal.clone().transformDirection(objectMesh.matrixWorld);
  if (normal.dot(ray.ray.direction) > 0) normal.negate(); // towards the viewer: the side that was clicked
  const u = hit.point.clone().addScaledVector(normal, OFFSET_REL * state.diagonal);
  placeFinger([u.x, u.y, u.z], null);
}

async function placeFinger(u, row) {
  for (const el of $("cage-list").children) el.classList.toggle("selected", el === row);
  state.u = u;
  const seq = ++state.regionSeq;
  const info = $("region-info");
  info.dataset.state = "loading";
  info.dataset.u = u.join(",");
  info.textContent = `u = (${u.map((x) => x.toFixed(4)).join(", ")}): computing the caging region…`;
  clearGroup(overlay);
  overlay.add(sphere(u, state.diagonal / 90, 0xe67700));
  try {
    const q = encodeURIComponent(u.join(","));
    const r = await api(`/v1/objects/${state.objectId}/caging-region?u=${q}`, {
      headers: { Accept: "application/json" },
    });
    const region = await r.json();
    if (seq !== state.regionSeq) return;
    showRegion(region);
  } catch (e) {
    if (seq !== state.regionSeq) return;
    info.dataset.state = "error";
    info.textContent = e.message;
  }
}

function showRegion(region) {
  state.region = region;
  const info = $("region-info");
  const { vertices, faces } = region.mesh;
  if (faces.length) {
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute("position", new THREE.Float32BufferAttribute(vertices.flat(), 3));
    geometry.setIndex(faces.flat());
    geometry.computeVertexNormals();
    const material = new THREE.MeshStandardMaterial({
      color: 0x1c7ed6, transparent: true, opacity: 0.45, depthWrite: false, side: THREE.DoubleSide,
    });
    const mesh = new THREE.Mesh(geometry, material);
    mesh.name = "caging region";
    mesh.renderOrder = 2;
    overlay.add(mesh);
  }
  const cages = [...new Set(region.cells.map((c) => c.cage_id))].sort((a, b) => a - b);
  const dplus = [...new Set(region.cells.map((c) => c.d_plus.toFixed(4)))];
  info.dataset.cells = region.cells.length;
  info.dataset.faces = faces.length;
  info.dataset.cageIds = cages.join(",");
  info.dataset.state = "ready";
  info.textContent = faces.length
    ? `u = (${region.u.map((x) => x.toFixed(4)).join(", ")}): finger 2 cages the object in ${region.cells.length} ` +
      `cell(s) of cage ${cages.join(", ")}, within d⁺ = ${dplus.join(", ")} of u`
    : `u = (${region.u.map((x) => x.toFixed(4)).join(", ")}): no position of finger 2 cages the object`;
}

// --- wiring --------------------------------------------------------------------------------------------

$("load-example").addEventListener("click", loadExample);
$("mesh-file").addEventListener("change", loadFile);
$("mesh-json").addEventListener("input", () => (state.body = null));
$("upload").addEventListener("click", upload);
window.meshViewer = { project, state, placeFinger };
loadExamples().then(() => document.body.setAttribute("data-ready", "true"));
