// The server under real use, over HTTP: streams cut at logout and scoped to a kiosk's own enrolment;
// the login limit under concurrency (N wrong passwords at once: at most the free attempts answered
// 401, the rest 429, the server's peak memory bounded) and one locked name not locking another; one
// server per port; malformed numbers answered 400 naming the parameter; Host and Origin checked; the
// kiosk sessions bounded; an enrolment killed with its server closed cleanly at the next start.
import fs from 'node:fs';
import http from 'node:http';
import { spawn, execFileSync } from 'node:child_process';
import { args, startServer, check, fail, request } from './harness.mjs';

const a = args();
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

const cookieOf = (r) => r.headers['set-cookie'][0].split(';')[0];
async function login(base, name, password = 'correct-horse-1') {
  const r = await request(base, 'POST', '/api/login', { body: { name, password } });
  check(r.status === 200, `login of ${name} answered ${r.status}: ${r.text}`);
  return { cookie: cookieOf(r), csrf: r.json.csrf };
}

// A stream reader: counts MJPEG parts or SSE events, and when the stream ended.
function stream(base, path, cookie) {
  const s = { frames: 0, events: [], status: 0, ended: null, frameTimes: [] };
  const u = new URL(path, base);
  s.req = http.get({ host: u.hostname, port: u.port, path: u.pathname + u.search, headers: { Cookie: cookie }, agent: false }, (res) => {
    s.status = res.statusCode;
    let buf = '';
    res.setEncoding('latin1');
    res.on('data', (d) => {
      buf += d;
      for (;;) {
        const i = buf.indexOf('--fsframe\r\n');
        if (i >= 0) { s.frames++; s.frameTimes.push(performance.now()); buf = buf.slice(i + 11); continue; }
        const j = buf.indexOf('\n\n');
        if (j >= 0 && path.includes('events')) {
          const line = buf.slice(0, j).split('\n').find((l) => l.startsWith('data: '));
          if (line) s.events.push({ at: performance.now(), e: JSON.parse(line.slice(6)) });
          buf = buf.slice(j + 2);
          continue;
        }
        if (buf.length > 64) buf = buf.slice(-16);
        break;
      }
    });
    res.on('end', () => { s.ended ??= performance.now(); });
    res.on('close', () => { s.ended ??= performance.now(); });
  });
  s.req.on('error', () => { s.ended ??= performance.now(); });
  s.close = () => s.req.destroy();
  return s;
}
async function until(what, cond, ms = 30000) {
  const t0 = Date.now();
const mark = (what) => console.log(`  ${((Date.now() - t0) / 1000).toFixed(1)} s: ${what}`);
  while (!cond()) {
    if (Date.now() - t0 > ms) throw new Error(`timed out waiting for ${what}`);
    await sleep(20);
  }
}
const vm = (pid, field) => +fs.readFileSync(`/proc/${pid}/status`, 'utf8').match(new RegExp(`${field}:\\s+(\\d+)`))[1] / 1024;

const addBob = (dir) => execFileSync(a.cli, ['operator', 'add', 'bob', '--data', dir], { input: 'correct-horse-1\n' });
let server = await startServer(a.cli, ['--kiosk', '--time-scale', '0.05', '--sim-still', '--no-process', '--operator-wait', '600'],
                               { operator: true, prepare: addBob });
let base = server.url;
const t0 = Date.now();
const mark = (what) => console.log(`  ${((Date.now() - t0) / 1000).toFixed(1)} s: ${what}`);
try {
  // ---------------------------------------------------------------- one server per port
  mark('one server per port');
  {
    const second = spawn(a.cli, ['serve', '--sim', '--port', String(server.port), '--data', server.dataDir], { stdio: ['ignore', 'pipe', 'pipe'] });
    let out = '', err = '';
    second.stdout.on('data', (d) => { out += d; });
    second.stderr.on('data', (d) => { err += d; });
    const code = await new Promise((r) => { const t = setTimeout(() => { second.kill('SIGKILL'); r('still running'); }, 30000); second.on('exit', (c) => { clearTimeout(t); r(c); }); });
    check(code !== 0 && code !== 'still running', `a second server on port ${server.port} started (${code}): ${out}`);
    const lines = err.trim().split('\n');
    check(lines.length === 1 && /^facestation: busy: cannot listen on 127\.0\.0\.1:\d+: another process listens on that port$/.test(lines[0]),
          `the second server's error is not one clear line: ${err}`);
    check(!/listening/.test(out), `the second server said it was listening: ${out}`);
  }

  // ---------------------------------------------------------------- malformed numbers, Host, Origin
  mark('malformed numbers, Host, Origin');
  const bob = await login(base, 'bob');
  for (const [path, param, headers] of [['/api/subjects/99999999999999999999', 'subject id'], ['/api/events?after=abc', 'after'],
                                        ['/api/captures/123456789012345678901/landmarks', 'capture id'], ['/api/subjects/1/face.glb?caricature=x', 'caricature'],
                                        ['/api/subjects/1/face.glb?transfer_from=1e3', 'transfer_from'], ['/api/events', 'Last-Event-ID', { 'Last-Event-ID': 'abc' }]]) {
    const r = await request(base, 'GET', path, { cookie: bob.cookie, headers });
    check(r.status === 400 && r.json?.error?.message?.includes(param), `GET ${path} answered ${r.status} (${r.text}), not 400 naming ${param}`);
  }
  const badHost = await request(base, 'GET', '/api/me', { cookie: bob.cookie, headers: { Host: `attacker.example:${server.port}` } });
  check(badHost.status === 400 && badHost.json?.error?.code === 'bad_host', `a foreign Host answered ${badHost.status}`);
  const wrongPort = await request(base, 'GET', '/api/me', { cookie: bob.cookie, headers: { Host: '127.0.0.1:1' } });
  check(wrongPort.status === 400, `a Host with another port answered ${wrongPort.status}`);
  const badOrigin = await request(base, 'POST', '/api/logout', { body: {}, ...bob, headers: { Origin: 'http://attacker.example' } });
  check(badOrigin.status === 403 && badOrigin.json?.error?.code === 'bad_origin', `a foreign Origin answered ${badOrigin.status}`);
  const ownOrigin = await request(base, 'GET', '/api/me', { cookie: bob.cookie, headers: { Origin: base } });
  check(ownOrigin.status === 200, `the station's own Origin answered ${ownOrigin.status}`);
  check((await request(base, 'GET', '/api/me', { cookie: bob.cookie, headers: { Host: `localhost:${server.port}` } })).status === 200,
        'localhost is refused on a loopback station');
  check(!/Secure/.test((await request(base, 'POST', '/api/kiosk/start', { body: {} })).headers['set-cookie'][0]), 'a loopback cookie is marked Secure');

  // ---------------------------------------------------------------- the kiosk sessions are bounded
  mark('the kiosk sessions are bounded');
  {
    const first = await request(base, 'POST', '/api/kiosk/start', { body: {} });
    let last;
    for (let i = 0; i < 200; ++i) {
      last = await request(base, 'POST', '/api/kiosk/start', { body: {} });
      check(last.status === 200, `kiosk start #${i} answered ${last.status}`);
    }
    const st = (await request(base, 'GET', '/api/status', { cookie: bob.cookie })).json;
    check(st.kiosk_sessions <= 32, `${st.kiosk_sessions} kiosk sessions are kept after 200 starts`);
    check((await request(base, 'GET', '/api/kiosk/enrolment', { cookie: cookieOf(first) })).status === 401, 'the oldest kiosk session was kept');
    check((await request(base, 'GET', '/api/kiosk/enrolment', { cookie: cookieOf(last) })).status === 404, 'the newest kiosk session is gone');
    check((await request(base, 'GET', '/api/me', { cookie: bob.cookie })).status === 200, 'kiosk sessions pushed out an operator');
  }

  // ---------------------------------------------------------------- logins at once: bounded, and no one else locked out
  mark('logins at once: bounded, and no one else locked out');
  {
    // The peak over the logins alone: the kernel's high-water mark reset (clear_refs 5) just before.
    fs.writeFileSync(`/proc/${server.child.pid}/clear_refs`, '5');
    const rss0 = vm(server.child.pid, 'VmRSS');
    const N = 20;
    const wrong = await Promise.all(Array.from({ length: N }, () => request(base, 'POST', '/api/login', { body: { name: 'alice', password: 'wrong-password' } })));
    const n401 = wrong.filter((r) => r.status === 401).length, n429 = wrong.filter((r) => r.status === 429).length;
    // At most the 5 free attempts are checked (fewer when one waited too long for a check: 429 too).
    check(n401 <= 5 && n401 >= 1 && n401 + n429 === N, `${N} wrong logins at once: ${n401} x 401, ${n429} x 429 (${wrong.map((r) => r.status).join(' ')})`);
    // Wrong passwords for 20 different names at once: the hashing bound holds the memory.
    const many = await Promise.all(Array.from({ length: N }, (_, i) => request(base, 'POST', '/api/login', { body: { name: `nobody${i}`, password: 'wrong-password' } })));
    check(many.every((r) => r.status === 401 || r.status === 429), `logins of unknown names answered ${many.map((r) => r.status).join(' ')}`);
    const hwm = vm(server.child.pid, 'VmHWM');
    const st = (await request(base, 'GET', '/api/status', { cookie: bob.cookie })).json;
    console.log(`logins: ${N} at once for one name: ${n401} x 401, ${n429} x 429; for ${N} names: ${many.filter((r) => r.status === 401).length} x 401, ` +
                `${many.filter((r) => r.status === 429).length} x 429; peak Argon2id checks at once ${st.login.peak_checks}; RSS ${rss0.toFixed(0)} MB before, peak ${hwm.toFixed(0)} MB`);
    check(st.login.peak_checks <= 2, `${st.login.peak_checks} password checks ran at once`);
    // Two checks of 64 MiB and the requests: well under the 1.2 GB 20 unbounded checks took.
    check(hwm < rss0 + 200, `the peak memory (${hwm.toFixed(0)} MB) rose more than 200 MB above ${rss0.toFixed(0)} MB`);
    // The name's free attempts used up one by one (those the burst did not check), then it is locked.
    for (let i = n401; i < 5; ++i) {
      const r = await request(base, 'POST', '/api/login', { body: { name: 'alice', password: 'wrong-password' } });
      check(r.status === 401, `wrong password after the burst answered ${r.status}`);
    }
    const alice = await request(base, 'POST', '/api/login', { body: { name: 'alice', password: 'correct-horse-1' } });
    check(alice.status === 429 && alice.headers['retry-after'], `the locked name logged in (${alice.status})`);
    const other = await request(base, 'POST', '/api/login', { body: { name: 'bob', password: 'correct-horse-1' } });
    check(other.status === 200, `another operator on the same address was locked out (${other.status}: ${other.text})`);
  }

  // ---------------------------------------------------------------- streams end at logout; a kiosk sees only its own person
  mark('streams');
  const k = await request(base, 'POST', '/api/kiosk/start', { body: {} });
  const kc = { cookie: cookieOf(k), csrf: k.json.csrf };
  const consent = await request(base, 'POST', '/api/kiosk/consent', { body: { accepted: true }, ...kc });
  check(consent.status === 200, `kiosk consent answered ${consent.status}: ${consent.text}`);
  const mine = consent.json.subject;
  const watch = stream(base, '/api/kiosk/preview.mjpg', kc.cookie);
  const kEvents = stream(base, `/api/kiosk/events?after=${consent.json.events_after}`, kc.cookie);
  const opEvents = stream(base, '/api/events', bob.cookie);
  {
    const op = await login(base, 'bob');
    const mjpeg = stream(base, '/api/preview.mjpg', op.cookie);
    const sse = stream(base, '/api/events', op.cookie);
    await until('preview frames', () => mjpeg.frames >= 5 && watch.frames >= 3);
    await until('events', () => sse.events.length >= 2);
    const out = await request(base, 'POST', '/api/logout', { body: {}, ...op });
    check(out.status === 200, `logout answered ${out.status}`);
    const framesAt = mjpeg.frames, eventsAt = sse.events.length, at = performance.now();
    await sleep(1000);
    check(mjpeg.frames - framesAt <= 1, `the preview sent ${mjpeg.frames - framesAt} frames after logout`);
    check(sse.events.length - eventsAt <= 1, `the event stream sent ${sse.events.length - eventsAt} events after logout`);
    check(mjpeg.ended !== null && mjpeg.ended - at < 500, `the preview did not end within 0.5 s of logout (${mjpeg.ended && (mjpeg.ended - at).toFixed(0)} ms)`);
    check(sse.ended !== null && sse.ended - at < 500, 'the event stream did not end within 0.5 s of logout');
    check(watch.ended === null, 'the logout of one operator session ended the kiosk\'s preview');
    console.log(`logout: preview ended ${(mjpeg.ended - at).toFixed(0)} ms, events ${(sse.ended - at).toFixed(0)} ms after; ` +
                `${mjpeg.frames - framesAt} frame(s), ${sse.events.length - eventsAt} event(s) in flight`);
  }
  // The kiosk's enrolment ends: its preview ends with it.
  check((await request(base, 'POST', '/api/live/decision', { body: { decision: 'abort' }, ...bob })).status === 200, 'abort refused');
  await until('the end of the kiosk enrolment', () => opEvents.events.some((x) => x.e.event === 'enrolment_finished'), 60000);
  const finishedEvent = opEvents.events.find((x) => x.e.event === 'enrolment_finished');
  const finished = finishedEvent.at;
  await until('the kiosk preview to end', () => watch.ended !== null, 2000);
  const late = watch.frameTimes.filter((t) => t > finished).length;
  check(late <= 1, `the kiosk's preview sent ${late} frames after its enrolment ended`);
  console.log(`enrolment end: the kiosk preview ended ${(watch.ended - finished).toFixed(0)} ms after, ${late} frame(s) in flight`);
  // The operator enrols the next person: the finished kiosk sees nothing of them.
  for (let i = 0; i < 300 && (await request(base, 'GET', '/api/status', { cookie: bob.cookie })).json.live.running; ++i) await sleep(50);
  const next = await request(base, 'POST', '/api/live/start', { body: {}, ...bob });
  check(next.status === 200, `the next enrolment did not start: ${next.text}`);
  check(next.json.subject !== mine, 'the next person is the same subject');
  const subject = next.json.subject;
  const opFrames = stream(base, '/api/preview.mjpg', bob.cookie);
  await until('the operator preview', () => opFrames.frames >= 3);
  for (const path of ['/api/preview.mjpg', '/api/kiosk/preview.mjpg', '/api/preview.jpg']) {
    const r = await request(base, 'GET', path, { cookie: kc.cookie });
    check(r.status === 403, `the finished kiosk opening ${path} during the next enrolment answered ${r.status}, not 403`);
  }
  opFrames.close();

  // ---------------------------------------------------------------- an enrolment killed with its server
  mark('restart');
  await until('a capture of the next person', () => opEvents.events.some((x) => x.e.event === 'quality' && x.at > finished), 60000);
  // Every event after the kiosk's enrolment_finished belongs to the next enrolment (the streams may
  // deliver at different times, the sequence numbers are the order).
  const others = kEvents.events.filter((x) => x.e.seq > finishedEvent.e.seq);
  check(others.length === 0, `the finished kiosk received ${others.length} events of the next enrolment: ${JSON.stringify(others[0]?.e)}`);
  kEvents.close();
  opEvents.close();
  {
    const dir = server.dataDir;
    await server.kill();
    check(fs.readdirSync(dir).some((f) => f.startsWith('serve-enrolment-')), 'the killed server left no state to recover (the test needs one)');
    server = await startServer(a.cli, ['--kiosk', '--time-scale', '0.05', '--sim-still', '--no-process'], { dataDir: dir });
    base = server.url;
    const left = fs.readdirSync(dir).filter((f) => /serve-enrolment-/.test(f));
    check(left.length === 0, `state files left after the restart: ${left.join(', ')}`);
    const again = await login(base, 'bob');
    const st = (await request(base, 'GET', '/api/status', { cookie: again.cookie })).json;
    const note = st.live.interrupted.find((x) => x.subject === subject);
    check(note && note.captures >= 1 && /interrupted by a server restart/.test(note.message), `the console is not told of the interrupted enrolment: ${JSON.stringify(st.live.interrupted)}`);
    const page = (await request(base, 'GET', `/api/subjects/${subject}`, { cookie: again.cookie })).json;
    check(page.sessions.length >= 1 && page.sessions.every((s) => s.state !== 'open'), `a session was left open: ${JSON.stringify(page.sessions)}`);
    check(page.sessions.some((s) => s.state === 'aborted'), 'the interrupted session is not marked aborted');
    check(page.captures.length >= 1, 'the captures taken before the kill were not kept');
    console.log(`restart: subject ${subject}'s enrolment closed as aborted, ${page.captures.length} capture(s) kept`);
    // The console's enrolment in kiosk mode; an unknown mode is a 400 naming the parameter.
    const bogus = await request(base, 'POST', '/api/live/start', { body: { mode: 'turbo' }, ...again });
    check(bogus.status === 400 && /mode/.test(bogus.json?.error?.message), `an unknown mode answered ${bogus.status}: ${bogus.text}`);
    const kioskMode = await request(base, 'POST', '/api/live/start', { body: { mode: 'kiosk' }, ...again });
    check(kioskMode.status === 200 && kioskMode.json.mode === 'kiosk', `a kiosk-mode enrolment from the console answered ${kioskMode.status}: ${kioskMode.text}`);
    const live = (await request(base, 'GET', '/api/status', { cookie: again.cookie })).json.live;
    check(live.running && live.mode === 'kiosk', `the console's kiosk-mode enrolment is not running as one: ${JSON.stringify({ running: live.running, mode: live.mode })}`);
  }
  // ---------------------------------------------------------------- beyond loopback: a warning, Secure cookies
  mark('beyond loopback');
  {
    const wide = await startServer(a.cli, ['--kiosk', '--no-process', '--bind', '0.0.0.0', '--host-name', 'station.example']);
    try {
      const r = await request(`http://127.0.0.1:${wide.port}`, 'POST', '/api/kiosk/start', { body: {} });
      check(r.status === 200 && /; Secure/.test(r.headers['set-cookie'][0]), `a cookie served beyond loopback is not Secure: ${r.headers['set-cookie']}`);
      check(/warning: 0\.0\.0\.0 is reachable beyond this machine over plain HTTP/.test(wide.stderr()), `no warning for plain HTTP beyond loopback:\n${wide.stderr()}`);
      const named = await request(`http://127.0.0.1:${wide.port}`, 'GET', '/api/me', { headers: { Host: 'station.example' } });
      check(named.status === 401, `the --host-name was refused (${named.status}: ${named.text})`);
      const other = await request(`http://127.0.0.1:${wide.port}`, 'GET', '/api/me', { headers: { Host: `attacker.example:${wide.port}` } });
      check(other.status === 400, `a foreign Host beyond loopback answered ${other.status}`);
    } finally {
      await wide.stop();
    }
  }
} catch (e) {
  console.error(server.stderr().split('\n').slice(-20).join('\n'));
  await server.stop();
  fail(e.message);
}
const code = await server.stop();
if (code !== 0) fail(`the server exited with ${code} on SIGTERM`);
console.log(`access test passed in ${((Date.now() - t0) / 1000).toFixed(1)} s`);
