// The server's access rules over HTTP (issue 11, tests "API"): no session -> 401; a state change
// without the CSRF token -> 403; a kiosk session asking for another subject -> 403 (and for the
// catalogue); five wrong passwords -> 429 even with the right one after; malformed JSON -> 400 with a
// message, and the server still answers; the session cookie is HttpOnly and SameSite=Strict; the
// password appears in no log.
import { args, startServer, check, fail, request } from './harness.mjs';

const a = args();


const server = await startServer(a.cli, ['--kiosk', '--time-scale', '0.05', '--sim-still', '--no-process'], { operator: true });
const base = server.url;
try {
  // No session.
  for (const path of ['/api/subjects', '/api/status', '/api/audit', '/api/jobs', '/api/events', '/api/subjects/1/face.glb']) {
    const r = await request(base, 'GET', path);
    check(r.status === 401, `GET ${path} without a session answered ${r.status}, not 401`);
  }
  // Login; the cookie's attributes.
  const login = await request(base, 'POST', '/api/login', { body: { name: 'alice', password: 'correct-horse-1' } });
  check(login.status === 200, `login answered ${login.status}: ${login.text}`);
  const setCookie = login.headers['set-cookie'][0];
  check(/HttpOnly/.test(setCookie) && /SameSite=Strict/.test(setCookie), `the session cookie lacks HttpOnly or SameSite=Strict: ${setCookie}`);
  const cookie = setCookie.split(';')[0];
  const csrf = login.json.csrf;
  check((await request(base, 'GET', '/api/subjects', { cookie })).status === 200, 'an operator cannot list subjects');

  // A state change without (or with a wrong) CSRF token.
  const noToken = await request(base, 'POST', '/api/subjects/1/reprocess', { body: {}, cookie });
  check(noToken.status === 403 && noToken.json?.error?.code === 'csrf', `reprocess without CSRF answered ${noToken.status}`);
  const wrongToken = await request(base, 'POST', '/api/live/decision', { body: { decision: 'abort' }, cookie, csrf: 'f'.repeat(64) });
  check(wrongToken.status === 403, `a wrong CSRF token answered ${wrongToken.status}`);
  const logoutNoToken = await request(base, 'POST', '/api/logout', { body: {}, cookie });
  check(logoutNoToken.status === 403, `logout without CSRF answered ${logoutNoToken.status}`);

  // Malformed JSON: 400 with a message, and the server still up.
  const bad = await request(base, 'POST', '/api/subjects/1/reprocess', { raw: '{"oops": ', cookie, csrf });
  check(bad.status === 400 && /malformed JSON/.test(bad.json?.error?.message ?? ''), `malformed JSON answered ${bad.status}: ${bad.text}`);
  const badLogin = await request(base, 'POST', '/api/login', { raw: 'not json' });
  check(badLogin.status === 400 && badLogin.json?.error?.message, `malformed login JSON answered ${badLogin.status}`);
  const wrongShape = await request(base, 'POST', '/api/login', { body: { name: 3 } });
  check(wrongShape.status === 400 && wrongShape.json?.error?.message, `a login of the wrong shape answered ${wrongShape.status}`);
  check((await request(base, 'GET', '/api/subjects', { cookie })).status === 200, 'the server did not answer after malformed JSON');

  // Two kiosk enrolments: the second kiosk asks for the first one's subject.
  const k1 = await request(base, 'POST', '/api/kiosk/start', { body: {} });
  const k1cookie = k1.headers['set-cookie'][0].split(';')[0];
  const before = await request(base, 'GET', '/api/preview.jpg', { cookie: k1cookie });
  check(before.status === 403, `a kiosk saw the camera before consent (${before.status})`);
  const c1 = await request(base, 'POST', '/api/kiosk/consent', { body: { accepted: true }, cookie: k1cookie, csrf: k1.json.csrf });
  check(c1.status === 200, `kiosk consent answered ${c1.status}: ${c1.text}`);
  const subject1 = c1.json.subject;
  // Wait for its first capture, then for the enrolment to end.
  let live;
  for (let i = 0; i < 600; ++i) {
    live = (await request(base, 'GET', '/api/kiosk/enrolment', { cookie: k1cookie })).json.live;
    if (live && !live.running) break;
    await new Promise((r) => setTimeout(r, 200));
  }
  check(live && !live.running, 'the first kiosk enrolment did not end');
  const own = await request(base, 'GET', '/api/subjects/' + subject1, { cookie: k1cookie });
  check(own.status === 403, `a kiosk read the catalogue's subject page (${own.status})`);
  const k2 = await request(base, 'POST', '/api/kiosk/start', { body: {} });
  const k2cookie = k2.headers['set-cookie'][0].split(';')[0];
  const c2 = await request(base, 'POST', '/api/kiosk/consent', { body: { accepted: true }, cookie: k2cookie, csrf: k2.json.csrf });
  check(c2.status === 200, `the second kiosk consent answered ${c2.status}: ${c2.text}`);
  for (const path of [`/api/subjects/${subject1}/face.glb`, `/api/captures/1/scan.glb`, '/api/subjects', '/api/audit', '/api/jobs', '/api/status']) {
    const r = await request(base, 'GET', path, { cookie: k2cookie });
    check(r.status === 403, `the second kiosk asking for ${path} answered ${r.status}, not 403`);
  }
  // The first kiosk sees its own scan.
  check((await request(base, 'GET', '/api/captures/1/scan.glb', { cookie: k1cookie })).status === 200, 'a kiosk cannot see its own scan');
  const abort = await request(base, 'POST', '/api/live/decision', { body: { decision: 'abort' }, cookie: k2cookie, csrf: k2.json.csrf });
  check(abort.status === 403, `a kiosk gave an operator override (${abort.status})`);
  await request(base, 'POST', '/api/live/decision', { body: { decision: 'abort' }, cookie, csrf });

  // Five wrong passwords: rate limited, even with the right password.
  for (let i = 0; i < 5; ++i) {
    const r = await request(base, 'POST', '/api/login', { body: { name: 'alice', password: 'wrong-password' } });
    check(r.status === 401, `wrong password #${i + 1} answered ${r.status}, not 401`);
  }
  const limited = await request(base, 'POST', '/api/login', { body: { name: 'alice', password: 'correct-horse-1' } });
  check(limited.status === 429 && limited.headers['retry-after'], `after five wrong passwords the login answered ${limited.status}, not 429`);
  check((await request(base, 'GET', '/api/subjects', { cookie })).status === 200, 'the server stopped answering the logged-in operator');

  // Every operator action is in the audit log, under the operator's name.
  const audit = (await request(base, 'GET', '/api/audit', { cookie })).json.audit;
  const actions = new Set(audit.filter((e) => e.actor === 'operator:alice').map((e) => e.action));
  for (const act of ['operator.login', 'operator.decision'])
    check(actions.has(act), `the audit log lacks ${act} by operator:alice (has ${[...actions].join(', ')})`);
  check(audit.some((e) => e.action === 'operator.login_failed'), 'failed logins are not in the audit log');
  const out = await request(base, 'POST', '/api/logout', { body: {}, cookie, csrf });
  check(out.status === 200, `logout answered ${out.status}`);
  check((await request(base, 'GET', '/api/subjects', { cookie })).status === 401, 'the session still works after logout');
} catch (e) {
  console.error(server.stderr().split('\n').slice(-20).join('\n'));
  await server.stop();
  fail(e.message);
}
const code = await server.stop();
const log = server.stderr();
if (/correct-horse-1|wrong-password/.test(log)) fail('a password appears in the server log');
if (/[0-9a-f]{64}/.test(log)) fail('a token appears in the server log');
if (code !== 0) fail(`the server exited with ${code} on SIGTERM`);
console.log('api test passed');
