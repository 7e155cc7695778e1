// End to end in headless Chromium: the console's fleet panel (GET /api/fleet, issue 13) on a station
// that has joined a fleet whose centre does not answer: the panel shows the station, the centre and
// the store without credentials, the backlog and the background uploader's error, and neither the
// page, the API nor the server's log holds a secret; the station keeps serving, and stops cleanly.
// No PostgreSQL or Ceph is needed: the centre is an address nothing listens on.
import path from 'node:path';
import fs from 'node:fs';
import { args, startServer, launchBrowser, check, fail } from './harness.mjs';

const a = args();
const secret = 'not-to-be-seen-' + process.pid;
const server = await startServer(a.cli, ['--no-process'], {
  operator: true,
  prepare: (dir) => {
    const secrets = path.join(dir, 's3-test.env');
    fs.writeFileSync(secrets, `FACESTATION_S3_ACCESS_KEY=AKIA${process.pid}\nFACESTATION_S3_SECRET_KEY=${secret}\n`, { mode: 0o600 });
    fs.writeFileSync(path.join(dir, 'fleet.json'), JSON.stringify({
      central: 'postgresql://facestation@127.0.0.1:1/fleet', store: 'http://127.0.0.1:1', bucket: 'facestation',
      station: 'e2e-station', secrets: [secrets] }, null, 2));
  },
});
const browser = await launchBrowser();
const errors = [];
const page = await browser.context.newPage();
page.on('pageerror', (e) => errors.push(`page error: ${e.message}`));
page.on('console', (m) => { // /api/me before the login (401) is expected.
  if (m.type() === 'error' && !/401/.test(m.text())) errors.push(`console: ${m.text()}`); });
try {
  // The API needs an operator.
  const anonymous = await fetch(server.url + '/api/fleet');
  check(anonymous.status === 401, `GET /api/fleet without a session: ${anonymous.status}, expected 401`);

  await page.goto(server.url + '/');
  await page.waitForSelector('#login-button');
  await page.fill('#name', 'alice');
  await page.fill('#password', 'correct-horse-1');
  await page.click('#login-button');
  await page.waitForSelector('body[data-ready="1"]');
  // The uploader's first pass fails at once (nothing listens); the panel shows it within its 5 s poll.
  await page.waitForSelector('#fleet[data-joined="yes"]', { timeout: 15000 });
  await page.waitForFunction(() => document.getElementById('fleet').dataset.error.length > 0, null, { timeout: 15000 });
  const text = await page.textContent('#fleet');
  check(text.includes('station e2e-station'), `the panel names the station: ${text}`);
  check(text.includes('postgresql://127.0.0.1:1/fleet'), `the panel shows the centre without its user: ${text}`);
  check(!text.includes('facestation@'), `the centre's user is not shown: ${text}`);
  check(text.includes('http://127.0.0.1:1 (bucket facestation)'), `the panel shows the store: ${text}`);
  check(/backlog: 0 subjects/.test(text), `the panel shows the backlog: ${text}`);
  check(/last error \(.*\): .*central catalogue/.test(text), `the panel shows the last error: ${text}`);
  check(/background sync: on, \d+ failed in a row/.test(text), `the panel shows the uploader retrying: ${text}`);
  await page.screenshot({ path: path.join(a.out, 'console-fleet.png') });

  const f = await page.evaluate(async () => (await fetch('/api/fleet')).json());
  check(f.joined === true && f.station === 'e2e-station', `joined: ${JSON.stringify(f)}`);
  check(f.central === 'postgresql://127.0.0.1:1/fleet' && f.store === 'http://127.0.0.1:1', `URLs: ${JSON.stringify(f)}`);
  check(f.background.running && f.background.enabled && f.background.failures >= 1, `background: ${JSON.stringify(f.background)}`);
  check(f.last_error.includes('central catalogue') && f.last_error_ms > 0, `last error: ${JSON.stringify(f)}`);
  check(f.backlog.subjects === 0 && f.lag_ms === null && f.last_success_ms === null, `backlog: ${JSON.stringify(f)}`);
  // The station still answers while its centre is away.
  const status = await page.evaluate(async () => (await fetch('/api/status')).status);
  check(status === 200, `GET /api/status: ${status}`);

  const everything = JSON.stringify(f) + (await page.content()) + server.stderr();
  check(!everything.includes(secret), 'a secret reached the page, the API or the log');
  check(errors.length === 0, errors.join('\n'));
} catch (e) {
  await page.screenshot({ path: path.join(a.out, 'console-fleet-failure.png') }).catch(() => {});
  await browser.close();
  await server.stop();
  fail(`${e.message}\n--- server stderr (tail) ---\n${server.stderr().slice(-3000)}`);
}
await browser.close();
const started = Date.now();
const code = await server.stop();
check(code === 0, `the server exited with ${code}`);
console.log(`ok: the fleet panel shows the station, its centre and store, the error; stopped in ${Date.now() - started} ms`);
