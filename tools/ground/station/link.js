// The page's one connection to cairn-ground: records (decoded by cairn-ground, never CCSDS here) arrive over a
// WebSocket and are kept per packet kind ('pose', 'health', 'event', 'map', 'ground'); the past comes from /api/history.
// After a ground restart the socket reconnects by itself with a growing delay and the missing span is fetched again.
const MAX_RECORDS = 20000; // per packet kind, in the page; the oldest go first

export class Link {
  constructor() {
    this.records = { pose: [], health: [], event: [], map: [], ground: [] };
    this.listeners = new Set(); // (packet, record) => void
    this.stateListeners = new Set(); // (state) => void
    this.state = 'connecting';
    this.retryMs = 500;
    this.version = 0; // grows with every change; views redraw when it moved
  }

  start() {
    this.connect();
  }

  connect() {
    const url = `${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}/`;
    const socket = new WebSocket(url, 'cairn-telemetry');
    socket.onopen = () => {
      this.retryMs = 500;
      this.setState('open');
      this.backfill();
    };
    socket.onmessage = (message) => {
      for (const record of JSON.parse(message.data)) this.add(record);
    };
    socket.onclose = () => {
      this.setState('reconnecting');
      setTimeout(() => this.connect(), this.retryMs);
      this.retryMs = Math.min(this.retryMs * 2, 8000);
    };
    socket.onerror = () => socket.close();
  }

  setState(state) {
    this.state = state;
    this.version++;
    for (const listener of this.stateListeners) listener(state);
  }

  // Everything this run of cairn-ground recorded after the last record the page holds, for each packet kind.
  async backfill() {
    for (const packet of Object.keys(this.records)) {
      const list = this.records[packet];
      const after = list.length > 0 ? list[list.length - 1].utc : -1;
      const history = await (await fetch(`api/history?key=${packet}&start=${after + 1e-3}`)).json();
      const live = list.splice(list.length - countAfter(list, after));
      for (const record of history) this.add(record, true);
      for (const record of live) this.add(record, true);
    }
  }

  add(record, quiet = false) {
    const list = this.records[record.packet];
    if (!list) return;
    const last = list[list.length - 1];
    if (last && record.utc <= last.utc) return; // already held (history and live overlap)
    // A new flight program run (its time starts again): the old run's records no longer share the axis.
    if (last && record.packet !== 'ground' && record.met < last.met - 1) list.length = 0;
    list.push(record);
    if (list.length > MAX_RECORDS) list.splice(0, list.length - MAX_RECORDS);
    this.version++;
    if (!quiet) for (const listener of this.listeners) listener(record.packet, record);
  }

  latest(packet) {
    const list = this.records[packet];
    return list[list.length - 1];
  }

  subscribe(listener) {
    this.listeners.add(listener);
    return () => this.listeners.delete(listener);
  }
}

function countAfter(list, utc) {
  let n = 0;
  while (n < list.length && list[list.length - 1 - n].utc > utc) n++;
  return n;
}

// Break a series where the time between samples is much longer than its usual spacing: the time without data
// shows as a gap, not as a line drawn across it.
export function gapThreshold(times) {
  const steps = [];
  for (let i = Math.max(1, times.length - 200); i < times.length; i++) steps.push(times[i] - times[i - 1]);
  steps.sort((a, b) => a - b);
  const median = steps.length > 0 ? steps[Math.floor(steps.length / 2)] : 1;
  return Math.max(3 * median, 0.5);
}
