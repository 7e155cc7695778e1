// The kiosk screen's logic: follows the enrolment's events (prompt, countdown, sweep, verdict) and
// shows each step in the person's language. Nothing is captured (and no camera picture is shown)
// before the person agrees. It never gets stuck: a reload or a second tab reattaches to the running
// enrolment, a busy station says to wait for the operator, the event stream reconnects with backoff,
// every error the server sends is shown in words, and every end screen returns to the start by itself.
import { api, setCsrf, subscribe, GlbViewer } from '/app/common/station.js';

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);
// Seconds an end screen (declined, stopped, failed, restarted) and the finale stay before the start.
const END_S = Math.max(1, +(params.get('end_s') || 20));
const FINALE_S = Math.max(1, +(params.get('finale_s') || 60));

// English and Brazilian Portuguese (the speech voice's), one variant throughout.
const T = {
  en: { declined: 'Thank you. Nothing was recorded.', scan: 'Your scan', accepted: 'Got it!', retake: 'Let\'s take that again:',
        hold: 'Hold still...', scanning: 'Scanning', processing: 'Building your animated face...', finale: 'This is you!',
        waiting: 'One moment: the operator is checking.', aborted: 'The session was stopped. Thank you.', failed: 'Something went wrong; the operator will help you.',
        busy: 'The station is in use. Please wait: the operator will call you.',
        restarted: 'This session has ended (the station was restarted). What was already scanned is kept; the operator will help you.',
        offline: 'Lost contact with the station: trying again in {s} s...', unreachable: 'Cannot reach the station: trying again in {s} s...',
        backIn: 'Back to the start in {s} s.', kiosk: 'Kiosk', kioskOperator: 'Kiosk mode: operator {name} stays logged in at the console',
        buildQueued: 'Waiting for the processing to start...', buildLeft: 'About {s} s left', buildAlmost: 'Almost done...', buildElapsed: '{s} s so far',
        error: 'The station said: {m}' },
  pt: { declined: 'Obrigado. Nada foi gravado.', scan: 'Seu escaneamento', accepted: 'Pronto!', retake: 'Vamos repetir:',
        hold: 'Fique parado...', scanning: 'Escaneando', processing: 'Construindo seu rosto animado...', finale: 'Este é você!',
        waiting: 'Um momento: o operador está verificando.', aborted: 'A sessão foi interrompida. Obrigado.', failed: 'Algo deu errado; o operador vai ajudar você.',
        busy: 'A estação está em uso. Aguarde: o operador vai chamar você.',
        restarted: 'Esta sessão terminou (a estação foi reiniciada). O que já foi escaneado está guardado; o operador vai ajudar você.',
        offline: 'Sem contato com a estação: tentando de novo em {s} s...', unreachable: 'Não foi possível falar com a estação: tentando de novo em {s} s...',
        backIn: 'Voltando ao início em {s} s.', kiosk: 'Quiosque', kioskOperator: 'Modo quiosque: o operador {name} continua conectado no console',
        buildQueued: 'Aguardando o início do processamento...', buildLeft: 'Faltam cerca de {s} s', buildAlmost: 'Quase pronto...', buildElapsed: '{s} s até agora',
        error: 'A estação respondeu: {m}' },
};
const fmt = (text, values) => text.replace(/\{(\w+)\}/g, (_, k) => values[k]);

const SHORT = {
  neutral: ['Neutral', 'Neutro'], joy: ['Joy', 'Alegria'], sadness: ['Sadness', 'Tristeza'], fear: ['Fear', 'Medo'],
  anger: ['Anger', 'Raiva'], surprise: ['Surprise', 'Surpresa'], disgust: ['Disgust', 'Nojo'], eyes_closed: ['Eyes closed', 'Olhos fechados'],
};
let lang = 'en', consent = null, poses = [], current = null, subject = 0, scanViewer = null, operatorName = null;
let events = null, endTimer = null, endKey = null, lastVerdict = null, build = null;
const state = {};  // pose -> 'done' | 'retry'
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

function setLang(l) {
  lang = l;
  document.documentElement.lang = l === 'pt' ? 'pt-BR' : 'en';
  $('lang-en').classList.toggle('on', l === 'en');
  $('lang-pt').classList.toggle('on', l === 'pt');
  if (consent) {
    const c = consent[l];
    $('consent-title').textContent = c.title;
    $('consent-body').textContent = c.body;
    $('agree').textContent = c.agree;
    $('decline').textContent = c.decline;
  }
  $('mode').textContent = operatorName ? fmt(T[l].kioskOperator, { name: operatorName }) : T[l].kiosk;
  $('scan-title').textContent = T[l].scan;
  if (endKey) $('declined-text').textContent = T[l][endKey];
  if (lastVerdict) showVerdict(lastVerdict);
  if (current) showPrompt(current);
  if (!$('screen-finale').classList.contains('hidden')) $('finale-title').textContent = build?.done ? T[l].finale : T[l].processing;
  drawProgress();
}

function show(id) {
  for (const s of ['screen-consent', 'screen-declined', 'screen-pose', 'screen-finale']) $(s).classList.toggle('hidden', s !== id);
  document.body.dataset.screen = id.replace('screen-', '');
}

// A notice across the top (lost contact, an error): shown until the next success.
function banner(text) {
  $('banner').textContent = text || '';
  $('banner').classList.toggle('hidden', !text);
}

function drawProgress() {
  const p = $('progress');
  p.replaceChildren();
  const done = poses.filter((x) => state[x.pose] === 'done').length;
  const label = document.createElement('strong');
  label.textContent = `${done} / ${poses.length}`;
  label.id = 'progress-count';
  p.append(label);
  for (const x of poses) {
    const s = document.createElement('span');
    s.textContent = SHORT[x.pose]?.[lang === 'en' ? 0 : 1] ?? x.pose;
    s.dataset.pose = x.pose;
    s.className = state[x.pose] === 'done' ? 'done' : x.pose === current?.pose ? (state[x.pose] === 'retry' ? 'retry' : 'now') : '';
    p.append(s);
  }
}

function showPrompt(e) {
  current = e;
  const p = poses.find((x) => x.pose === e.pose);
  $('prompt').textContent = p ? p[lang] : e.message;
  const src = `/api/examples/${e.pose}.png`;
  if (!$('example').src.endsWith(src)) $('example').src = src;
  $('example').alt = e.pose;
  drawProgress();
}

// The reason for a retake in plain words (the server's advice per failed check); the measured values
// stay in the console and the events.
function reasonText(e) {
  const advice = e.advice?.[lang];
  if (advice?.length) return advice.join('; ');
  return lang === 'en' ? e.message.replace(/^.*rejected:\s*/, '') : '';
}

function showVerdict(e) {
  lastVerdict = e;
  const v = $('verdict');
  v.className = e.passed ? 'accepted' : 'retake';
  v.textContent = e.passed ? T[lang].accepted : `${T[lang].retake} ${reasonText(e)}`;
}

// An end screen: its words, and back to the start after END_S seconds.
function endScreen(key, detail = '') {
  events?.close();
  events = null;
  current = null;
  $('preview').removeAttribute('src');
  endKey = key;
  show('screen-declined');
  $('declined-text').textContent = T[lang][key];
  $('declined-detail').textContent = detail;
  document.body.dataset.end = key;
  backToStart(END_S, $('back-in'));
}

function backToStart(seconds, el) {
  clearInterval(endTimer);
  let left = seconds;
  const tick = () => {
    el.textContent = fmt(T[lang].backIn, { s: left });
    if (left-- <= 0) {
      clearInterval(endTimer);
      restart();
    }
  };
  tick();
  endTimer = setInterval(tick, 1000);
}

// The next person: this kiosk session ends and the page starts afresh.
async function restart() {
  events?.close();
  try { await api('/api/kiosk/end', { method: 'POST', body: {} }); } catch { /* gone already (a restart): nothing to end */ }
  location.replace(location.pathname + location.search);
}

// Processing: a bar against the time the last faces took (the server's estimate), else the time so far.
function drawBuild() {
  if (!build || build.done) return;
  const bar = $('build-bar'), text = $('build-text');
  if (!build.started) {
    bar.style.width = '3%';
    text.textContent = T[lang].buildQueued;
  } else {
    const elapsed = (performance.now() - build.started) / 1000;
    if (build.expected) {
      const f = Math.min(0.95, elapsed / build.expected);
      bar.style.width = `${Math.round(f * 100)}%`;
      const left = Math.round(build.expected - elapsed);
      text.textContent = left > 2 ? fmt(T[lang].buildLeft, { s: left }) : T[lang].buildAlmost;
    } else {
      bar.style.width = `${Math.round(100 * (1 - Math.exp(-elapsed / 60)) * 0.95)}%`;
      text.textContent = fmt(T[lang].buildElapsed, { s: Math.round(elapsed) });
    }
  }
  document.body.dataset.build = bar.style.width;
}

function onEvent(e) {
  switch (e.event) {
    case 'prompt':
      showPrompt(e);
      $('status').textContent = '';
      $('countdown').textContent = '';
      break;
    case 'countdown':
      $('countdown').textContent = e.seconds;
      break;
    case 'progress':
      if (e.step === 'sweep') {
        $('countdown').textContent = '';
        $('status').textContent = `${T[lang].scanning} ${Math.round(e.fraction * 100)}% - ${T[lang].hold}`;
      }
      break;
    case 'quality': {
      state[e.pose] = e.passed ? 'done' : 'retry';
      showVerdict(e);
      if (!e.passed) {
        $('verdict').dataset.reason = e.message;
        document.body.dataset.retakeText = $('verdict').textContent;  // what the person read (the next verdict replaces it)
        document.body.dataset.rejected = `${document.body.dataset.rejected || ''} ${e.pose}#${e.attempt}`.trim();
      }
      $('status').textContent = '';
      if (e.detail?.capture) scanViewer.load(`/api/captures/${e.detail.capture}/scan.glb`).then(() => { document.body.dataset.scans = (+(document.body.dataset.scans || 0) + 1); });
      drawProgress();
      break;
    }
    case 'operator':
      if (e.message?.includes('accepted') && e.pose) state[e.pose] = 'done';
      drawProgress();
      break;
    case 'awaiting_operator':
      $('status').textContent = T[lang].waiting;
      break;
    case 'landmark_review':
      // The operator checks an unsure automatic fit now; at a kiosk it is left for later and nothing is said.
      if (e.detail?.reviewer === 'operator' && e.detail?.english) $('status').textContent = lang === 'pt' ? e.detail.portuguese : e.detail.english;
      break;
    case 'enrolment_finished':
      current = null;
      drawProgress();
      $('preview').removeAttribute('src');  // the camera stream ends with the captures
      if (e.step === 'processing_queued') {
        show('screen-finale');
        $('finale-title').textContent = T[lang].processing;
        build = { started: 0, expected: 0, done: false, timer: setInterval(drawBuild, 500) };
        drawBuild();
      } else {
        document.body.dataset.failed = e.message || e.step;
        endScreen(e.step === 'aborted' ? 'aborted' : 'failed');
      }
      break;
    case 'processing':
      if (e.detail?.subject !== subject) break;
      if (e.step === 'started' && build) {
        build.started = performance.now();
        build.expected = (e.expected_ms || 0) / 1000;
        drawBuild();
      }
      if (e.step === 'done') finale();
      if (e.step === 'failed') endScreen('failed');
      break;
  }
}

async function finale() {
  if (build) {
    build.done = true;
    clearInterval(build.timer);
  }
  $('build').classList.add('hidden');
  $('finale-title').textContent = T[lang].finale;
  const viewer = new GlbViewer($('face'), { background: 0xffffff });
  try {
    await viewer.load(`/api/subjects/${subject}/face.glb`);
  } catch (err) {
    endScreen('failed', fmt(T[lang].error, { m: err.message }));
    return;
  }
  viewer.play();
  document.body.dataset.finale = 'playing';
  backToStart(FINALE_S, $('finale-back'));
}

// The pose screen for the enrolment of `id`: its events from `after`; `live` (a reattach) restores
// what was done so far.
function begin(id, after, live, finaleState = null) {
  subject = id;
  document.body.dataset.subject = subject;
  if (finaleState) {
    // Reattached after the captures: the face is being built, or is ready.
    for (const x of poses) state[x.pose] = 'done';
    onEvent({ event: 'enrolment_finished', step: 'processing_queued' });
    document.body.dataset.attached = '1';
    if (finaleState === 'processed') finale();
  } else {
    show('screen-pose');
    scanViewer ??= new GlbViewer($('scan3d'));
    $('preview').src = `/api/kiosk/preview.mjpg?t=${Date.now()}`;
  }
  if (live && !finaleState) {
    for (const [pose, p] of Object.entries(live.poses || {})) state[pose] = p.passed ? 'done' : 'retry';
    if (live.pose) showPrompt({ pose: live.pose, message: '' });
    if (live.awaiting_operator) $('status').textContent = T[lang].waiting;
    const shot = Object.values(live.poses || {}).map((p) => p.capture).filter(Boolean).pop();
    if (shot) scanViewer.load(`/api/captures/${shot}/scan.glb`).catch(() => {});
    document.body.dataset.attached = '1';
  }
  drawProgress();
  events = subscribe(onEvent, after, {
    path: '/api/kiosk/events',
    onState: ({ up, retryInMs }) => {
      banner(up ? '' : fmt(T[lang].offline, { s: Math.round(retryInMs / 1000) }));
      document.body.dataset.stream = up ? 'up' : 'down';
      if (up && current && !finaleState) $('preview').src = `/api/kiosk/preview.mjpg?t=${Date.now()}`;
    },
    // Before each reconnection: is this session still there? (A restarted server knows it no more.)
    check: async () => {
      try {
        await api('/api/kiosk/enrolment');
        return true;
      } catch (err) {
        if (err.status === 401) {
          banner('');
          endScreen('restarted');
          return false;
        }
        return true;  // unreachable: the stream retries, later
      }
    },
  });
}

// Another enrolment runs: the person waits; the screen asks again every few seconds.
async function waitForStation() {
  endKey = 'busy';
  show('screen-declined');
  $('declined-text').textContent = T[lang].busy;
  $('declined-detail').textContent = '';
  $('back-in').textContent = '';
  document.body.dataset.end = 'busy';
  for (;;) {
    await sleep(3000);
    try {
      const s = await api('/api/kiosk/start', { method: 'POST', body: {} });
      setCsrf(s.csrf);
      if (s.enrolment) return begin(s.enrolment.subject, s.enrolment.events_after, s.enrolment.live, s.enrolment.finale);
      if (!s.busy) {
        endKey = null;
        delete document.body.dataset.end;
        return show('screen-consent');
      }
    } catch { /* unreachable for now: ask again */ }
  }
}

async function start() {
  let s;
  for (let delay = 1000; ; delay = Math.min(delay * 2, 15000)) {
    try {
      s = await api('/api/kiosk/start', { method: 'POST', body: {} });
      break;
    } catch (err) {
      if (err.status && err.status < 500) {  // e.g. not a kiosk station: say so, nothing to retry
        $('consent-body').textContent = fmt(T[lang].error, { m: err.message });
        document.body.dataset.error = err.message;
        return;
      }
      banner(fmt(T[lang].unreachable, { s: Math.round(delay / 1000) }));
      await sleep(delay);
    }
  }
  banner('');
  setCsrf(s.csrf);
  consent = s.consent;
  poses = s.poses;
  operatorName = s.operator;
  document.body.dataset.mode = s.operator ? 'kiosk-beside-operator' : 'kiosk';
  setLang(lang);
  if (s.enrolment) begin(s.enrolment.subject, s.enrolment.events_after, s.enrolment.live, s.enrolment.finale);
  else if (s.busy) waitForStation();
  else show('screen-consent');
}

async function main() {
  $('lang-en').onclick = () => setLang('en');
  $('lang-pt').onclick = () => setLang('pt');
  $('decline').onclick = () => endScreen('declined');
  $('agree').onclick = async () => {
    $('agree').disabled = true;
    $('consent-error').textContent = '';
    let r;
    try {
      r = await api('/api/kiosk/consent', { method: 'POST', body: { accepted: true, language: lang } });
    } catch (err) {
      $('agree').disabled = false;
      if (err.status === 409 && /busy/.test(err.message)) return waitForStation();
      $('consent-error').textContent = fmt(T[lang].error, { m: err.message });
      document.body.dataset.error = err.message;
      if (err.status === 401) setTimeout(restart, 3000);  // the session is gone: start afresh
      return;
    }
    // Another tab of this kiosk agreed first: the same enrolment, as it stands.
    const live = r.attached ? (await api('/api/kiosk/enrolment').catch(() => ({}))).live : null;
    begin(r.subject, r.events_after, live);
  };
  await start();
  document.body.dataset.ready = '1';
}
main().catch((err) => { document.body.dataset.error = err.message; $('consent-body').textContent = fmt(T[lang].error, { m: err.message }); });
