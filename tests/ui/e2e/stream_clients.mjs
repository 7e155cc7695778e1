// Raw HTTP clients of the station's streams for the load test and the benchmark: an operator login,
// a Server-Sent Events reader that checks the sequence numbers (nothing lost, nothing reordered) and
// the engine-to-client latency, and an MJPEG reader that counts frames.
import http from 'node:http';

export function post(base, path, body, { cookie, csrf } = {}) {
  return new Promise((resolve, reject) => {
    const u = new URL(path, base);
    const headers = { 'Content-Type': 'application/json' };
    if (cookie) headers.Cookie = cookie;
    if (csrf) headers['X-CSRF-Token'] = csrf;
    const req = http.request({ host: u.hostname, port: u.port, path: u.pathname, method: 'POST', headers }, (res) => {
      let data = '';
      res.on('data', (d) => { data += d; });
      res.on('end', () => resolve({ status: res.statusCode, headers: res.headers, json: data ? JSON.parse(data) : null }));
    });
    req.on('error', reject);
    req.end(JSON.stringify(body));
  });
}

export function getJson(base, path, cookie) {
  return new Promise((resolve, reject) => {
    const u = new URL(path, base);
    http.get({ host: u.hostname, port: u.port, path: u.pathname + u.search, headers: { Cookie: cookie } }, (res) => {
      let data = '';
      res.on('data', (d) => { data += d; });
      res.on('end', () => resolve(JSON.parse(data)));
    }).on('error', reject);
  });
}

export async function login(base) {
  const r = await post(base, '/api/login', { name: 'alice', password: 'correct-horse-1' });
  if (r.status !== 200) throw new Error(`login answered ${r.status}`);
  return { cookie: r.headers['set-cookie'][0].split(';')[0], csrf: r.json.csrf };
}

const nowUs = () => (performance.timeOrigin + performance.now()) * 1000;

export function sseClient(base, cookie, after) {
  const c = { seqs: [], latencies: [], problems: [], gaps: 0, request: null };
  const u = new URL(after !== undefined ? `/api/events?after=${after}` : '/api/events', base);
  c.request = http.get({ host: u.hostname, port: u.port, path: u.pathname + u.search, headers: { Cookie: cookie, Accept: 'text/event-stream' } }, (res) => {
    let buf = '';
    res.setEncoding('utf8');
    res.on('data', (d) => {
      buf += d;
      let end;
      while ((end = buf.indexOf('\n\n')) >= 0) {
        const block = buf.slice(0, end);
        buf = buf.slice(end + 2);
        if (block.startsWith('event: gap')) { c.gaps++; continue; }
        const line = block.split('\n').find((l) => l.startsWith('data: '));
        if (!line) continue;
        const e = JSON.parse(line.slice(6));
        c.latencies.push((nowUs() - e.ts_us) / 1000);
        const last = c.seqs[c.seqs.length - 1];
        if (last !== undefined && e.seq !== last + 1) c.problems.push(`seq ${e.seq} after ${last}`);
        c.seqs.push(e.seq);
      }
    });
  });
  c.request.on('error', (e) => { if (!c.closing) c.problems.push(`stream error: ${e.message}`); });
  c.close = () => { c.closing = true; c.request.destroy(); };
  return c;
}

export function mjpegClient(base, cookie) {
  const c = { frames: 0, bytes: 0, problems: [], times: [] };
  const u = new URL('/api/preview.mjpg', base);
  c.request = http.get({ host: u.hostname, port: u.port, path: u.pathname, headers: { Cookie: cookie } }, (res) => {
    if (res.statusCode !== 200) c.problems.push(`preview answered ${res.statusCode}`);
    let tail = '';
    res.on('data', (d) => {
      c.bytes += d.length;
      // Count part headers; a header may straddle two chunks, so keep the end of the last one.
      const s = tail + d.toString('latin1');
      const n = s.split('--fsframe\r\n').length - 1;
      for (let i = 0; i < n; ++i) c.times.push(performance.now());
      c.frames += n;
      tail = s.slice(-16);
      if (tail.includes('--fsframe\r\n')) tail = '';
    });
  });
  c.request.on('error', (e) => { if (!c.closing) c.problems.push(`preview error: ${e.message}`); });
  c.close = () => { c.closing = true; c.request.destroy(); };
  return c;
}
