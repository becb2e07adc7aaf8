// End-to-end test of the dashboard in headless Debian Chromium (playwright-core, pointed at
// /usr/bin/chromium) against a real `ehatune serve` on an ephemeral 127.0.0.1 port, with bearer
// tokens on. It loads `/`, answers the token prompt, submits a small job through the form (first
// with a bad value: the server's error must show at that field, and nothing typed is lost),
// watches it finish, checks that the charts hold the job's real data, downloads the CSV exports
// and checks them against the API, opens the compare view, and saves screenshots. No console
// errors, page errors or failed requests are allowed beyond the 401 and 400 it provokes.
//
//   node dashboard.test.mjs --binary build/cli/ehatune --modules DIR/node_modules --artifacts DIR
//
// Writes only under a fresh temporary directory (the server's token file, Chromium's profile,
// downloads) and the --artifacts directory (screenshots). Exit status 0 when every check passed.
import { spawn } from 'node:child_process';
import { createRequire } from 'node:module';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import assert from 'node:assert/strict';

const args = Object.fromEntries(
  process.argv.slice(2).reduce((out, a, i, all) => (a.startsWith('--') ? [...out, [a.slice(2), all[i + 1]]] : out), []));
for (const need of ['binary', 'modules', 'artifacts']) {
  if (!args[need]) {
    console.error(`usage: node dashboard.test.mjs --binary EHATUNE --modules NODE_MODULES --artifacts DIR (missing --${need})`);
    process.exit(2);
  }
}
const CHROMIUM = process.env.EHATUNE_CHROMIUM ?? '/usr/bin/chromium';
const TOKEN = 'browser-test-token-0123456789abcdef';
const TIMEOUT = 30_000;

let chromiumLib;
try {
  chromiumLib = createRequire(path.join(path.resolve(args.modules), 'noop.js'))('playwright-core').chromium;
} catch (e) {
  console.error(`playwright-core is not installed in ${args.modules}: run ./deploy/test.sh (npm ci) (${e.message})`);
  process.exit(1);
}
if (!fs.existsSync(CHROMIUM)) {
  console.error(`${CHROMIUM} is missing: ./deploy/test.sh installs Debian's chromium`);
  process.exit(1);
}

const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'ehatune_browser_'));
fs.mkdirSync(args.artifacts, { recursive: true });
const checks = [];
function check(name, fn) {
  checks.push(name);
  return fn();
}

/** Starts `ehatune serve` on a free port; resolves with {url, process}. */
function startServer() {
  fs.writeFileSync(path.join(tmp, 'tokens'), `${TOKEN}\n`, { mode: 0o600 });
  const child = spawn(args.binary, ['serve', '--host', '127.0.0.1', '--port', '0', '--db', ':memory:',
    '--threads', '2', '--max-running-jobs', '1', '--auth-tokens', path.join(tmp, 'tokens')], { stdio: ['ignore', 'pipe', 'pipe'] });
  let out = '';
  const log = fs.createWriteStream(path.join(tmp, 'access.log'));
  child.stderr.pipe(log);
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`ehatune serve did not start: ${out}`)), 20_000);
    child.stdout.on('data', (chunk) => {
      out += chunk;
      const m = out.match(/http:\/\/127\.0\.0\.1:\d+/);
      if (m) {
        clearTimeout(timer);
        resolve({ url: m[0], child });
      }
    });
    child.on('exit', (code) => reject(new Error(`ehatune serve exited ${code}: ${out}`)));
  });
}

async function apiJson(url, p, init = {}) {
  const res = await fetch(url + p, {
    ...init,
    headers: { Authorization: `Bearer ${TOKEN}`, 'Content-Type': 'application/json', ...(init.headers ?? {}) },
  });
  return { status: res.status, body: await res.json() };
}

async function apiText(url, p) {
  const res = await fetch(url + p, { headers: { Authorization: `Bearer ${TOKEN}` } });
  assert.equal(res.status, 200, p);
  return res.text();
}

async function waitFinished(url, id) {
  const deadline = Date.now() + TIMEOUT;
  for (;;) {
    const { body } = await apiJson(url, `/v1/jobs/${id}`);
    if (['succeeded', 'failed', 'cancelled'].includes(body.status)) return body;
    assert.ok(Date.now() < deadline, `${id} did not finish`);
    await new Promise((r) => setTimeout(r, 100));
  }
}

/** The chart on a canvas, as plain data. */
function chartData(page, id) {
  return page.evaluate((canvasId) => {
    const chart = globalThis.Chart.getChart(canvasId);
    if (!chart) return null;
    return {
      type: chart.config.type,
      yScale: chart.options.scales.y.type,
      datasets: chart.data.datasets.map((d) => ({ label: d.label, data: d.data.map((p) => ({ x: p.x, y: p.y })) })),
    };
  }, id);
}

function parseCsv(text) {
  const lines = text.trimEnd().split('\n');
  return { header: lines[0].split(','), rows: lines.slice(1).map((l) => l.split(',')) };
}

async function download(page, selector) {
  const [file] = await Promise.all([page.waitForEvent('download'), page.click(selector)]);
  const where = path.join(tmp, 'downloads', file.suggestedFilename());
  await file.saveAs(where);
  return { name: file.suggestedFilename(), text: fs.readFileSync(where, 'utf8') };
}

async function main() {
  const { url, child } = await startServer();
  const consoleErrors = [];
  const pageErrors = [];
  const failedRequests = [];
  const errorResponses = [];
  const context = await chromiumLib.launchPersistentContext(path.join(tmp, 'profile'), {
    executablePath: CHROMIUM,
    headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
    viewport: { width: 1280, height: 900 },
    acceptDownloads: true,
    downloadsPath: path.join(tmp, 'downloads'),
  });
  try {
    const page = context.pages()[0] ?? await context.newPage();
    page.setDefaultTimeout(TIMEOUT);
    page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
    page.on('pageerror', (e) => pageErrors.push(String(e)));
    // A fetch the page aborts itself (leaving a view) is not a failure.
    page.on('requestfailed', (r) => {
      if (r.failure()?.errorText !== 'net::ERR_ABORTED') failedRequests.push(`${r.method()} ${r.url()}: ${r.failure()?.errorText}`);
    });
    page.on('response', (r) => { if (r.status() >= 400) errorResponses.push(`${r.status()} ${r.request().method()} ${new URL(r.url()).pathname}`); });

    // 1. The page, the token prompt (the service runs with --auth-tokens), the jobs list.
    await check('page loads and asks for the token', async () => {
      const res = await page.goto(`${url}/`);
      assert.equal(res.status(), 200);
      await page.waitForSelector('#token-dialog[open]');
      await page.fill('#token-input', TOKEN);
      await page.press('#token-input', 'Enter');
      await page.waitForSelector('#token-dialog', { state: 'hidden' });
      await page.waitForSelector('#jobs-empty', { state: 'visible' });
      assert.equal(await page.evaluate(() => sessionStorage.getItem('ehatune.token')), TOKEN);
      assert.ok(!page.url().includes(TOKEN), 'the token is never in a URL');
    });

    // 2. The form, prefilled from /v1/spec/default; a bad value gets the server's error at it.
    const defaults = (await apiJson(url, '/v1/spec/default')).body;
    await check('form is prefilled with the default spec', async () => {
      await page.click('a[data-nav="submit"]');
      await page.waitForFunction(() => document.querySelector('#spec-json').value.length > 100);
      const shown = JSON.parse(await page.inputValue('#spec-json'));
      assert.deepEqual(shown, defaults);
      assert.equal(await page.inputValue('[data-path="/tuner/particles"]'), String(defaults.tuner.particles));
    });
    const fill = async (p, v) => {
      await page.fill(`[data-path="${p}"]`, v);
      await page.press(`[data-path="${p}"]`, 'Tab');
    };
    await fill('/name', 'browser test');
    await fill('/tuner/particles', '0');
    await fill('/tuner/iterations', '8');
    await fill('/tuner/seed', '7');
    await fill('/simulation/duration', '0.1');
    await check('bad input shows the server error at the field', async () => {
      const spec = JSON.parse(await page.inputValue('#spec-json'));
      const server = await apiJson(url, '/v1/jobs', { method: 'POST', body: JSON.stringify(spec) });
      assert.equal(server.status, 400);
      assert.equal(server.body.error.path, '/tuner/particles');
      await page.click('#submit-button');
      const note = page.locator('.field-error.server');
      await note.waitFor();
      assert.equal(await note.getAttribute('data-error-path'), '/tuner/particles');
      assert.ok((await note.textContent()).includes(server.body.error.message), await note.textContent());
      const field = page.locator('[data-path="/tuner/particles"]');
      assert.equal(await field.getAttribute('aria-invalid'), 'true');
      assert.equal(await field.getAttribute('aria-describedby'), await note.getAttribute('id'));
      // Nothing is lost: what was typed is still there.
      assert.equal(await page.inputValue('[data-path="/name"]'), 'browser test');
      assert.equal(await page.inputValue('[data-path="/tuner/iterations"]'), '8');
      assert.equal(await page.inputValue('[data-path="/simulation/duration"]'), '0.1');
    });

    // 3. Fixed, submitted, followed live to the end. One job runs at a time (--max-running-jobs 1)
    // and a long one runs first, so the form's job waits queued while the page follows its event
    // stream. The first stream is cut after three iterations (no `end`): the page must reconnect
    // with Last-Event-ID 3 and get the rest once.
    await fill('/tuner/particles', '6');
    const blocker = (await apiJson(url, '/v1/jobs', {
      method: 'POST',
      body: JSON.stringify({ name: 'blocker', simulation: { duration: 0.05 }, tuner: { particles: 4, iterations: 10000 } }),
    })).body;
    const streams = [];
    await page.route(/\/v1\/jobs\/job-\d+\/events$/, async (route) => {
      streams.push(route.request().headers()['last-event-id']);
      if (streams.length > 1) return route.continue();
      const real = await route.fetch(); // the whole stream: it ends when the job has ended
      const text = await real.text();
      const events = text.split('\n\n').filter((e) => e.includes('event: iteration'));
      return route.fulfill({ status: 200, headers: real.headers(), body: `${events.slice(0, 3).join('\n\n')}\n\n` });
    });
    let id;
    await check('submit through the form, follow it live (with a reconnect), watch it finish', async () => {
      const [req] = await Promise.all([
        page.waitForRequest((r) => r.method() === 'POST' && r.url().endsWith('/v1/jobs')),
        page.click('#submit-button'),
      ]);
      assert.match(req.headers()['idempotency-key'] ?? '', /^ui-[0-9a-f]{32}$/);
      assert.equal(req.headers().authorization, `Bearer ${TOKEN}`);
      await page.waitForURL(/#\/jobs\/job-\d+$/);
      id = page.url().match(/job-\d+$/)[0];
      await page.waitForSelector('#view-job[data-status="queued"]');
      while (streams.length === 0) await new Promise((r) => setTimeout(r, 20)); // the page follows it
      assert.equal((await apiJson(url, `/v1/jobs/${blocker.id}`, { method: 'DELETE' })).status, 202);
      await page.waitForSelector('#view-job[data-ready="result"]');
      assert.equal(await page.getAttribute('#view-job', 'data-status'), 'succeeded');
      assert.deepEqual(streams, ['0', '3']);
    });
    await page.unroute(/\/v1\/jobs\/job-\d+\/events$/);
    const job = (await apiJson(url, `/v1/jobs/${id}`)).body;
    const result = (await apiJson(url, `/v1/jobs/${id}/result`)).body;
    assert.equal(job.name, 'browser test');
    assert.equal(job.spec.tuner.particles, 6);

    // 4. The charts hold the job's real data.
    await check('convergence chart: one point per iteration, last cost the API\'s', async () => {
      const c = await chartData(page, 'chart-convergence');
      assert.equal(c.yScale, 'logarithmic');
      const [gbest, mean] = c.datasets;
      assert.equal(gbest.data.length, job.spec.tuner.iterations);
      assert.equal(gbest.data.length, result.history.length);
      assert.equal(gbest.data.at(-1).y, result.history.at(-1).gbest_cost);
      assert.equal(gbest.data.at(-1).y, result.gbest_cost);
      assert.deepEqual(mean.data.map((p) => p.y), result.history.map((e) => e.mean_cost));
    });
    await check('gains trajectory: one line per tuned parameter', async () => {
      // Redrawn at most once an animation frame: the last frame may still be due.
      await page.waitForFunction((n) => globalThis.Chart.getChart('chart-gains').data.datasets
        .every((d) => d.data.length === n), result.history.length);
      const c = await chartData(page, 'chart-gains');
      assert.deepEqual(c.datasets.map((d) => d.label), job.spec.tuner.tune);
      for (const d of c.datasets) assert.equal(d.data.length, result.history.length);
    });
    await check('step response, e(t), u(t) with the rails: the trace', async () => {
      const r = await chartData(page, 'chart-response');
      const t = result.trace;
      assert.equal(r.datasets[1].data.length, t.t.length);
      r.datasets[1].data.forEach((p, i) => {
        assert.equal(p.x, t.t[i]);
        assert.equal(p.y, t.x_p[i] * 1e3);
      });
      assert.deepEqual(r.datasets[0].data.map((p) => p.y), t.x_r.map((v) => v * 1e3));
      const e = await chartData(page, 'chart-error');
      assert.deepEqual(e.datasets[0].data.map((p) => p.y), t.e.map((v) => v * 1e3));
      const u = await chartData(page, 'chart-control');
      assert.deepEqual(u.datasets[0].data.map((p) => p.y), t.u);
      assert.deepEqual(u.datasets[1].data.map((p) => p.y), [job.spec.plant.u_max, job.spec.plant.u_max]);
      assert.deepEqual(u.datasets[2].data.map((p) => p.y), [-job.spec.plant.u_max, -job.spec.plant.u_max]);
    });
    await check('gains and metrics tables', async () => {
      const gains = await page.textContent('#job-gains');
      assert.ok(gains.includes(result.gains.controller), gains);
      const metrics = await page.locator('#job-metrics tr').count();
      assert.equal(metrics, 12);
      assert.ok((await page.textContent('#job-metrics')).includes('overshoot'));
    });
    await page.screenshot({ path: path.join(args.artifacts, 'dashboard-job.png'), fullPage: true });

    // 5. Exports: the CSVs against the API, the C header and Structured Text as the server gives them.
    await check('trace CSV download matches the API', async () => {
      const { name, text } = await download(page, '[data-export="trace"]');
      assert.equal(name, `${id}-trace.csv`);
      const csv = parseCsv(text);
      assert.deepEqual(csv.header, ['t', 'x_r', 'x_p', 'e', 'u']);
      assert.equal(csv.rows.length, result.trace.t.length);
      csv.rows.forEach((row, i) => {
        csv.header.forEach((col, c) => assert.equal(Number(row[c]), result.trace[col][i], `${col}[${i}]`));
      });
    });
    await check('history CSV download matches the API', async () => {
      const { text } = await download(page, '[data-export="history"]');
      const csv = parseCsv(text);
      assert.equal(csv.rows.length, result.history.length);
      csv.rows.forEach((row, i) => {
        const e = result.history[i];
        assert.equal(Number(row[0]), e.iteration);
        assert.equal(Number(row[2]), e.gbest_cost);
        job.spec.tuner.tune.forEach((p, k) => assert.equal(Number(row[8 + k]), e.gbest[p]));
      });
    });
    await check('spec JSON, C header and Structured Text downloads', async () => {
      assert.deepEqual(JSON.parse((await download(page, '[data-export="spec"]')).text), job.spec);
      assert.equal((await download(page, '[data-export="c"]')).text, await apiText(url, `/v1/jobs/${id}/result?format=c`));
      assert.equal((await download(page, '[data-export="st"]')).text, await apiText(url, `/v1/jobs/${id}/result?format=st`));
    });

    // 6. A second job (through the API), the jobs list, then both compared.
    const second = (await apiJson(url, '/v1/jobs', {
      method: 'POST',
      headers: { 'Idempotency-Key': 'browser-second' },
      body: JSON.stringify({ name: 'pid', controller: { type: 'pid' }, simulation: { duration: 0.1 }, tuner: { particles: 6, iterations: 5, seed: 3 } }),
    })).body;
    await waitFinished(url, second.id);
    const secondResult = (await apiJson(url, `/v1/jobs/${second.id}/result`)).body;
    await check('jobs list shows both, filtered by status', async () => {
      await page.click('a[data-nav="jobs"]');
      await page.waitForFunction(() => document.querySelectorAll('#jobs-table tbody tr').length === 3);
      await page.selectOption('#jobs-status', 'failed');
      await page.waitForSelector('#jobs-empty', { state: 'visible' });
      await page.selectOption('#jobs-status', 'succeeded');
      await page.waitForFunction(() => document.querySelectorAll('#jobs-table tbody tr').length === 2);
      assert.equal(await page.isDisabled('#jobs-next'), true);
    });
    await check('compare view overlays both jobs and the baselines', async () => {
      await page.check(`tr[data-job="${id}"] input[type="checkbox"]`);
      await page.check(`tr[data-job="${second.id}"] input[type="checkbox"]`);
      await page.click('#jobs-compare');
      await page.waitForSelector('#view-compare[data-runs="2"]');
      const r = await chartData(page, 'chart-compare-response');
      assert.equal(r.datasets.length, 3); // two x_p and the reference
      const xp = new Map([[id, result], [second.id, secondResult]]);
      for (const d of r.datasets.slice(0, 2)) {
        const which = d.label.split(' ')[0];
        assert.deepEqual(d.data.map((p) => p.y), xp.get(which).trace.x_p.map((v) => v * 1e3), d.label);
      }
      const c = await chartData(page, 'chart-compare-convergence');
      assert.equal(c.datasets.length, 2);
      assert.equal(c.datasets[1].data.at(-1).y, secondResult.gbest_cost);
      await page.click('#compare-baselines');
      await page.waitForSelector('#view-compare[data-runs="4"]');
      assert.equal(await page.locator('#compare-table tbody tr').count(), 4);
    });
    await page.screenshot({ path: path.join(args.artifacts, 'dashboard-compare.png'), fullPage: true });

    // 7. Cancel from a running job's page.
    await check('cancel a running job from its page', async () => {
      const long = (await apiJson(url, '/v1/jobs', {
        method: 'POST',
        body: JSON.stringify({ name: 'to cancel', simulation: { duration: 0.05 }, tuner: { particles: 4, iterations: 10000 } }),
      })).body;
      await page.goto(`${url}/#/jobs/${long.id}`);
      await page.waitForSelector('#view-job[data-status="running"]');
      await page.click('#job-cancel');
      await page.waitForSelector('#view-job[data-status="cancelled"]');
      assert.equal((await apiJson(url, `/v1/jobs/${long.id}`)).body.status, 'cancelled');
    });

    // 8. Keyboard: the navigation is reachable with Tab.
    await check('keyboard reaches the navigation', async () => {
      await page.goto(`${url}/#/jobs`);
      await page.reload(); // a fresh load: the token stays in sessionStorage
      await page.waitForSelector('#jobs-table tbody tr');
      await page.keyboard.press('Tab'); // skip link
      await page.keyboard.press('Tab'); // brand
      await page.keyboard.press('Tab');
      assert.equal(await page.evaluate(() => document.activeElement?.dataset?.nav), 'jobs');
    });

    // 9. Nothing went wrong beyond what the test provoked: one 401 (the token prompt) and the 400.
    await check('no console errors, page errors or failed requests', async () => {
      assert.deepEqual(pageErrors, []);
      assert.deepEqual(failedRequests, []);
      const expected = errorResponses.filter((r) => r.startsWith('401 GET /v1/') || r === '400 POST /v1/jobs');
      assert.deepEqual(errorResponses, expected, 'unexpected error responses');
      assert.equal(errorResponses.filter((r) => r === '400 POST /v1/jobs').length, 1);
      // Chromium logs each 4xx answer to a fetch as "Failed to load resource"; nothing else.
      const others = consoleErrors.filter((m) => !/Failed to load resource: the server responded with a status of (400|401)/.test(m));
      assert.deepEqual(others, []);
    });
  } finally {
    await context.close();
    child.kill('SIGTERM');
    await new Promise((r) => child.once('exit', r));
  }
}

main().then(() => {
  fs.rmSync(tmp, { recursive: true, force: true });
  console.log(`dashboard browser test: ${checks.length} checks passed; screenshots in ${args.artifacts}`);
}, (e) => {
  console.error(`dashboard browser test FAILED at "${checks.at(-1)}": ${e.stack ?? e}`);
  console.error(`(kept ${tmp} for inspection)`);
  process.exit(1);
});
