// web/test/posepicker.test.mjs — the pose picker's grouping and filtering (web/src/posepicker.js)
// without a browser, on a list shaped like ../shared/data/mh_hand_xl's (30 subjects, 1532 poses)
// plus two uploads.  `make test-web` runs it before the browser test.
import { ALL, UPLOADS, filterPoses, groupPoses } from '../src/posepicker.js';

let passed = 0, failed = 0;
function check(cond, what) {
  if (cond) { passed++; console.log(`ok   ${what}`); } else { failed++; console.log(`FAIL ${what}`); }
}
const names = ['fist', 'flat', 'claw', 'point', 'fist-t025', 'fist-t050', 'index-flex', 'callme'];
const items = [];
for (let s = 1; s <= 30; s++) {
  const subj = 'h' + String(s).padStart(2, '0');
  const n = s <= 2 ? 52 : 51;                       // 2 x 52 + 28 x 51 = 1532
  for (let k = 0; k < n; k++) {
    const nm = k < names.length ? names[k] : 'rnd' + String(k).padStart(3, '0');
    items.push({ id: `pose:${s - 1}:${k}`, name: `${subj}_${nm}`, subject: subj });
  }
}
items.push({ id: 'upload:1', name: 'scan_fist' }, { id: 'upload:2', name: 'my_hand' });

const g = groupPoses(items);
check(g.length === 31 && g[0].id === 'h01' && g[29].id === 'h30' && g[30].id === UPLOADS,
  `groupPoses: 30 subjects in order, then uploads (${g.length} groups)`);
check(g[0].n === 52 && g[2].n === 51 && g[30].n === 2 && g.reduce((a, x) => a + x.n, 0) === 1534,
  'groupPoses: the pose count of each group');
check(filterPoses(items, ALL, '').length === 1534, 'no subject, no filter: every pose');
const h07 = filterPoses(items, 'h07', '');
check(h07.length === 51 && h07.every((p) => p.subject === 'h07'), 'a subject: exactly its 51 poses');
const fists = filterPoses(items, ALL, 'FIST');
check(fists.length === 3 * 30 + 1 && fists.every((p) => p.name.toLowerCase().includes('fist')),
  `filter "FIST" (any case) on all subjects: the 3 fist poses of each subject and the upload (${fists.length})`);
const two = filterPoses(items, ALL, ' fist  h12 ');
check(two.length === 3 && two.every((p) => p.subject === 'h12'), 'every word must match: "fist h12" = h12\'s three');
check(filterPoses(items, 'h03', 'index').map((p) => p.name).join() === 'h03_index-flex', 'subject + filter: one pose');
check(filterPoses(items, UPLOADS, '').map((p) => p.id).join() === 'upload:1,upload:2', 'uploads: the entries without a subject');
check(filterPoses(items, ALL, 'nothing-like-this').length === 0, 'a filter matching nothing: empty');
const order = filterPoses(items, ALL, 'rnd010').map((p) => p.subject);
check(order.length === 30 && order.every((s, i) => s === 'h' + String(i + 1).padStart(2, '0')), 'matches keep the list order');
console.log(`posepicker: ${passed} passed, ${failed} failed`);
process.exit(failed ? 1 : 0);
