// The status panel (link state, CRC errors, sequence gaps and the rover's health summary) and the event log.
import { formatNumber } from './canvas.js';

const FAULT_BITS = ['heartbeat held', 'CAN bus-off', 'camera lost', 'UDP failing', 'estimator fault',
  'heap after init', 'real-time degraded', 'clock failure', 'vision lost', 'covariance repaired'];
const SEVERITIES = ['activity', 'warning low', 'warning high', 'fatal'];

function enumName(dictionary, key, value) {
  const point = dictionary.byKey[key];
  const e = point && point.enumerations ? point.enumerations.find((x) => x.value === value) : null;
  return e ? e.string : formatNumber(value);
}

// 'ok', 'warn' or 'alarm' for a value against the dictionary's limits.
function limitState(dictionary, key, value) {
  const p = dictionary.byKey[key];
  if (!p || value === undefined || value === null) return '';
  if ((p.warn_low !== undefined && value < p.warn_low) || (p.warn_high !== undefined && value > p.warn_high)) {
    return 'alarm';
  }
  return 'ok';
}

function cell(label, value, state = '') {
  return `<div class="c-cairn-status__cell ${state ? `is-${state}` : ''}"><span class="c-cairn-status__label">${label}</span>` +
    `<span class="c-cairn-status__value">${value}</span></div>`;
}

function periodic(link, element, render) {
  let drawn = -1;
  const timer = setInterval(() => {
    if (link.version !== drawn) {
      drawn = link.version;
      element.innerHTML = render();
    }
  }, 250);
  element.innerHTML = render();
  return () => clearInterval(timer);
}

export function statusView(link, dictionary) {
  let stop = null;
  return {
    show(element) {
      element.classList.add('c-cairn-status');
      stop = periodic(link, element, () => renderStatus(link, dictionary, element));
    },
    destroy() {
      if (stop) stop();
    }
  };
}

function renderStatus(link, dictionary, element) {
  const g = link.latest('ground');
  const h = link.latest('health');
  const p = link.latest('pose');
  const receiving = link.state === 'open' && g && g['ground.link_up'] === 1;
  const linkText = link.state !== 'open' ? `ground ${link.state}` : receiving ? 'receiving' : 'no signal';
  element.dataset.link = linkText;
  const faults = h ? FAULT_BITS.filter((_, bit) => (h['health.fault_flags'] >> bit) & 1) : [];
  const value = (r, key) => (r ? formatNumber(r[key]) : '—');
  const state = (r, key) => (r ? limitState(dictionary, key, r[key]) : '');
  return [
    cell('link', linkText, receiving ? 'ok' : 'alarm'),
    cell('rover time', p ? `${p.met.toFixed(1)} s` : '—'),
    cell('mode', p ? enumName(dictionary, 'pose.estimator_mode', p['pose.estimator_mode']) : '—', state(p, 'pose.estimator_mode')),
    cell('packets', value(g, 'ground.packets')),
    cell('CRC errors', value(g, 'ground.crc_errors'), state(g, 'ground.crc_errors')),
    cell('sequence gaps', value(g, 'ground.sequence_gaps'), state(g, 'ground.sequence_gaps')),
    cell('missing', value(g, 'ground.missing_packets'), state(g, 'ground.missing_packets')),
    cell('malformed', value(g, 'ground.malformed'), state(g, 'ground.malformed')),
    cell('overruns', value(h, 'health.total_overruns'), h && h['health.total_overruns'] > 0 ? 'warn' : h ? 'ok' : ''),
    cell('slips', value(h, 'health.cycle_slips'), h && h['health.cycle_slips'] > 0 ? 'warn' : h ? 'ok' : ''),
    cell('heap after init', value(h, 'health.heap_allocs_after_init'), state(h, 'health.heap_allocs_after_init')),
    cell('CAN bus', h ? enumName(dictionary, 'health.can_bus_state', h['health.can_bus_state']) : '—', state(h, 'health.can_bus_state')),
    cell('faults', h ? (faults.length > 0 ? faults.join(', ') : 'none') : '—', state(h, 'health.fault_flags'))
  ].join('');
}

export function eventLogView(link, dictionary) {
  let stop = null;
  return {
    show(element) {
      element.classList.add('c-cairn-events');
      stop = periodic(link, element, () => renderEvents(link, dictionary, element));
    },
    destroy() {
      if (stop) stop();
    }
  };
}

function renderEvents(link, dictionary, element) {
  const events = link.records.event;
  element.dataset.events = String(events.length);
  const rows = events.slice(-200).reverse().map((e) => {
    const severity = e['event.severity'];
    const args = [];
    for (let i = 0; i < e['event.argument_count'] && i < 4; i++) args.push(formatNumber(e[`event.argument_${i}`]));
    return `<tr class="is-severity-${severity}"><td>${e.met.toFixed(3)}</td><td>${SEVERITIES[severity] || severity}</td>` +
      `<td>${e['event.name'] || enumName(dictionary, 'event.event_id', e['event.event_id'])}</td><td>${args.join(', ')}</td></tr>`;
  });
  return '<table class="c-cairn-events__table"><thead><tr><th>rover time (s)</th><th>severity</th><th>event</th>' +
    `<th>arguments</th></tr></thead><tbody>${rows.join('') || '<tr><td colspan="4">no events yet</td></tr>'}</tbody></table>`;
}
