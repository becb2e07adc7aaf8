// The dashboard's charts, on Chart.js 3 (Debian's libjs-chart.js, compiled into the service and
// loaded as the global `Chart`). Colours come from the page's CSS variables, so light and dark
// mode both read well; every chart is a line chart on linear x, points as {x, y}.

const Chart = globalThis.Chart;

function css(name) {
  return getComputedStyle(document.documentElement).getPropertyValue(name).trim();
}

/** The series colours, in order (CSS --series-0 ...). */
export function seriesColour(i) {
  return css(`--series-${i % 8}`);
}

function theme() {
  return { text: css('--text'), muted: css('--muted'), grid: css('--grid'), rail: css('--rail') };
}

function baseOptions({ xTitle, yTitle, logY = false }) {
  const t = theme();
  return {
    animation: false,
    responsive: true,
    maintainAspectRatio: false,
    parsing: false,
    normalized: true,
    interaction: { mode: 'nearest', axis: 'x', intersect: false },
    plugins: {
      legend: { labels: { color: t.text, boxWidth: 14, boxHeight: 2 } },
      tooltip: {
        callbacks: {
          label: (ctx) => `${ctx.dataset.label}: ${formatNumber(ctx.parsed.y)}`,
        },
      },
    },
    scales: {
      x: {
        type: 'linear',
        title: { display: true, text: xTitle, color: t.muted },
        ticks: { color: t.muted, maxTicksLimit: 8 },
        grid: { color: t.grid },
      },
      y: {
        type: logY ? 'logarithmic' : 'linear',
        title: { display: true, text: yTitle, color: t.muted },
        ticks: {
          color: t.muted,
          maxTicksLimit: 7,
          callback: (v) => formatNumber(v),
        },
        grid: { color: t.grid },
      },
    },
  };
}

export function formatNumber(v) {
  if (v === null || v === undefined || Number.isNaN(v)) return '–';
  if (v === 0) return '0';
  const a = Math.abs(v);
  if (a >= 1e5 || a < 1e-3) return v.toExponential(3);
  return Number(v.toPrecision(5)).toString();
}

function line(label, colour, data, extra = {}) {
  return {
    label,
    data,
    borderColor: colour,
    backgroundColor: colour,
    borderWidth: 1.6,
    pointRadius: 0,
    pointHitRadius: 6,
    tension: 0,
    ...extra,
  };
}

/** Calls `fn` once in the next animation frame however often it is asked (live streams can
 * deliver hundreds of iterations a second; the chart redraws at most once a frame). */
function coalesce(fn) {
  let pending = false;
  return () => {
    if (pending) return;
    pending = true;
    requestAnimationFrame(() => {
      pending = false;
      fn();
    });
  };
}

/** Replaces a canvas's chart with a new one. */
function make(canvas, config) {
  Chart.getChart(canvas)?.destroy();
  return new Chart(canvas, config);
}

/** gbest cost and the iteration's mean cost per iteration, log scale; grows with add(). */
export function convergenceChart(canvas) {
  const chart = make(canvas, {
    type: 'line',
    data: {
      datasets: [
        line('gbest cost', seriesColour(0), [], { borderWidth: 2.2 }),
        line('iteration mean', seriesColour(1), [], { borderDash: [5, 3] }),
      ],
    },
    options: baseOptions({ xTitle: 'iteration', yTitle: 'cost', logY: true }),
  });
  const redraw = coalesce(() => chart.update('none'));
  return {
    chart,
    /** Adds history entries (iteration order); repeats of an iteration are ignored. */
    add(entries) {
      const [gbest, mean] = chart.data.datasets;
      for (const e of entries) {
        const lastX = gbest.data.length ? gbest.data[gbest.data.length - 1].x : 0;
        if (e.iteration <= lastX) continue;
        gbest.data.push({ x: e.iteration, y: e.gbest_cost });
        // A null mean (every particle failed) leaves a gap; log axes need positive values.
        mean.data.push({ x: e.iteration, y: e.mean_cost > 0 ? e.mean_cost : null });
      }
      redraw();
    },
  };
}

/** gbest value of each tuned parameter per iteration, each on its own normalised axis label. */
export function gainsChart(canvas, parameters) {
  const datasets = parameters.map((p, i) => line(p, seriesColour(i + 2), []));
  const options = baseOptions({ xTitle: 'iteration', yTitle: 'value / final value' });
  const chart = make(canvas, { type: 'line', data: { datasets }, options });
  const raw = parameters.map(() => []);
  options.plugins.tooltip.callbacks.label = (ctx) => `${ctx.dataset.label}: ${formatNumber(ctx.raw.v)}`;
  // Each trajectory relative to its latest value, so kp ~ 1e3 and kd ~ 1 share one axis; the
  // tooltip shows the real value.
  const redraw = coalesce(() => {
    parameters.forEach((p, i) => {
      const end = raw[i].length ? raw[i][raw[i].length - 1].y : 1;
      datasets[i].data = raw[i].map((pt) => ({ x: pt.x, y: end !== 0 ? pt.y / end : pt.y, v: pt.y }));
    });
    chart.update('none');
  });
  return {
    chart,
    add(entries) {
      for (const e of entries) {
        parameters.forEach((p, i) => {
          const last = raw[i].length ? raw[i][raw[i].length - 1].x : 0;
          if (e.iteration > last) raw[i].push({ x: e.iteration, y: e.gbest[p] });
        });
      }
      redraw();
    },
  };
}

/** Lines against t from a trace (columns t, x_r, x_p, e, u). */
function series(trace, key, scale = 1) {
  return trace.t.map((t, i) => ({ x: t, y: trace[key][i] * scale }));
}

/** x_r and x_p [mm] against t. */
export function responseChart(canvas, trace) {
  return make(canvas, {
    type: 'line',
    data: {
      datasets: [
        line('x_r reference', seriesColour(1), series(trace, 'x_r', 1e3), { borderDash: [6, 4] }),
        line('x_p position', seriesColour(0), series(trace, 'x_p', 1e3), { borderWidth: 2 }),
      ],
    },
    options: baseOptions({ xTitle: 't [s]', yTitle: 'position [mm]' }),
  });
}

/** e(t) [mm]. */
export function errorChart(canvas, trace) {
  return make(canvas, {
    type: 'line',
    data: { datasets: [line('e = x_r − x_p', seriesColour(3), series(trace, 'e', 1e3))] },
    options: baseOptions({ xTitle: 't [s]', yTitle: 'error [mm]' }),
  });
}

/** u(t) [V] with the rails ±u_max drawn as dashed lines. */
export function controlChart(canvas, trace, uMax) {
  const t0 = trace.t[0] ?? 0;
  const t1 = trace.t[trace.t.length - 1] ?? 1;
  const rail = theme().rail;
  const options = baseOptions({ xTitle: 't [s]', yTitle: 'u [V]' });
  options.scales.y.suggestedMin = -uMax * 1.1;
  options.scales.y.suggestedMax = uMax * 1.1;
  return make(canvas, {
    type: 'line',
    data: {
      datasets: [
        line('u command', seriesColour(4), series(trace, 'u'), { borderWidth: 1.2 }),
        line(`+u_max ${uMax} V`, rail, [{ x: t0, y: uMax }, { x: t1, y: uMax }], { borderDash: [4, 4] }),
        line(`−u_max`, rail, [{ x: t0, y: -uMax }, { x: t1, y: -uMax }], { borderDash: [4, 4] }),
      ],
    },
    options,
  });
}

/** Overlays: runs = [{label, trace}] -> x_p of each, and the first reference. */
export function compareResponseChart(canvas, runs) {
  const datasets = runs.map((r, i) => line(r.label, seriesColour(i), series(r.trace, 'x_p', 1e3), { borderWidth: 1.8 }));
  if (runs.length) {
    datasets.push(line('x_r reference', theme().muted, series(runs[0].trace, 'x_r', 1e3), { borderDash: [6, 4] }));
  }
  return make(canvas, {
    type: 'line',
    data: { datasets },
    options: baseOptions({ xTitle: 't [s]', yTitle: 'position [mm]' }),
  });
}

/** Overlays: runs = [{label, history}] -> gbest cost per iteration, log scale. */
export function compareConvergenceChart(canvas, runs) {
  const datasets = runs.map((r, i) =>
    line(r.label, seriesColour(i), r.history.map((e) => ({ x: e.iteration, y: e.gbest_cost })), { borderWidth: 1.8 }));
  return make(canvas, {
    type: 'line',
    data: { datasets },
    options: baseOptions({ xTitle: 'iteration', yTitle: 'gbest cost', logY: true }),
  });
}

/** Re-colours every chart after a light/dark switch. */
export function onThemeChange(redraw) {
  matchMedia('(prefers-color-scheme: dark)').addEventListener('change', redraw);
}
