// web/src/posepicker.js — the pose picker of the editor: thousands of poses grouped by subject,
// a subject select, a text filter and a list box, all usable from the keyboard.
//   subject select: "all subjects", one entry per subject (with its pose count), "uploads";
//   filter: case-insensitive, every word must occur in the pose's name or subject ("fist h0");
//   list: <select size=N> (the page's #pose, whose value is the pose id to encode); with all
//   subjects shown the poses are in one <optgroup> per subject.
// Keys: in the filter, ArrowDown / ArrowUp move the selection, Enter encodes it, Escape clears
// the filter; in the list, Enter (or a double click) encodes.  The pure functions below
// (groupPoses, filterPoses) carry the logic and are tested without a browser too.

export const ALL = '';
export const UPLOADS = '\u0000uploads';

// Subjects in first-seen order: [{ id, n }], uploads (entries without a subject) last.
export function groupPoses(items) {
  const counts = new Map();
  let uploads = 0;
  for (const it of items) {
    if (it.subject) counts.set(it.subject, (counts.get(it.subject) || 0) + 1);
    else uploads++;
  }
  const out = [...counts].map(([id, n]) => ({ id, n }));
  if (uploads) out.push({ id: UPLOADS, n: uploads });
  return out;
}

// The entries of subject (ALL: every one, UPLOADS: those without a subject) whose name or
// subject contains every word of query (case-insensitive), in their order.
export function filterPoses(items, subject, query) {
  const words = String(query || '').toLowerCase().split(/\s+/).filter(Boolean);
  return items.filter((it) => {
    if (subject === UPLOADS ? it.subject : subject !== ALL && it.subject !== subject) return false;
    const hay = (it.name + ' ' + (it.subject || '')).toLowerCase();
    return words.every((w) => hay.includes(w));
  });
}

// Wires the picker to its elements: { subject: <select>, filter: <input>, list: <select>,
// count: element for "N of M poses", onEncode: () => ... }.  Returns { setPoses(items),
// setSubject(id), value() }.
export function createPosePicker({ subject, filter, list, count, onEncode }) {
  let items = [];
  const subjectName = (id) => (id === UPLOADS ? 'uploads' : id);

  function render() {
    const keep = list.value;
    const shown = filterPoses(items, subject.value, filter.value);
    const frag = document.createDocumentFragment();
    let group = null, groupKey = null;
    for (const it of shown) {
      const key = it.subject || UPLOADS;
      if (subject.value === ALL && key !== groupKey) {
        group = document.createElement('optgroup');
        group.label = subjectName(key);
        frag.appendChild(group);
        groupKey = key;
      }
      (subject.value === ALL ? group : frag).appendChild(new Option(it.name, it.id));
    }
    list.replaceChildren(frag);
    if (shown.some((it) => it.id === keep)) list.value = keep;
    else list.selectedIndex = shown.length ? 0 : -1;
    count.textContent = shown.length === items.length ? `${items.length} poses`
      : `${shown.length} of ${items.length} poses${shown.length ? '' : ': none matches'}`;
  }

  function setPoses(next) {
    items = next;
    const was = subject.value;
    const groups = groupPoses(items);
    subject.replaceChildren(new Option(`all subjects (${groups.length})`, ALL),
      ...groups.map((g) => new Option(`${subjectName(g.id)} (${g.n})`, g.id)));
    subject.value = groups.some((g) => g.id === was) ? was : ALL;
    render();
  }

  function setSubject(id) {
    if ([...subject.options].some((o) => o.value === id)) subject.value = id;
    render();
  }

  function move(step) {
    const n = list.options.length;
    if (!n) return;
    list.selectedIndex = Math.min(n - 1, Math.max(0, list.selectedIndex + step));
    list.options[list.selectedIndex].scrollIntoView({ block: 'nearest' });
  }

  subject.addEventListener('change', render);
  filter.addEventListener('input', render);
  filter.addEventListener('keydown', (e) => {
    if (e.key === 'ArrowDown' || e.key === 'ArrowUp') { move(e.key === 'ArrowDown' ? 1 : -1); e.preventDefault(); }
    else if (e.key === 'Enter') { if (list.value) onEncode(); e.preventDefault(); }
    else if (e.key === 'Escape' && filter.value) { filter.value = ''; render(); e.preventDefault(); }
  });
  list.addEventListener('keydown', (e) => {
    if (e.key === 'Enter' && list.value) { onEncode(); e.preventDefault(); }
  });
  list.addEventListener('dblclick', () => { if (list.value) onEncode(); });
  return { setPoses, setSubject, value: () => list.value };
}
