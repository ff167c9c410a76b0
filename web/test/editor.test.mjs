// web/test/editor.test.mjs — `make test-web`: the editor page in a real browser (Debian's
// chromium, headless, driven by puppeteer-core; no browser download) against a real
// `pandas serve` on 127.0.0.1 with a model trained briefly here on a tiny synthetic hand.
//   node web/test/editor.test.mjs BUILD
// Checks: the page loads and opens the default source; the pose picker starts on the source's
// subject, its filter narrows the list and Enter in it encodes the pose (job polled, page
// responsive); with 1532 poses of 30 subjects (the size of mh_hand_xl, set through the hook) it
// groups by subject, filters by every word, clears on Escape and moves by the arrow keys; a brush stroke by real pointer events paints exactly the faces whose centroid
// lies within the brush radius of the hit point; moving the alpha slider moves the painted region
// and leaves the rest in place (vertex buffer read through window.__pandas); the exported mask
// (.npy, int64 face indices) equals the painted faces; the command line names the mask and the
// alpha step; fill part, a mix layer, an uploaded target of another connectivity and statistics
// decode; no page error.  Screenshot (the
// index finger filled, alpha 1): BUILD/web-test/editor.png.  PN_WEB_VERTICES=N (default 400)
// runs on a hand of N vertices for latency (the briefly trained model barely moves larger ones).
// Ends with "test-web: N passed, N failed".
import { spawn, execFileSync } from 'node:child_process';
import { existsSync, mkdirSync, writeFileSync } from 'node:fs';
import { join, resolve } from 'node:path';
import puppeteer from 'puppeteer-core';

const build = resolve(process.argv[2] || 'build');
const pandas = join(build, 'pandas');
// PN_WEB_VERTICES=N: a hand of about N vertices (default 400) in BUILD/web-test[-N]
const nvert = process.env.PN_WEB_VERTICES || '400';
const work = join(build, nvert === '400' ? 'web-test' : `web-test-${nvert}`);
const chromium = process.env.CHROMIUM || '/usr/bin/chromium';
let passed = 0, failed = 0;
function check(cond, what) {
  if (cond) { passed++; console.log(`ok   ${what}`); } else { failed++; console.log(`FAIL ${what}`); }
}
function run(args) { execFileSync(pandas, args, { cwd: work, stdio: ['ignore', 'ignore', 'inherit'] }); }

mkdirSync(work, { recursive: true });
if (!existsSync(join(work, 'data', 'dataset.json')))
  run(['synth', 'hand', '--out', 'data', '--identities', '1', '--poses', '2', '--sequences', '0',
       '--vertices', nvert, '--remeshed', '1', '--seed', '3', '--quiet']);
if (!existsSync(join(work, 'model.safetensors')))
  run(['train', '--data', 'data', '--out', 'model.safetensors', '--width', '8', '--blocks', '1',
       '--k-eig', '16', '--latent', '16', '--decoder-width', '16', '--decoder-layers', '2',
       '--dropout', '0', '--lr', '1e-2', '--steps', '200', '--val-every', '0', '--cache', 'cache']);

// the server, on a port the system picks
const server = spawn(pandas, ['serve', '--model', 'model.safetensors', '--data', 'data', '--cache',
  'cache', '--assets', join(build, 'web'), '--port', '0', '--quiet'], { cwd: work, stdio: ['ignore', 'pipe', 'inherit'] });
const url = await new Promise((res, rej) => {
  let out = '';
  const timer = setTimeout(() => rej(new Error('pandas serve printed no URL in 30 s')), 30000);
  server.stdout.on('data', (d) => {
    out += d;
    const m = out.match(/open (http:\/\/127\.0\.0\.1:\d+\/\S*)/);
    if (m) { clearTimeout(timer); res(m[1]); }
  });
  server.on('exit', (c) => rej(new Error(`pandas serve exited with ${c}`)));
});
console.log(`server: ${url}`);

const browser = await puppeteer.launch({
  executablePath: chromium,
  headless: true,
  args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--window-size=1280,800'],
  defaultViewport: { width: 1280, height: 800 },
});
const errors = [];
let code = 1;
try {
  const page = await browser.newPage();
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  await page.goto(url);
  await page.waitForFunction(() => window.__pandas && window.__pandas.ready, { timeout: 60000 });
  const st0 = await page.evaluate(() => ({ nv: __pandas.state.nv, nf: __pandas.state.nf, me: __pandas.state.meanEdge }));
  check(st0.nv > 100 && st0.nf > 100, `page opened the default source (${st0.nv} vertices, ${st0.nf} faces)`);

  // encode a pose (index-flex: the index finger bends) from the keyboard: filter, Enter
  const picker0 = await page.evaluate(() => ({
    subject: document.getElementById('poseSubject').value, mine: __pandas.state.subjectId,
    shown: [...document.querySelectorAll('#pose option')].map((o) => o.textContent),
    all: __pandas.state.info.poses.filter((p) => p.subject === __pandas.state.subjectId).length,
  }));
  check(picker0.subject === picker0.mine && picker0.shown.length === picker0.all && picker0.all > 0,
    `the pose picker starts on the source's subject ${picker0.mine} (${picker0.shown.length} poses listed)`);
  await page.click('#poseFilter');
  await page.keyboard.type('index-fl');
  const filteredNames = await page.evaluate(() => [...document.querySelectorAll('#pose option')].map((o) => o.textContent));
  const poseId = await page.evaluate(() => document.getElementById('pose').value);
  check(filteredNames.length >= 1 && filteredNames.length < picker0.shown.length &&
    filteredNames.every((n) => n.includes('index-fl')) && /^pose:/.test(poseId),
    `typing "index-fl" in the filter leaves ${filteredNames.join(', ')} (selected ${poseId})`);
  await page.keyboard.press('Enter');
  await page.waitForFunction(() => __pandas.state.codes.length === 1 && __pandas.idle(), { timeout: 60000 });
  const enc = await page.evaluate(() => __pandas.state.codes[0].name);
  check(enc.includes('index-flex'), `Enter in the filter encodes the selected pose (${enc})`);
  await page.keyboard.press('Escape');
  const cleared = await page.evaluate(() => document.getElementById('poseFilter').value === '' &&
    document.querySelectorAll('#pose option').length);
  check(cleared === picker0.shown.length, 'Escape clears the filter (the whole subject listed again)');

  // the picker at the size of mh_hand_xl: 1532 poses of 30 subjects (ids never encoded)
  const scale = await page.evaluate(() => {
    const P = __pandas.posePicker(), real = __pandas.state.info.poses.concat(__pandas.state.info.uploads);
    const many = [];
    for (let s = 1; s <= 30; s++)
      for (let k = 0; k < (s <= 2 ? 52 : 51); k++)
        many.push({ id: `fake:${s}:${k}`, subject: 'h' + String(s).padStart(2, '0'),
          name: `h${String(s).padStart(2, '0')}_${['fist', 'flat', 'fist-t050', 'claw'][k] || 'rnd' + String(k).padStart(3, '0')}` });
    P.setPoses(many);
    const subj = document.getElementById('poseSubject'), list = document.getElementById('pose');
    const out = { subjects: subj.options.length, opts: list.options.length, groups: list.querySelectorAll('optgroup').length };
    out.h12 = list.querySelector('optgroup[label="h12"]') ? list.querySelector('optgroup[label="h12"]').children.length : 0;
    window.__realPoses = real;
    return out;
  });
  check(scale.subjects === 31 && scale.opts === 1532 && scale.groups === 30 && scale.h12 === 51,
    `1532 poses: a subject select of ${scale.subjects} entries (all + 30), the list in ${scale.groups} subject groups (h12: ${scale.h12})`);
  await page.click('#poseFilter');
  await page.keyboard.type('fist h12');
  const f12 = await page.evaluate(() => ({
    names: [...document.querySelectorAll('#pose option')].map((o) => o.textContent),
    count: document.getElementById('poseCount').textContent, sel: document.getElementById('pose').value }));
  check(f12.names.join() === 'h12_fist,h12_fist-t050' && f12.count === '2 of 1532 poses' && f12.sel === 'fake:12:0',
    `filter "fist h12": ${f12.names.join(', ')} ("${f12.count}"), the first selected`);
  await page.keyboard.press('ArrowDown');
  const down = await page.evaluate(() => document.getElementById('pose').value);
  check(down === 'fake:12:2', `ArrowDown in the filter selects the next match (${down})`);
  await page.keyboard.press('Escape');
  await page.select('#poseSubject', 'h05');
  const h05 = await page.evaluate(() => ({ n: document.querySelectorAll('#pose option').length,
    groups: document.querySelectorAll('#pose optgroup').length,
    every: [...document.querySelectorAll('#pose option')].every((o) => o.textContent.startsWith('h05_')) }));
  check(h05.n === 51 && h05.groups === 0 && h05.every, `subject h05 chosen: its ${h05.n} poses only, ungrouped`);
  await page.click('#poseFilter');
  await page.keyboard.type('nothing-like-this');
  const none = await page.evaluate(() => [document.querySelectorAll('#pose option').length, document.getElementById('poseCount').textContent]);
  check(none[0] === 0 && /none matches/.test(none[1]), `a filter matching nothing says so ("${none[1]}")`);
  await page.keyboard.press('Escape');
  await page.evaluate(() => { const P = __pandas.posePicker(); P.setPoses(window.__realPoses); P.setSubject(__pandas.state.subjectId); });
  // alpha 0 first: the view shows X, so the brush works on the source geometry
  await page.evaluate(() => { const a = document.getElementById('alpha'); a.value = '0'; a.dispatchEvent(new Event('input')); });
  await page.waitForFunction(() => __pandas.idle(), { timeout: 30000 });
  const before = await page.evaluate(() => ({ V: __pandas.displayed(), F: Array.from(__pandas.state.F), X: Array.from(__pandas.state.X) }));
  let d0 = 0;
  for (let i = 0; i < before.V.length; i++) d0 = Math.max(d0, Math.abs(before.V[i] - before.X[i]));
  check(d0 < 1e-6, `alpha 0 shows the source (max |V - X| = ${d0.toExponential(2)})`);

  // paint: one click of the brush near the tip of the index finger (a known region: the part
  // labels give the finger; the face one mean edge from its far end, facing the camera)
  const radius = 2.5 * st0.me;
  await page.click('input[name=tool][value=paint]');
  await page.evaluate((r) => { const e = document.getElementById('radius'); e.value = String(r); e.dispatchEvent(new Event('input')); }, radius);
  const rad = await page.evaluate(() => parseFloat(document.getElementById('radius').value));
  const part = await page.evaluate(() => __pandas.partFaces('index'));
  check(part.length > 10, `the index finger has ${part.length} labelled faces`);
  const { V: X0, F: F0 } = before;
  const cen = [0, 1, 2].map((c) => { let a = 0; for (let v = 0; v < X0.length / 3; v++) a += X0[3 * v + c]; return a / (X0.length / 3); });
  const fc = (t) => [0, 1, 2].map((c) => (X0[3 * F0[3 * t] + c] + X0[3 * F0[3 * t + 1] + c] + X0[3 * F0[3 * t + 2] + c]) / 3);
  const dist = (a, b) => Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
  let tip = fc(part[0]);
  for (const t of part) if (dist(fc(t), cen) > dist(tip, cen)) tip = fc(t);
  let aim = null, best = Infinity;
  for (const t of part) {
    const [a, b, c] = [0, 1, 2].map((k) => X0.slice(3 * F0[3 * t + k], 3 * F0[3 * t + k] + 3));
    const nz = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);   // normal's z (unnormalised)
    const e = Math.abs(dist(fc(t), tip) - st0.me);
    if (nz > 0 && e < best) { best = e; aim = fc(t); }
  }
  const [cx, cy] = await page.evaluate((p) => __pandas.screenOf(p), aim);
  await page.mouse.move(cx, cy);
  await page.mouse.down();
  await page.mouse.up();
  await page.waitForFunction(() => __pandas.idle(), { timeout: 30000 });
  const painted = await page.evaluate(() => __pandas.painted());
  const hit = await page.evaluate(() => __pandas.state.lastHit);
  check(hit !== null && painted.length > 0 && dist(hit, aim) < st0.me,
    `the brush hit the finger where aimed and painted ${painted.length} faces`);
  const expect = [];
  const { V, F } = before;
  for (let t = 0; t < F.length / 3; t++) {
    let d2 = 0;
    for (let c = 0; c < 3; c++) {
      const x = (V[3 * F[3 * t] + c] + V[3 * F[3 * t + 1] + c] + V[3 * F[3 * t + 2] + c]) / 3 - hit[c];
      d2 += x * x;
    }
    if (d2 <= rad * rad) expect.push(t);
  }
  check(JSON.stringify(expect) === JSON.stringify(painted),
    `painted faces = faces within the brush radius ${rad.toPrecision(3)} of the hit (${expect.length})`);

  // move the alpha slider: inside moves, outside stays
  await page.evaluate(() => { const a = document.getElementById('alpha'); a.value = '0.6'; a.dispatchEvent(new Event('input')); });
  await page.waitForFunction(() => __pandas.idle(), { timeout: 30000 });
  const after = await page.evaluate(() => __pandas.displayed());
  const inside = new Uint8Array(V.length / 3);
  for (const t of painted) for (let c = 0; c < 3; c++) inside[F[3 * t + c]] = 1;
  // outside: vertices sharing no face with a painted vertex (the one-ring border excluded)
  const near = inside.slice();
  for (let t = 0; t < F.length / 3; t++)
    if (inside[F[3 * t]] || inside[F[3 * t + 1]] || inside[F[3 * t + 2]]) for (let c = 0; c < 3; c++) near[F[3 * t + c]] = 1;
  let din = 0, dout = 0, nout = 0;
  for (let v = 0; v < inside.length; v++) {
    const d = Math.hypot(after[3 * v] - V[3 * v], after[3 * v + 1] - V[3 * v + 1], after[3 * v + 2] - V[3 * v + 2]);
    if (inside[v]) din = Math.max(din, d); else if (!near[v]) { dout = Math.max(dout, d); nout++; }
  }
  check(din > 1e-4 * st0.me, `alpha 0.6 moves the painted region (max ${din.toExponential(2)})`);
  check(nout > inside.length / 2 && dout <= 0.1 * din,
    `the rest stays in place (${nout} vertices beyond the border ring: max ${dout.toExponential(2)} <= 10 % of inside)`);
  // latency: 30 slider moves, each waited for (input event -> vertices on the page)
  const lat = await page.evaluate(async () => {
    const a = document.getElementById('alpha'), server = [], round = [];
    for (let i = 0; i < 30; i++) {
      a.value = String(((i * 37) % 100) / 100);
      a.dispatchEvent(new Event('input'));
      while (!__pandas.idle()) await new Promise((r) => setTimeout(r, 1));
      server.push(__pandas.state.lastServerMs);
      round.push(__pandas.state.lastRoundMs);
    }
    a.value = '0.6';
    a.dispatchEvent(new Event('input'));
    while (!__pandas.idle()) await new Promise((r) => setTimeout(r, 1));
    const med = (x) => x.slice().sort((p, q) => p - q)[x.length >> 1];
    return [med(server), med(round), Math.max(...round)];
  });
  console.log(`latency (${st0.nv} vertices, 30 slider moves): server decode median ${lat[0].toFixed(2)} ms, ` +
    `slider to vertices median ${lat[1].toFixed(2)} ms, max ${lat[2].toFixed(2)} ms`);

  // the mask export: an int64 list of the painted face indices (pandas mask's rule)
  const bytes = Buffer.from(await page.evaluate(() => __pandas.exportMask()));
  const hl = bytes.readUInt16LE(8), header = bytes.subarray(10, 10 + hl).toString();
  const data = bytes.subarray(10 + hl);
  const faces = [];
  for (let i = 0; i + 8 <= data.length; i += 8) faces.push(Number(data.readBigInt64LE(i)));
  check(header.includes("'<i8'") && JSON.stringify(faces) === JSON.stringify(painted),
    `the exported mask.npy lists the ${painted.length} painted faces`);
  const cmd = await page.evaluate(() => __pandas.commandLine());
  check(/pandas partial .*--mask mask\.npy.*--steps 6/.test(cmd) && cmd.includes('partial_003.ply'),
    'the command line reproduces the edit (partial, mask.npy, alpha 3/5)');
  check(!cmd.includes('--frame'), 'the default parent frame needs no --frame on the command line');
  // the frame selector: world reaches the server, and the command line says --frame world
  await page.select('#frame', 'world');
  await page.waitForFunction(() => __pandas.idle(), { timeout: 30000 });
  const cmdw = await page.evaluate(() => __pandas.commandLine());
  const errw = await page.evaluate(() => document.getElementById('status').className === 'err');
  check(cmdw.includes('--frame world') && !errw, 'frame: world reaches the server (--frame world)');
  await page.select('#frame', 'parent');
  await page.waitForFunction(() => __pandas.idle(), { timeout: 30000 });

  // the other tools, briefly: fill a part, mix layers, statistics over the identity's poses
  const statusErr = () => page.evaluate(() => document.getElementById('status').className === 'err' ? document.getElementById('status').textContent : null);
  await page.select('#part', 'index');
  await page.click('#fillPart');
  await page.waitForFunction((n) => __pandas.painted().length > n && __pandas.idle(), { timeout: 30000 }, painted.length);
  const filled = await page.evaluate(() => __pandas.painted());
  check(part.every((t) => filled.includes(t)), `fill part adds the ${part.length} index faces (${filled.length} painted)`);
  // the screenshot: the whole finger painted, alpha 1, the command line shown
  await page.evaluate(() => { const a = document.getElementById('alpha'); a.value = '1'; a.dispatchEvent(new Event('input')); });
  await page.waitForFunction(() => __pandas.idle(), { timeout: 30000 });
  await page.click('input[name=tool][value=orbit]');
  await page.click('#expCmd');
  await page.waitForFunction(() => document.getElementById('cmd').value.startsWith('pandas'), { timeout: 30000 });
  await page.screenshot({ path: join(work, 'editor.png') });
  console.log(`screenshot: ${join(work, 'editor.png')}`);
  await page.select('#op', 'mix');
  await page.click('#addLayer');
  await page.waitForFunction(() => __pandas.state.layers.length === 1 && __pandas.idle(), { timeout: 30000 });
  const mixV = await page.evaluate(() => __pandas.displayed());
  let dmix = 0;
  for (let i = 0; i < mixV.length; i++) dmix = Math.max(dmix, Math.abs(mixV[i] - X0[i]));
  check(dmix > 1e-4 * st0.me && !(await statusErr()), `a mix layer decodes (max displacement ${dmix.toExponential(2)})`);
  // an uploaded target of another connectivity (the remeshed pose of the synthetic set)
  const { readdirSync, readFileSync } = await import('node:fs');
  const remeshed = readdirSync(join(work, 'data', 'remeshed')).filter((f) => f.endsWith('.ply') && !f.includes('_rest'))[0];
  const upNv = parseInt(/element vertex (\d+)/.exec(readFileSync(join(work, 'data', 'remeshed', remeshed), 'latin1').slice(0, 2000))[1], 10);
  const n0 = await page.evaluate(() => __pandas.state.codes.length);
  const fileInput = await page.$('#poseFile');
  await fileInput.uploadFile(join(work, 'data', 'remeshed', remeshed));
  await page.click('#encode');
  await page.waitForFunction((n) => __pandas.state.codes.length === n + 1 && __pandas.idle(), { timeout: 60000 }, n0);
  const up = await page.evaluate(() => __pandas.state.codes[__pandas.state.codes.length - 1].name);
  check(upNv !== st0.nv && up.includes(remeshed.replace(/\.ply$/, '')) && !(await statusErr()),
    `an uploaded target of another connectivity (${remeshed}, ${upNv} vertices) encodes as ${up}`);
  await page.select('#op', 'stats');
  await page.click('#encodeAll');
  await page.waitForFunction(() => __pandas.state.codes.length >= 3 && __pandas.idle(), { timeout: 120000 });
  await new Promise((r) => setTimeout(r, 300));
  await page.waitForFunction(() => __pandas.idle() && !/encoding/.test(document.getElementById('status').textContent), { timeout: 120000 });
  await page.evaluate(() => { for (const [id, v] of [['k', '1'], ['c', '1.5']]) { const e = document.getElementById(id); e.value = v; e.dispatchEvent(new Event('input')); } });
  await page.waitForFunction(() => __pandas.idle(), { timeout: 30000 });
  const ncodes = await page.evaluate(() => __pandas.state.codes.length);
  check(!(await statusErr()), `statistics over ${ncodes} encoded poses, mode 1 at 1.5 sigma, decode without error`);
  await page.click('input[name=shade][value=flat]');
  await page.select('#colors', 'disp');
  await new Promise((r) => setTimeout(r, 200));
  check(errors.length === 0, `no page errors${errors.length ? ': ' + errors.join(' | ') : ''}`);
  code = failed ? 1 : 0;
} catch (e) {
  console.log(`FAIL ${e.stack || e}`);
  failed++;
} finally {
  await browser.close();
  const exited = new Promise((res) => server.on('exit', (c, sig) => res(c)));
  server.kill('SIGTERM');
  const c = await exited;
  check(c === 0, `pandas serve stops cleanly on SIGTERM (exit ${c})`);
  if (c !== 0) code = 1;
}
console.log(`test-web: ${passed} passed, ${failed} failed`);
writeFileSync(join(work, 'result.txt'), `${passed} passed, ${failed} failed\n`);
process.exit(failed ? 1 : code);
