// The Open MCT station in headless Chromium (puppeteer-core, Debian's /usr/bin/chromium):
//   node station_browser_check.cjs URL ICD.md SCREENSHOT.png FSW_COMMAND...
// Loads the page served by cairn-ground --serve, checks that it logs no console error and that its dictionary
// lists every field of the ICD's pose, health, event and map tables, then starts the flight program's replay
// (FSW_COMMAND, real time) and checks that a live pose chart gains points. In the middle of the run it stops the
// ground (CAIRN_GROUND_PID) and starts it again (CAIRN_GROUND_RESTART, a JSON argv): the page must reconnect by
// itself, keep its data, get the rest of the run and show the outage as a gap. Then the map must show the
// trajectory and landmarks. Writes a screenshot. Exit code 0 pass, 1 fail, 77 Chromium cannot start.
'use strict';
const fs = require('fs');
const path = require('path');
const { spawn } = require('child_process');

const [url, icdPath, screenshot, ...fswCommand] = process.argv.slice(2);
const modules = process.env.CAIRN_NODE_MODULES;
const chromium = process.env.CAIRN_CHROMIUM || '/usr/bin/chromium';
// The ground to stop (its pid) and how to start it again on the same ports, for the restart check.
const groundPid = Number(process.env.CAIRN_GROUND_PID || 0);
const groundCommand = JSON.parse(process.env.CAIRN_GROUND_RESTART || '[]');

function fail(message) {
  console.error(`FAIL: ${message}`);
  process.exitCode = 1;
}

// Field names of the ICD's offset tables in §4 (pose), §5 (health), §6 (events) and §6b (map), framing left out.
function icdFields(text) {
  const fields = [];
  let section = '';
  for (const line of text.split('\n')) {
    if (line.startsWith('## ')) section = line.slice(3);
    if (!/^(4\. Pose|5\. Health|6\. Event|6b\. Map)/.test(section) || !line.startsWith('|')) continue;
    const cells = line.split('|').slice(1, -1).map((c) => c.trim());
    if (cells.length !== 4 || !/^[0-9][0-9 +·i]*$/.test(cells[0])) continue;
    if (['primary header', 'CUC time', 'headers', 'CRC', 'spare'].includes(cells[2])) continue;
    const packet = { 4: 'pose', 5: 'health', 6: 'event', '6b': 'map' }[section.split('.')[0]];
    fields.push({ packet, field: cells[2] });
  }
  return fields;
}

async function waitFor(page, what, predicate, timeoutMs) {
  try {
    await page.waitForFunction(predicate, { timeout: timeoutMs, polling: 200 });
    return true;
  } catch (e) {
    fail(`${what} (after ${timeoutMs} ms)`);
    return false;
  }
}

async function main() {
  const puppeteer = require(path.join(modules, 'puppeteer-core'));
  let browser;
  try {
    browser = await puppeteer.launch({
      executablePath: chromium,
      headless: true,
      args: ['--no-sandbox', '--disable-gpu', '--disable-dev-shm-usage', '--window-size=1600,1000']
    });
  } catch (e) {
    console.log(`SKIP: Chromium cannot start (${chromium}): ${e.message.split('\n')[0]}`);
    process.exit(77);
  }
  const consoleErrors = [];
  // While the ground is down for the restart check, Chromium logs each refused reconnection attempt as an error.
  let groundDown = false;
  const expectedWhileDown = (text) => groundDown && /WebSocket connection to .* failed/.test(text);
  try {
    const page = await browser.newPage();
    await page.setViewport({ width: 1600, height: 1000 });
    page.on('console', (m) => {
      if (m.type() === 'error' && !expectedWhileDown(m.text())) {
        consoleErrors.push(`console: ${m.text()} ${JSON.stringify(m.location())}`);
      }
    });
    page.on('pageerror', (e) => consoleErrors.push(`page error: ${e.message}`));
    page.on('requestfailed', (r) => consoleErrors.push(`request failed: ${r.url()} ${r.failure()?.errorText}`));
    const started = Date.now();
    await page.goto(url, { waitUntil: 'domcontentloaded', timeout: 20000 });
    await waitFor(page, 'the mission console shows its map', () => document.querySelector('.c-cairn-map') !== null, 15000);
    console.log(`page loaded in ${Date.now() - started} ms`);

    // The dictionary the page works from lists every ICD field.
    const icd = icdFields(fs.readFileSync(icdPath, 'utf8'));
    if (icd.length < 60) fail(`the ICD parsed into only ${icd.length} fields`);
    const points = await page.evaluate(() => window.cairnStation.dictionary.points.map((p) => ({ packet: p.packet, icd: p.icd_field })));
    const missing = icd.filter((f) => !points.some((p) => p.packet === f.packet && p.icd === f.field));
    if (missing.length > 0) fail(`dictionary misses ICD fields: ${missing.map((f) => `${f.packet}/${f.field}`).join(', ')}`);
    console.log(`dictionary: ${points.length} points cover the ${icd.length} ICD fields`);

    const chartPoints = () => page.evaluate(() => {
      const el = document.querySelector('.c-cairn-console__chart-position .c-cairn-chart');
      return el ? Number(el.dataset.points || 0) : -1;
    });
    const before = await chartPoints();

    // Live telemetry: the flight program replays (in real time) into the ground now, while the page is open.
    const fsw = spawn(fswCommand[0], fswCommand.slice(1), { stdio: ['ignore', 'ignore', 'pipe'] });
    let fswErr = '';
    fsw.stderr.on('data', (d) => (fswErr += d));
    const fswDone = new Promise((resolve) => fsw.on('exit', (code) => resolve(code)));
    await waitFor(page, 'the live position chart gains points',
      `(() => { const el = document.querySelector('.c-cairn-console__chart-position .c-cairn-chart');
                return el && Number(el.dataset.points || 0) > ${Math.max(0, before)} + 60; })()`, 25000);
    const live = await chartPoints();
    console.log(`position chart: ${before} -> ${live} points live`);

    // A ground restart in the middle of the run: the page notices, reconnects by itself to the new cairn-ground,
    // keeps what it holds, and shows the time without data as a gap in its lines.
    let restarted = null;
    let restartErr = '';
    let heldBefore = 0;
    if (groundPid > 0 && groundCommand.length > 0) {
      heldBefore = await page.evaluate(() => Number(document.querySelector('.c-cairn-map').dataset.points));
      groundDown = true;
      process.kill(groundPid, 'SIGINT');
      await waitFor(page, 'the status panel shows the ground gone',
        () => (document.querySelector('.c-cairn-status')?.dataset.link || '').startsWith('ground '), 10000);
      await new Promise((r) => setTimeout(r, 1000)); // a second of telemetry that nobody receives
      restarted = spawn(groundCommand[0], groundCommand.slice(1), { stdio: ['ignore', 'ignore', 'pipe'] });
      restarted.stderr.on('data', (d) => (restartErr += d));
      const reconnected = await waitFor(page, 'the page reconnects to the restarted ground',
        () => window.cairnStation.link.state === 'open', 15000);
      await new Promise((r) => setTimeout(r, 300)); // a refusal logged just before the connection counts as down
      groundDown = false;
      console.log(`ground restart: reconnected ${reconnected}`);
    }
    const code = await fswDone;
    if (code !== 0) fail(`cairn-fsw exited with ${code}: ${fswErr.slice(-500)}`);
    await waitFor(page, 'the map draws the trajectory (its point count)',
      () => Number(document.querySelector('.c-cairn-map')?.dataset.points || 0) > 10, 10000);
    await waitFor(page, 'the map shows the landmarks of a map snapshot (APID 0x104)',
      () => Number(document.querySelector('.c-cairn-map')?.dataset.landmarks || 0) > 0, 10000);
    await new Promise((r) => setTimeout(r, 600)); // the last records in flight
    const after = await chartPoints();
    const mapPoints = await page.evaluate(() => Number(document.querySelector('.c-cairn-map').dataset.points));
    const events = await page.evaluate(() => Number(document.querySelector('.c-cairn-events').dataset.events || 0));
    const landmarks = await page.evaluate(() => Number(document.querySelector('.c-cairn-map').dataset.landmarks));
    const segments = await page.evaluate(() =>
      Number(document.querySelector('.c-cairn-console__chart-position .c-cairn-chart').dataset.segments || 0));
    console.log(`position chart: ${after} points in ${segments} segments; map: ${mapPoints} poses (${heldBefore} ` +
      `before the restart), ${landmarks} landmarks; event log: ${events} events`);
    if (events < 1) fail('the event log shows no event (the flight program sends "executive started" at start)');
    if (restarted) {
      if (mapPoints <= heldBefore) fail('no poses arrived after the ground restart, or the page lost some');
      if (segments < 2) fail('the chart draws a line across the time the ground was down (expected a gap)');
    }

    // Pixels: the map's canvas is not blank where the trajectory runs.
    const drawn = await page.evaluate(() => {
      const c = document.querySelector('.c-cairn-map canvas');
      const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
      let n = 0;
      for (let i = 0; i < d.length; i += 4) if (d[i + 2] > 200 && d[i] < 120) n++; // the trajectory's light blue
      return n;
    });
    console.log(`map: ${drawn} trajectory-coloured pixels`);
    if (drawn < 20) fail('the map canvas shows no trajectory pixels');

    // The inspector pane off, for a console that uses the window.
    await page.evaluate(() => document.querySelector('.l-shell__pane-inspector .l-pane__collapse-button')?.click());
    await new Promise((r) => setTimeout(r, 800)); // one more redraw of every view
    fs.mkdirSync(path.dirname(screenshot), { recursive: true });
    await page.screenshot({ path: screenshot });
    console.log(`screenshot: ${screenshot}`);
    if (restarted) {
      restarted.kill('SIGINT');
      await new Promise((resolve) => restarted.on('exit', resolve));
      if (!restartErr.includes('serving http://')) fail(`the restarted ground did not serve: ${restartErr}`);
    }
  } catch (e) {
    fail(e.stack || String(e));
  } finally {
    await browser.close();
  }
  for (const e of consoleErrors) fail(e);
}

main().catch((e) => {
  fail(e.stack || String(e));
});
