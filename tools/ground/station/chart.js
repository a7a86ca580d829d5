// A time chart of dictionary points against the rover's time (s). Series break where data is missing (gapThreshold).
// Chart objects name their series in `series: [{key, label}]`; optional `budgets` draws a dashed line per series
// from the budget of the last overrun event of that task (budgets are not in the health packet).
import { COLORS, INK, GRID, mountCanvas, niceStep, formatNumber, tickLabel } from './canvas.js';
import { gapThreshold } from './link.js';

export function chartView(link, dictionary, domainObject) {
  let unmount = null;
  return {
    show(element) {
      element.classList.add('c-cairn-chart');
      unmount = mountCanvas(element, (ctx, w, h) => drawChart(ctx, w, h, link, dictionary, domainObject, element), link);
    },
    destroy() {
      if (unmount) unmount();
    }
  };
}

function seriesOf(domainObject, dictionary, link) {
  const health = link.records.health;
  const taskCount = health.length > 0 ? health[health.length - 1]['health.task_count'] : 0;
  return domainObject.series
    .filter((s) => s.task === undefined || s.task < Math.max(taskCount, 1))
    .map((s, i) => ({ ...s, point: dictionary.byKey[s.key], color: COLORS[i % COLORS.length] }));
}

function drawChart(ctx, w, h, link, dictionary, domainObject, element) {
  const series = seriesOf(domainObject, dictionary, link);
  const pad = { left: 58, right: 10, top: 20, bottom: 22 };
  const records = series.length > 0 ? link.records[series[0].point.packet] : [];
  const windowS = domainObject.windowSeconds || 600;
  const tEnd = records.length > 0 ? records[records.length - 1].met : windowS;
  const tStart = Math.max(records.length > 0 ? records[0].met : 0, tEnd - windowS);
  let first = 0;
  while (first < records.length && records[first].met < tStart) first++;
  const visible = records.slice(first);
  const scale = domainObject.scale || 1;
  let lo = Infinity;
  let hi = -Infinity;
  for (const r of visible) {
    for (const s of series) {
      const v = r[s.key];
      if (v === null || v === undefined) continue;
      lo = Math.min(lo, v * scale);
      hi = Math.max(hi, v * scale);
    }
  }
  const budgets = budgetLines(link, series, scale);
  for (const b of budgets) hi = Math.max(hi, b.value);
  if (!Number.isFinite(lo)) {
    lo = 0;
    hi = 1;
  }
  if (hi - lo < 1e-9) {
    hi += 0.5 * Math.max(1, Math.abs(hi));
    lo -= domainObject.fromZero ? 0 : 0.5 * Math.max(1, Math.abs(lo));
  }
  if (domainObject.fromZero) lo = Math.min(lo, 0);
  const span = hi - lo;
  hi += span * 0.08;
  const x = (t) => pad.left + ((t - tStart) / Math.max(1e-9, tEnd - tStart)) * (w - pad.left - pad.right);
  const y = (v) => h - pad.bottom - ((v - lo) / (hi - lo)) * (h - pad.top - pad.bottom);

  // Axes and grid
  ctx.strokeStyle = GRID;
  ctx.fillStyle = INK;
  ctx.lineWidth = 1;
  const vStep = niceStep(hi - lo, Math.max(2, Math.floor((h - pad.top - pad.bottom) / 28)));
  ctx.textAlign = 'right';
  for (let v = Math.ceil(lo / vStep) * vStep; v <= hi; v += vStep) {
    ctx.beginPath();
    ctx.moveTo(pad.left, y(v));
    ctx.lineTo(w - pad.right, y(v));
    ctx.stroke();
    ctx.fillText(tickLabel(v), pad.left - 4, y(v) + 4);
  }
  const tStep = niceStep(Math.max(1, tEnd - tStart), Math.max(3, Math.floor((w - pad.left) / 45)));
  ctx.textAlign = 'center';
  for (let t = Math.ceil(tStart / tStep) * tStep; t <= tEnd; t += tStep) {
    ctx.beginPath();
    ctx.moveTo(x(t), pad.top);
    ctx.lineTo(x(t), h - pad.bottom);
    ctx.stroke();
    ctx.fillText(`${tickLabel(t)} s`, x(t), h - 6);
  }
  ctx.textAlign = 'left';
  const axisLabel = domainObject.units ? `${domainObject.axisLabel || ''} [${domainObject.units}]` : domainObject.axisLabel || '';
  ctx.fillText(axisLabel, 4, 12);

  // Budget lines
  ctx.setLineDash([5, 4]);
  for (const b of budgets) {
    ctx.strokeStyle = b.color;
    ctx.beginPath();
    ctx.moveTo(pad.left, y(b.value));
    ctx.lineTo(w - pad.right, y(b.value));
    ctx.stroke();
  }
  ctx.setLineDash([]);

  // Series, broken at gaps
  const times = visible.map((r) => r.met);
  const gap = gapThreshold(times);
  let drawn = 0;
  let segments = 0;
  for (const [index, s] of series.entries()) {
    ctx.strokeStyle = s.color;
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    let pen = false;
    let previous = -Infinity;
    for (const r of visible) {
      const v = r[s.key];
      if (v === null || v === undefined || r.met - previous > gap) pen = false;
      previous = r.met;
      if (v === null || v === undefined) continue;
      if (pen) {
        ctx.lineTo(x(r.met), y(v * scale));
      } else {
        ctx.moveTo(x(r.met), y(v * scale));
        if (index === 0) segments++;
      }
      if (visible.length < 3) ctx.fillRect(x(r.met) - 1.5, y(v * scale) - 1.5, 3, 3);
      pen = true;
      drawn++;
    }
    ctx.stroke();
  }
  // Legend with the latest value
  let lx = Math.max(pad.left + 6, 4 + ctx.measureText(axisLabel).width + 12);
  const latest = visible[visible.length - 1];
  for (const s of series) {
    const value = latest ? latest[s.key] : undefined;
    const text = `${s.label} ${value === undefined ? '—' : formatNumber(value * scale)}`;
    if (lx + ctx.measureText(text).width + 14 > w) break; // no room for more legend entries
    ctx.fillStyle = s.color;
    ctx.fillRect(lx, 6, 10, 3);
    ctx.fillStyle = INK;
    ctx.fillText(text, lx + 14, 12);
    lx += ctx.measureText(text).width + 22;
  }
  element.dataset.points = String(drawn);
  element.dataset.segments = String(segments); // lines of the first series: 1 + the gaps in view
  element.dataset.gapThreshold = String(gap);
}

function budgetLines(link, series, scale) {
  const out = [];
  for (const s of series) {
    if (s.task === undefined || !s.budget) continue;
    const events = link.records.event;
    for (let i = events.length - 1; i >= 0; i--) {
      const e = events[i];
      if (e['event.event_id'] === 3 && e['event.argument_0'] === s.task) {
        out.push({ value: e['event.argument_2'] * scale, color: s.color });
        break;
      }
    }
  }
  return out;
}
