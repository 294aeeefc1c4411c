// The page: query by a dropped mesh or a stored shape, browse the collection, evaluate it.
// Views are picked by the URL's hash (#query, #browse, #evaluate).
import * as api from './api.js';
import { formatOf, parseMesh } from './meshes.js';
import { drawThumbnail, InteractiveViewer, webglAvailable } from './viewer.js';

const $ = (id) => document.getElementById(id);
const fmt = (x, digits = 3) => (Number.isFinite(x) ? x.toFixed(digits) : String(x));

// What the last query took, for people and for the browser test (tests/browser/).
window.shapeApp = { lastQuery: null };

function showMessage(text, isError = true) {
  const m = $('message');
  m.textContent = text;
  m.className = isError ? 'error' : '';
  m.hidden = !text;
}

function showError(e) {
  showMessage(e instanceof api.ApiError ? `${e.code}: ${e.message}` : String(e.message || e));
}

// ---- shapes, their meshes and pictures ----

const geometries = new Map(); // id -> Promise<BufferGeometry>
function geometryOf(id) {
  if (!geometries.has(id)) {
    const p = api.mesh(id).then(({ bytes, format }) => parseMesh(bytes, format));
    p.catch(() => geometries.delete(id));
    geometries.set(id, p);
  }
  return geometries.get(id);
}

// Thumbnails are drawn one after another (one WebGL context), in the order asked.
let drawing = Promise.resolve();
function drawLater(canvas, geometryPromise) {
  const done = drawing.then(async () => {
    try {
      const g = await geometryPromise;
      if (!drawThumbnail(g, canvas)) canvas.replaceWith(noPicture('no WebGL in this browser'));
    } catch (e) {
      canvas.replaceWith(noPicture(e.message || String(e)));
    }
  });
  drawing = done;
  return done;
}

function noPicture(why) {
  const d = document.createElement('div');
  d.className = 'no-picture';
  d.textContent = why;
  return d;
}

function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === 'class') e.className = v;
    else if (k.startsWith('data-')) e.setAttribute(k, v);
    else e[k] = v;
  }
  for (const c of children) if (c !== null && c !== undefined) e.append(c);
  return e;
}

// A card for a stored shape: its picture, name, label and id (and `extra` lines).
function shapeCard(shape, extra = []) {
  const canvas = el('canvas', { width: 160, height: 160 });
  const card = el(
    'li',
    { class: 'card', tabIndex: 0, 'data-id': shape.id },
    canvas,
    el('div', { class: 'name' }, shape.name),
    el('div', { class: 'label' }, shape.label || '(no label)'),
    ...extra,
  );
  card.addEventListener('click', () => inspect(shape.id));
  card.addEventListener('keydown', (e) => {
    if (e.key === 'Enter') inspect(shape.id);
  });
  return { card, drawn: drawLater(canvas, geometryOf(shape.id)) };
}

// ---- query ----

function queryK() {
  return parseInt($('query-k').value, 10);
}

function showQueryShape(caption, geometryPromise) {
  const fig = $('query-shape');
  fig.hidden = false;
  fig.querySelector('figcaption').textContent = caption;
  let canvas = fig.querySelector('canvas, .no-picture');
  const fresh = el('canvas', { width: 200, height: 200 });
  canvas.replaceWith(fresh);
  canvas = fresh;
  drawLater(canvas, geometryPromise);
}

async function showResults(reply, started, what) {
  const list = $('results');
  list.dataset.state = 'drawing';
  list.replaceChildren();
  const drawn = [];
  reply.matches.forEach((m, rank) => {
    const levels = (m.level_distances || []).map((d) => fmt(d)).join(' · ');
    const parts = [
      el('div', { class: 'distance' }, `#${rank + 1}  distance ${fmt(m.distance, 4)}`),
      el('div', { class: 'levels', title: 'per-level ISPM distances B0 … BL' }, `levels ${levels}`),
    ];
    if (m.spectrum_distance) {
      parts.push(el('div', { class: 'levels', title: 'the spectrum channel (eigenvalues)' },
        `spectrum ${fmt(m.spectrum_distance)}`));
    }
    const { card, drawn: d } = shapeCard(m, parts);
    list.append(card);
    drawn.push(d);
  });
  const listed = performance.now() - started;
  $('query-status').textContent =
    `${reply.matches.length} results for ${what} in ${Math.round(listed)} ms ` +
    `(server ${fmt(reply.seconds, 3)} s, vocabulary ${reply.vocabulary_id}, ` +
    `${reply.candidates} candidates scored)` +
    (reply.query_simplified_from
      ? `; its ${reply.query_simplified_from} faces were simplified to ${reply.query_faces}, ` +
        'the collection\'s median, to compare it at the collection\'s resolution'
      : '');
  await Promise.all(drawn);
  const withViews = performance.now() - started;
  window.shapeApp.lastQuery = {
    what,
    listedMs: listed,
    withViewsMs: withViews,
    serverSeconds: reply.seconds,
    top: reply.matches[0] || null,
  };
  list.dataset.state = 'done';
}

async function runQuery(what, call, queryGeometry, started = performance.now()) {
  showMessage('');
  $('results').dataset.state = 'querying';
  $('query-status').textContent = `Querying with ${what}…`;
  showQueryShape(what, queryGeometry);
  try {
    const reply = await call();
    await showResults(reply, started, what);
  } catch (e) {
    $('results').dataset.state = 'error';
    $('query-status').textContent = `The query with ${what} failed.`;
    showError(e);
  }
}

async function queryFile(file) {
  const started = performance.now(); // from the drop (or the file chosen) to the results
  const format = formatOf(file.name);
  const bytes = await file.arrayBuffer();
  const geometry = Promise.resolve().then(() => parseMesh(bytes, format));
  await runQuery(file.name, () => api.queryByMesh(bytes, format, queryK()), geometry, started);
}

function queryStored(id) {
  location.hash = '#query';
  $('query-id-value').value = id;
  return runQuery(`shape ${id}`, () => api.queryById(id, queryK()), geometryOf(String(id)));
}

function setUpQuery() {
  const drop = $('drop');
  $('file').addEventListener('change', (e) => {
    if (e.target.files.length) queryFile(e.target.files[0]);
    e.target.value = '';
  });
  drop.addEventListener('dragover', (e) => {
    e.preventDefault();
    drop.classList.add('over');
  });
  drop.addEventListener('dragleave', () => drop.classList.remove('over'));
  drop.addEventListener('drop', (e) => {
    e.preventDefault();
    drop.classList.remove('over');
    if (e.dataTransfer.files.length) queryFile(e.dataTransfer.files[0]);
  });
  $('query-id').addEventListener('submit', (e) => {
    e.preventDefault();
    queryStored($('query-id-value').value);
  });
}

// ---- collection browser ----

const browse = { pages: [0], label: '', pageSize: 24 };

async function showPage() {
  const grid = $('browse-grid');
  grid.dataset.state = 'loading';
  try {
    const after = browse.pages[browse.pages.length - 1];
    const reply = await api.list({ after, limit: browse.pageSize, label: browse.label });
    grid.replaceChildren();
    const drawn = reply.shapes.map((s) => {
      const { card, drawn: d } = shapeCard(s, [el('div', { class: 'muted' }, `id ${s.id}`)]);
      grid.append(card);
      return d;
    });
    const first = (browse.pages.length - 1) * browse.pageSize;
    $('browse-status').textContent = reply.shapes.length
      ? `${first + 1}–${first + reply.shapes.length} of ${reply.total}` +
        (browse.label ? ` labelled ${browse.label}` : '')
      : 'no shapes';
    browse.next = reply.next_after_id !== '0' ? reply.next_after_id : null;
    $('browse-next').disabled = !browse.next;
    $('browse-prev').disabled = browse.pages.length < 2;
    await Promise.all(drawn);
    grid.dataset.state = 'done';
  } catch (e) {
    grid.dataset.state = 'error';
    showError(e);
  }
}

async function fillLabels() {
  try {
    const reply = await api.list({ limit: 1000 });
    const labels = [...new Set(reply.shapes.map((s) => s.label).filter((l) => l))].sort();
    $('labels').replaceChildren(...labels.map((l) => el('option', { value: l })));
  } catch {
    // the datalist only helps typing
  }
}

function setUpBrowse() {
  $('browse-form').addEventListener('submit', (e) => {
    e.preventDefault();
    browse.label = $('browse-label').value.trim();
    browse.pages = [0];
    showPage();
  });
  $('browse-next').addEventListener('click', () => {
    if (!browse.next) return;
    browse.pages.push(browse.next);
    showPage();
  });
  $('browse-prev').addEventListener('click', () => {
    if (browse.pages.length > 1) browse.pages.pop();
    showPage();
  });
}

// ---- evaluation ----

const kMeasures = [
  ['nn', 'NN'],
  ['ft', 'FT'],
  ['st', 'ST'],
  ['e', 'E'],
  ['dcg', 'DCG'],
];

function scoresTable(table, rows) {
  const head = el('tr', {}, el('th', {}, 'class'), ...kMeasures.map(([, n]) => el('th', {}, n)));
  table.replaceChildren(
    el('thead', {}, head),
    el(
      'tbody',
      {},
      ...rows.map((r) =>
        el('tr', {}, el('td', {}, r.name), ...kMeasures.map(([k]) => el('td', {}, fmt(r[k])))),
      ),
    ),
  );
}

// The precision-recall curve as SVG (recall on x, precision on y, both 0..1).
function prCurve(recall, precision) {
  const W = 360;
  const H = 300;
  const L = 48;
  const B = 40;
  const T = 12;
  const R = 12;
  const x = (r) => L + r * (W - L - R);
  const y = (p) => H - B - p * (H - B - T);
  const ns = 'http://www.w3.org/2000/svg';
  const svg = document.createElementNS(ns, 'svg');
  svg.setAttribute('viewBox', `0 0 ${W} ${H}`);
  svg.setAttribute('width', W);
  svg.setAttribute('height', H);
  const add = (tag, attrs, text) => {
    const e = document.createElementNS(ns, tag);
    for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
    if (text !== undefined) e.textContent = text;
    svg.append(e);
    return e;
  };
  for (let i = 0; i <= 10; i += 2) {
    const v = i / 10;
    add('line', { x1: x(0), x2: x(1), y1: y(v), y2: y(v), class: 'grid' });
    add('line', { x1: x(v), x2: x(v), y1: y(0), y2: y(1), class: 'grid' });
    add('text', { x: L - 6, y: y(v) + 4, 'text-anchor': 'end' }, v.toFixed(1));
    add('text', { x: x(v), y: H - B + 16, 'text-anchor': 'middle' }, v.toFixed(1));
  }
  add('text', { x: (L + W - R) / 2, y: H - 6, 'text-anchor': 'middle' }, 'recall');
  add('text', { x: 12, y: (T + H - B) / 2, transform: `rotate(-90 12 ${(T + H - B) / 2})`,
    'text-anchor': 'middle' }, 'precision');
  const points = recall.map((r, i) => `${x(r).toFixed(1)},${y(precision[i]).toFixed(1)}`);
  add('polyline', { points: points.join(' '), class: 'curve' });
  return svg;
}

async function runEvaluate() {
  const out = $('evaluate-out');
  const status = $('evaluate-status');
  out.dataset.state = 'running';
  status.textContent = 'Evaluating…';
  showMessage('');
  try {
    const r = await api.evaluate();
    scoresTable($('evaluate-overall'), [r.overall]);
    scoresTable($('evaluate-classes'), r.per_class);
    $('pr-curve').replaceChildren(prCurve(r.recall, r.precision));
    status.textContent =
      `${r.shapes} labelled shapes, ${r.per_class.length} classes, vocabulary ` +
      `${r.vocabulary_id}, ${fmt(r.seconds, 2)} s`;
    out.hidden = false;
    out.dataset.state = 'done';
  } catch (e) {
    out.dataset.state = 'error';
    status.textContent = 'The evaluation failed.';
    showError(e);
  }
}

// ---- inspector ----

let viewer;
async function inspect(id) {
  const dialog = $('inspector');
  $('inspector-title').textContent = `shape ${id}`;
  $('inspector-info').replaceChildren();
  $('inspector-download').href = `/api/shapes/${id}/mesh`;
  $('inspector-query').onclick = () => {
    dialog.close();
    queryStored(id);
  };
  if (!dialog.open) dialog.showModal();
  try {
    const info = await api.get(id);
    $('inspector-title').textContent = info.name;
    const rows = [
      ['id', info.id],
      ['label', info.label || '(none)'],
      ['vertices', info.vertices],
      ['faces', info.faces],
      ['file', `${info.format}, ${info.mesh_bytes} bytes`],
      ['stored', info.created_at],
      ['eigenpairs', `${info.eigenpairs} (max residual ${Number(info.max_residual).toExponential(1)})`],
      ['histogram', info.has_histogram ? 'under the active vocabulary' : 'none yet'],
      ['content hash', info.content_hash],
    ];
    for (const [k, v] of Object.entries(info.metadata || {})) rows.push([k, v]);
    $('inspector-info').replaceChildren(
      ...rows.flatMap(([k, v]) => [el('dt', {}, k), el('dd', {}, String(v))]),
    );
    const view = $('inspector-view');
    if (!webglAvailable()) {
      view.replaceChildren(noPicture('no WebGL in this browser'));
      return;
    }
    if (!viewer) viewer = new InteractiveViewer(view);
    viewer.show(await geometryOf(String(id)));
    view.dataset.state = 'done';
  } catch (e) {
    showError(e);
  }
}

// ---- views and start ----

function showView() {
  const name = (location.hash || '#query').slice(1);
  for (const v of ['query', 'browse', 'evaluate']) $(`view-${v}`).hidden = v !== name;
  for (const a of document.querySelectorAll('nav a'))
    a.classList.toggle('active', a.dataset.view === name);
  if (name === 'browse' && !$('browse-grid').dataset.state) showPage();
}

async function refreshStats() {
  try {
    const s = await api.stats();
    $('stats').textContent =
      `${s.shapes} shapes (${s.labelled} labelled) · ` +
      (s.active ? `vocabulary ${s.active.id}` : 'no vocabulary yet') +
      ` · index ${s.index}`;
  } catch (e) {
    showError(e);
  }
}

function start() {
  $('token').value = api.getToken();
  $('token').addEventListener('change', (e) => {
    api.setToken(e.target.value);
    refreshStats();
  });
  setUpQuery();
  setUpBrowse();
  $('evaluate-run').addEventListener('click', runEvaluate);
  window.addEventListener('hashchange', showView);
  showView();
  refreshStats();
  fillLabels();
  if (!webglAvailable()) showMessage('This browser has no WebGL: shapes are listed without 3D views.');
  document.body.dataset.ready = 'true';
}

start();
