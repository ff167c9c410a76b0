// web/src/main.js — the editor page of `pandas serve` (bundled by web/build.mjs with three.js).
// The server holds the model and the editing session; this page holds the painted mask (one
// byte per face), sends one JSON edit description per change and draws the raw Float32Array of
// vertices it gets back.  API: docs/serve.md.  Test hook: window.__pandas (web/test/).
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { ALL, createPosePicker } from './posepicker.js';

const $ = (id) => document.getElementById(id);
// The server's token (docs/serve.md "Security"): it comes in the printed URL (?token=...); the
// page keeps it in sessionStorage (this tab only), takes it out of the address bar and sends it
// as the header X-Pandas-Token on every API request.
const token = (() => {
  const fromUrl = new URLSearchParams(location.search).get('token');
  if (fromUrl) {
    try { sessionStorage.setItem('pandas-token', fromUrl); } catch (e) { /* storage off */ }
    history.replaceState(null, '', location.pathname);
    return fromUrl;
  }
  try { return sessionStorage.getItem('pandas-token'); } catch (e) { return null; }
})();

// ---- API -----------------------------------------------------------------------------------
// A POST carries JSON (Content-Type: application/json) or, for uploads, a file
// (application/octet-stream): the server refuses any other (no cross-site form can post).
async function api(path, { method = 'GET', json, body, keepalive = false } = {}) {
  const headers = {};
  if (token) headers['X-Pandas-Token'] = token;
  let b = body;
  if (method === 'POST' && json === undefined && body === undefined) json = {};
  if (json !== undefined) { b = JSON.stringify(json); headers['Content-Type'] = 'application/json'; }
  else if (b !== undefined) headers['Content-Type'] = 'application/octet-stream';
  let r;
  for (let i = 0; ; i++) {   // 503: every job thread busy (another tab encodes): retry
    r = await fetch('/api/' + path, { method, headers, body: b, keepalive });
    if (r.status !== 503 || i >= 40) break;
    status('the server is busy encoding, retrying…');
    await new Promise((res) => setTimeout(res, 250));
  }
  if (!r.ok) {
    let msg = r.status + ' ' + r.statusText;
    try { msg = (await r.json()).error || msg; } catch (e) { /* not JSON */ }
    throw new Error(msg);
  }
  return r;
}

function status(text, err = false) {
  const s = $('status');
  s.textContent = text;
  s.className = err ? 'err' : '';
}
function progress(p) { $('bar').firstElementChild.style.width = Math.round(100 * p) + '%'; }

// Polls a job of session sid until it is done (the page stays usable meanwhile).
async function waitJob(sid, id, label) {
  for (;;) {
    const j = await (await api(`s/${sid}/jobs/${id}`)).json();
    progress(j.progress);
    if (j.state === 'done') { progress(0); return j.result; }
    if (j.state === 'failed') { progress(0); throw new Error(j.error); }
    status(`${label}: ${j.stage} (${Math.round(100 * j.progress)} %)`);
    await new Promise((res) => setTimeout(res, 120));
  }
}

// ---- state ----------------------------------------------------------------------------------
const st = {
  info: null, sid: null, nv: 0, nf: 0, meanEdge: 1, parts: false,
  X: null, F: null, painted: null, undo: [], codes: [], layers: [],
  inflight: false, pending: false, decodes: 0, lastHit: null,
  lastServerMs: 0, lastRoundMs: 0, version: 0, shownVersion: -1,
};

// ---- three.js view --------------------------------------------------------------------------
const view = $('view');
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio || 1);
view.appendChild(renderer.domElement);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0xffffff);
const camera = new THREE.PerspectiveCamera(35, 1, 0.001, 1000);
scene.add(new THREE.HemisphereLight(0xffffff, 0x888888, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 1.6);
sun.position.set(1, 2, 3);
camera.add(sun);
scene.add(camera);
const controls = new OrbitControls(camera, renderer.domElement);
controls.enableDamping = false;
const material = new THREE.MeshStandardMaterial({ vertexColors: true, roughness: 0.8, metalness: 0, flatShading: false, side: THREE.DoubleSide });
let mesh = null;

function resize() {
  const w = view.clientWidth, h = view.clientHeight;
  renderer.setSize(w, h, false);
  camera.aspect = w / Math.max(h, 1);
  camera.updateProjectionMatrix();
}
window.addEventListener('resize', () => { resize(); redraw(); });
// Renders on demand only (a change of the view, the vertices, the colours or the material).
let dirty = true;
const redraw = () => { dirty = true; };
controls.addEventListener('change', redraw);
function frame() {
  if (dirty) {
    dirty = false;
    renderer.render(scene, camera);
  }
  requestAnimationFrame(frame);
}

function setGeometry(X, F) {
  if (mesh) { scene.remove(mesh); mesh.geometry.dispose(); }
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.BufferAttribute(new Float32Array(X), 3));
  g.setAttribute('color', new THREE.BufferAttribute(new Float32Array(X.length), 3));
  g.setIndex(new THREE.BufferAttribute(F, 1));
  g.computeVertexNormals();
  g.computeBoundingSphere();
  mesh = new THREE.Mesh(g, material);
  redraw();
  scene.add(mesh);
  const bs = g.boundingSphere;
  controls.target.copy(bs.center);
  camera.position.copy(bs.center).add(new THREE.Vector3(0, 0, bs.radius * 3.2));
  camera.near = bs.radius / 100;
  camera.far = bs.radius * 100;
  camera.updateProjectionMatrix();
  controls.update();
}

function showVertices(V) {
  const pos = mesh.geometry.attributes.position;
  pos.array.set(V);
  pos.needsUpdate = true;
  mesh.geometry.computeVertexNormals();
  mesh.geometry.computeBoundingSphere();
  colour();
}

// Vertex colours: the mask (largest painted value of the vertex's faces) or the displacement.
function colour() {
  if (!mesh) return;
  const col = mesh.geometry.attributes.color.array, nv = st.nv, F = st.F;
  const base = [0.80, 0.78, 0.74], on = [0.84, 0.37, 0.0];
  const mode = $('colors').value;
  const a = new Float32Array(nv);
  if (mode === 'mask') {
    for (let t = 0; t < st.nf; t++) if (st.painted[t]) { a[F[3 * t]] = 1; a[F[3 * t + 1]] = 1; a[F[3 * t + 2]] = 1; }
  } else if (mode === 'disp') {
    const P = mesh.geometry.attributes.position.array;
    let mx = 1e-12;
    for (let v = 0; v < nv; v++) {
      const d = Math.hypot(P[3 * v] - st.X[3 * v], P[3 * v + 1] - st.X[3 * v + 1], P[3 * v + 2] - st.X[3 * v + 2]);
      a[v] = d; if (d > mx) mx = d;
    }
    for (let v = 0; v < nv; v++) a[v] /= mx;
  }
  for (let v = 0; v < nv; v++) {
    const x = a[v];
    if (mode === 'disp') {   // blue (still) -> yellow -> red (moved most)
      col[3 * v] = Math.min(1, 0.2 + 1.6 * x); col[3 * v + 1] = x < 0.5 ? 0.3 + x : 1.6 - 1.4 * x; col[3 * v + 2] = Math.max(0, 0.9 - 1.8 * x);
    } else {
      for (let c = 0; c < 3; c++) col[3 * v + c] = base[c] + x * (on[c] - base[c]);
    }
  }
  mesh.geometry.attributes.color.needsUpdate = true;
  redraw();
  let n = 0;
  for (let t = 0; t < st.nf; t++) n += st.painted[t];
  $('maskInfo').textContent = `${n} of ${st.nf} faces painted`;
}

// ---- the edit description -------------------------------------------------------------------
function maskSpec(painted) {
  const faces = [];
  for (let t = 0; t < painted.length; t++) if (painted[t]) faces.push(t);
  return faces.length ? { faces } : null;
}

function editSpec() {
  const op = $('op').value, mode = $('mode').value, soft = parseFloat($('soft').value) || 0;
  const frame = $('frame').value;
  const alpha = parseFloat($('alpha').value), mask = maskSpec(st.painted);
  if (op === 'mix') {
    if (!st.layers.length) return null;
    return { op, mode, frame, soft, layers: st.layers.map((l) => ({ target: l.code, mask: l.mask })) };
  }
  if (op === 'stats') {
    const codes = st.codes.filter((c) => !c.transfer).map((c) => c.code);
    if (!codes.length) return null;
    return { op, mode, frame, soft, codes, k: parseInt($('k').value, 10), c: parseFloat($('c').value), mask };
  }
  const target = $('target').value;
  if (!target) return null;
  const spec = { op, mode, frame, soft, target, alpha, mask };
  if (op === 'partial' && $('from').value) spec.from = $('from').value;
  return spec;
}

// Decodes the current edit; changes during a decode are coalesced into one more decode.
async function decode() {
  if (!st.sid) return;
  if (st.inflight) { st.pending = true; return; }
  const spec = editSpec();
  if (!spec) { showVertices(st.X); st.shownVersion = st.version; return; }
  st.inflight = true;
  const version = st.version;
  const t0 = performance.now();
  try {
    const r = await api(`s/${st.sid}/decode`, { method: 'POST', json: spec });
    const buf = await r.arrayBuffer();
    const V = new Float32Array(buf);
    if (V.length !== 3 * st.nv) throw new Error(`decode returned ${V.length / 3} vertices`);
    showVertices(V);
    st.lastServerMs = parseFloat(r.headers.get('X-Decode-Ms') || '0');
    st.lastRoundMs = performance.now() - t0;
    st.decodes++;
    st.shownVersion = version;
    $('hud').textContent = `decode ${st.lastServerMs.toFixed(1)} ms on the server, ${st.lastRoundMs.toFixed(1)} ms slider to vertices · ${st.nv} vertices`;
    status('ready');
  } catch (e) {
    status(e.message, true);
    st.shownVersion = version;
  } finally {
    st.inflight = false;
    if (st.pending) { st.pending = false; decode(); }
  }
}
function changed() { st.version++; decode(); }

// ---- sources, poses, sessions -------------------------------------------------------------
function fillSelect(sel, items, keepFirst = 0) {
  while (sel.options.length > keepFirst) sel.remove(keepFirst);
  for (const it of items) sel.add(new Option(it.name, it.id));
}

async function loadInfo() {
  st.info = await (await api('info')).json();
  const i = st.info;
  fillSelect($('source'), i.sources.concat(i.uploads));
  posePicker.setPoses(i.poses.concat(i.uploads));
  fillSelect($('poseSource'), i.sources.concat(i.uploads), 1);
  fillSelect($('part'), i.parts.map((p) => ({ id: p, name: p })));
  const names = [...new Set(i.masks.map((m) => m.name))];
  fillSelect($('named'), names.map((n) => ({ id: n, name: n })));
}

async function upload(file) {
  const safe = file.name.replace(/[^A-Za-z0-9._-]/g, '_').slice(0, 60) || 'upload.ply';
  const r = await api('uploads/' + encodeURIComponent(safe), { method: 'POST', body: await file.arrayBuffer() });
  const u = await r.json();
  await loadInfo();
  return u.upload;
}

async function openSession(source) {
  if (st.sid) api(`s/${st.sid}/close`, { method: 'POST' }).catch(() => {});
  st.sid = null;
  status('opening the source…');
  const r = await (await api('sessions', { method: 'POST', json: { source } })).json();
  const sid = r.session;
  await waitJob(sid, r.job, 'opening');
  const info = await (await api('s/' + sid)).json();
  const X = new Float32Array(await (await api(`s/${sid}/vertices`)).arrayBuffer());
  const F = new Uint32Array(await (await api(`s/${sid}/faces`)).arrayBuffer());
  const src = st.info.sources.find((x) => x.id === source);
  st.subjectId = src && src.subject ? src.subject : (st.info.sources.find((x) => x.subject && x.name === info.source) || {}).subject;
  posePicker.setSubject(st.subjectId || ALL);
  Object.assign(st, { sid, nv: info.nv, nf: info.nf, meanEdge: info.mean_edge, parts: info.parts, X, F,
    painted: new Uint8Array(info.nf), undo: [], codes: [], layers: [] });
  const me = st.meanEdge;
  Object.assign($('radius'), { min: 0.5 * me, max: 20 * me, step: 0.1 * me, value: 4 * me });
  Object.assign($('soft'), { min: 0, max: 10 * me, step: 0.1 * me, value: 0 });
  showSliders();
  setGeometry(X, F);
  refreshCodes();
  renderLayers();
  colour();
  status(`source ${info.source}: ${info.nv} vertices, ${info.nf} faces (encoded in ${info.encode_ms.toFixed(0)} ms)`);
  changed();
}

async function encodePose(poseId) {
  if (!st.sid) return;
  let pose = poseId || $('pose').value;
  const file = poseId ? null : $('poseFile').files[0];
  if (file) { pose = await upload(file); $('poseFile').value = ''; }
  const psrc = poseId ? '' : $('poseSource').value;
  const body = { pose };
  if (psrc) body.pose_source = psrc;
  const sid = st.sid;
  const r = await (await api(`s/${sid}/codes`, { method: 'POST', json: body })).json();
  const res = await waitJob(sid, r.job, 'encoding the pose');
  if (sid !== st.sid) return;
  st.codes.push(res);
  refreshCodes(res.code);
  status(`encoded ${res.name} as ${res.code}`);
  changed();
}

// Every dataset pose of the source's subject, one job after the other (the statistics' collection).
async function encodeAll() {
  const subject = st.subjectId;
  const poses = st.info.poses.filter((p) => p.subject === subject);
  if (!poses.length) throw new Error('the source is not a template of the dataset');
  for (const p of poses) {
    if (st.codes.some((c) => c.name === p.name)) continue;
    await encodePose(p.id);
  }
}

function refreshCodes(select) {
  const op = $('op').value;
  const list = st.codes.filter((c) => (op === 'transfer' ? c.transfer : !c.transfer));
  fillSelect($('target'), list.map((c) => ({ id: c.code, name: `${c.code}: ${c.name}` })));
  fillSelect($('from'), st.codes.filter((c) => !c.transfer).map((c) => ({ id: c.code, name: `${c.code}: ${c.name}` })), 1);
  if (select && list.some((c) => c.code === select)) $('target').value = select;
  const n = st.codes.filter((c) => !c.transfer).length;
  $('k').max = Math.max(0, Math.min(n - 1, st.info ? st.info.model.latent : 0));
}

function showSliders() {
  $('alphaVal').textContent = parseFloat($('alpha').value).toFixed(2);
  $('radiusVal').textContent = parseFloat($('radius').value).toPrecision(3) + ' (mesh units)';
  $('softVal').textContent = parseFloat($('soft').value).toPrecision(3);
  const k = parseInt($('k').value, 10);
  $('kVal').textContent = k === 0 ? '0 (mean)' : String(k);
  $('cVal').textContent = parseFloat($('c').value).toFixed(1);
}

function renderLayers() {
  const ol = $('layers');
  ol.innerHTML = '';
  st.layers.forEach((l, i) => {
    const li = document.createElement('li');
    li.textContent = `${l.name}, ${l.mask ? l.mask.faces.length + ' faces' : 'everywhere'} `;
    const b = document.createElement('button');
    b.textContent = 'remove';
    b.onclick = () => { st.layers.splice(i, 1); renderLayers(); changed(); };
    li.appendChild(b);
    if (l.mask) {   // the file the mix command line names: mask_<i>.npy
      const e = document.createElement('button');
      e.textContent = `mask_${i + 1}.npy`;
      e.onclick = guard(async () => download(await (await api(`s/${st.sid}/export/mask`, { method: 'POST', json: { mask: l.mask } })).arrayBuffer(), `mask_${i + 1}.npy`));
      li.appendChild(e);
    }
    ol.appendChild(li);
  });
}

// ---- painting -------------------------------------------------------------------------------
const raycaster = new THREE.Raycaster();
const ndc = new THREE.Vector2();
let painting = false;

function tool() { return document.querySelector('input[name=tool]:checked').value; }

function pick(ev) {
  const r = renderer.domElement.getBoundingClientRect();
  ndc.set(((ev.clientX - r.left) / r.width) * 2 - 1, -((ev.clientY - r.top) / r.height) * 2 + 1);
  raycaster.setFromCamera(ndc, camera);
  const hit = raycaster.intersectObject(mesh, false)[0];
  return hit || null;
}

// Faces whose centroid (as displayed) lies within the brush radius of the hit point.
function brush(point, value) {
  const P = mesh.geometry.attributes.position.array, F = st.F, rad = parseFloat($('radius').value);
  const r2 = rad * rad;
  let n = 0;
  for (let t = 0; t < st.nf; t++) {
    let d2 = 0;
    for (let c = 0; c < 3; c++) {
      const x = (P[3 * F[3 * t] + c] + P[3 * F[3 * t + 1] + c] + P[3 * F[3 * t + 2] + c]) / 3 - point.getComponent(c);
      d2 += x * x;
    }
    if (d2 <= r2 && st.painted[t] !== value) { st.painted[t] = value; n++; }
  }
  return n;
}

function pushUndo() {
  st.undo.push(st.painted.slice());
  if (st.undo.length > 50) st.undo.shift();
}

renderer.domElement.addEventListener('pointerdown', (ev) => {
  if (!mesh || tool() === 'orbit' || ev.button !== 0) return;
  const hit = pick(ev);
  if (!hit) return;
  controls.enabled = false;
  painting = true;
  renderer.domElement.setPointerCapture(ev.pointerId);
  pushUndo();
  st.lastHit = hit.point.toArray();
  brush(hit.point, tool() === 'paint' ? 1 : 0);
  colour();
});
renderer.domElement.addEventListener('pointermove', (ev) => {
  if (!painting) return;
  const hit = pick(ev);
  if (!hit) return;
  st.lastHit = hit.point.toArray();
  if (brush(hit.point, tool() === 'paint' ? 1 : 0)) colour();
});
function endPaint() {
  if (!painting) return;
  painting = false;
  controls.enabled = true;
  changed();
}
renderer.domElement.addEventListener('pointerup', endPaint);
renderer.domElement.addEventListener('pointercancel', endPaint);

async function fill(kind) {
  const name = $(kind === 'part' ? 'part' : 'named').value;
  if (!st.sid || !name) return;
  const r = await (await api(`s/${st.sid}/fill`, { method: 'POST', json: { [kind]: name } })).json();
  pushUndo();
  for (const t of r.faces) st.painted[t] = 1;
  colour();
  changed();
}

// ---- exports --------------------------------------------------------------------------------
function download(buf, name) {
  const a = document.createElement('a');
  a.href = URL.createObjectURL(new Blob([buf]));
  a.download = name;
  a.click();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}
async function exportMask() {
  const mask = maskSpec(st.painted);
  if (!mask) throw new Error('paint a mask first');
  return (await api(`s/${st.sid}/export/mask`, { method: 'POST', json: { mask } })).arrayBuffer();
}
async function exportMesh(kind) {
  const spec = editSpec();
  if (!spec) throw new Error('encode a pose first');
  return (await api(`s/${st.sid}/export/${kind}`, { method: 'POST', json: spec })).arrayBuffer();
}
async function commandLine() {
  const spec = editSpec();
  if (!spec) throw new Error('encode a pose first');
  const r = await (await api(`s/${st.sid}/command`, { method: 'POST', json: spec })).json();
  let text = r.command + (r.result ? `\n# result: ${r.result}` : '');
  if (r.mask_files.length) text += `\n# masks: export each layer's mask as ${r.mask_files.join(', ')}`;
  if (r.note) text += `\n# note: ${r.note}`;
  return text;
}

// ---- wiring ---------------------------------------------------------------------------------
const guard = (f) => async (...a) => { try { await f(...a); } catch (e) { status(e.message, true); progress(0); } };
$('open').onclick = guard(async () => {
  const file = $('sourceFile').files[0];
  let src = $('source').value;
  if (file) { src = await upload(file); $('sourceFile').value = ''; }
  await openSession(src);
});
$('encode').onclick = guard(() => encodePose());
const posePicker = createPosePicker({ subject: $('poseSubject'), filter: $('poseFilter'), list: $('pose'),
  count: $('poseCount'), onEncode: guard(() => encodePose()) });
$('encodeAll').onclick = guard(encodeAll);
for (const id of ['alpha', 'k', 'c', 'soft']) $(id).addEventListener('input', () => { showSliders(); changed(); });
$('radius').addEventListener('input', showSliders);
$('mode').onchange = changed;
$('frame').onchange = changed;
$('target').onchange = changed;
$('from').onchange = changed;
$('op').onchange = () => {
  const op = $('op').value;
  $('statsBox').classList.toggle('hidden', op !== 'stats');
  $('mixBox').classList.toggle('hidden', op !== 'mix');
  $('fromRow').classList.toggle('hidden', op !== 'partial');
  refreshCodes();
  changed();
};
$('colors').onchange = colour;
for (const r of document.querySelectorAll('input[name=shade]'))
  r.onchange = () => { material.flatShading = r.value === 'flat' && r.checked; material.needsUpdate = true; redraw(); };
$('addLayer').onclick = () => {
  const code = $('target').value;
  if (!code) return;
  const c = st.codes.find((x) => x.code === code);
  st.layers.push({ code, name: c ? c.name : code, mask: maskSpec(st.painted) });
  renderLayers();
  changed();
};
$('fillPart').onclick = guard(() => fill('part'));
$('fillNamed').onclick = guard(() => fill('named'));
$('clear').onclick = () => { if (!st.painted) return; pushUndo(); st.painted.fill(0); colour(); changed(); };
$('undo').onclick = () => { if (!st.undo.length) return; st.painted = st.undo.pop(); colour(); changed(); };
$('expPly').onclick = guard(async () => download(await exportMesh('ply'), 'edit.ply'));
$('expObj').onclick = guard(async () => download(await exportMesh('obj'), 'edit.obj'));
$('expMask').onclick = guard(async () => download(await exportMask(), 'mask.npy'));
$('expCmd').onclick = guard(async () => { $('cmd').value = await commandLine(); });
window.addEventListener('beforeunload', () => {
  if (st.sid) api(`s/${st.sid}/close`, { method: 'POST', keepalive: true }).catch(() => {});
});

// The test hook (web/test/editor.test.mjs): read-only views and the same actions as the buttons.
window.__pandas = {
  state: st,
  ready: false,
  displayed: () => Array.from(mesh.geometry.attributes.position.array),
  painted: () => { const f = []; st.painted.forEach((v, t) => { if (v) f.push(t); }); return f; },
  idle: () => !st.inflight && !st.pending && st.shownVersion === st.version,
  openSession: (src) => openSession(src),
  encodePose: () => encodePose(),
  posePicker: () => posePicker,
  exportMask: async () => Array.from(new Uint8Array(await exportMask())),
  commandLine: () => commandLine(),
  partFaces: async (part) => (await (await api(`s/${st.sid}/fill`, { method: 'POST', json: { part } })).json()).faces,
  screenOf: (p) => {
    const v = new THREE.Vector3(p[0], p[1], p[2]).project(camera), r = renderer.domElement.getBoundingClientRect();
    return [r.left + (v.x + 1) / 2 * r.width, r.top + (1 - v.y) / 2 * r.height];
  },
  canvasCentre: () => { const r = renderer.domElement.getBoundingClientRect(); return [r.left + r.width / 2, r.top + r.height / 2]; },
};

resize();
frame();
guard(async () => {
  await loadInfo();
  await openSession('default');
  window.__pandas.ready = true;
})();
