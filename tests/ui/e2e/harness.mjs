// What the browser tests share: the station's server started on a free loopback port with a fresh
// data directory, Debian's Chromium driven by playwright-core (from .tools/node_modules), screenshots
// kept in the artifacts folder, and a failure (never a skip) with a clear message when Chromium or
// playwright-core is missing.
import { spawn, execFileSync } from 'node:child_process';
import http from 'node:http';
import fs from 'node:fs';
import path from 'node:path';
import os from 'node:os';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
export const sourceDir = path.resolve(here, '../../..');

export function args() {
  const a = { cli: '', out: '' };
  for (let i = 2; i < process.argv.length; i += 2) a[process.argv[i].replace(/^--/, '')] = process.argv[i + 1];
  if (!a.cli || !fs.existsSync(a.cli)) fail(`--cli must name the built facestation executable (got "${a.cli}")`);
  a.out = a.out || fs.mkdtempSync(path.join(os.tmpdir(), 'fs-e2e-'));
  fs.mkdirSync(a.out, { recursive: true });
  return a;
}

export function fail(message) {
  console.error(`FAIL: ${message}`);
  process.exit(1);
}

export async function loadPlaywright() {
  const chromiumPath = '/usr/bin/chromium';
  if (!fs.existsSync(chromiumPath)) fail(`${chromiumPath} is missing: install Debian's chromium (scripts/setup)`);
  const pw = path.join(sourceDir, '.tools/node_modules/playwright-core/index.mjs');
  if (!fs.existsSync(pw)) fail(`playwright-core is missing from ${path.dirname(pw)}: run scripts/setup`);
  return (await import(pw)).chromium;
}

export async function launchBrowser() {
  const chromium = await loadPlaywright();
  const userDir = fs.mkdtempSync(path.join(os.tmpdir(), 'fs-chromium-'));
  const context = await chromium.launchPersistentContext(userDir, {
    executablePath: '/usr/bin/chromium',
    headless: true,
    viewport: { width: 1440, height: 900 },
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
           '--disable-component-update', '--disable-sync', '--no-proxy-server', '--use-gl=swiftshader', '--enable-unsafe-swiftshader'],
  });
  return { context, close: async () => { await context.close(); fs.rmSync(userDir, { recursive: true, force: true }); } };
}

// Starts `facestation serve --sim --port <port, default 0: any> ...extra` on a new data directory, or on `dataDir` (with
// operator `alice` when `operator` is set; `prepare(dataDir)` runs before the server starts). Resolves
// to { url, port, dataDir, stop({ keep }), kill(), stderr() }; stop() removes the data directory unless
// `keep`.
export async function startServer(cli, extra = [], { operator = false, prepare = null, dataDir: reuse = null, port = 0 } = {}) {
  const dataDir = reuse ?? fs.mkdtempSync(path.join(os.tmpdir(), 'fs-serve-'));
  if (operator) execFileSync(cli, ['operator', 'add', 'alice', '--data', dataDir], { input: 'correct-horse-1\n' });
  if (prepare) prepare(dataDir);
  const child = spawn(cli, ['serve', '--sim', '--port', String(port), '--data', dataDir, ...extra], { stdio: ['ignore', 'pipe', 'pipe'] });
  let err = '';
  child.stderr.on('data', (d) => { err += d; if (err.length > 1e6) err = err.slice(-5e5); });
  const url = await new Promise((resolve, reject) => {
    let out = '';
    const t = setTimeout(() => reject(new Error(`the server did not start in 60 s:\n${err}`)), 60000);
    child.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/listening on (http:\/\/[\d.]+:\d+)\//);
      if (m) { clearTimeout(t); resolve(m[1]); }
    });
    child.on('exit', (code) => { clearTimeout(t); reject(new Error(`the server exited (${code}):\n${err}`)); });
  });
  const exited = new Promise((r) => child.on('exit', (code, signal) => r(code ?? signal)));
  return {
    url, port: +url.split(':').pop(), dataDir, child, stderr: () => err,
    stop: async ({ keep = false } = {}) => {
      if (child.exitCode === null && child.signalCode === null) child.kill('SIGTERM');
      const code = await exited;
      if (!keep) fs.rmSync(dataDir, { recursive: true, force: true });
      return code;
    },
    // SIGKILL: the server gets no chance to tidy up (a crash, a power cut).
    kill: async () => {
      if (child.exitCode === null && child.signalCode === null) child.kill('SIGKILL');
      return exited;
    },
  };
}

export function percentile(values, p) {
  const s = [...values].sort((a, b) => a - b);
  if (!s.length) return NaN;
  return s[Math.min(s.length - 1, Math.ceil((p / 100) * s.length) - 1)];
}

export function check(condition, message) {
  if (!condition) throw new Error(message);
}

// One HTTP request to the server at `base` (a fresh connection each): a JSON `body` or `raw` text,
// the session `cookie`, the `csrf` token, further `headers`. Resolves to { status, headers, json
// (null when the answer is not JSON), text }.
export function request(base, method, path, { body, raw, cookie, csrf, headers: extra = {} } = {}) {
  return new Promise((resolve, reject) => {
    const u = new URL(path, base);
    const headers = { ...extra };
    if (body !== undefined || raw !== undefined) headers['Content-Type'] = 'application/json';
    if (cookie) headers.Cookie = cookie;
    if (csrf) headers['X-CSRF-Token'] = csrf;
    const req = http.request({ host: u.hostname, port: u.port, path: u.pathname + u.search, method, headers, agent: false }, (res) => {
      let data = '';
      res.on('data', (d) => { data += d; });
      res.on('end', () => {
        let json = null;
        try { json = JSON.parse(data); } catch { /* not JSON */ }
        resolve({ status: res.statusCode, headers: res.headers, json, text: data });
      });
    });
    req.on('error', reject);
    if (raw !== undefined) req.write(raw);
    else if (body !== undefined) req.write(JSON.stringify(body));
    req.end();
  });
}
