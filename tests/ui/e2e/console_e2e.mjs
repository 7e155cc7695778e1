// End to end in headless Chromium: an operator session at the console of the simulated station: log
// in, enrol a person from the console, open the subject, move three landmarks on the 3D scan, save
// (which reprocesses), see the new result in the viewer, export, erase. Screenshots go to --out.
import path from 'node:path';
import fs from 'node:fs';
import { execFileSync } from 'node:child_process';
import { args, startServer, launchBrowser, check, fail } from './harness.mjs';

const a = args();
fs.rmSync(path.join(a.out, 'console-failure.png'), { force: true });  // from an earlier failed run
const server = await startServer(a.cli, ['--time-scale', '0.1', '--sim-still'], { operator: true });
const browser = await launchBrowser();
const errors = [];
const page = await browser.context.newPage();
page.on('pageerror', (e) => errors.push(`page error: ${e.message}`));
page.on('console', (m) => { // The refused login (401) and the unconfirmed export (400) are expected.
  if (m.type() === 'error' && !/40[01]/.test(m.text())) errors.push(`console: ${m.text()}`); });
const shot = (name) => page.screenshot({ path: path.join(a.out, `console-${name}.png`) });
try {
  await page.goto(server.url + '/');
  await page.waitForSelector('#login-button');
  await page.fill('#name', 'alice');
  await page.fill('#password', 'wrong password');
  await page.click('#login-button');
  await page.waitForFunction(() => document.getElementById('login-error').textContent.length > 0);
  await shot('1-login-refused');
  await page.fill('#password', 'correct-horse-1');
  await page.click('#login-button');
  await page.waitForSelector('body[data-ready="1"]');

  // An enrolment from the console, processed.
  await page.click('#live-start');
  await page.waitForSelector('body[data-live="running"]', { timeout: 20000 });
  await page.waitForFunction(() => document.getElementById('live-preview').naturalWidth === 640, null, { timeout: 20000 });
  await shot('2-station-live');
  await page.waitForFunction(() => (document.body.dataset.processed || '').includes(' 1:'), null, { timeout: 180000 });
  await shot('3-station-done');

  // The catalogue: search, open the subject.
  await page.click('nav [data-tab="catalogue"]');
  await page.fill('#search', 'S-');
  await page.click('#search-button');
  await page.waitForSelector('[data-open]');
  const pseudonym = await page.getAttribute('[data-open]', 'data-open');
  await page.click(`[data-open="${pseudonym}"]`);
  await page.waitForFunction(() => +document.body.dataset.resultMs > 0);
  const firstResult = +(await page.evaluate(() => document.body.dataset.resultMs));
  await shot('4-subject');

  // The landmark editor: three landmarks moved by clicking on the scan.
  await page.click('[data-edit="neutral-1"]');
  await page.waitForFunction(() => document.getElementById('editor-list').children.length === 48, null, { timeout: 30000 });
  await page.waitForTimeout(500);
  const canvas = await page.$('#editor-view canvas');
  await canvas.scrollIntoViewIfNeeded();
  const box = await canvas.boundingBox();
  const targets = [[0, -18, -10], [5, 20, 8], [30, 0, 25]];  // landmark, dx, dy from the view's centre
  for (const [i, dx, dy] of targets) {
    await page.click(`[data-landmark="${i}"]`);
    await page.mouse.click(box.x + box.width / 2 + dx, box.y + box.height / 2 + dy);
  }
  const moved = +(await page.evaluate(() => document.body.dataset.moved || 0));
  check(moved === 3, `${moved} landmarks moved, not 3 (the clicks missed the scan?)`);
  await page.waitForTimeout(300);
  await shot('5-landmark-editor');
  await page.click('#editor-save');
  await page.waitForFunction(() => +document.body.dataset.savedJob > 0);
  const job = +(await page.evaluate(() => document.body.dataset.savedJob));
  await page.waitForFunction((j) => (document.body.dataset.processed || '').includes(`:${j}`), job, { timeout: 120000 });
  await page.waitForFunction((t) => +document.body.dataset.resultMs > t, firstResult, { timeout: 20000 });
  await page.click('nav [data-tab="queue"]');
  await page.waitForTimeout(300);
  await shot('6-queue');
  await page.click('nav [data-tab="catalogue"]');

  // The new result in the viewer (the exporter's .glb with its morph targets).
  await page.click('#view-result');
  await page.waitForFunction(() => +document.body.dataset.viewer >= 7, null, { timeout: 30000 });
  await page.fill('[data-pose="joy"]', '0.8');
  await page.dispatchEvent('[data-pose="joy"]', 'input');
  await page.waitForTimeout(500);
  await shot('7-viewer');
  // Speech in the viewer: the artificial viseme set is built beside the running server (another
  // process on the same catalogue), then the subject says a sentence.
  execFileSync(a.cli, ['visemes', 'build', '--data', server.dataDir], { stdio: 'ignore' });
  await page.fill('#speak-text', 'Please buy me a map of old Rome.');
  await page.click('#speak');
  await page.waitForFunction(() => +document.body.dataset.speech > 30, null, { timeout: 60000 });
  await page.waitForTimeout(800);
  await shot('7b-speech');

  // Export and erase, each behind its confirmation.
  await page.click('nav [data-tab="catalogue"]');
  await page.click('#export');
  await page.waitForFunction(() => /pseudonym/.test(document.getElementById('subject-message').textContent));
  await page.fill('#confirm', pseudonym);
  await page.click('#export');
  await page.waitForFunction(() => /exported/.test(document.getElementById('subject-message').textContent));
  const exported = await page.textContent('#subject-message');
  const folder = exported.replace(/^.* to /, '');
  check(fs.existsSync(folder) && fs.readdirSync(folder).length > 0, `the export folder ${folder} is empty or missing`);
  await shot('8-exported');
  await page.click('#erase');
  await page.waitForFunction(() => /erased/.test(document.getElementById('subject-message').textContent));
  await shot('9-erased');
  // The erased person is gone; the artificial viseme set built for the speech stays.
  const left = await page.evaluate(async () => (await (await fetch('/api/subjects')).json()).subjects.map((s) => s.pseudonym));
  check(!left.includes(pseudonym), `${pseudonym} is still listed after the erasure`);
  check(left.length === 1 && left[0] === 'VISEMES-ICT', `subjects left after the erasure: ${left.join(', ')}`);
  const audit = await page.evaluate(async () => (await (await fetch('/api/audit')).json()).audit.map((e) => `${e.actor} ${e.action}`));
  for (const act of ['operator.login', 'operator.live_start', 'operator.landmarks_edit', 'operator.speak', 'operator.export', 'operator.erase'])
    check(audit.includes(`operator:alice ${act}`), `the audit log lacks ${act}`);
  check(errors.length === 0, `the page reported errors:\n${errors.join('\n')}`);
  console.log(`console e2e passed; screenshots in ${a.out}`);
} catch (e) {
  console.error(server.stderr().split('\n').slice(-30).join('\n'));
  if (errors.length) console.error(errors.join('\n'));
  try { await page.screenshot({ path: path.join(a.out, 'console-failure.png') }); } catch {}
  await browser.close();
  await server.stop();
  fail(e.message);
}
await browser.close();
const code = await server.stop();
if (code !== 0) fail(`the server exited with ${code} on SIGTERM`);
