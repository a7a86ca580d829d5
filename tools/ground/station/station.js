// cairn's Open MCT plugin: a tree of objects made from the dictionary cairn-ground serves (/api/dictionary), a
// telemetry provider (realtime from the station's WebSocket, historical from /api/history), limits from the
// dictionary, and the views: mission console, map, charts, status panel and event log.
import { Link } from './link.js';
import { chartView } from './chart.js';
import { mapView } from './map.js';
import { statusView, eventLogView } from './panels.js';

const NS = 'cairn';
const id = (key) => ({ namespace: NS, key });
const MINUTE = 60 * 1000;

// Charts of the console; series keys are dictionary keys.
function charts(dictionary) {
  const tasks = (column) =>
    Array.from({ length: 16 }, (_, i) => ({ key: `health.task${i}_${column}`, label: `task ${i}`, task: i, budget: true }));
  return {
    'chart.position': { name: 'Position', axisLabel: 'position', units: 'm', series: [
      { key: 'pose.position_x', label: 'x' }, { key: 'pose.position_y', label: 'y' }, { key: 'pose.position_z', label: 'z' }] },
    'chart.nis': { name: 'NIS (per period)', axisLabel: 'NIS', fromZero: true, series: [
      { key: 'health.nis_mean', label: 'mean' }, { key: 'health.nis_max', label: 'max / dof' }] },
    'chart.task_max': { name: 'Task times against budgets', axisLabel: 'max execution', units: 'ms', scale: 1e-6,
      fromZero: true, series: tasks('max') },
    'chart.overruns': { name: 'Overruns and slips', axisLabel: 'count', fromZero: true, series: [
      { key: 'health.total_overruns', label: 'overruns' }, { key: 'health.cycle_slips', label: 'slips' },
      { key: 'health.missed_ticks', label: 'missed ticks' }] },
    'chart.frame': { name: 'Frame time', axisLabel: 'frame work', units: 'ms', scale: 1e-6, fromZero: true, series: [
      { key: 'health.frame_max', label: 'max' }, { key: 'health.frame_mean', label: 'mean' },
      { key: 'health.wake_latency_max', label: 'wake latency max' }] }
  };
}

function telemetryValues(points, dictionary) {
  const values = [
    { key: 'utc', source: 'utc', name: 'Ground receive time', format: 'utc', hints: { domain: 1 } },
    { key: 'met', source: 'met', name: 'Rover time', units: 's', format: 'float' }
  ];
  points.forEach((p, i) => {
    const value = { key: p.key, source: p.key, name: p.name, units: p.units || undefined, format: p.format,
      hints: { range: i + 1 } };
    if (p.format === 'enum') value.enumerations = p.enumerations;
    if (p.format === 'integer') value.format = 'number';
    if (p.format === 'float') value.format = 'number';
    values.push(value);
  });
  if (points.length > 0 && points[0].packet === 'event') {
    values.push({ key: 'event.name', source: 'event.name', name: 'event', format: 'string', hints: { range: 0 } });
  }
  return values;
}

function buildObjects(dictionary) {
  const objects = {};
  const add = (key, object, parent) => {
    objects[key] = { identifier: id(key), location: parent ? `${NS}:${parent}` : 'ROOT', ...object };
    if (parent) objects[parent].composition.push(id(key));
    return objects[key];
  };
  add('rover', { name: 'cairn rover', type: 'folder', composition: [] });
  add('console', { name: 'Mission console', type: 'cairn.console' }, 'rover');
  add('map', { name: 'Map', type: 'cairn.map' }, 'rover');
  add('status', { name: 'Status', type: 'cairn.status' }, 'rover');
  add('eventlog', { name: 'Event log', type: 'cairn.eventlog' }, 'rover');
  add('charts', { name: 'Charts', type: 'folder', composition: [] }, 'rover');
  for (const [key, chart] of Object.entries(charts(dictionary))) add(key, { type: 'cairn.chart', ...chart }, 'charts');
  add('events', { name: 'Events (table)', type: 'cairn.telemetry', packet: 'event',
    telemetry: { values: telemetryValues(dictionary.byPacket.event, dictionary) } }, 'rover');
  const folders = { pose: 'Pose (APID 0x101)', health: 'Health (APID 0x102)', event: 'Event fields (APID 0x103)',
    map: 'Map chunks (APID 0x104)', ground: 'Ground link' };
  for (const [packet, name] of Object.entries(folders)) {
    add(`folder.${packet}`, { name, type: 'folder', composition: [] }, 'rover');
    if (packet === 'health') add('folder.tasks', { name: 'Task slots', type: 'folder', composition: [] }, 'folder.health');
    for (const p of dictionary.byPacket[packet].filter((q) => q.format !== 'array')) {
      const parent = /^health\.task\d+_/.test(p.key) ? 'folder.tasks' : `folder.${packet}`;
      add(p.key, { name: p.name, type: 'cairn.telemetry', packet, point: p.key,
        telemetry: { values: telemetryValues([p], dictionary) } }, parent);
    }
  }
  return objects;
}

function limitEvaluator(dictionary) {
  return {
    evaluate(datum, valueMetadata) {
      const p = valueMetadata && dictionary.byKey[valueMetadata.key];
      const v = p ? datum[p.key] : undefined;
      if (v === undefined || v === null) return undefined;
      if (p.warn_high !== undefined && v > p.warn_high) return { cssClass: 'is-limit--upr is-limit--red', name: 'above limit' };
      if (p.warn_low !== undefined && v < p.warn_low) return { cssClass: 'is-limit--lwr is-limit--red', name: 'below limit' };
      return undefined;
    }
  };
}

function cairnPlugin(dictionary, link) {
  return (openmct) => {
    const objects = buildObjects(dictionary);
    openmct.objects.addRoot(id('rover'));
    openmct.objects.addProvider(NS, { get: (identifier) => Promise.resolve(objects[identifier.key]) });

    openmct.types.addType('cairn.telemetry', { name: 'cairn telemetry point', cssClass: 'icon-telemetry',
      description: 'A field of cairn telemetry, decoded by cairn-ground' });
    openmct.types.addType('cairn.chart', { name: 'cairn chart', cssClass: 'icon-plot-overlay' });
    openmct.types.addType('cairn.map', { name: 'cairn map', cssClass: 'icon-image' });
    openmct.types.addType('cairn.status', { name: 'cairn status', cssClass: 'icon-box-with-dashed-lines' });
    openmct.types.addType('cairn.eventlog', { name: 'cairn event log', cssClass: 'icon-list-view' });
    openmct.types.addType('cairn.console', { name: 'cairn mission console', cssClass: 'icon-layout' });

    const isTelemetry = (o) => o.type === 'cairn.telemetry';
    const historyKey = (o) => o.point || o.packet;
    openmct.telemetry.addProvider({
      supportsRequest: isTelemetry,
      request: async (o, options = {}) => {
        const start = options.start ?? '';
        const end = options.end ?? '';
        const response = await fetch(`api/history?key=${encodeURIComponent(historyKey(o))}&start=${start}&end=${end}`);
        return response.json();
      },
      supportsSubscribe: isTelemetry,
      subscribe: (o, callback) => link.subscribe((packet, record) => {
        if (packet === o.packet) callback(record);
      }),
      supportsLimits: (o) => isTelemetry(o) && o.point && (dictionary.byKey[o.point].warn_low !== undefined ||
        dictionary.byKey[o.point].warn_high !== undefined),
      getLimitEvaluator: () => limitEvaluator(dictionary)
    });

    const view = (key, name, cssClass, type, make) => openmct.objectViews.addProvider({
      key, name, cssClass, canView: (o) => o.type === type, priority: () => 10, view: (o) => standalone(make(o))
    });
    view('cairn.map', 'Map', 'icon-image', 'cairn.map', () => mapView(link));
    view('cairn.chart', 'Chart', 'icon-plot-overlay', 'cairn.chart', (o) => chartView(link, dictionary, o));
    view('cairn.status', 'Status', 'icon-box-with-dashed-lines', 'cairn.status', () => statusView(link, dictionary));
    view('cairn.eventlog', 'Event log', 'icon-list-view', 'cairn.eventlog', () => eventLogView(link, dictionary));
    view('cairn.console', 'Mission console', 'icon-layout', 'cairn.console', () => consoleView(link, dictionary, objects));
  };
}

// A view shown on its own gets the window's height (the console sizes its parts itself).
function standalone(v) {
  return {
    show(element) {
      const box = document.createElement('div');
      box.className = 'c-cairn-standalone';
      element.appendChild(box);
      v.show(box);
    },
    destroy() {
      v.destroy();
    }
  };
}

// The console: status strip on top, the map and the charts side by side, the event log below.
function consoleView(link, dictionary, objects) {
  const children = [];
  return {
    show(element) {
      element.classList.add('c-cairn-console');
      const place = (area, title, v) => {
        const frame = document.createElement('div');
        frame.className = `c-cairn-console__frame c-cairn-console__${area}`;
        frame.innerHTML = `<div class="c-cairn-console__title">${title}</div>`;
        const body = document.createElement('div');
        body.className = 'c-cairn-console__body';
        frame.appendChild(body);
        element.appendChild(frame);
        v.show(body);
        children.push(v);
      };
      place('status', 'Status', statusView(link, dictionary));
      place('map', 'Map — trajectory, 2σ position ellipse, landmarks', mapView(link));
      for (const key of ['chart.position', 'chart.nis', 'chart.task_max', 'chart.overruns']) {
        place(key.replace('.', '-'), objects[key].name, chartView(link, dictionary, objects[key]));
      }
      place('events', 'Event log', eventLogView(link, dictionary));
    },
    destroy() {
      for (const v of children) v.destroy();
    }
  };
}

async function main() {
  const dictionary = await (await fetch('api/dictionary')).json();
  dictionary.byKey = Object.fromEntries(dictionary.points.map((p) => [p.key, p]));
  dictionary.byPacket = { pose: [], health: [], event: [], map: [], ground: [] };
  for (const p of dictionary.points) dictionary.byPacket[p.packet].push(p);
  const link = new Link();
  link.start();

  openmct.setAssetPath('openmct');
  openmct.install(openmct.plugins.LocalStorage());
  openmct.install(openmct.plugins.MyItems());
  openmct.install(openmct.plugins.UTCTimeSystem());
  openmct.install(openmct.plugins.Espresso());
  openmct.install(openmct.plugins.Conductor({
    menuOptions: [
      { name: 'Realtime', timeSystem: 'utc', clock: 'local', clockOffsets: { start: -15 * MINUTE, end: 15 * 1000 } },
      { name: 'Fixed', timeSystem: 'utc', bounds: { start: Date.now() - 30 * MINUTE, end: Date.now() } }
    ]
  }));
  openmct.install(cairnPlugin(dictionary, link));
  if (!location.hash || location.hash === '#/') location.hash = `#/browse/${NS}:rover/${NS}:console`;
  openmct.start();
  window.cairnStation = { link, dictionary };
}

main();
