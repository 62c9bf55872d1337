/* drivetrain web page: plain JS, no framework, no build step, no network but this origin.
 *
 * Data flow: every request goes through api(), which adds "Authorization: Bearer <token>"
 * when the token field (kept in sessionStorage) is filled, and turns a 401 into a banner.
 * Plot images and downloads are fetched the same way and shown through blob: URLs, with or
 * without a token (one code path; the CSP allows img-src blob:).
 *
 * - The form is built from GET /v1/model (units, defaults, ranges); an empty field is left
 *   out of the request, so the server's default applies. Values go to the server as typed
 *   (numbers as numbers, anything else as a string), so validation lives in one place: the
 *   422/400 problem's errors[{path, message}] are shown next to the field with that path.
 * - The job list polls GET /v1/jobs?view=brief (no per-signal indicators: ~1/4 of the bytes)
 *   every second while a job is queued or running, every 5 s otherwise. The selected job is
 *   kept in the URL hash; its indicators come from its full object, fetched once.
 * - A succeeded job shows five plots (/v1/jobs/{id}/plots/NAME.png) with the options of
 *   API.md (compare, scale, fmin/fmax, from/to) and links to its JSON and CSV; below, the
 *   dte TSA plot, the TSA indicators and, with a comparison job, the ranking of /v1/compare.
 * State lives in the one object `S`; render functions rebuild their part of the DOM. */
'use strict';

const S = {
  model: null,
  jobs: [],
  selected: location.hash.slice(1) || null,
  shown: null,      /* "id state" of the detail on screen, to rebuild only on change */
  plotGen: 0,       /* bumps on every plot reload; stale fetches are dropped */
  blobs: [],        /* object URLs of the plots on screen, revoked on reload */
  plotKinds: [],    /* the kind chosen for each of PLOTS (else its first kind) */
  diagGen: 0,       /* the same for the TSA plot and the ranking */
  diagBlob: null,
  full: {},         /* id -> full job object of a succeeded job (results never change) */
  timer: 0,
};

/* The form's main parameters: request paths, as the server names them in errors. */
const FIELDS = [
  ['Operating point', [
    ['params.engine.speed_rpm', 'Engine speed'],
    ['params.engine.Tp', 'Engine torque Tp'],
    ['params.engine.Tpm', 'Firing amplitude Tpm'],
    ['params.load.Td', 'Load torque Td'],
    ['params.brake.N', 'Brake pad force N'],
  ]],
  ['Defects', [
    ['params.defects.local.depth', 'Damage depth'],
    ['params.defects.local.tooth', 'Damaged tooth'],
    ['params.defects.profile.e12', 'Profile error e12'],
  ]],
  ['Output', [
    ['output.duration', 'Duration'],
    ['output.discard', 'Discarded transient'],
  ]],
];

/* The plots of a succeeded job: [signal, first kind, caption]. Each plot's kind is chosen
 * among GET /v1/model's plot_kinds (the server's table of kinds), and it is sent the options
 * of the controls below that its kind draws by (the kind's "uses"). */
const PLOTS = [
  ['dte', 'spectrum', 'Dynamic transmission error dte'],
  ['y2_dot', 'time', 'Block 2 (pinion) velocity y2_dot'],
  ['theta12_dot', 'time', 'Pinion angular velocity theta12_dot'],
  ['ftx', 'spectrum', 'Tangential clutch force ftx'],
  ['thetad', 'spectrum', 'Brake disc angle thetad'],
];
/* The plot options the controls set: option name -> control id. */
const PLOT_FIELDS = { scale: 'p-scale', fmin: 'p-fmin', fmax: 'p-fmax', from: 'p-from', to: 'p-to' };

const $ = (id) => document.getElementById(id);

/* el('div', {class: 'x', onclick: f}, child, 'text', ...): a new element. */
function el(tag, attrs, ...kids) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === undefined || v === null || v === false) continue;
    if (k.startsWith('on')) e.addEventListener(k.slice(2), v);
    else if (k === 'text') e.textContent = v;
    else e.setAttribute(k, v === true ? '' : v);
  }
  for (const c of kids.flat()) if (c !== null && c !== undefined) e.append(c);
  return e;
}

/* ---- API ---- */

function token() { return sessionStorage.getItem('drivetrain-token') || ''; }

function banner(msg) {
  const b = $('banner');
  b.hidden = !msg;
  b.textContent = msg || '';
}

/* fetch with the token; 401 shows the banner. Resolves to the Response. */
async function api(path, opts = {}) {
  const headers = Object.assign({}, opts.headers);
  if (token()) headers.Authorization = 'Bearer ' + token();
  const r = await fetch(path, Object.assign({}, opts, { headers }));
  if (r.status === 401) {
    banner(token() ? '401 Unauthorized: the server refused this token. Check the API token field.'
                   : '401 Unauthorized: this server needs a token. Enter it in the API token field.');
    $('token').classList.add('invalid');
  } else if (r.ok) {
    $('token').classList.remove('invalid');
    banner('');
  }
  return r;
}

/* The JSON of a response, or null when it has none. */
async function body(r) {
  try { return await r.json(); } catch (e) { return null; }
}

/* A one-line description of a failed response (problem+json's detail). */
async function problemText(r) {
  const p = await body(r);
  return r.status + ' ' + ((p && (p.detail || p.title)) || r.statusText);
}

/* ---- numbers ---- */

function fmt(v, digits = 4) {
  if (typeof v !== 'number' || !isFinite(v)) return String(v);
  if (v === 0) return '0';
  const a = Math.abs(v);
  if (a >= 1e5 || a < 1e-3) return v.toExponential(digits - 1).replace(/\.?0+e/, 'e').replace('e+', 'e');
  return String(+v.toPrecision(digits));
}

function range(p) {
  if (p.min === undefined && p.max === undefined) return '';
  return (p.min_open ? '(' : '[') + fmt(p.min) + ', ' + fmt(p.max) + (p.max_open ? ')' : ']');
}

/* ---- the form ---- */

function fieldInfo(path) {
  const m = S.model;
  if (path.startsWith('output.')) {
    const k = path.slice(7);
    return { unit: 's', default: m.output[k], description: '' };
  }
  const p = m.parameters.find((q) => 'params.' + q.path === path);
  return p ? Object.assign({}, p, { range: range(p) }) : { unit: '', default: '' };
}

function buildForm() {
  const sel = $('f-scenario');
  for (const s of S.model.scenarios)
    sel.append(el('option', { value: s.name, text: s.name }));
  sel.value = 'local';
  const hint = () => {
    const s = S.model.scenarios.find((q) => q.name === sel.value);
    $('f-scenario-hint').textContent =
      s && s.defects.length ? 'defects: ' + s.defects.join(', ') : 'no defects';
  };
  sel.addEventListener('change', hint);
  hint();
  const box = $('fields');
  for (const [group, fields] of FIELDS) {
    const fs = el('fieldset', {}, el('legend', { text: group }));
    for (const [path, label] of fields) {
      const info = fieldInfo(path);
      const id = 'f-' + path.replace(/\./g, '-');
      fs.append(el('div', { class: 'row' },
        el('label', { for: id, title: info.description || '' }, label),
        el('span', { class: 'input' },
          el('input', { id, type: 'text', inputmode: 'decimal', 'data-path': path,
                        placeholder: fmt(info.default), autocomplete: 'off' }),
          el('span', { class: 'unit', text: info.unit === '-' ? '' : info.unit })),
        el('span', { class: 'hint', title: 'valid range', text: info.range || '' }),
        el('span', { class: 'err', 'data-err': path })));
    }
    box.append(fs);
  }
  $('job-form').addEventListener('submit', submit);
}

/* Sets obj.a.b.c = v for path "a.b.c". */
function setPath(obj, path, v) {
  const keys = path.split('.');
  let o = obj;
  for (const k of keys.slice(0, -1)) o = o[k] = o[k] || {};
  o[keys[keys.length - 1]] = v;
}

function clearErrors() {
  for (const e of document.querySelectorAll('#job-form .err')) e.textContent = '';
  for (const e of document.querySelectorAll('#job-form .invalid')) e.classList.remove('invalid');
  $('form-error').hidden = true;
}

/* Shows each {path, message} by the field of that path; the rest in the general box. */
function showErrors(problem, status) {
  const general = [];
  for (const e of (problem && problem.errors) || []) {
    const slot = document.querySelector('#job-form [data-err="' + CSS.escape(e.path) + '"]');
    if (slot) {
      slot.textContent = e.message;
      const input = slot.parentElement.querySelector('input, select');
      if (input) input.classList.add('invalid');
    } else {
      general.push((e.path ? e.path + ': ' : '') + e.message);
    }
  }
  const marked = ((problem && problem.errors) || []).length - general.length;
  const head = status + ' ' + (marked > 0
    ? ((problem.title || 'error') + ': see the ' + (marked > 1 ? marked + ' fields' : 'field') + ' marked above')
    : ((problem && (problem.detail || problem.title)) || 'error'));
  const g = $('form-error');
  g.replaceChildren(el('div', { text: head }), ...general.map((t) => el('div', { text: t })));
  g.hidden = false;
}

async function submit(ev) {
  ev.preventDefault();
  clearErrors();
  const req = { scenario: $('f-scenario').value };
  const label = $('f-label').value.trim();
  if (label) req.label = label;
  for (const input of document.querySelectorAll('#fields input')) {
    const v = input.value.trim();
    if (!v) continue;
    const num = /^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$/.test(v);
    setPath(req, input.dataset.path, num ? Number(v) : v);
  }
  $('submit').disabled = true;
  try {
    const r = await api('/v1/jobs', { method: 'POST', body: JSON.stringify(req),
                                      headers: { 'Content-Type': 'application/json' } });
    const j = await body(r);
    if (r.status === 202 || r.status === 200) {
      select(j.id);
      await poll(); /* and poll every second while it runs */
    } else {
      showErrors(j, r.status);
    }
  } catch (e) {
    showErrors({ detail: 'the server did not answer (' + e.message + ')' }, 'network');
  } finally {
    $('submit').disabled = false;
  }
}

/* ---- the job list ---- */

function describe(j) {
  const p = (j.input && j.input.params) || {};
  const rpm = p.engine && p.engine.speed_rpm;
  return (j.label || (j.input ? j.input.scenario : '')) + (rpm ? ' \u00b7 ' + fmt(rpm) + ' rpm' : '');
}

function shortTime(t) {
  return t ? t.slice(11, 19) : '';
}

function progressBar(j) {
  const pct = j.state === 'succeeded' ? 100 : Math.round((j.progress || 0) * 100);
  return el('span', { class: 'bar ' + j.state, title: pct + ' %' },
    el('span', { 'data-pct': pct }));
}

/* Widths are set from JS (style attributes would need 'unsafe-inline' in the CSP). */
function applyBars(root) {
  for (const s of root.querySelectorAll('[data-pct]')) s.style.width = s.dataset.pct + '%';
}

function renderJobs() {
  const ul = $('jobs');
  ul.replaceChildren(...S.jobs.map((j) => el('li', {},
    el('button', { type: 'button', class: 'job' + (j.id === S.selected ? ' selected' : ''),
                   'data-id': j.id, 'data-state': j.state, onclick: () => select(j.id) },
      el('span', { class: 'name', text: describe(j) }),
      el('span', { class: 'meta' },
        el('span', { class: 'state ' + j.state, text: j.state }),
        progressBar(j),
        el('span', { class: 'time', text: shortTime(j.created_at) }))))));
  applyBars(ul);
  $('jobs-count').textContent = S.jobs.length ? '(' + S.jobs.length + ')' : '';
}

async function refreshJobs() {
  const r = await api('/v1/jobs?limit=50&view=brief');
  if (!r.ok) return;
  S.jobs = (await body(r)).jobs || [];
  renderJobs();
  renderDetail();
}

function busy() {
  return S.jobs.some((j) => j.state === 'queued' || j.state === 'running');
}

async function poll() {
  clearTimeout(S.timer);
  try { await refreshJobs(); } catch (e) { banner('The server does not answer (' + e.message + '); retrying.'); }
  S.timer = setTimeout(poll, busy() ? 1000 : 5000);
}

function select(id) {
  S.selected = id;
  history.replaceState(null, '', id ? '#' + id : location.pathname);
  renderJobs();
  renderDetail();
}

/* ---- the selected job ---- */

async function jobAction(method, path) {
  const r = await api(path, { method });
  if (!r.ok && r.status !== 401) alert(await problemText(r));
  if (method === 'DELETE' && r.ok) select(null);
  poll();
}

function renderDetail() {
  const d = $('detail');
  const j = S.jobs.find((q) => q.id === S.selected);
  const key = j ? j.id + ' ' + j.state : '';
  if (j && key === S.shown && j.state !== 'running' && j.state !== 'queued') {
    refreshCompare(j);
    return;
  }
  if (j && key === S.shown) { /* running: update the bar only */
    const bar = d.querySelector('.head .bar > span'), txt = $('run-text');
    if (bar) bar.style.width = Math.round(j.progress * 100) + '%';
    if (txt) txt.textContent = runText(j);
    return;
  }
  S.shown = key;
  if (!j) {
    d.replaceChildren(el('p', { class: 'muted placeholder',
      text: S.selected ? 'Job ' + S.selected + ' is not in the list.' : 'Select a job to see its results.' }));
    return;
  }
  const actions = el('span', { class: 'actions' });
  if (j.state === 'queued' || j.state === 'running')
    actions.append(el('button', { type: 'button', class: 'small',
      onclick: () => jobAction('POST', '/v1/jobs/' + j.id + '/cancel') }, 'Cancel'));
  else
    actions.append(el('button', { type: 'button', class: 'small danger',
      onclick: () => confirm('Delete this job and its results?') &&
        jobAction('DELETE', '/v1/jobs/' + j.id) }, 'Delete'));
  const parts = [el('div', { class: 'head' },
    el('h2', {}, describe(j), ' ', el('span', { class: 'state ' + j.state, text: j.state })),
    actions,
    el('div', { class: 'ids' }, el('code', { text: j.id }),
       ' created ' + (j.created_at || '') + (j.finished_at ? ', finished ' + j.finished_at : '')),
    (j.state === 'running' || j.state === 'queued') ? progressBar(j) : null)];
  parts.push(el('p', { class: 'input-line', text: inputLine(j) }));
  if (j.state === 'queued') parts.push(el('p', { class: 'muted', text: 'Waiting for a worker.' }));
  if (j.state === 'running') parts.push(el('p', { class: 'muted', id: 'run-text', text: runText(j) }));
  if (j.error) parts.push(el('p', { class: 'err general', text: 'error: ' + (typeof j.error === 'string' ? j.error : JSON.stringify(j.error)) }));
  if (j.state === 'succeeded') parts.push(summary(j), plotControls(j),
    el('div', { id: 'plots', class: 'plots' }), diagSection(j), downloads(j));
  d.replaceChildren(...parts);
  applyBars(d);
  if (j.state === 'succeeded') { refreshCompare(j); loadPlots(j); }
}

function runText(j) {
  return 'Running: ' + Math.round(j.progress * 100) + ' %. The plots appear when it has finished.';
}

/* The main inputs of a job in one line, from its canonical input. */
function inputLine(j) {
  const i = j.input || {}, p = i.params || {}, e = p.engine || {}, d = p.defects || {};
  const o = i.output || {}, u = (path) => fieldInfo('params.' + path).unit;
  const parts = ['scenario ' + i.scenario, fmt(e.speed_rpm) + ' rpm',
    'Tp ' + fmt(e.Tp) + ' ' + u('engine.Tp'), 'Tpm ' + fmt(e.Tpm) + ' ' + u('engine.Tpm'),
    'Td ' + (p.load ? fmt(p.load.Td) : '?')];
  if (d.local) parts.push('damage: tooth ' + d.local.tooth + ', depth ' + fmt(d.local.depth));
  if (d.profile) parts.push('profile error ' + fmt(d.profile.e12) + ' m');
  parts.push(fmt(o.duration) + ' s simulated, first ' + fmt(o.discard) + ' s discarded');
  return parts.join(' \u00b7 ');
}

function summary(j) {
  const s = j.summary || {}, k = s.kinematics || {}, sol = s.solver || {};
  const facts = [['fp', k.fp, 'Hz'], ['fm', k.fm, 'Hz'], ['fe', k.fe, 'Hz'], ['fw', k.fw, 'Hz'],
    ['method', sol.method, ''], ['steps', sol.steps, ''], ['rhs evals', sol.rhs_evals, ''],
    ['wall', sol.wall_seconds, 's'], ['samples', s.samples, ''], ['rate', s.sample_rate, 'Hz']];
  const unit = (n) => (S.model.signals.find((q) => q.name === n) || {}).unit || '';
  const rows = (ind) => PLOTS.map(([n]) => ind[n] && el('tr', {},
    el('td', {}, el('code', { text: n })), el('td', { text: unit(n) }),
    ['rms', 'peak', 'crest', 'kurtosis'].map((m) => el('td', { class: 'num', text: fmt(ind[n][m]) }))));
  const tbody = el('tbody', {});
  fullJob(j.id).then((f) => {
    const ind = f && f.summary && f.summary.indicators;
    if (ind) tbody.replaceChildren(...rows(ind).filter(Boolean));
  });
  return el('div', { class: 'summary' },
    el('dl', { class: 'facts' }, facts.map(([n, v, u]) =>
      el('div', {}, el('dt', { text: n }), el('dd', { text: (typeof v === 'number' ? fmt(v) : v) + (u ? ' ' + u : '') })))),
    el('table', { class: 'ind' },
      el('thead', {}, el('tr', {}, ['signal', 'unit', 'rms', 'peak', 'crest', 'kurtosis'].map((h) => el('th', { text: h })))),
      tbody));
}

/* The full job object (with the indicators the brief list leaves out), fetched once. */
async function fullJob(id) {
  if (!S.full[id]) {
    const r = await api('/v1/jobs/' + id);
    if (!r.ok) return null;
    S.full[id] = await body(r);
  }
  return S.full[id];
}

function plotControls(j) {
  const opt = (id, label, input) => el('label', { for: id }, label, input);
  const num = (id, ph) => el('input', { id, type: 'text', inputmode: 'decimal', placeholder: ph,
                                        class: 'short', onchange: () => loadPlots(j) });
  return el('div', { class: 'controls' },
    opt('p-compare', 'Compare with', el('select', { id: 'p-compare', onchange: () => loadPlots(j) },
      el('option', { value: '', text: '(none)' }))),
    opt('p-scale', 'Scale', el('select', { id: 'p-scale', onchange: () => loadPlots(j) },
      el('option', { value: 'linear', text: 'linear' }), el('option', { value: 'db', text: 'dB' }))),
    opt('p-fmin', 'f from', num('p-fmin', '0')), opt('p-fmax', 'to', num('p-fmax', 'auto')),
    el('span', { class: 'unit' }, 'Hz'),
    opt('p-from', 'Time from', num('p-from', 'start')), opt('p-to', 'to', num('p-to', 'end')),
    el('span', { class: 'unit' }, 's'));
}

/* Keeps the compare select's options equal to the other succeeded jobs. */
function refreshCompare(j) {
  const sel = $('p-compare');
  if (!sel) return;
  const others = S.jobs.filter((q) => q.state === 'succeeded' && q.id !== j.id);
  const want = others.map((q) => q.id).join(' ');
  if (sel.dataset.ids === want) return;
  sel.dataset.ids = want;
  const cur = sel.value;
  sel.replaceChildren(el('option', { value: '', text: '(none)' }),
    ...others.map((q) => el('option', { value: q.id, text: describe(q) + ' \u00b7 ' + q.id.slice(0, 6) })));
  sel.value = others.some((q) => q.id === cur) ? cur : '';
}

function plotURL(j, name, kind, width, wide) {
  const height = Math.max(150, Math.round(width * (wide ? 0.36 : 0.55)));
  const q = new URLSearchParams({ kind, width, height });
  const v = (id) => ($(id) && $(id).value.trim()) || '';
  if (v('p-compare')) q.set('compare', v('p-compare'));
  const k = (S.model.plot_kinds || []).find((x) => x.name === kind);
  for (const o of (k && k.uses) || [])
    if (PLOT_FIELDS[o] && v(PLOT_FIELDS[o])) q.set(o, v(PLOT_FIELDS[o]));
  return '/v1/jobs/' + j.id + '/plots/' + name + '.png?' + q;
}

/* The kind of plot i: chosen in its select, else PLOTS' first kind. */
function plotKind(i) {
  const sel = $('p-kind-' + i);
  return (sel && sel.value) || S.plotKinds[i] || PLOTS[i][1];
}

/* A select of the server's plot kinds for plot i (each option titled with what it draws). */
function kindSelect(j, i) {
  const kinds = S.model.plot_kinds || [];
  const cur = plotKind(i);
  const sel = el('select', { id: 'p-kind-' + i, 'aria-label': PLOTS[i][0] + ' plot kind',
                             onchange: () => { S.plotKinds[i] = sel.value; loadPlots(j); } },
    kinds.map((k) => el('option', { value: k.name, text: k.name, title: k.help })));
  sel.value = kinds.some((k) => k.name === cur) ? cur : (kinds[0] || {}).name || '';
  return sel;
}

async function loadPlots(j) {
  loadDiag(j);
  const gen = ++S.plotGen;
  for (const u of S.blobs) URL.revokeObjectURL(u);
  S.blobs = [];
  const box = $('plots');
  const kinds = PLOTS.map((p, i) => plotKind(i));
  box.replaceChildren(...PLOTS.map(([name, , caption], i) =>
    el('figure', { class: 'plot' + (i === 0 ? ' wide' : ''), 'data-state': 'loading' },
      el('figcaption', {}, caption + ', ', kindSelect(j, i)),
      el('div', { class: 'frame' }, el('img', { alt: name + ' ' + kinds[i] + ' plot', 'data-name': name })))));
  await Promise.all([...box.children].map(async (fig, i) => {
    const name = PLOTS[i][0], kind = kinds[i];
    const img = fig.querySelector('img');
    const dpr = window.devicePixelRatio || 1;
    const frame = fig.querySelector('.frame');
    const width = Math.max(200, Math.min(4000, Math.round(frame.clientWidth * dpr)));
    try {
      const r = await api(plotURL(j, name, kind, width, i === 0));
      if (gen !== S.plotGen) return;
      if (!r.ok) throw new Error(await problemText(r));
      const url = URL.createObjectURL(await r.blob());
      S.blobs.push(url);
      img.src = url;
      await img.decode();
      fig.dataset.state = 'loaded';
    } catch (e) {
      if (gen !== S.plotGen) return;
      fig.dataset.state = 'error';
      frame.append(el('p', { class: 'err', text: 'plot unavailable: ' + e.message }));
    }
  }));
}

/* ---- diagnostics (DIAGNOSTICS.md): the TSA plot of dte, the TSA indicators of the plotted
 * signals (pinion shaft) beside the record ones, and with a comparison job chosen the ranking
 * of GET /v1/compare (the chosen job as the baseline). ---- */

const TSA_IND = ['fm0', 'fm4', 'na4', 'nb4', 'er', 'ser', 'tooth'];

function diagSection(j) {
  const tbody = el('tbody', { id: 'tsa-ind' });
  fullJob(j.id).then((f) => {
    const ind = f && f.summary && f.summary.indicators;
    if (!ind) return;
    tbody.replaceChildren(...PLOTS.map(([n]) => {
      const p = (ind[n] || {}).pinion || {};
      return el('tr', {}, el('td', {}, el('code', { text: n })),
        TSA_IND.map((m) => el('td', { class: 'num', text: p[m] === null || p[m] === undefined ? '\u2013' : fmt(p[m]) })));
    }));
  });
  return el('div', { class: 'diag', id: 'diag' },
    el('h3', {}, 'Diagnostics ', el('span', { class: 'muted', text: '(time-synchronous average of the pinion)' })),
    el('div', { class: 'controls' },
      el('label', { for: 'd-view' }, 'TSA view', el('select', { id: 'd-view', onchange: () => loadDiag(j) },
        ['difference', 'residual', 'tsa'].map((v) => el('option', { value: v, text: v })))),
      el('label', { for: 'd-snr' }, 'Ranking at SNR', el('input', { id: 'd-snr', type: 'number', value: '40',
        min: '-20', max: '200', step: '1', onchange: () => loadDiag(j) }), 'dB'),
      el('label', { for: 'd-channels' }, 'Channels', el('select', { id: 'd-channels', onchange: () => loadDiag(j) },
        [['measured', 'measurable'], ['all', 'all, internal too']].map(([v, t]) => el('option', { value: v, text: t }))))),
    el('figure', { class: 'plot wide', id: 'tsa-plot', 'data-state': 'loading' },
      el('figcaption', { text: 'dte, pinion TSA against the angle; a marker per tooth pitch' }),
      el('div', { class: 'frame' }, el('img', { alt: 'dte TSA plot' }))),
    el('div', { class: 'diag-tables' },
      el('table', { class: 'tsaind' },
        el('thead', {}, el('tr', {}, ['signal', ...TSA_IND].map((h) => el('th', { text: h })))), tbody),
      el('div', { id: 'ranking' })));
}

async function loadDiag(j) {
  const fig = $('tsa-plot');
  if (!fig) return;
  const gen = ++S.diagGen;
  const frame = fig.querySelector('.frame'), img = fig.querySelector('img');
  frame.querySelectorAll('.err').forEach((e) => e.remove());
  const cmp = ($('p-compare') && $('p-compare').value) || '';
  const width = Math.max(200, Math.min(4000, Math.round(frame.clientWidth * (window.devicePixelRatio || 1))));
  const q = new URLSearchParams({ kind: 'tsa', view: ($('d-view') && $('d-view').value) || 'difference',
    width, height: Math.max(150, Math.round(width * 0.36)) });
  if (cmp) q.set('compare', cmp);
  fig.dataset.state = 'loading';
  try {
    const r = await api('/v1/jobs/' + j.id + '/plots/dte.png?' + q);
    if (gen !== S.diagGen) return;
    if (!r.ok) throw new Error(await problemText(r));
    if (S.diagBlob) URL.revokeObjectURL(S.diagBlob);
    S.diagBlob = URL.createObjectURL(await r.blob());
    img.src = S.diagBlob;
    await img.decode();
    fig.dataset.state = 'loaded';
  } catch (e) {
    if (gen !== S.diagGen) return;
    fig.dataset.state = 'error';
    frame.append(el('p', { class: 'err', text: 'TSA plot unavailable: ' + e.message }));
  }
  const box = $('ranking');
  if (!box) return;
  if (!cmp) {
    box.replaceChildren(el('p', { class: 'muted', text: 'Choose a job to compare with (a healthy one) to rank the indicators by their change.' }));
    return;
  }
  const snr = (($('d-snr') && $('d-snr').value) || '40').trim();
  const channels = ($('d-channels') && $('d-channels').value) || 'measured';
  const r = await api('/v1/compare?' + new URLSearchParams({ base: cmp, with: j.id, top: 12, snr_db: snr, channels }));
  if (gen !== S.diagGen) return;
  if (!r.ok) { box.replaceChildren(el('p', { class: 'err', text: 'ranking unavailable: ' + await problemText(r) })); return; }
  const c = await body(r);
  const db = (x) => x == null ? '\u2013' : (x >= 0 ? '+' : '') + x.toFixed(1);
  box.replaceChildren(el('table', { class: 'ranking' },
    el('thead', {}, el('tr', {}, ['#', 'signal', 'sensor', 'shaft', 'indicator', 'change dB', 'auc'].map((h) => el('th', { text: h })))),
    el('tbody', {}, (c.ranking || []).map((e, i) => el('tr', { 'data-auc': e.auc, 'data-change': e.change_db == null ? '' : e.change_db },
      el('td', { class: 'num', text: String(i + 1) }), el('td', {}, el('code', { text: e.signal })),
      el('td', { text: e.sensor || '\u2013' }),
      el('td', { text: e.shaft || '\u2013' }), el('td', { text: e.indicator }),
      el('td', { class: 'num', text: db(e.change_db) }),
      el('td', { class: 'num', text: e.auc.toFixed(3) }))))),
    el('p', { class: 'muted', id: 'ranking-note', text: 'Against ' + cmp.slice(0, 6) + ' as the baseline at ' + c.snr_db +
      ' dB SNR (' + c.draws + ' noise draws each, ' + (c.channels === 'all' ? 'every channel' : 'measurable channels') +
      '): auc, how often a draw of this job exceeds one of the baseline; change, 20 log10 of the medians.' }));
}

/* Links to the data. Clicking fetches with the token and saves the answer under a file name. */
function downloads(j) {
  const base = '/v1/jobs/' + j.id;
  const link = (href, text, file) => el('a', { href, 'data-file': file, onclick: download }, text);
  return el('div', { class: 'downloads' },
    el('h3', {}, 'Data ', el('span', { class: 'muted', text: '(fetched with the API token, saved as files)' })),
    el('p', {}, link(base, 'job JSON', 'job-' + j.id + '.json'), ' \u00b7 ',
       link(base + '/signals', 'signal list JSON', 'signals-' + j.id + '.json')),
    el('table', { class: 'dl' }, el('tbody', {}, PLOTS.map(([n]) => el('tr', {},
      el('td', {}, el('code', { text: n })),
      el('td', {}, link(base + '/signals/' + n + '?format=csv', 'signal CSV', n + '.csv')),
      el('td', {}, link(base + '/signals/' + n, 'signal JSON', n + '.json')),
      el('td', {}, link(base + '/spectra/' + n, 'spectrum JSON', n + '-spectrum.json')),
      el('td', {}, link(base + '/spectra/' + n + '?format=csv', 'spectrum CSV', n + '-spectrum.csv')))))));
}

async function download(ev) {
  if (ev.button !== 0 || ev.ctrlKey || ev.metaKey || ev.shiftKey) return;
  ev.preventDefault();
  const a = ev.currentTarget;
  const r = await api(a.getAttribute('href'));
  if (!r.ok) { if (r.status !== 401) alert(await problemText(r)); return; }
  const url = URL.createObjectURL(await r.blob());
  const tmp = el('a', { href: url, download: a.dataset.file });
  document.body.append(tmp);
  tmp.click();
  tmp.remove();
  setTimeout(() => URL.revokeObjectURL(url), 60000);
}

/* ---- studies: a form (base scenario, up to three factors, design, replicates, noise), the
 * study's progress, its ranking (top 10), the plot of the best detector and the CSV link ---- */

const STUDY = { id: null, timer: 0, blob: null };

function buildStudyForm() {
  const sel = $('s-scenario');
  for (const s of S.model.scenarios) sel.append(el('option', { value: s.name, text: s.name }));
  sel.value = 'local';
  const dl = $('s-paths');
  dl.append(el('option', { value: 'scenario' }));
  for (const p of S.model.parameters || []) dl.append(el('option', { value: 'params.' + p.path }));
  dl.append(el('option', { value: 'output.noise.snr_db' }));
  const box = $('s-factors');
  const first = [['params.defects.local.depth', '0', '0.5', '6'], ['', '', '', ''], ['', '', '', '']];
  first.forEach(([path, from, to, count], i) => {
    const f = (k, ph, v) => el('input', { id: 's-f' + i + '-' + k, type: 'text', placeholder: ph,
                                          value: v || null, autocomplete: 'off',
                                          list: k === 'path' ? 's-paths' : null });
    box.append(el('div', { class: 'factor' },
      el('label', { for: 's-f' + i + '-path', text: 'Factor ' + (i + 1) }),
      f('path', i ? 'optional: a job path' : 'job path', path),
      el('div', { class: 'nums' }, f('from', 'from', from), f('to', 'to', to), f('count', 'count', count)),
      f('values', 'or values: a, b, c', ''),
      el('span', { class: 'err', 'data-serr': 'factors[' + i + ']' })));
  });
  $('study-form').addEventListener('submit', submitStudy);
}

function studyBody() {
  const v = (id) => $(id).value.trim();
  const num = (t) => (t === '' ? undefined : (isNaN(Number(t)) ? t : Number(t)));
  const base = { scenario: v('s-scenario') };
  if (v('s-snr') !== '') base.output = { noise: { snr_db: num(v('s-snr')) } };
  const factors = [];
  for (let i = 0; i < 3; i++) {
    const path = v('s-f' + i + '-path');
    if (!path) continue;
    const vals = v('s-f' + i + '-values');
    if (vals) factors.push({ path, values: vals.split(',').map((t) => num(t.trim())) });
    else factors.push({ path, from: num(v('s-f' + i + '-from')), to: num(v('s-f' + i + '-to')),
                        count: num(v('s-f' + i + '-count')) });
  }
  const body = { base, factors, design: { kind: v('s-design') } };
  if (v('s-design') === 'random') body.design.samples = num(v('s-samples') || '20');
  if (v('s-replicates') !== '') body.replicates = num(v('s-replicates'));
  return body;
}

async function submitStudy(ev) {
  ev.preventDefault();
  for (const e of document.querySelectorAll('[data-serr]')) e.textContent = '';
  const ge = $('study-error');
  ge.hidden = true;
  const r = await api('/v1/studies', { method: 'POST', headers: { 'Content-Type': 'application/json' },
                                         body: JSON.stringify(studyBody()) });
  const b = await body(r);
  if (r.status !== 202) {
    const lines = [];
    for (const e of (b && b.errors) || []) {
      const m = /^(factors\[\d+\]|design|replicates|base)/.exec(e.path || '');
      const slot = m && document.querySelector('[data-serr="' + m[1] + '"]');
      if (slot) slot.textContent = e.path + ': ' + e.message;
      else lines.push((e.path ? e.path + ': ' : '') + e.message);
    }
    if (lines.length || !(b && b.errors && b.errors.length)) {
      ge.textContent = r.status + ' ' + ((b && b.detail) || r.statusText) + (lines.length ? ': ' + lines.join('; ') : '');
      ge.hidden = false;
    }
    return;
  }
  STUDY.id = b.id;
  showStudy(b);
  pollStudy();
}

async function pollStudy() {
  clearTimeout(STUDY.timer);
  if (!STUDY.id) return;
  const r = await api('/v1/studies/' + STUDY.id);
  if (!r.ok) return;
  const st = await body(r);
  const done = st.jobs.queued === 0 && st.jobs.running === 0;
  showStudy(st);
  if (done) loadStudyResults(st);
  else STUDY.timer = setTimeout(pollStudy, 1000);
}

function showStudy(st) {
  const v = $('study-view');
  v.hidden = false;
  let head = $('study-head');
  if (!head) {
    v.replaceChildren(el('h2', { id: 'study-head' }), el('p', { id: 'study-progress' }),
      el('div', { id: 'study-results' }));
    head = $('study-head');
  }
  head.textContent = 'Study ' + st.id.slice(0, 8) + ' \u2014 ' + st.state;
  const j = st.jobs;
  $('study-progress').textContent = j.succeeded + ' succeeded, ' + j.failed + ' failed, ' +
    j.cancelled + ' cancelled, ' + j.running + ' running, ' + j.queued + ' queued of ' + j.total +
    ' (' + Math.round(st.progress * 100) + ' %' +
    (st.eta_seconds ? ', about ' + Math.ceil(st.eta_seconds) + ' s left' : '') + ')';
}

async function loadStudyResults(st) {
  const box = $('study-results');
  const r = await api('/v1/studies/' + st.id + '/ranking?top=10');
  if (!r.ok) { box.textContent = 'ranking unavailable: ' + await problemText(r); return; }
  const rk = await body(r);
  const f0 = rk.factors[0];
  const link = el('a', { href: '/v1/studies/' + st.id + '/table', 'data-file': 'study-' + st.id + '.csv',
                         onclick: download, id: 'study-csv' }, 'table CSV');
  const rows = rk.ranking.map((e) => el('tr', {},
    el('td', { text: e.signal }), el('td', { text: e.shaft || '' }), el('td', { text: e.indicator }),
    el('td', { text: fmt(e.max_change_db, 3) }), el('td', { text: f0 ? fmt(e.spearman[f0], 3) : '' }),
    el('td', { text: e.auc === null ? '' : fmt(e.auc, 3) }),
    el('td', { text: e.detects_from === null ? '' : fmt(e.detects_from, 3) })));
  const img = el('img', { id: 'study-plot', alt: 'study plot' });
  box.replaceChildren(
    el('p', {}, link, ' \u00b7 sorted by ', el('span', { class: 'muted', text: rk.sort })),
    el('table', { id: 'study-ranking' },
      el('thead', {}, el('tr', {}, ['signal', 'shaft', 'indicator', 'max change dB',
        'Spearman (' + (f0 || '') + ')', 'AUC', 'detects from'].map((t) => el('th', { text: t })))),
      el('tbody', {}, rows)),
    el('figure', { class: 'plot' }, img));
  const best = rk.ranking[0];
  if (!best || !f0) return;
  const ind = (best.shaft ? best.shaft + '.' : '') + best.indicator;
  const pr = await api('/v1/studies/' + st.id + '/plots/' + best.signal + '/' + ind + '.png?width=900&height=450');
  if (!pr.ok) { img.replaceWith(el('p', { class: 'err', text: 'plot unavailable: ' + await problemText(pr) })); return; }
  if (STUDY.blob) URL.revokeObjectURL(STUDY.blob);
  STUDY.blob = URL.createObjectURL(await pr.blob());
  img.src = STUDY.blob;
}

/* ---- start ---- */

async function start() {
  const t = $('token');
  t.value = token();
  t.addEventListener('change', () => {
    sessionStorage.setItem('drivetrain-token', t.value.trim());
    boot();
  });
  window.addEventListener('hashchange', () => select(location.hash.slice(1) || null));
  let timer = 0;
  window.addEventListener('resize', () => {
    clearTimeout(timer);
    const j = S.jobs.find((q) => q.id === S.selected);
    if (j && j.state === 'succeeded') timer = setTimeout(() => loadPlots(j), 400);
  });
  await boot();
}

/* Loads the model (once it succeeds) and starts polling. */
async function boot() {
  if (!S.model) {
    let r;
    try { r = await api('/v1/model'); } catch (e) {
      banner('The server does not answer (' + e.message + '). Reload the page to retry.');
      return;
    }
    if (!r.ok) { if (r.status !== 401) banner('GET /v1/model: ' + await problemText(r)); return; }
    S.model = await body(r);
    buildForm();
    buildStudyForm();
  }
  poll();
}

start();
