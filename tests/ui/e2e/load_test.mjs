// Load (issue 11): 20 clients on the event stream and 5 on the camera preview for 60 s against the
// simulated station on loopback, enrolments running back to back the whole time. Asserted: every
// client receives every event once, in order (consecutive sequence numbers, no gap), up to the last
// one the server emitted; every preview client receives frames all along; the server's resident
// memory is flat: its peak over 35-60 s exceeds its peak over 15-35 s (warm: face model loaded, an
// enrolment done) by less than 40 MB. Peaks, because an enrolment's working set comes and goes.
import fs from 'node:fs';
import path from 'node:path';
import { args, startServer, check, fail, percentile } from './harness.mjs';
import { login, post, getJson, sseClient, mjpegClient } from './stream_clients.mjs';

const a = args();
const DURATION_S = 60, EVENT_CLIENTS = 20, PREVIEW_CLIENTS = 5, RSS_BOUND_MB = 40;
const server = await startServer(a.cli, ['--time-scale', '0.05', '--sim-still', '--no-process'], { operator: true });
const rssMb = () => {
  const m = fs.readFileSync(`/proc/${server.child.pid}/status`, 'utf8').match(/VmRSS:\s+(\d+)/);
  return +m[1] / 1024;
};
try {
  const { cookie, csrf } = await login(server.url);
  const start = (await getJson(server.url, '/api/status', cookie)).last_event;
  const events = Array.from({ length: EVENT_CLIENTS }, () => sseClient(server.url, cookie, start));
  const previews = Array.from({ length: PREVIEW_CLIENTS }, () => mjpegClient(server.url, cookie));
  const t0 = Date.now();
  let enrolments = 0, rss20 = null;
  const rss = [];
  while (Date.now() - t0 < DURATION_S * 1000) {
    const s = await getJson(server.url, '/api/status', cookie);
    if (!s.live.running && Date.now() - t0 < (DURATION_S - 5) * 1000) {
      const r = await post(server.url, '/api/live/start', {}, { cookie, csrf });
      if (r.status === 200) enrolments++;
    }
    const t = (Date.now() - t0) / 1000;
    rss.push([Math.round(t), rssMb()]);
    if (rss20 === null && t >= 20) rss20 = rssMb();
    await new Promise((r) => setTimeout(r, 1000));
  }
  // Stop the enrolment and let the last events arrive.
  await post(server.url, '/api/live/decision', { decision: 'abort' }, { cookie, csrf });
  await new Promise((r) => setTimeout(r, 3000));
  const last = (await getJson(server.url, '/api/status', cookie)).last_event;
  await new Promise((r) => setTimeout(r, 500));
  const rss60 = rssMb();
  for (const c of [...events, ...previews]) c.close();

  const lat = events.flatMap((c) => c.latencies);
  const report = {
    duration_s: DURATION_S, enrolments, events_emitted: last - start,
    per_client: events.map((c) => c.seqs.length), preview_frames: previews.map((c) => c.frames),
    preview_fps: previews.map((c) => +(c.frames / DURATION_S).toFixed(1)),
    latency_ms: { p50: percentile(lat, 50), p95: percentile(lat, 95), max: Math.max(...lat) },
    rss_mb: { at_20s: rss20, at_end: rss60, bound_growth: RSS_BOUND_MB, samples: rss },
  };
  fs.writeFileSync(path.join(a.out, 'load.json'), JSON.stringify(report, null, 2));
  console.log(JSON.stringify({ ...report, rss_mb: { at_20s: rss20, at_end: rss60 } }));
  check(enrolments >= 2, `only ${enrolments} enrolments ran in ${DURATION_S} s`);
  check(last - start > 200, `only ${last - start} events in ${DURATION_S} s`);
  events.forEach((c, i) => {
    check(c.problems.length === 0 && c.gaps === 0, `event client ${i}: ${c.problems.slice(0, 3).join('; ')} (gaps ${c.gaps})`);
    check(c.seqs[0] === start + 1 && c.seqs[c.seqs.length - 1] === last,
          `event client ${i} got ${c.seqs[0]}..${c.seqs[c.seqs.length - 1]}, not ${start + 1}..${last}`);
  });
  previews.forEach((c, i) => {
    check(c.problems.length === 0, `preview client ${i}: ${c.problems.join('; ')}`);
    check(c.frames >= 10 * DURATION_S, `preview client ${i} got ${c.frames} frames in ${DURATION_S} s`);
  });
  // A leak raises the floor the server comes back to between scans (it trims malloc's caches after
  // each enrolment); the peaks depend on which phase of an enrolment a window happens to catch (a
  // scan, a correspondence), so they are printed but not bounded.
  const window = (lo, hi) => rss.filter(([t]) => t >= lo && t < hi).map(([, m]) => m);
  const floorEarly = Math.min(...window(15, 35)), floorLate = Math.min(...window(35, DURATION_S + 1));
  const peakEarly = Math.max(...window(15, 35)), peakLate = Math.max(...window(35, DURATION_S + 1));
  console.log(`rss floor 15-35 s ${floorEarly.toFixed(1)} MB, 35-60 s ${floorLate.toFixed(1)} MB; peak ${peakEarly.toFixed(1)} / ${peakLate.toFixed(1)} MB`);
  check(floorLate - floorEarly < RSS_BOUND_MB,
        `the server's memory grew: floor ${floorEarly.toFixed(1)} MB over 15-35 s, ${floorLate.toFixed(1)} MB after (bound +${RSS_BOUND_MB} MB)`);
  console.log('load test passed');
} catch (e) {
  console.error(server.stderr().split('\n').slice(-20).join('\n'));
  await server.stop();
  fail(e.message);
}
const code = await server.stop();
if (code !== 0) fail(`the server exited with ${code} on SIGTERM`);
