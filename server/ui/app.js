// The dashboard: one page on the service's JSON API and event stream (no second API). Views by
// URL fragment: #/jobs, #/jobs/<id>, #/submit, #/compare?ids=<id>,<id>.
import * as api from './api.js';
import * as charts from './charts.js';

const $ = (selector, root = document) => root.querySelector(selector);
const $$ = (selector, root = document) => Array.from(root.querySelectorAll(selector));

/** Tunable parameters, where their starting value lives in the spec, and fallback bounds. */
const PARAMETERS = [
  { name: 'kp', label: 'kp [V/m]', start: '/controller/gains/kp', bounds: [1, 3000] },
  { name: 'ki', label: 'ki [V/(m s)]', start: '/controller/gains/ki', bounds: [0, 1e5] },
  { name: 'kd', label: 'kd [V s/m]', start: '/controller/gains/kd', bounds: [0.01, 20] },
  { name: 'lambda', label: 'λ [1/s] (SMC)', start: '/controller/lambda', bounds: [0.1, 100] },
  { name: 'k_s', label: 'k_s [V] (SMC)', start: '/controller/k_s', bounds: [0.1, 100] },
  { name: 'phi', label: 'φ [1/s] (SMC)', start: '/controller/phi', bounds: [0.1, 100] },
];

/** Metrics in display order, with units. */
const METRICS = [
  ['rmse', 'RMSE', 'm'], ['iae', 'IAE', 'm s'], ['ise', 'ISE', 'm² s'], ['itae', 'ITAE', 'm s²'],
  ['max_abs_error', 'max |e|', 'm'], ['overshoot', 'overshoot', '%'], ['rise_time', 'rise time', 's'],
  ['settling_time', 'settling time', 's'], ['steady_state_error', 'steady-state error', 'm'],
  ['control_effort', 'control effort', 'V² s'], ['chattering', 'chattering', 'V'],
  ['samples', 'samples', ''],
];

const fmt = charts.formatNumber;
const state = {
  view: null,
  stop: null, // AbortController of the current view's live work
  defaults: null, // the normalised default spec
  spec: null, // the spec the submit form edits
  selected: new Set(), // jobs ticked for comparison
  jobsPage: null, // the path of the jobs page shown
  compare: [], // [{label, job?, result}]
};

function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === 'class') e.className = v;
    else if (k === 'text') e.textContent = v;
    else if (v !== undefined && v !== null && v !== false) e.setAttribute(k, v === true ? '' : v);
  }
  e.append(...children);
  return e;
}

function banner(message) {
  const b = $('#banner');
  b.textContent = message ?? '';
  b.hidden = !message;
}

function live(text) {
  $('#live').textContent = text ?? '';
}

/** Reports an unexpected failure in the banner (never to the console as an error). */
function failed(e) {
  if (e?.name === 'AbortError') return;
  banner(e instanceof api.ApiError ? `${e.code}: ${e.message}` : String(e?.message ?? e));
}

function duration(seconds) {
  if (seconds === null || seconds === undefined) return '–';
  if (seconds < 60) return `${seconds.toFixed(1)} s`;
  const m = Math.floor(seconds / 60);
  return `${m} min ${Math.round(seconds - 60 * m)} s`;
}

function when(iso) {
  return iso ? new Date(iso).toLocaleString() : '–';
}

function badge(status) {
  return el('span', { class: `badge ${status}`, text: status });
}

// ---------------------------------------------------------------------------------------------
// JSON pointers (the server's error paths, the form's fields)

function pointerParts(pointer) {
  return pointer === '' ? [] : pointer.slice(1).split('/').map((p) => p.replace(/~1/g, '/').replace(/~0/g, '~'));
}

function getAt(doc, pointer) {
  let v = doc;
  for (const p of pointerParts(pointer)) v = v?.[p];
  return v;
}

function setAt(doc, pointer, value) {
  const parts = pointerParts(pointer);
  let v = doc;
  for (const p of parts.slice(0, -1)) {
    if (v[p] === undefined || v[p] === null || typeof v[p] !== 'object') v[p] = {};
    v = v[p];
  }
  v[parts[parts.length - 1]] = value;
}

// ---------------------------------------------------------------------------------------------
// token prompt

let tokenPrompt = null;
function askToken(reason) {
  if (tokenPrompt) return tokenPrompt;
  const dialog = $('#token-dialog');
  $('#token-error').textContent = reason ?? '';
  $('#token-error').hidden = !reason;
  $('#token-input').value = '';
  $('#token-button').hidden = false;
  tokenPrompt = new Promise((resolve) => {
    const form = $('#token-form');
    const done = (ev) => {
      ev.preventDefault();
      const value = $('#token-input').value.trim();
      if (!value) return;
      form.removeEventListener('submit', done);
      dialog.close();
      tokenPrompt = null;
      resolve(value);
    };
    form.addEventListener('submit', done);
    dialog.addEventListener('cancel', (ev) => ev.preventDefault(), { once: true });
  });
  dialog.showModal();
  $('#token-input').focus();
  return tokenPrompt;
}

// ---------------------------------------------------------------------------------------------
// Jobs list

async function showJobs() {
  const status = $('#jobs-status').value;
  if (!state.jobsPage) state.jobsPage = `/v1/jobs?limit=20${status ? `&status=${status}` : ''}`;
  const signal = state.stop.signal;
  const render = async () => {
    const page = await api.getJson(state.jobsPage, { signal });
    const body = $('#jobs-table tbody');
    body.replaceChildren(...page.jobs.map(jobRow));
    $('#jobs-empty').hidden = page.jobs.length > 0;
    $('#jobs-next').disabled = !page.next;
    $('#jobs-next').dataset.next = page.next ?? '';
    $('#jobs-first').disabled = !state.jobsPage.includes('cursor=');
    return page.jobs.some((j) => j.status === 'queued' || j.status === 'running');
  };
  // Live: refreshed every second while a job on the page runs, every 5 s otherwise.
  while (!signal.aborted) {
    let busy = false;
    try {
      busy = await render();
      live('');
    } catch (e) {
      if (signal.aborted) return;
      failed(e);
    }
    await sleep(busy ? 1000 : 5000, signal);
  }
}

function sleep(ms, signal) {
  return new Promise((resolve) => {
    const t = setTimeout(resolve, ms);
    signal?.addEventListener('abort', () => { clearTimeout(t); resolve(); }, { once: true });
  });
}

function jobRow(job) {
  const p = job.progress;
  const tick = el('input', { type: 'checkbox', 'aria-label': `compare ${job.id}` });
  tick.checked = state.selected.has(job.id);
  tick.addEventListener('change', () => {
    if (tick.checked) state.selected.add(job.id);
    else state.selected.delete(job.id);
  });
  const bar = el('progress', { max: 1, value: p.fraction, 'aria-label': `${job.id} progress` });
  return el('tr', { 'data-job': job.id },
    el('td', {}, tick),
    el('td', {}, el('a', { href: `#/jobs/${job.id}`, text: job.id })),
    el('td', { text: job.name || '–' }),
    el('td', {}, badge(job.status)),
    el('td', { class: 'progress-cell' }, bar, el('span', { class: 'muted', text: ` ${p.iteration}/${p.iterations}` })),
    el('td', { class: 'num', text: job.best ? fmt(job.best.cost) : '–' }),
    el('td', { text: when(job.started_at) }),
    el('td', { class: 'num', text: duration(p.elapsed_seconds) }));
}

// ---------------------------------------------------------------------------------------------
// Submit

async function defaults() {
  if (!state.defaults) state.defaults = await api.getJson('/v1/spec/default');
  return state.defaults;
}

function buildGainsRows() {
  const rows = PARAMETERS.map((p) => el('tr', { 'data-parameter': p.name },
    el('th', { scope: 'row', text: p.label }),
    el('td', {}, el('input', { type: 'checkbox', 'data-path': '/tuner/tune', 'data-kind': 'tune', 'data-parameter': p.name, 'aria-label': `tune ${p.name}` })),
    el('td', {}, el('input', { type: 'number', step: 'any', 'data-path': p.start, 'data-kind': 'number', 'aria-label': `${p.name} start` })),
    el('td', {}, el('input', { type: 'number', step: 'any', 'data-path': `/tuner/bounds/${p.name}/0`, 'data-kind': 'bound', 'aria-label': `${p.name} lower bound` })),
    el('td', {}, el('input', { type: 'number', step: 'any', 'data-path': `/tuner/bounds/${p.name}/1`, 'data-kind': 'bound', 'aria-label': `${p.name} upper bound` }))));
  $('#gains-rows').replaceChildren(...rows);
}

/** Shows state.spec in the form fields (and, unless editing it, in the JSON editor). */
function specToForm({ editor = true } = {}) {
  const spec = state.spec;
  for (const input of $$('#submit-form [data-path]')) {
    const path = input.dataset.path;
    const kind = input.dataset.kind;
    if (input.id === 'spec-json') continue;
    if (kind === 'tune') {
      input.checked = (spec.tuner?.tune ?? []).includes(input.dataset.parameter);
    } else if (kind === 'objective') {
      const w = spec.objective?.weights ?? {};
      input.value = spec.objective?.metric ?? Object.keys(w)[0] ?? 'rmse';
    } else if (kind === 'bound') {
      const parameter = path.split('/')[3];
      const tuned = (spec.tuner?.tune ?? []).includes(parameter);
      const v = getAt(spec, path);
      input.value = v ?? '';
      input.disabled = !tuned;
    } else {
      const v = getAt(spec, path);
      input.value = v ?? '';
    }
  }
  const ref = spec.reference?.type ?? 'step';
  for (const label of $$('#submit-form [data-show]')) label.hidden = label.dataset.show !== ref;
  if (editor) $('#spec-json').value = JSON.stringify(spec, null, 2);
}

/** A form field changed: write it into state.spec. */
function formToSpec(input) {
  const spec = state.spec;
  const path = input.dataset.path;
  const kind = input.dataset.kind;
  if (kind === 'tune') {
    const p = input.dataset.parameter;
    const tune = new Set(spec.tuner.tune ?? []);
    if (input.checked) tune.add(p);
    else tune.delete(p);
    spec.tuner.tune = PARAMETERS.map((q) => q.name).filter((q) => tune.has(q));
    spec.tuner.bounds ??= {};
    if (input.checked && !spec.tuner.bounds[p]) {
      spec.tuner.bounds[p] = [...PARAMETERS.find((q) => q.name === p).bounds];
    }
    if (!input.checked) {
      delete spec.tuner.bounds[p];
      spec.tuner.log_scale = (spec.tuner.log_scale ?? []).filter((q) => q !== p);
      // Initial particles name exactly the tuned parameters.
      spec.tuner.initial = (spec.tuner.initial ?? []).map((particle) => {
        const copy = { ...particle };
        delete copy[p];
        return copy;
      });
    } else {
      const start = getAt(spec, PARAMETERS.find((q) => q.name === p).start);
      spec.tuner.initial = (spec.tuner.initial ?? []).map((particle) => ({ ...particle, [p]: start }));
    }
  } else if (kind === 'objective') {
    spec.objective = { weights: { [input.value]: 1 } };
  } else if (kind === 'reference') {
    const amplitude = spec.reference?.amplitude ?? 0.01;
    spec.reference = input.value === 'sine' ? { type: 'sine', amplitude, frequency: 2 } : { type: 'step', amplitude, t0: 0 };
  } else if (kind === 'int' || kind === 'number' || kind === 'bound') {
    // An empty field is sent as null: the server names it, instead of a silent default.
    setAt(spec, path, input.value === '' ? null : Number(input.value));
  } else {
    setAt(spec, path, input.value);
  }
  specToForm();
}

function clearErrors() {
  for (const e of $$('#submit-form .field-error.server')) e.remove();
  for (const e of $$('#submit-form [aria-invalid]')) e.removeAttribute('aria-invalid');
  $('#spec-json-error').hidden = true;
}

/** The form field a JSON path names: exact, else the longest field path that is a prefix of it. */
function fieldFor(path) {
  const inputs = $$('#submit-form [data-path]').filter((i) => i.id !== 'spec-json');
  const exact = inputs.find((i) => i.dataset.path === path);
  if (exact) return exact;
  const inside = inputs.find((i) => i.dataset.path.startsWith(`${path}/`));
  if (inside && path !== '') return inside;
  let best = null;
  for (const i of inputs) {
    const p = i.dataset.path;
    if (p !== '' && path.startsWith(`${p}/`) && (!best || p.length > best.dataset.path.length)) best = i;
  }
  return best;
}

function showFieldError(error) {
  const input = fieldFor(error.path);
  const message = error.path ? `${error.message} (${error.path})` : error.message;
  if (!input || input.closest('[hidden]')) {
    $('#json-details').open = true;
    const box = $('#spec-json-error');
    box.textContent = message;
    box.hidden = false;
    $('#spec-json').setAttribute('aria-invalid', 'true');
    $('#spec-json').focus();
    return;
  }
  const note = el('span', { class: 'field-error server', role: 'alert', id: `error-${Date.now()}`, 'data-error-path': error.path, text: message });
  input.setAttribute('aria-invalid', 'true');
  input.setAttribute('aria-describedby', note.id);
  (input.closest('label') ?? input.closest('td') ?? input).after(note);
  input.focus();
}

async function showSubmit() {
  try {
    const d = await defaults();
    if (!state.spec) state.spec = structuredClone(d);
    if (!$('#gains-rows').children.length) buildGainsRows();
    specToForm();
  } catch (e) {
    failed(e);
  }
}

async function submitJob(ev) {
  ev.preventDefault();
  clearErrors();
  let spec;
  try {
    spec = JSON.parse($('#spec-json').value);
  } catch (e) {
    showFieldError({ path: '', message: `the JSON does not parse: ${e.message}` });
    return;
  }
  const button = $('#submit-button');
  button.disabled = true;
  $('#submit-status').textContent = 'submitting…';
  // One key per submission: a retry of this request (e.g. after a token prompt) is the same job.
  const key = api.newIdempotencyKey();
  try {
    const job = await api.postJson('/v1/jobs', spec, { headers: { 'Idempotency-Key': key } });
    $('#submit-status').textContent = `submitted ${job.id}`;
    location.hash = `#/jobs/${job.id}`;
  } catch (e) {
    $('#submit-status').textContent = '';
    if (e instanceof api.ApiError && e.status >= 400 && e.status < 500) showFieldError(e);
    else failed(e);
  } finally {
    button.disabled = false;
  }
}

// ---------------------------------------------------------------------------------------------
// One job

async function showJob(id) {
  const signal = state.stop.signal;
  const view = $('#view-job');
  delete view.dataset.ready;
  $('#job-title').textContent = id;
  $('#job-compare').href = `#/compare?ids=${encodeURIComponent(id)}`;
  $('#job-error').hidden = true;
  for (const t of ['#job-gains', '#job-metrics', '#job-run']) $(t).replaceChildren();
  let job;
  try {
    job = await api.getJson(`/v1/jobs/${encodeURIComponent(id)}`, { signal });
  } catch (e) {
    failed(e);
    return;
  }
  const tuned = job.spec.tuner.tune;
  const convergence = charts.convergenceChart($('#chart-convergence'));
  const gains = charts.gainsChart($('#chart-gains'), tuned);
  for (const c of ['#chart-response', '#chart-error', '#chart-control']) Chart.getChart($(c))?.destroy();
  const showStatus = (j) => {
    job = j;
    $('#job-title').textContent = j.name ? `${j.id} · ${j.name}` : j.id;
    $('#job-status').replaceWith(Object.assign(badge(j.status), { id: 'job-status' }));
    view.dataset.status = j.status;
    const running = j.status === 'queued' || j.status === 'running';
    $('#job-cancel').hidden = !running || j.cancel_requested;
    setProgress(j.progress.iteration, j.progress.iterations, j.best?.cost);
    if (j.error) {
      $('#job-error').textContent = `${j.error.code}: ${j.error.message}`;
      $('#job-error').hidden = false;
    }
  };
  const setProgress = (iteration, iterations, best) => {
    $('#job-progress').value = iterations ? iteration / iterations : 0;
    $('#job-progress-text').textContent =
      `iteration ${iteration} of ${iterations}${best !== undefined ? ` · gbest ${fmt(best)}` : ''}`;
  };
  showStatus(job);
  renderRun(job, null);

  // The history so far, then the live stream from there.
  let last = 0;
  try {
    const h = await api.getJson(`/v1/jobs/${encodeURIComponent(id)}/history?since=0`, { signal });
    convergence.add(h.history);
    gains.add(h.history);
    last = h.next_since;
  } catch (e) {
    failed(e);
    return;
  }
  if (job.status === 'queued' || job.status === 'running') {
    try {
      await api.followEvents(id, last, {
        signal,
        onState: (s) => live(s === 'live' ? `● live ${id}` : `reconnecting to ${id}…`),
        onIteration: (e) => {
          convergence.add([e]);
          gains.add([e]);
          setProgress(e.iteration, job.progress.iterations, e.gbest_cost);
          if (job.status === 'queued') showStatus({ ...job, status: 'running' });
        },
        onEnd: (j) => showStatus({ ...j, spec: job.spec }),
      });
    } catch (e) {
      failed(e);
    }
    live('');
    if (signal.aborted) return;
  }
  if (!job.has_result) {
    view.dataset.ready = 'no-result';
    return;
  }
  try {
    const result = await api.getJson(`/v1/jobs/${encodeURIComponent(id)}/result`, { signal });
    renderResult(job, result);
    view.dataset.ready = 'result';
  } catch (e) {
    failed(e);
  }
}

function kvRows(table, rows) {
  table.replaceChildren(...rows.map(([k, v, unit]) =>
    el('tr', {}, el('th', { scope: 'row', text: k }), el('td', { class: 'num', text: v }), el('td', { class: 'unit', text: unit ?? '' }))));
}

function renderRun(job, result) {
  const t = job.spec.tuner;
  const rows = [
    ['method', t.method], ['controller', job.spec.controller.type],
    ['particles × iterations', `${t.particles} × ${t.iterations}`], ['seed', String(t.seed)],
    ['created', when(job.created_at)], ['started', when(job.started_at)],
  ];
  if (result) {
    rows.push(['stop reason', result.stop_reason], ['run status', result.status],
      ['evaluations', String(result.evaluations)], ['elapsed', duration(result.elapsed_seconds)]);
  }
  kvRows($('#job-run'), rows);
}

function renderResult(job, result) {
  const uMax = job.spec.plant.u_max ?? 10;
  charts.responseChart($('#chart-response'), result.trace);
  charts.errorChart($('#chart-error'), result.trace);
  charts.controlChart($('#chart-control'), result.trace, uMax);
  const g = result.gains;
  const rows = [['controller', g.controller], ['kp', fmt(g.kp), 'V/m'], ['ki', fmt(g.ki), 'V/(m s)'], ['kd', fmt(g.kd), 'V s/m']];
  if (g.standard) {
    rows.push(['Ti (standard)', g.standard.ti === null ? '∞' : fmt(g.standard.ti), 's'], ['Td (standard)', fmt(g.standard.td), 's']);
  }
  if (g.controller !== 'pid') rows.push(['λ', fmt(g.lambda), '1/s'], ['k_s', fmt(g.k_s), 'V'], ['φ', fmt(g.phi), '1/s']);
  rows.push(['cost', fmt(result.cost)]);
  kvRows($('#job-gains'), rows);
  const m = result.metrics;
  kvRows($('#job-metrics'), METRICS.map(([key, label, unit]) => {
    const v = key === 'overshoot' ? (m.overshoot ?? m.overshoot_pct) : m[key];
    return [label, typeof v === 'number' ? fmt(v) : '–', unit];
  }));
  renderRun(job, result);
  state.result = { job, result };
}

async function exportFile(kind) {
  const { job } = state.result ?? {};
  if (!job) return;
  const id = encodeURIComponent(job.id);
  try {
    if (kind === 'spec') {
      api.saveFile(`${job.id}-spec.json`, `${JSON.stringify(job.spec, null, 2)}\n`, 'application/json');
      return;
    }
    const path = {
      trace: [`/v1/jobs/${id}/result?format=csv`, `${job.id}-trace.csv`, 'text/csv'],
      history: [`/v1/jobs/${id}/history?format=csv`, `${job.id}-history.csv`, 'text/csv'],
      c: [`/v1/jobs/${id}/result?format=c`, `${job.id}-gains.h`, 'text/x-c'],
      st: [`/v1/jobs/${id}/result?format=st`, `${job.id}-gains.st`, 'text/plain'],
    }[kind];
    const res = await api.request(path[0], { headers: { Accept: path[2] } });
    api.saveFile(path[1], await res.text(), path[2]);
  } catch (e) {
    failed(e);
  }
}

async function cancelJob() {
  const id = $('#job-title').textContent.split(' ')[0];
  try {
    await api.request(`/v1/jobs/${encodeURIComponent(id)}`, { method: 'DELETE' });
    $('#job-cancel').hidden = true;
  } catch (e) {
    failed(e);
  }
}

// ---------------------------------------------------------------------------------------------
// Compare

async function showCompare(params) {
  const ids = (params.get('ids') ?? '').split(',').filter(Boolean);
  const signal = state.stop.signal;
  // Keep baselines already added; load the jobs named in the URL.
  const baselines = state.compare.filter((r) => !r.job);
  const runs = [];
  try {
    for (const id of ids) {
      const job = await api.getJson(`/v1/jobs/${encodeURIComponent(id)}`, { signal });
      if (!job.has_result) {
        banner(`${id} has no result yet (${job.status}); it is left out`);
        continue;
      }
      const result = await api.getJson(`/v1/jobs/${encodeURIComponent(id)}/result`, { signal });
      runs.push({ label: `${id}${job.name ? ` ${job.name}` : ''} (${result.gains.controller})`, job, result });
    }
    const done = await api.getJson('/v1/jobs?status=succeeded&limit=100', { signal });
    $('#compare-add').replaceChildren(el('option', { value: '', text: 'choose…' }),
      ...done.jobs.filter((j) => !ids.includes(j.id)).map((j) => el('option', { value: j.id, text: `${j.id} ${j.name}` })));
  } catch (e) {
    failed(e);
    return;
  }
  state.compare = [...runs, ...baselines];
  renderCompare();
}

function compareIds() {
  return state.compare.filter((r) => r.job).map((r) => r.job.id);
}

function renderCompare() {
  const runs = state.compare;
  $('#compare-list').replaceChildren(...runs.map((r, i) => {
    const remove = el('button', { type: 'button', class: 'ghost small', 'aria-label': `remove ${r.label}`, text: '×' });
    remove.addEventListener('click', () => {
      if (r.job) {
        location.hash = `#/compare?ids=${compareIds().filter((id) => id !== r.job.id).join(',')}`;
      } else {
        state.compare.splice(i, 1);
        renderCompare();
      }
    });
    const swatch = el('span', { class: 'swatch' });
    swatch.style.background = charts.seriesColour(i);
    return el('li', {}, swatch, r.label, remove);
  }));
  charts.compareResponseChart($('#chart-compare-response'), runs.map((r) => ({ label: r.label, trace: r.result.trace })));
  charts.compareConvergenceChart($('#chart-compare-convergence'),
    runs.filter((r) => r.result.history?.length).map((r) => ({ label: r.label, history: r.result.history })));
  const head = el('tr', {}, ...['run', 'controller', 'kp', 'ki', 'kd', 'cost', 'RMSE [m]', 'overshoot [%]', 'settling [s]', 'status']
    .map((h) => el('th', { scope: 'col', text: h })));
  const body = runs.map((r) => {
    const g = r.result.gains;
    const m = r.result.metrics;
    return el('tr', {}, el('td', { text: r.label }), el('td', { text: g.controller }),
      ...[g.kp, g.ki, g.kd, r.result.cost, m.rmse, m.overshoot ?? m.overshoot_pct, m.settling_time]
        .map((v) => el('td', { class: 'num', text: typeof v === 'number' ? fmt(v) : '–' })),
      el('td', { text: r.result.status }));
  });
  $('#compare-table').replaceChildren(el('thead', {}, head), el('tbody', {}, ...body));
  $('#view-compare').dataset.runs = String(runs.length);
}

/** Simulates the first job's spec with its starting gains as PID and as SMC (the paper's ZN rows). */
async function addBaselines() {
  const first = state.compare.find((r) => r.job);
  if (!first) {
    banner('add a job first');
    return;
  }
  try {
    for (const type of ['pid', 'smc_pid']) {
      const spec = structuredClone(first.job.spec);
      spec.controller.type = type;
      const result = await api.postJson('/v1/simulate', spec);
      const label = `${type === 'pid' ? 'PID' : 'SMC'} + ${first.job.id}'s starting gains`;
      state.compare = state.compare.filter((r) => r.label !== label);
      state.compare.push({ label, result: { ...result, history: [] } });
    }
    renderCompare();
  } catch (e) {
    failed(e);
  }
}

// ---------------------------------------------------------------------------------------------
// Router

function route() {
  state.stop?.abort();
  state.stop = new AbortController();
  banner('');
  live('');
  const [path, query] = location.hash.replace(/^#/, '').split('?');
  const parts = path.split('/').filter(Boolean);
  const params = new URLSearchParams(query ?? '');
  let view = 'jobs';
  if (parts[0] === 'submit') view = 'submit';
  else if (parts[0] === 'compare') view = 'compare';
  else if (parts[0] === 'jobs' && parts[1]) view = 'job';
  for (const v of $$('.view')) v.hidden = v.id !== `view-${view}`;
  for (const a of $$('[data-nav]')) {
    if (a.dataset.nav === (view === 'job' ? 'jobs' : view)) a.setAttribute('aria-current', 'page');
    else a.removeAttribute('aria-current');
  }
  document.body.dataset.view = view;
  state.view = view;
  if (view === 'jobs') showJobs();
  else if (view === 'submit') showSubmit();
  else if (view === 'job') showJob(decodeURIComponent(parts[1]));
  else showCompare(params);
}

function init() {
  api.onTokenNeeded(askToken);
  if (api.token()) $('#token-button').hidden = false;
  $('#token-button').addEventListener('click', async () => {
    api.setToken(await askToken(''));
    route();
  });
  $('#jobs-status').addEventListener('change', () => {
    state.jobsPage = null;
    route();
  });
  $('#jobs-next').addEventListener('click', () => {
    if (!$('#jobs-next').dataset.next) return;
    state.jobsPage = $('#jobs-next').dataset.next;
    route();
  });
  $('#jobs-first').addEventListener('click', () => {
    state.jobsPage = null;
    route();
  });
  $('#jobs-compare').addEventListener('click', () => {
    location.hash = `#/compare?ids=${[...state.selected].join(',')}`;
  });
  const form = $('#submit-form');
  form.addEventListener('submit', submitJob);
  form.addEventListener('change', (ev) => {
    if (ev.target.dataset?.path !== undefined && ev.target.id !== 'spec-json') formToSpec(ev.target);
  });
  $('#spec-json').addEventListener('input', () => {
    try {
      state.spec = JSON.parse($('#spec-json').value);
      $('#spec-json-error').hidden = true;
      specToForm({ editor: false });
    } catch {
      // Shown when submitted; the text is kept as typed.
    }
  });
  $('#reset-button').addEventListener('click', () => {
    clearErrors();
    state.spec = structuredClone(state.defaults);
    specToForm();
  });
  $('#job-cancel').addEventListener('click', cancelJob);
  for (const b of $$('[data-export]')) b.addEventListener('click', () => exportFile(b.dataset.export));
  $('#compare-add').addEventListener('change', () => {
    const id = $('#compare-add').value;
    if (id) location.hash = `#/compare?ids=${[...compareIds(), id].join(',')}`;
  });
  $('#compare-baselines').addEventListener('click', addBaselines);
  charts.onThemeChange(() => route());
  window.addEventListener('hashchange', route);
  if (!location.hash) history.replaceState(null, '', '#/jobs');
  route();
}

init();
