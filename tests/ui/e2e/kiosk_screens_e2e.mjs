// The kiosk screen in headless Chromium under real use: it fits 1024 x 768, 1280 x 800, 1366 x 768,
// 1920 x 1080 and portrait 1080 x 1920 with nothing cut off and no scrolling (every instruction's box
// inside the viewport, with the longest texts of either language in place; screenshots of each go to
// --out); opened beside the operator's console in one browser it leaves the operator logged in and
// says which mode it is in; a reload and a second tab reattach to the running enrolment; a busy
// station is said in words; a stopped enrolment, a refusal and a server restart each end on a screen
// that returns to the start by itself.
import fs from 'node:fs';
import path from 'node:path';
import { args, startServer, launchBrowser, check, fail } from './harness.mjs';
import { post as postJson } from './stream_clients.mjs';

const a = args();
const t0 = Date.now();
const VIEWPORTS = [[1024, 768], [1280, 800], [1366, 768], [1920, 1080], [1080, 1920]];
const serveArgs = ['--kiosk', '--time-scale', '0.05', '--countdown', '100', '--sim-still', '--no-process', '--operator-wait', '600'];
let server = await startServer(a.cli, serveArgs, { operator: true });

const post = (pathname, body, session) => postJson(server.url, pathname, body, session);
async function operator() {
  const r = await post('/api/login', { name: 'alice', password: 'correct-horse-1' });
  check(r.status === 200, `operator login answered ${r.status}`);
  return { cookie: r.headers['set-cookie'][0].split(';')[0], csrf: r.json.csrf };
}

// Every listed element that is shown lies inside the viewport, and the page has nothing to scroll.
async function layoutProblems(page, selectors) {
  return page.evaluate((sels) => {
    const W = innerWidth, H = innerHeight, bad = [];
    const se = document.scrollingElement;
    if (se.scrollHeight > H + 1 || se.scrollWidth > W + 1) bad.push(`the page needs a scroll: ${se.scrollWidth} x ${se.scrollHeight}`);
    for (const sel of sels) {
      const found = [...document.querySelectorAll(sel)].filter((el) => !el.closest('.hidden'));
      if (!found.length) bad.push(`${sel} is not shown`);
      for (const el of found) {
        const r = el.getBoundingClientRect();
        if (r.left < -0.5 || r.top < -0.5 || r.right > W + 0.5 || r.bottom > H + 0.5)
          bad.push(`${sel} lies at (${r.left.toFixed(0)}, ${r.top.toFixed(0)})-(${r.right.toFixed(0)}, ${r.bottom.toFixed(0)})`);
        if (el.scrollHeight > el.clientHeight + 2 && getComputedStyle(el).overflowY === 'hidden') bad.push(`${sel} cuts off its content`);
      }
    }
    return bad;
  }, selectors);
}

async function checkLayouts(page, screen, selectors, prepare) {
  for (const [w, h] of VIEWPORTS) {
    await page.setViewportSize({ width: w, height: h });
    if (prepare) await prepare();
    await page.waitForTimeout(150);
    const bad = await layoutProblems(page, selectors);
    await page.screenshot({ path: path.join(a.out, `kiosk-layout-${screen}-${w}x${h}.png`) });
    check(bad.length === 0, `the ${screen} screen at ${w} x ${h}:\n  ${bad.join('\n  ')}`);
  }
  await page.setViewportSize({ width: 1280, height: 800 });
}

const browser = await launchBrowser();
const errors = [];
const watch = (p) => {
  p.on('pageerror', (e) => errors.push(`page error: ${e.message}`));
  // Refusals the test provokes (409 busy, 401 after the restart, the ended streams) are expected in the console.
  p.on('console', (m) => { if (m.type() === 'error' && !/40[139]|ERR_|net::/.test(m.text())) errors.push(`console: ${m.text()}`); });
};
const kioskUrl = () => `${server.url}/app/kiosk/index.html?end_s=2&finale_s=2`;
const page = await browser.context.newPage();
watch(page);
const mark = (what) => console.log(`  ${((Date.now() - t0) / 1000).toFixed(1)} s: ${what}`);
const screen = (p, name, timeout = 30000) => p.waitForSelector(`body[data-screen="${name}"]`, { timeout });
try {
  // The operator's session in this browser first (as the console's login leaves it): the kiosk beside
  // it must leave it logged in.
  const login = await operator();
  await browser.context.addCookies([{ name: 'fs_session', value: login.cookie.split('=')[1], url: server.url }]);
  await page.goto(kioskUrl(), { waitUntil: 'domcontentloaded' });
  await page.waitForSelector('body[data-ready="1"]');
  await screen(page, 'consent');
  const mode = await page.textContent('#mode');
  check(/Kiosk mode/.test(mode) && /alice/.test(mode), `the kiosk does not say it runs beside alice's console: "${mode}"`);
  const me = await page.evaluate(async () => (await (await fetch('/api/me')).json()));
  check(me.kind === 'operator' && me.operator === 'alice', `opening the kiosk logged the operator out (the browser's session is now ${JSON.stringify(me)})`);

  // ---------------------------------------------------------------- layouts
  mark('layouts');
  await page.click('#lang-pt');  // the longer texts
  await checkLayouts(page, 'consent', ['#consent-title', '#consent-body', '#agree', '#decline', '#lang-en', '#lang-pt', '#mode', '.consent']);
  await page.click('#lang-en');
  await page.click('#agree');
  await screen(page, 'pose');
  await page.waitForFunction(() => document.getElementById('preview').naturalWidth === 640, null, { timeout: 20000 });
  await page.waitForFunction(() => document.getElementById('example').naturalWidth > 0, null, { timeout: 30000 });
  const subject = await page.evaluate(() => document.body.dataset.subject);
  // The longest instruction, retake reason and status of either language in place.
  const longest = async () => page.evaluate(() => {
    document.getElementById('lang-pt').click();
    document.getElementById('prompt').textContent = 'Faça uma expressão triste: abaixe os cantos da boca e levante o início das sobrancelhas.';
    document.getElementById('verdict').className = 'retake';
    document.getElementById('verdict').textContent = 'Vamos repetir: não conseguimos ver o suficiente do seu rosto: afaste o cabelo do rosto e tire os óculos, se estiver usando';
    document.getElementById('status').textContent = 'Escaneando 100% - Fique parado...';
    document.getElementById('countdown').textContent = '3';
  });
  await checkLayouts(page, 'pose', ['#prompt', '#example', '.preview', '#preview', '#countdown', '#status', '#scan-title', '#scan3d', '#verdict',
                                    '#progress', '#progress span', '#progress-count', '#lang-en', '#lang-pt'], longest);
  await page.click('#lang-en');

  // ---------------------------------------------------------------- reload and a second tab reattach
  mark('reload and a second tab reattach');
  await page.reload({ waitUntil: 'domcontentloaded' });
  mark('reloaded');
  await page.waitForSelector('body[data-ready="1"]');
  await screen(page, 'pose');
  check(await page.evaluate(() => document.body.dataset.attached) === '1', 'the reloaded kiosk did not reattach to its enrolment');
  check(await page.evaluate(() => document.body.dataset.subject) === subject, 'the reloaded kiosk shows another enrolment');
  check((await page.textContent('#prompt')).length > 10, 'the reloaded kiosk shows no instruction');
  mark('reattached');
  const tab2 = await browser.context.newPage();
  watch(tab2);
  await tab2.goto(kioskUrl(), { waitUntil: 'domcontentloaded' });
  await tab2.waitForSelector('body[data-ready="1"]');
  await screen(tab2, 'pose');
  check(await tab2.evaluate(() => document.body.dataset.subject) === subject, 'a second tab did not reattach to the running enrolment');
  await tab2.close();

  // ---------------------------------------------------------------- a stopped enrolment: an end screen, then the start
  mark('a stopped enrolment: an end screen, then the start');
  const op = login;
  check((await post('/api/live/decision', { decision: 'abort' }, op)).status === 200, 'the abort was refused');
  await screen(page, 'declined', 60000);
  check(await page.evaluate(() => document.body.dataset.end) === 'aborted', 'the stopped enrolment is not said');
  await page.screenshot({ path: path.join(a.out, 'kiosk-end-aborted.png') });
  await screen(page, 'consent', 15000);

  // A refusal: "No, thank you", then the start again.
  mark('refusal');
  await page.click('#decline');
  await screen(page, 'declined');
  check((await page.textContent('#declined-text')) === 'Thank you. Nothing was recorded.', 'the refusal is not thanked');
  check(/Back to the start in/.test(await page.textContent('#back-in')), 'the refusal screen does not say it returns to the start');
  await screen(page, 'consent', 15000);

  // ---------------------------------------------------------------- a busy station, in words
  mark('a busy station, in words');
  const started = await post('/api/live/start', {}, op);
  check(started.status === 200, `the operator's enrolment did not start (${started.status})`);
  await page.click('#agree');
  await page.waitForSelector('body[data-end="busy"]', { timeout: 10000 });
  check(/in use/.test(await page.textContent('#declined-text')), 'the kiosk does not say the station is in use');
  await page.screenshot({ path: path.join(a.out, 'kiosk-busy.png') });
  check((await post('/api/live/decision', { decision: 'abort' }, op)).status === 200, 'the second abort was refused');
  await screen(page, 'consent', 60000);  // it asks again by itself

  // ---------------------------------------------------------------- a server restart mid-enrolment
  mark('a server restart mid-enrolment');
  await page.click('#agree');
  await screen(page, 'pose');
  await page.waitForFunction(() => document.getElementById('preview').naturalWidth === 640, null, { timeout: 20000 });
  const { port, dataDir } = server;
  await server.kill();
  await page.waitForSelector('body[data-stream="down"]', { timeout: 10000 });
  check(/trying again/.test(await page.textContent('#banner')), 'the lost contact is not said');
  await page.screenshot({ path: path.join(a.out, 'kiosk-lost-contact.png') });
  server = await startServer(a.cli, serveArgs, { dataDir, port });
  await page.waitForSelector('body[data-end="restarted"]', { timeout: 30000 });
  await page.screenshot({ path: path.join(a.out, 'kiosk-restarted.png') });
  await page.waitForFunction(() => document.body.dataset.screen === 'consent' && document.body.dataset.ready === '1', null, { timeout: 20000 });
  check(!fs.readdirSync(dataDir).some((f) => f.startsWith('serve-enrolment-')), 'the restarted server left the enrolment\'s state files');
  check(errors.length === 0, `the pages reported errors:\n${errors.join('\n')}`);
  console.log(`kiosk screens e2e passed in ${((Date.now() - t0) / 1000).toFixed(1)} s; screenshots in ${a.out}`);
} catch (e) {
  console.error(server.stderr().split('\n').slice(-30).join('\n'));
  if (errors.length) console.error(errors.join('\n'));
  try { await page.screenshot({ path: path.join(a.out, 'kiosk-screens-failure.png') }); } catch {}
  await browser.close();
  await server.stop();
  fail(e.message);
}
await browser.close();
const code = await server.stop();
if (code !== 0) fail(`the server exited with ${code} on SIGTERM`);
