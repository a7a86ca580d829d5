// The 2D map: the trajectory (x, y of the pose packets, broken at gaps), the rover's heading, the 2-sigma ellipse
// of the position covariance's x-y block, and the landmarks of the latest complete map snapshot (APID 0x104) by type.
import { INK, GRID, COLORS, mountCanvas, niceStep, formatNumber, tickLabel } from './canvas.js';
import { gapThreshold } from './link.js';

export function mapView(link) {
  let unmount = null;
  return {
    show(element) {
      element.classList.add('c-cairn-map');
      unmount = mountCanvas(element, (ctx, w, h) => drawMap(ctx, w, h, link, element), link);
    },
    destroy() {
      if (unmount) unmount();
    }
  };
}

// Semi-axes (1 sigma) and angle of the ellipse of a 2x2 covariance [[a, b], [b, c]].
export function ellipseOf(a, b, c) {
  const mean = (a + c) / 2;
  const root = Math.sqrt(((a - c) / 2) ** 2 + b * b);
  return {
    major: Math.sqrt(Math.max(0, mean + root)),
    minor: Math.sqrt(Math.max(0, mean - root)),
    angle: 0.5 * Math.atan2(2 * b, a - c)
  };
}

function yawOf(r) {
  const w = r['pose.quaternion_w'];
  const x = r['pose.quaternion_x'];
  const y = r['pose.quaternion_y'];
  const z = r['pose.quaternion_z'];
  return Math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z));
}

const LANDMARK_STYLE = [
  { name: 'inverse depth', color: '#90a4ae', size: 2 },
  { name: 'XYZ', color: '#ffb74d', size: 3 },
  { name: 'rigid body', color: '#81c784', size: 5 }
];

// The landmarks of the newest snapshot whose chunks all arrived (else the newest one, as far as it came).
export function latestSnapshot(mapRecords) {
  let partial = null;
  for (let i = mapRecords.length - 1, seen = 0; i >= 0 && seen < 3; ) {
    const id = mapRecords[i]['map.snapshot'];
    const chunks = new Map();
    let count = mapRecords[i]['map.chunk_count'];
    while (i >= 0 && mapRecords[i]['map.snapshot'] === id) {
      chunks.set(mapRecords[i]['map.chunk'], mapRecords[i].entries || []);
      count = mapRecords[i]['map.chunk_count'];
      i--;
    }
    seen++;
    const snapshot = { id, complete: chunks.size >= count, entries: [...chunks.values()].flat() };
    if (snapshot.complete) return snapshot;
    partial = partial || snapshot;
  }
  return partial || { id: 0, complete: false, entries: [] };
}

function drawMap(ctx, w, h, link, element) {
  const poses = link.records.pose;
  const last = poses[poses.length - 1];
  const snapshot = latestSnapshot(link.records.map);
  let minX = Infinity;
  let maxX = -Infinity;
  let minY = Infinity;
  let maxY = -Infinity;
  for (const r of poses) {
    minX = Math.min(minX, r['pose.position_x']);
    maxX = Math.max(maxX, r['pose.position_x']);
    minY = Math.min(minY, r['pose.position_y']);
    maxY = Math.max(maxY, r['pose.position_y']);
  }
  if (!Number.isFinite(minX)) {
    minX = -5;
    maxX = 5;
    minY = -5;
    maxY = 5;
  }
  // Landmarks widen the view up to half a drive-span (at least 3 m) beyond the trajectory; farther ones are off-map.
  const reach = Math.max(3, 0.5 * Math.max(maxX - minX, maxY - minY));
  for (const [, , x, y] of snapshot.entries) {
    if (x < minX - reach || x > maxX + reach || y < minY - reach || y > maxY + reach) continue;
    minX = Math.min(minX, x);
    maxX = Math.max(maxX, x);
    minY = Math.min(minY, y);
    maxY = Math.max(maxY, y);
  }
  const margin = 40;
  const legendWidth = w > 800 ? 214 : 0; // the legend gets its own strip on the right when there is room
  const plotWidth = w - legendWidth;
  const span = Math.max(maxX - minX, maxY - minY, 2) * 1.15;
  const scale = Math.min(plotWidth - 2 * margin, h - 2 * margin) / span; // px per metre, the same on both axes
  const cx = (minX + maxX) / 2;
  const cy = (minY + maxY) / 2;
  const px = (x) => plotWidth / 2 + (x - cx) * scale;
  const py = (y) => h / 2 - (y - cy) * scale; // world y up

  // Metre grid
  const step = niceStep(span, Math.max(3, Math.floor(Math.min(plotWidth, h) / 70)));
  ctx.strokeStyle = GRID;
  ctx.fillStyle = 'rgba(200, 210, 220, 0.55)';
  ctx.lineWidth = 1;
  const x0 = cx - plotWidth / 2 / scale;
  const x1 = cx + plotWidth / 2 / scale;
  const y0 = cy - h / 2 / scale;
  const y1 = cy + h / 2 / scale;
  ctx.textAlign = 'left';
  for (let x = Math.ceil(x0 / step) * step; x <= x1; x += step) {
    ctx.beginPath();
    ctx.moveTo(px(x), 0);
    ctx.lineTo(px(x), h);
    ctx.stroke();
    ctx.fillText(`${tickLabel(x)} m`, px(x) + 3, h - 6);
  }
  for (let y = Math.ceil(y0 / step) * step; y <= y1; y += step) {
    ctx.beginPath();
    ctx.moveTo(0, py(y));
    ctx.lineTo(plotWidth, py(y));
    ctx.stroke();
    ctx.fillText(`${tickLabel(y)} m`, 4, py(y) - 3);
  }

  // Landmarks by type
  const byType = [0, 0, 0];
  for (const [, type, x, y] of snapshot.entries) {
    const style = LANDMARK_STYLE[type] || LANDMARK_STYLE[0];
    byType[type] = (byType[type] || 0) + 1;
    ctx.fillStyle = style.color;
    if (type === 2) {
      ctx.beginPath();
      ctx.moveTo(px(x), py(y) - style.size);
      ctx.lineTo(px(x) + style.size, py(y));
      ctx.lineTo(px(x), py(y) + style.size);
      ctx.lineTo(px(x) - style.size, py(y));
      ctx.closePath();
      ctx.fill();
    } else {
      ctx.fillRect(px(x) - style.size / 2, py(y) - style.size / 2, style.size, style.size);
    }
  }
  element.dataset.landmarks = String(snapshot.entries.length);

  // Trajectory, broken where poses are missing
  const gap = gapThreshold(poses.map((r) => r.met));
  ctx.strokeStyle = COLORS[0];
  ctx.lineWidth = 2;
  ctx.beginPath();
  let previous = -Infinity;
  for (const r of poses) {
    const X = px(r['pose.position_x']);
    const Y = py(r['pose.position_y']);
    if (r.met - previous > gap) ctx.moveTo(X, Y);
    else ctx.lineTo(X, Y);
    previous = r.met;
  }
  ctx.stroke();
  if (poses.length > 0) {
    ctx.fillStyle = '#81c784';
    ctx.beginPath();
    ctx.arc(px(poses[0]['pose.position_x']), py(poses[0]['pose.position_y']), 4, 0, 2 * Math.PI);
    ctx.fill();
  }

  if (last) {
    // 2-sigma ellipse of the x-y position covariance (the pose packet's (0,0), (0,1), (1,1)), drawn to scale but at
    // least a few pixels wide so it stays visible when the estimate is tight.
    const e = ellipseOf(last['pose.covariance_00'], last['pose.covariance_01'], last['pose.covariance_11']);
    const X = px(last['pose.position_x']);
    const Y = py(last['pose.position_y']);
    ctx.strokeStyle = '#ffb74d';
    ctx.fillStyle = 'rgba(255, 183, 77, 0.15)';
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    ctx.ellipse(X, Y, Math.max(3, 2 * e.major * scale), Math.max(3, 2 * e.minor * scale), -e.angle, 0, 2 * Math.PI);
    ctx.fill();
    ctx.stroke();
    // Rover: a triangle along its heading
    const yaw = yawOf(last);
    ctx.save();
    ctx.translate(X, Y);
    ctx.rotate(-yaw);
    ctx.fillStyle = '#ffffff';
    ctx.beginPath();
    ctx.moveTo(11, 0);
    ctx.lineTo(-7, 6);
    ctx.lineTo(-4, 0);
    ctx.lineTo(-7, -6);
    ctx.closePath();
    ctx.fill();
    ctx.restore();
    element.dataset.ellipseMajor = String(2 * e.major);
  }

  // Legend: the pose and the landmark counts by type (positions are not in the telemetry)
  const health = link.latest('health');
  const lines = [
    ['trajectory', COLORS[0]],
    ['2σ position', '#ffb74d'],
    [last ? `x ${formatNumber(last['pose.position_x'])} m  y ${formatNumber(last['pose.position_y'])} m` : 'no pose yet', INK],
    [last ? `σx ${formatNumber(Math.sqrt(last['pose.covariance_00']))} m  σy ${formatNumber(Math.sqrt(last['pose.covariance_11']))} m` : '', INK],
    [`landmarks (map ${snapshot.id}${snapshot.complete ? '' : ', partial'}):`, INK],
    ...LANDMARK_STYLE.map((style, type) => [`  ${style.name} ${byType[type]}` +
      (health ? ` (health ${health[['health.landmarks_inverse_depth', 'health.landmarks_xyz', 'health.landmarks_rigid_body'][type]]})` : ''),
      style.color])
  ];
  // In a strip on the right, or over the map's lower right corner.
  const left = legendWidth > 0 ? plotWidth : w - 222;
  const top = legendWidth > 0 ? 0 : h - 18 * lines.length - 30;
  ctx.fillStyle = legendWidth > 0 ? '#1a1e22' : 'rgba(20, 24, 28, 0.85)';
  ctx.fillRect(left, top, legendWidth > 0 ? legendWidth : 214, legendWidth > 0 ? h : 18 * lines.length + 8);
  lines.forEach(([text, color], i) => {
    ctx.fillStyle = color;
    ctx.fillText(text, left + 10, top + 18 + 18 * i);
  });
  element.dataset.points = String(poses.length);
}
