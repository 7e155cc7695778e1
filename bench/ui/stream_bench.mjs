// Benchmark of the station's live streams on loopback (issue 11): the latency of events from the
// engine (the moment the station emits, stamped ts_us) to (a) a page in headless Chromium (an
// EventSource, nothing else on the page) and (b) a plain Node client, over one simulated enrolment;
// and the camera preview (640 x 480 MJPEG) to one client for 10 s. The naive baseline beside it: a
// client polling /api/status every 100 ms for the last event number sees a new event on average
// half a period (50 ms) late.
// Run: node bench/ui/stream_bench.mjs --cli build/ui/facestation [--out DIR]
import fs from 'node:fs';
import path from 'node:path';
import { args, startServer, launchBrowser, percentile } from '../../tests/ui/e2e/harness.mjs';
import { login, post, getJson, sseClient, mjpegClient } from '../../tests/ui/e2e/stream_clients.mjs';

const a = args();
const server = await startServer(a.cli, ['--time-scale', '0.05', '--sim-still', '--no-process'], { operator: true });
const browser = await launchBrowser();
const figures = {};
try {
  const { cookie, csrf } = await login(server.url);
  // Preview alone first: one client, 10 s, the station idle.
  const pv = mjpegClient(server.url, cookie);
  await new Promise((r) => setTimeout(r, 2000));
  const f0 = pv.frames, t0 = performance.now();
  await new Promise((r) => setTimeout(r, 10000));
  const fps = (pv.frames - f0) / ((performance.now() - t0) / 1000);
  const gaps = pv.times.slice(1).map((t, i) => t - pv.times[i]).filter((_, i) => pv.times[i] >= t0);
  pv.close();
  figures.preview = { fps: +fps.toFixed(1), frame_interval_p95_ms: +percentile(gaps, 95).toFixed(1), kb_per_frame: +(pv.bytes / pv.frames / 1024).toFixed(1) };

  // Events: the page and a Node client, during one enrolment.
  const page = await browser.context.newPage();
  await page.goto(server.url + '/app/favicon.svg');
  const start = (await getJson(server.url, '/api/status', cookie)).last_event;
  await page.evaluate(async () => {
    const r = await fetch('/api/login', { method: 'POST', headers: { 'Content-Type': 'application/json' },
                                         body: JSON.stringify({ name: 'alice', password: 'correct-horse-1' }) });
    if (!r.ok) throw new Error('login failed');
    window.lat = [];
    const s = new EventSource('/api/events');
    s.onmessage = (m) => { const e = JSON.parse(m.data); window.lat.push((performance.timeOrigin + performance.now()) - e.ts_us / 1000); };
    await new Promise((res) => { s.onopen = res; });
  });
  const node = sseClient(server.url, cookie, start);
  await post(server.url, '/api/live/start', {}, { cookie, csrf });
  for (;;) {
    await new Promise((r) => setTimeout(r, 500));
    if (!(await getJson(server.url, '/api/status', cookie)).live.running) break;
  }
  await new Promise((r) => setTimeout(r, 1000));
  const inPage = await page.evaluate(() => window.lat);
  node.close();
  const stats = (v) => ({ events: v.length, p50_ms: +percentile(v, 50).toFixed(2), p95_ms: +percentile(v, 95).toFixed(2), max_ms: +Math.max(...v).toFixed(2) });
  figures.events_to_chromium = stats(inPage);
  figures.events_to_node = stats(node.latencies);
  figures.baseline_polling_100ms = { mean_ms: 50 };
  console.log(JSON.stringify(figures, null, 2));
  fs.writeFileSync(path.join(a.out, 'stream_bench.json'), JSON.stringify(figures, null, 2));
} finally {
  await browser.close();
  await server.stop();
}
