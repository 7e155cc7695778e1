// End to end in headless Chromium: one person enrolled at the kiosk of the simulated station, with a
// forced retake (the simulated person blinks during the first neutral sweep), from consent to their
// own animated face, and back to the start for the next person by itself. Screenshots of each screen go
// to --out; the engine-to-browser latency of the events the page received is written to
// --out/kiosk-latency.json.
import fs from 'node:fs';
import path from 'node:path';
import { args, startServer, launchBrowser, percentile, check, fail } from './harness.mjs';

const a = args();
fs.rmSync(path.join(a.out, 'kiosk-failure.png'), { force: true });  // from an earlier failed run
const server = await startServer(a.cli, ['--kiosk', '--time-scale', '0.1', '--sim-still', '--sim-retake', 'neutral']);
const browser = await launchBrowser();
const errors = [];
const page = await browser.context.newPage();
try {
  page.on('pageerror', (e) => errors.push(`page error: ${e.message}`));
  // The 403 of the preview asked for before consent is expected.
  page.on('console', (m) => { if (m.type() === 'error' && !/403/.test(m.text())) errors.push(`console: ${m.text()}`); });
  // Streams the page itself ends (the finale's return to the start reloads it) are aborted, not failed.
  page.on('requestfailed', (r) => { if (r.failure()?.errorText !== 'net::ERR_ABORTED') errors.push(`request failed: ${r.url()} ${r.failure()?.errorText}`); });
  const shot = (name) => page.screenshot({ path: path.join(a.out, `kiosk-${name}.png`) });

  await page.goto(server.url + '/');
  await page.waitForSelector('body[data-ready="1"]', { timeout: 30000 });
  await page.goto(server.url + '/app/kiosk/index.html?finale_s=10');  // the finale returns to the start after 10 s
  await page.waitForSelector('body[data-ready="1"]', { timeout: 30000 });
  check(await page.textContent('#consent-title') === 'Before we start', 'the consent text is not shown in English');
  // Nothing of the person before consent: the preview is refused.
  const before = await page.evaluate(async () => (await fetch('/api/preview.jpg')).status);
  check(before === 403, `the preview before consent answered ${before}, not 403`);
  await page.click('#lang-pt');
  check((await page.textContent('#agree')) === 'Concordo', 'the Portuguese consent text is not shown');
  await shot('1-consent-pt');
  await page.click('#lang-en');
  await shot('1-consent');
  await page.click('#agree');

  await page.waitForSelector('#screen-pose:not(.hidden)');
  await page.waitForFunction(() => document.getElementById('preview').naturalWidth === 640, null, { timeout: 20000 });
  await page.waitForFunction(() => document.getElementById('example').naturalWidth > 0, null, { timeout: 30000 });
  await shot('2-pose');
  // The forced retake: the neutral's first attempt is rejected with a plain-language reason.
  await page.waitForFunction(() => (document.body.dataset.rejected || '').split(' ').includes('neutral#1'), null, { timeout: 60000 });
  const reason = await page.evaluate(() => document.body.dataset.retakeText);  // as shown, before the next verdict
  check(/again/.test(reason) && /eyes open/.test(reason), `the retake reason is not the plain-language blink reason: "${reason}"`);
  check(!/mm|%|lid gap/.test(reason), `the retake reason shows measurements: "${reason}"`);
  await page.waitForFunction(() => +(document.body.dataset.scans || 0) >= 1, null, { timeout: 30000 });
  await shot('3-retake');
  await page.waitForFunction(() => document.getElementById('progress-count')?.textContent.startsWith('3 /'), null, { timeout: 60000 });
  await shot('4-progress-scan');
  await page.waitForSelector('#screen-finale:not(.hidden)', { timeout: 120000 });
  // While the face is built: a progress indication (queued, then a bar against the time jobs took).
  const building = await page.evaluate(() => document.body.dataset.finale ? 'done already' : document.getElementById('build-text').textContent);
  check(building.length > 0, 'no progress is shown while the face is built');
  await page.waitForFunction(() => document.body.dataset.finale || /s (left|so far)|Almost/.test(document.getElementById('build-text').textContent),
                             null, { timeout: 120000 });
  await shot('4b-building');
  await page.waitForSelector('body[data-finale="playing"]', { timeout: 120000 });
  await page.waitForTimeout(1500);
  await shot('5-finale');
  const progress = await page.textContent('#progress-count');
  check(progress === '8 / 8', `the progress at the end is "${progress}", not 8 / 8`);

  const rejected = await page.evaluate(() => document.body.dataset.rejected || '');
  check(rejected.split(' ').includes('neutral#1'), `the forced retake (neutral, attempt 1) was not shown; rejected: "${rejected}"`);
  const latencies = await page.evaluate(() => window.__fsLatencies);
  const p95 = percentile(latencies, 95), p50 = percentile(latencies, 50);
  fs.writeFileSync(path.join(a.out, 'kiosk-latency.json'), JSON.stringify({ events: latencies.length, p50_ms: p50, p95_ms: p95, max_ms: Math.max(...latencies) }, null, 2));
  console.log(`kiosk: ${latencies.length} events, engine->browser latency p50 ${p50.toFixed(2)} ms, p95 ${p95.toFixed(2)} ms`);
  check(latencies.length > 50, `only ${latencies.length} events reached the page`);
  // The next person: the finale returns to the consent screen, with a new kiosk session.
  await page.waitForFunction(() => document.body.dataset.screen === 'consent' && document.body.dataset.ready === '1' && !document.body.dataset.subject,
                             null, { timeout: 20000 });
  check(errors.length === 0, `the page reported errors:\n${errors.join('\n')}`);
  console.log(`kiosk e2e passed; screenshots in ${a.out}`);
} catch (e) {
  console.error(server.stderr().split('\n').slice(-30).join('\n'));
  if (errors.length) console.error(errors.join('\n'));
  try { await page.screenshot({ path: path.join(a.out, 'kiosk-failure.png') }); } catch {}
  await browser.close();
  await server.stop();
  fail(e.message);
}
await browser.close();
const code = await server.stop();
if (code !== 0) fail(`the server exited with ${code} on SIGTERM`);
