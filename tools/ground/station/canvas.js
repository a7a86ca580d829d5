// Small canvas helpers shared by the chart and the map: a canvas that follows its element's size, and a redraw
// loop that only draws when the link's records changed.
export const COLORS = ['#4fc3f7', '#ffb74d', '#81c784', '#e57373', '#ba68c8', '#fff176', '#4db6ac', '#f06292'];
export const INK = '#c8d2dc';
export const GRID = 'rgba(200, 210, 220, 0.12)';
export const FONT = '11px "Helvetica Neue", Helvetica, Arial, sans-serif';

export function mountCanvas(element, draw, link) {
  const canvas = document.createElement('canvas');
  canvas.className = 'c-cairn-canvas';
  element.appendChild(canvas);
  let drawnVersion = -1;
  let size = '';
  let frame = 0;
  const tick = () => {
    const w = Math.max(1, element.clientWidth);
    const h = Math.max(1, element.clientHeight);
    const ratio = window.devicePixelRatio || 1;
    const key = `${w}x${h}@${ratio}`;
    if (key !== size || link.version !== drawnVersion) {
      size = key;
      drawnVersion = link.version;
      canvas.width = Math.round(w * ratio);
      canvas.height = Math.round(h * ratio);
      canvas.style.width = `${w}px`;
      canvas.style.height = `${h}px`;
      const ctx = canvas.getContext('2d');
      ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
      ctx.clearRect(0, 0, w, h);
      ctx.font = FONT;
      draw(ctx, w, h);
    }
    frame = setTimeout(() => requestAnimationFrame(tick), 250);
  };
  tick();
  return () => {
    clearTimeout(frame);
    canvas.remove();
  };
}

// "Nice" tick spacing for a span: 1, 2 or 5 times a power of ten.
export function niceStep(span, count) {
  const raw = span / Math.max(1, count);
  const power = Math.pow(10, Math.floor(Math.log10(raw)));
  const m = raw / power;
  return (m <= 1 ? 1 : m <= 2 ? 2 : m <= 5 ? 5 : 10) * power;
}

export function formatNumber(v) {
  if (v === null || v === undefined || Number.isNaN(v)) return '—';
  const a = Math.abs(v);
  if (Number.isInteger(v) && a < 1e15) return String(v); // counters and codes exactly
  if (a !== 0 && (a >= 1e6 || a < 1e-3)) return v.toExponential(2);
  return Number.isInteger(v) ? String(v) : v.toFixed(a >= 100 ? 1 : 3);
}

// An axis tick: the step's own digits, without float noise (0.30000000000000004 -> 0.3).
export function tickLabel(v) {
  return String(Number(v.toPrecision(6)));
}
