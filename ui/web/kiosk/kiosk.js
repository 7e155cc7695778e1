// The kiosk screen's logic: follows the enrolment's events (prompt, countdown, sweep, verdict) and
// shows each step in the person's language. Nothing is captured (and no camera picture is shown)
// before the person agrees.
import { api, setCsrf, subscribe, GlbViewer } from '/app/common/station.js';

const $ = (id) => document.getElementById(id);
const T = {
  en: { declined: 'Thank you. Nothing was recorded.', scan: 'Your scan', accepted: 'Got it!', retake: 'Let\'s take that again:',
        hold: 'Hold still...', scanning: 'Scanning', processing: 'Building your animated face...', finale: 'This is you!',
        waiting: 'One moment: the operator is checking.', aborted: 'The session was stopped. Thank you.', failed: 'Something went wrong; the operator will help you.' },
  pt: { declined: 'Obrigado. Nada foi gravado.', scan: 'A sua digitalização', accepted: 'Feito!', retake: 'Vamos repetir:',
        hold: 'Fique quieto...', scanning: 'A digitalizar', processing: 'A construir o seu rosto animado...', finale: 'Este é você!',
        waiting: 'Um momento: o operador está a verificar.', aborted: 'A sessão foi interrompida. Obrigado.', failed: 'Algo correu mal; o operador vai ajudá-lo.' },
};
// The checks' reasons (processing/capture_quality.h) in Portuguese, by their English words.
const REASONS_PT = [
  [/hold still/i, 'fique quieto durante a digitalização'], [/move closer/i, 'aproxime-se'], [/move back/i, 'afaste-se um pouco'],
  [/eyes open/i, 'mantenha os olhos abertos durante a digitalização'], [/close your eyes/i, 'feche os olhos'],
  [/stronger|more/i, 'faça a expressão com mais intensidade'], [/centre|center/i, 'centre o rosto no guia'],
];

const SHORT = {
  neutral: ['Neutral', 'Neutro'], joy: ['Joy', 'Alegria'], sadness: ['Sadness', 'Tristeza'], fear: ['Fear', 'Medo'],
  anger: ['Anger', 'Raiva'], surprise: ['Surprise', 'Surpresa'], disgust: ['Disgust', 'Nojo'], eyes_closed: ['Eyes closed', 'Olhos fechados'],
};
let lang = 'en', consent = null, poses = [], current = null, subject = 0, scanViewer = null;
const state = {};  // pose -> 'done' | 'retry'

function setLang(l) {
  lang = l;
  document.documentElement.lang = l;
  $('lang-en').classList.toggle('on', l === 'en');
  $('lang-pt').classList.toggle('on', l === 'pt');
  if (consent) {
    const c = consent[l];
    $('consent-title').textContent = c.title;
    $('consent-body').textContent = c.body;
    $('agree').textContent = c.agree;
    $('decline').textContent = c.decline;
  }
  $('declined-text').textContent = T[l].declined;
  $('scan-title').textContent = T[l].scan;
  if (current) showPrompt(current);
  drawProgress();
}

function show(id) {
  for (const s of ['screen-consent', 'screen-declined', 'screen-pose', 'screen-finale']) $(s).classList.toggle('hidden', s !== id);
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
  $('example').src = `/api/examples/${e.pose}.png`;
  $('example').alt = e.pose;
  drawProgress();
}

function reasonText(message) {
  const r = message.replace(/^.*rejected:\s*/, '');
  if (lang === 'en') return r;
  const hit = REASONS_PT.find(([re]) => re.test(r));
  return hit ? hit[1] : r;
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
      const v = $('verdict');
      if (e.passed) {
        state[e.pose] = 'done';
        v.className = 'accepted';
        v.textContent = T[lang].accepted;
      } else {
        state[e.pose] = 'retry';
        v.className = 'retake';
        v.textContent = `${T[lang].retake} ${reasonText(e.message)}`;
        v.dataset.reason = e.message;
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
      } else {
        show('screen-declined');
        $('declined-text').textContent = e.step === 'aborted' ? T[lang].aborted : T[lang].failed;
        document.body.dataset.failed = e.message || e.step;
      }
      break;
    case 'processing':
      if (e.step === 'done' && e.detail?.subject === subject) finale();
      break;
  }
}

async function finale() {
  $('finale-title').textContent = T[lang].finale;
  const viewer = new GlbViewer($('face'), { background: 0xffffff });
  await viewer.load(`/api/subjects/${subject}/face.glb`);
  viewer.play();
  document.body.dataset.finale = 'playing';
}

async function main() {
  $('lang-en').onclick = () => setLang('en');
  $('lang-pt').onclick = () => setLang('pt');
  const start = await api('/api/kiosk/start', { method: 'POST', body: {} });
  setCsrf(start.csrf);
  consent = start.consent;
  poses = start.poses;
  setLang(lang);
  $('decline').onclick = () => show('screen-declined');
  $('agree').onclick = async () => {
    $('agree').disabled = true;
    const r = await api('/api/kiosk/consent', { method: 'POST', body: { accepted: true, language: lang } });
    subject = r.subject;
    document.body.dataset.subject = subject;
    show('screen-pose');
    scanViewer = new GlbViewer($('scan3d'));
    $('preview').src = '/api/preview.mjpg';
    subscribe(onEvent, r.events_after);
  };
  document.body.dataset.ready = '1';
}
main().catch((err) => { document.body.dataset.error = err.message; $('consent-body').textContent = err.message; });
