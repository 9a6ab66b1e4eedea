// The CAST browser viewer (docs/viewer.md): one plan, or one maneuver of an assembly, drawn from
// cast-server's API with three.js — the cell's link meshes posed along the trajectory, the
// objects the plan was certified against, the members it carries, the sphere model, a slice of
// the scene's distance field and the closest pair — with the plots beside it.
//
// Posing: the link poses at every trajectory sample are fetched once (GET /v1/plans/{id}/poses);
// while the slider moves or the motion plays the nearest sample is shown, and once time rests the
// exact pose at that time is fetched and shown, with the clearance and the spheres there.
// window.castViewer is a small hook for the browser test (tests/viewer/).

import * as THREE from "three";
import { OrbitControls } from "three/addons/OrbitControls.js";
import { batched, getJson, getText, setToken, timesParameter, token } from "./api.js";
import { COLORS, clearancePlot, jointPanels, pointCounts, toolPaths } from "./plots.js";

const CLEARANCE_TARGET_M = 0.1; // the clearance the paper's figures draw as the target
const CLEARANCE_POINTS = 101; // clearance-over-time curve: at most this many times
const POSE_BATCH = 100; // times per GET .../poses request
const CLEARANCE_BATCH = 50; // times per GET .../clearance request

const $ = (id) => document.getElementById(id);

const view = {
  renderer: new THREE.WebGLRenderer({ canvas: $("canvas"), antialias: true,
                                       preserveDrawingBuffer: true }),
  scene: new THREE.Scene(),
  camera: new THREE.PerspectiveCamera(45, 1, 0.05, 200),
  links: new Map(), // link name -> THREE.Mesh
  carried: [], // {mesh, link, X_LO}
  objects: new THREE.Group(),
  spheres: new THREE.Group(),
  cables: new THREE.Group(),
  field: new THREE.Group(),
  closest: new THREE.Group(),
};
view.camera.up.set(0, 0, 1);
view.controls = new OrbitControls(view.camera, view.renderer.domElement);
view.scene.background = new THREE.Color(0xdfe3e6);
view.scene.add(new THREE.HemisphereLight(0xffffff, 0x667788, 2.2));
const sun = new THREE.DirectionalLight(0xffffff, 1.6);
sun.position.set(5, -8, 12);
view.scene.add(sun);
const floorGrid = new THREE.GridHelper(30, 30, 0x90a4ae, 0xb0bec5);
floorGrid.rotation.x = Math.PI / 2;
view.scene.add(floorGrid, view.objects, view.spheres, view.cables, view.field, view.closest);

// Everything about the loaded plan.
const state = {
  robot: null, // GET /v1/robots/{id}
  planId: null,
  scene: null, // {id, revision} of the plan, or null for an inline scene
  times: [], // sample times (s)
  q: [], // q[k][j]
  samplePoses: [], // per sample: {links: {name: Matrix4}, tools: {name: Matrix4}}
  clearance: null, // {times, entries} over the whole motion, or null
  t: 0,
  playing: false,
  exactSeq: 0,
  cursors: [],
  error: null,
};

function status(text, isError = false) {
  $("status").textContent = text;
  $("status").classList.toggle("error", isError);
}

function matrixFromRows(rows) {
  const m = new THREE.Matrix4();
  m.set(...rows.flat());
  return m;
}

function rowsOf(matrix) {
  const e = matrix.elements; // column-major
  return [0, 1, 2, 3].map((r) => [0, 1, 2, 3].map((c) => e[c * 4 + r]));
}

function meshGeometry({ vertices, faces }) {
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("position", new THREE.Float32BufferAttribute(vertices.flat(), 3));
  geometry.setIndex(faces.flat());
  geometry.computeVertexNormals();
  return geometry;
}

function placed(mesh) {
  mesh.matrixAutoUpdate = false;
  return mesh;
}

function linkColor(name) {
  if (name.startsWith("robot1")) return 0xe57c23;
  if (name.startsWith("robot2")) return 0x3f7fbf;
  return 0x9e9e9e;
}

function clear(group) {
  for (const child of [...group.children]) {
    group.remove(child);
    child.geometry?.dispose();
  }
}

// --- loading ---------------------------------------------------------------------------------

async function loadRobot(id) {
  if (state.robot && state.robot.id === id) return;
  state.robot = await getJson(`/v1/robots/${encodeURIComponent(id)}`);
  const meshes = await getJson(`/v1/robots/${encodeURIComponent(id)}/meshes`);
  for (const mesh of view.links.values()) view.scene.remove(mesh);
  view.links.clear();
  for (const [name, data] of Object.entries(meshes.links)) {
    const material = new THREE.MeshStandardMaterial({ color: linkColor(name), roughness: 0.7,
                                                      metalness: 0.1 });
    const mesh = placed(new THREE.Mesh(meshGeometry(data), material));
    mesh.name = name;
    view.links.set(name, mesh);
    view.scene.add(mesh);
  }
}

async function fetchPoses(times) {
  // The drawn links and those the carried members hang on.
  const links = [...new Set([...view.links.keys(), ...view.carried.map((c) => c.link)])].join(",");
  return batched(times, POSE_BATCH, async (batch) => {
    const answer = await getJson(`/v1/plans/${state.planId}/poses?t=${timesParameter(batch)}` +
                                 `&links=${encodeURIComponent(links)}`);
    return answer.poses.map((pose) => ({
      links: Object.fromEntries(Object.entries(pose.links)
        .map(([name, p]) => [name, matrixFromRows(p.matrix)])),
      tools: Object.fromEntries(Object.entries(pose.tools)
        .map(([name, p]) => [name, matrixFromRows(p.matrix)])),
    }));
  });
}

async function fetchClearance(times) {
  return batched(times, CLEARANCE_BATCH, async (batch) => {
    const answer = await getJson(`/v1/plans/${state.planId}/clearance?t=${timesParameter(batch)}`);
    return answer.clearance;
  });
}

// The plan's objects and carried members (an assembly's maneuver: its scene at that maneuver, which
// the server replays from the assembly); null (and nothing drawn) when the server has none.
async function loadPlanScene() {
  clear(view.objects);
  for (const c of view.carried) view.scene.remove(c.mesh);
  view.carried = [];
  let answer = null;
  try {
    answer = await getJson(`/v1/plans/${state.planId}/scene`);
  } catch (error) {
    if (error.status !== 409) throw error;
    return null;
  }
  const objectMaterial = new THREE.MeshStandardMaterial({ color: 0xc8a165, roughness: 0.9 });
  for (const object of answer.objects) {
    const mesh = new THREE.Mesh(meshGeometry(object), objectMaterial);
    mesh.name = object.id;
    view.objects.add(mesh);
  }
  const carriedMaterial = new THREE.MeshStandardMaterial({ color: 0xd4a017, roughness: 0.6,
                                                           emissive: 0x332200 });
  for (const c of answer.carried) {
    const mesh = placed(new THREE.Mesh(meshGeometry(c), carriedMaterial));
    mesh.name = c.id;
    view.scene.add(mesh);
    view.carried.push({ mesh, link: c.link, X_LO: matrixFromRows(c.X_LO) });
  }
  return answer;
}

async function loadPlan(planId) {
  state.planId = planId;
  state.playing = false;
  status(`loading plan ${planId} …`);
  const plan = await getJson(`/v1/plans/${encodeURIComponent(planId)}`);
  if (!plan.trajectory) throw new Error(`plan ${planId} is ${plan.status} and has no trajectory`);
  await loadRobot(plan.robot);
  // Times and positions from the CSV (every number exact; compas_fab's times are in whole ns),
  // velocities from the compas_fab points.
  const rows = (await getText(`/v1/plans/${encodeURIComponent(planId)}/trajectory?format=csv`))
    .trim().split("\n").slice(1).map((line) => line.split(",").map(Number));
  state.times = rows.map((row) => row[0]);
  state.q = rows.map((row) => row.slice(1));
  state.qd = plan.trajectory.data.points.map((p) => p.velocities);
  state.scene = plan.scene;
  if (plan.scene) {
    $("scene").value = plan.scene.id;
    $("revision").value = plan.scene.revision;
  }
  const planScene = await loadPlanScene();
  status(`plan ${planId}: poses at ${state.times.length} samples …`);
  state.samplePoses = await fetchPoses(state.times);
  const duration = state.times[state.times.length - 1];
  $("time").max = String(duration);
  $("time").step = String(Math.max(duration / 2000, 1e-4));
  status(`plan ${planId}: clearance …`);
  const count = Math.min(CLEARANCE_POINTS, state.times.length);
  const clearanceTimes = Array.from({ length: count },
                                    (_, i) => (count === 1 ? 0 : (duration * i) / (count - 1)));
  state.clearance = planScene
    ? { times: clearanceTimes, entries: await fetchClearance(clearanceTimes) }
    : null;
  drawPlots();
  frameCamera();
  await setTime(0, true);
  status(`plan ${planId}: ${state.times.length} samples, ${duration.toFixed(2)} s` +
         (plan.scene ? `, scene ${plan.scene.id} r${plan.scene.revision}` : ", inline scene"));
}

async function loadAssembly(assemblyId, maneuver) {
  const assembly = await getJson(`/v1/assemblies/${encodeURIComponent(assemblyId)}`);
  if (!assembly.result) throw new Error(`assembly ${assemblyId} is ${assembly.state}`);
  const select = $("maneuver");
  select.replaceChildren();
  assembly.result.maneuvers.forEach((m, i) => {
    if (!m.plan) return;
    const option = new Option(`${i + 1}. ${m.step}: ${m.name}`, m.plan);
    option.dataset.index = String(i);
    select.add(option);
  });
  select.hidden = select.options.length === 0;
  if (select.options.length === 0) throw new Error(`assembly ${assemblyId} has no trajectories`);
  const wanted = [...select.options].find((o) => o.dataset.index === String(maneuver));
  select.value = (wanted || select.options[0]).value;
  await loadPlan(select.value);
}

async function listScenes() {
  const answer = await getJson("/v1/scenes");
  const select = $("scene");
  for (const s of answer.scenes) {
    select.add(new Option(`${s.id} (r${s.revision})`, s.id));
  }
}

// --- plots -----------------------------------------------------------------------------------

function drawPlots() {
  const joints = state.robot.joints;
  const names = joints.map((j) => j.name);
  const column = (rows, j) => rows.map((row) => row[j]);
  const setPositions = jointPanels($("plot-positions"), {
    times: state.times, names, values: names.map((_, j) => column(state.q, j)),
    lower: joints.map((j) => j.lower), upper: joints.map((j) => j.upper),
  });
  const setVelocities = jointPanels($("plot-velocities"), {
    times: state.times, names, values: names.map((_, j) => column(state.qd, j)),
    lower: joints.map((j) => -j.velocity), upper: joints.map((j) => j.velocity),
  });
  const c = state.clearance;
  // The cable series is there when the plan checks a cable (an entry's "cable" is null if not).
  const categories = [["obstacle", COLORS[0]], ["self", COLORS[2]], ["arm", COLORS[3]]];
  if (c && c.entries.some((e) => e.cable)) categories.push(["cable", COLORS[4]]);
  const series = c ? categories.map(([name, color]) => ({
    name, color, times: c.times,
    values: c.entries.map((e) => (e[name] ? e[name].distance_m : null)),
  })) : [];
  const setClearance = clearancePlot($("plot-clearance"), {
    duration: state.times[state.times.length - 1], series, target_m: CLEARANCE_TARGET_M,
  });
  $("clearance-legend").innerHTML =
    (c ? categories.map(([name, color]) => `<span style="--c:${color}">${name}</span>`).join("")
       : "<em>obstacle, self, arm: no scene for this plan</em>") +
    `<span style="--c:#d62728">target ${CLEARANCE_TARGET_M} m</span>` +
    (c && !categories.some(([name]) => name === "cable") ? "<em>cable: not checked</em>" : "");
  const tools = Object.keys(state.samplePoses[0].tools);
  const setTools = toolPaths($("plot-tools"), {
    paths: tools.map((name) => ({
      name,
      points: state.samplePoses.map((p) => {
        const e = p.tools[name].elements;
        return [e[12], e[13]];
      }),
    })),
  });
  state.cursors = [setPositions, setVelocities, setClearance];
  state.toolCursor = setTools;
}

// --- posing ----------------------------------------------------------------------------------

function nearestSample(t) {
  const times = state.times;
  let lo = 0, hi = times.length - 1;
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (times[mid] <= t) lo = mid;
    else hi = mid;
  }
  return t - times[lo] <= times[hi] - t ? lo : hi;
}

function applyPose(pose) {
  for (const [name, matrix] of Object.entries(pose.links)) {
    const mesh = view.links.get(name);
    if (mesh) mesh.matrix.copy(matrix);
  }
  for (const c of view.carried) {
    const X_WL = pose.links[c.link];
    if (X_WL) c.mesh.matrix.multiplyMatrices(X_WL, c.X_LO);
  }
}

function drawClosest(entry) {
  clear(view.closest);
  const label = $("closest-label");
  label.hidden = true;
  view.closestPoint = null;
  if (!entry || !$("show-closest").checked) return;
  // Obstacle or self, the clearances the 0.10 m target is about; the arm's own non-adjacent links
  // sit about 2 cm apart by construction and would always win (their curve is in the plot).
  const pair = [entry.obstacle, entry.self]
    .reduce((best, p) => (p.distance_m < best.distance_m ? p : best));
  if (!pair.p_link || !pair.p_other) return;
  const a = new THREE.Vector3(...pair.p_link), b = new THREE.Vector3(...pair.p_other);
  const line = new THREE.Line(new THREE.BufferGeometry().setFromPoints([a, b]),
                              new THREE.LineBasicMaterial({ color: 0xd32f2f }));
  const dots = [a, b].map((p) => {
    const dot = new THREE.Mesh(new THREE.SphereGeometry(0.025, 12, 8),
                               new THREE.MeshBasicMaterial({ color: 0xd32f2f }));
    dot.position.copy(p);
    return dot;
  });
  view.closest.add(line, ...dots);
  view.closestPoint = a.clone().add(b).multiplyScalar(0.5);
  label.textContent = `${pair.distance_m.toFixed(3)} m: ${pair.link} – ${pair.other}`;
  label.hidden = false;
}

function nearestClearance(t) {
  const c = state.clearance;
  if (!c || c.times.length === 0) return null;
  let best = 0;
  c.times.forEach((time, i) => {
    if (Math.abs(time - t) < Math.abs(c.times[best] - t)) best = i;
  });
  return c.entries[best];
}

async function drawSpheres(q) {
  clear(view.spheres);
  if (!$("show-spheres").checked) return;
  const answer = await getJson(`/v1/robots/${state.robot.id}/spheres?joint_values=` +
                               q.map((v) => String(v)).join(","));
  const geometry = new THREE.SphereGeometry(1, 14, 10);
  const material = new THREE.MeshStandardMaterial({ color: 0x26a69a, transparent: true,
                                                    opacity: 0.35, depthWrite: false });
  const spheres = new THREE.InstancedMesh(geometry, material, answer.spheres.length);
  const m = new THREE.Matrix4();
  answer.spheres.forEach((s, i) => {
    m.makeScale(s.radius, s.radius, s.radius).setPosition(...s.center);
    spheres.setMatrixAt(i, m);
  });
  view.spheres.add(spheres);
}

// The predicted cable housings at q (GET /v1/robots/{id}/cable): each branch of a learned hose
// as a tube of the hose's radius, each tool loop's envelope as translucent spheres.
async function drawCables(q) {
  clear(view.cables);
  if (!$("show-cables").checked) return;
  const answer = await getJson(`/v1/robots/${state.robot.id}/cable?joint_values=` +
                               q.map((v) => String(v)).join(","));
  const hose = new THREE.MeshStandardMaterial({ color: 0xef6c00 });
  const loop = new THREE.MeshStandardMaterial({ color: 0xffb74d, transparent: true,
                                                opacity: 0.25, depthWrite: false });
  const unit = new THREE.SphereGeometry(1, 14, 10);
  for (const cable of answer.cables) {
    for (const branch of cable.branches || []) {
      const curve = new THREE.CatmullRomCurve3(branch.points.map((p) => new THREE.Vector3(...p)));
      const tube = new THREE.Mesh(new THREE.TubeGeometry(curve, 32, cable.radius_m, 8), hose);
      tube.name = cable.name;
      view.cables.add(tube);
    }
    const spheres = cable.spheres || [];
    if (spheres.length === 0) continue;
    const mesh = new THREE.InstancedMesh(unit, loop, spheres.length);
    const m = new THREE.Matrix4();
    spheres.forEach((s, i) => {
      m.makeScale(s.radius, s.radius, s.radius).setPosition(...s.center);
      mesh.setMatrixAt(i, m);
    });
    mesh.name = cable.name;
    view.cables.add(mesh);
  }
}

function showTime(t) {
  const duration = state.times[state.times.length - 1];
  $("time").value = String(t);
  $("time-readout").textContent = `t = ${t.toFixed(3)} / ${duration.toFixed(3)} s`;
  for (const set of state.cursors) set(t);
  state.toolCursor?.(nearestSample(t));
}

/**
 * Shows time t: the nearest sample at once; with `exact`, then the exact pose, clearance and
 * spheres at t (a later call supersedes an earlier one still waiting for its answers).
 */
async function setTime(t, exact) {
  if (state.times.length === 0) return;
  const duration = state.times[state.times.length - 1];
  t = Math.min(Math.max(t, 0), duration);
  state.t = t;
  const k = nearestSample(t);
  applyPose(state.samplePoses[k]);
  showTime(t);
  drawClosest(nearestClearance(t));
  if (!exact) return;
  const seq = ++state.exactSeq;
  const [[pose], clearance] = await Promise.all([
    fetchPoses([t]), state.clearance ? fetchClearance([t]) : [null]]);
  if (seq !== state.exactSeq) return;
  applyPose(pose);
  drawClosest(clearance[0]);
  const q = interpolatedQ(t);
  await Promise.all([drawSpheres(q), drawCables(q)]);
}

// Joint values at t for the sphere query: linear between samples (the drawing, not the FK test).
function interpolatedQ(t) {
  const k = nearestSample(t);
  const j = t >= state.times[k] ? Math.min(k + 1, state.times.length - 1) : Math.max(k - 1, 0);
  const span = state.times[j] - state.times[k];
  const f = span === 0 ? 0 : (t - state.times[k]) / span;
  return state.q[k].map((v, i) => v + f * (state.q[j][i] - v));
}

// --- field slice -----------------------------------------------------------------------------

function fieldColor(d, limit) {
  if (d <= 0) return [120, 0, 0];
  const f = Math.min(d / limit, 1);
  // red (touching) -> yellow (0.1 m) -> green -> blue (far)
  const stops = [[0, [220, 40, 30]], [0.2, [250, 210, 60]], [0.5, [90, 190, 90]],
                 [1, [60, 110, 200]]];
  for (let i = 1; i < stops.length; ++i) {
    if (f <= stops[i][0]) {
      const [f0, c0] = stops[i - 1], [f1, c1] = stops[i];
      const s = (f - f0) / (f1 - f0);
      return c0.map((c, n) => Math.round(c + s * (c1[n] - c)));
    }
  }
  return stops[stops.length - 1][1];
}

async function drawField() {
  clear(view.field);
  const sceneId = $("scene").value || state.scene?.id;
  if (!$("show-field").checked || !sceneId) return;
  const revision = $("revision").value ? `&revision=${$("revision").value}` : "";
  // The slider spans the field's region (its nodes' heights).
  const info = await getJson(`/v1/scenes/${encodeURIComponent(sceneId)}?${revision.slice(1)}`);
  const [zmin, zmax] = [info.field.min[2] + 1e-6, info.field.max[2] - 1e-6]; // inside, rounded
  $("field-z").min = String(zmin);
  $("field-z").max = String(zmax);
  const z = Math.min(Math.max(Number($("field-z").value), zmin), zmax);
  const slice = await getJson(`/v1/scenes/${encodeURIComponent(sceneId)}/field?z=${z}${revision}`);
  const [nx, ny] = slice.dims;
  const pixels = new Uint8Array(nx * ny * 4);
  slice.distances.forEach((d, i) => {
    const [r, g, b] = fieldColor(d, slice.max_distance_m);
    pixels.set([r, g, b, 170], 4 * i);
  });
  const texture = new THREE.DataTexture(pixels, nx, ny, THREE.RGBAFormat);
  texture.needsUpdate = true;
  const width = (nx - 1) * slice.cell_m, height = (ny - 1) * slice.cell_m;
  const plane = new THREE.Mesh(new THREE.PlaneGeometry(width, height),
                               new THREE.MeshBasicMaterial({ map: texture, transparent: true,
                                                             side: THREE.DoubleSide,
                                                             depthWrite: false }));
  plane.position.set(slice.min[0] + width / 2, slice.min[1] + height / 2, slice.z);
  view.field.add(plane);
  $("field-z-readout").textContent = `${slice.z.toFixed(2)} m`;
}

// --- view ------------------------------------------------------------------------------------

function frameCamera() {
  const box = new THREE.Box3();
  for (const mesh of view.links.values()) {
    mesh.geometry.computeBoundingBox();
    box.union(mesh.geometry.boundingBox.clone().applyMatrix4(state.samplePoses[0].links[mesh.name]
                                                             || mesh.matrix));
  }
  box.expandByObject(view.objects);
  const centre = box.getCenter(new THREE.Vector3());
  const size = box.getSize(new THREE.Vector3()).length();
  view.controls.target.copy(centre);
  view.camera.position.copy(centre).add(new THREE.Vector3(0.25, -0.75, 0.5).multiplyScalar(size));
  view.camera.near = size / 500;
  view.camera.far = size * 10;
  view.camera.updateProjectionMatrix();
  view.controls.update();
}

function resize() {
  const canvas = view.renderer.domElement;
  const { clientWidth: w, clientHeight: h } = canvas;
  if (canvas.width !== Math.floor(w * devicePixelRatio) ||
      canvas.height !== Math.floor(h * devicePixelRatio)) {
    view.renderer.setPixelRatio(devicePixelRatio);
    view.renderer.setSize(w, h, false);
    view.camera.aspect = w / Math.max(h, 1);
    view.camera.updateProjectionMatrix();
  }
}

function placeLabel() {
  const label = $("closest-label");
  if (label.hidden || !view.closestPoint) return;
  const p = view.closestPoint.clone().project(view.camera);
  const canvas = view.renderer.domElement;
  label.style.left = `${((p.x + 1) / 2) * canvas.clientWidth}px`;
  label.style.top = `${((1 - p.y) / 2) * canvas.clientHeight}px`;
}

let lastFrame = performance.now();
function frame(now) {
  const dt = (now - lastFrame) / 1000;
  lastFrame = now;
  if (state.playing && state.times.length > 0) {
    const duration = state.times[state.times.length - 1];
    const t = state.t + dt;
    if (t >= duration) pause(duration);
    else setTime(t, false);
  }
  resize();
  view.controls.update();
  view.renderer.render(view.scene, view.camera);
  placeLabel();
  requestAnimationFrame(frame);
}

function pause(t) {
  state.playing = false;
  $("play").textContent = "Play";
  setTime(t, true).catch(fail);
}

function fail(error) {
  state.error = String(error.message || error);
  status(state.error, true);
}

// --- wiring ----------------------------------------------------------------------------------

async function loadTarget() {
  const target = $("target").value.trim();
  const params = new URLSearchParams(location.search);
  if (target.startsWith("a_")) await loadAssembly(target, params.get("maneuver"));
  else if (target) await loadPlan(target);
  await drawField();
}

function wire() {
  $("token").value = token();
  $("token").addEventListener("change", () => setToken($("token").value));
  $("load").addEventListener("click", () => loadTarget().catch(fail));
  $("maneuver").addEventListener("change", () => loadPlan($("maneuver").value).catch(fail));
  $("play").addEventListener("click", () => {
    if (state.playing) return pause(state.t);
    const duration = state.times[state.times.length - 1];
    if (state.t >= duration) state.t = 0;
    state.playing = true;
    $("play").textContent = "Pause";
  });
  $("time").addEventListener("input", () => setTime(Number($("time").value), false));
  $("time").addEventListener("change", () => setTime(Number($("time").value), true).catch(fail));
  $("show-spheres").addEventListener("change",
                                     () => drawSpheres(interpolatedQ(state.t)).catch(fail));
  $("show-cables").addEventListener("change",
                                    () => drawCables(interpolatedQ(state.t)).catch(fail));
  $("show-field").addEventListener("change", () => drawField().catch(fail));
  $("field-z").addEventListener("change", () => drawField().catch(fail));
  $("field-z").addEventListener("input", () => {
    $("field-z-readout").textContent = `${Number($("field-z").value).toFixed(2)} m`;
  });
  $("scene").addEventListener("change", () => drawField().catch(fail));
  $("show-closest").addEventListener("change", () => drawClosest(nearestClearance(state.t)));
}

async function start() {
  const params = new URLSearchParams(location.search);
  if (params.has("token")) {
    // Kept for this tab, not in the address bar or its history.
    setToken(params.get("token"));
    params.delete("token");
    history.replaceState(null, "", `${location.pathname}?${params}`);
  }
  for (const name of ["spheres", "field"]) {
    if (params.get(name) === "1") $(`show-${name}`).checked = true;
  }
  if (params.has("z")) $("field-z").value = params.get("z");
  wire();
  requestAnimationFrame(frame);
  await listScenes();
  const target = params.get("plan") || params.get("assembly");
  if (target) {
    $("target").value = target;
    await loadTarget();
  } else {
    status("enter a plan (p_…) or an assembly (a_…) and press Load");
  }
}

// The browser test's hook: the loaded plan, the posed links, the plots' point counts.
window.castViewer = {
  ready: start().then(() => true, (error) => {
    fail(error);
    return false;
  }),
  get t() { return state.t; },
  get duration() { return state.times.length ? state.times[state.times.length - 1] : 0; },
  get samples() { return state.times.length; },
  get clearanceTimes() { return state.clearance ? state.clearance.times.length : 0; },
  get error() { return state.error; },
  setTime: (t) => setTime(t, true),
  /** Each posed link's world matrix, 4 x 4 row-major (m). */
  linkMatrices: () => Object.fromEntries([...view.links].map(([name, m]) => [name,
                                                                             rowsOf(m.matrix)])),
  objectNames: () => view.objects.children.map((mesh) => mesh.name),
  /** The drawn housings: one tube per branch of a learned hose, one sphere set per tool loop. */
  cableShapes: () => view.cables.children.map((mesh) => ({ name: mesh.name,
                                                          tube: !mesh.isInstancedMesh })),
  carriedMatrices: () => Object.fromEntries(view.carried.map((c) => [c.mesh.name,
                                                                     rowsOf(c.mesh.matrix)])),
  plotPointCounts: () => ({
    positions: pointCounts($("plot-positions")),
    velocities: pointCounts($("plot-velocities")),
    clearance: pointCounts($("plot-clearance")),
    tools: pointCounts($("plot-tools")),
  }),
  closestLabel: () => ($("closest-label").hidden ? "" : $("closest-label").textContent),
  drawField,
};
