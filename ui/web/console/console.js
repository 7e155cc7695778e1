// The operator console's logic. Every state change goes through api() (CSRF token); the live
// events update the station view, the event log and the queue as they happen.
import * as THREE from 'three';
import { api, setCsrf, subscribe, el, GlbViewer } from '/app/common/station.js';

const $ = (id) => document.getElementById(id);
const when = (ms) => new Date(ms).toISOString().replace('T', ' ').slice(0, 19);
let subject = null, editor = null, viewer = null, baseFace = null;

function tab(name) {
  for (const b of document.querySelectorAll('nav [data-tab]')) b.classList.toggle('on', b.dataset.tab === name);
  for (const t of ['station', 'catalogue', 'queue', 'viewer']) $(`tab-${t}`).classList.toggle('hidden', t !== name);
  if (name === 'queue') refreshJobs();
  if (name === 'viewer') fillViewerSubjects();
}

function table(t, head, rows) {
  t.replaceChildren(el('tr', {}, ...head.map((h) => el('th', {}, h))), ...rows.map((r) => el('tr', {}, ...r.map((c) => el('td', {}, c)))));
}

// ---------------------------------------------------------------- station
async function refreshStatus() {
  const s = await api('/api/status');
  const l = s.live;
  $('devices').replaceChildren(...Object.entries(l.devices).map(([k, v]) => el('div', {}, `${k}: ${v}`)));
  $('faults').replaceChildren(...(l.faults.length ? l.faults.map((f) => el('div', { class: 'fault' }, f.message)) : ['none']));
  $('live').textContent = l.running
    ? `subject ${l.subject} (${l.mode}): ${l.step} ${l.pose || ''}${l.awaiting_operator ? ' - waiting for your decision' : ''}`
    : `idle${l.summary ? ` (last: ${l.summary.step}, ${l.summary.captures} captures, ${l.summary.retakes} retakes)` : ''}`;
  document.body.dataset.live = l.running ? 'running' : 'idle';
  // Enrolments a server restart interrupted (closed as aborted, captures kept).
  $('interrupted').replaceChildren(...(l.interrupted || []).map((x) => el('div', { class: 'fault', 'data-interrupted': x.subject }, x.message)));
}

// The fleet's state (GET /api/fleet): where the station sends to, what waits, the last error. Polled
// while the console is open (the uploader runs on its own schedule, not through events).
const ago = (ms) => (ms == null ? 'never' : `${Math.max(0, Math.round((Date.now() - ms) / 1000))} s ago`);
const mib = (b) => `${(b / 1048576).toFixed(1)} MiB`;
async function refreshFleet() {
  let f;
  try { f = await api('/api/fleet'); } catch (e) { $('fleet').textContent = `fleet state unavailable: ${e.message}`; return; }
  const box = $('fleet');
  box.dataset.joined = f.joined ? 'yes' : 'no';
  box.dataset.backlog = f.joined ? f.backlog.subjects : 0;
  box.dataset.error = f.last_error || '';
  box.dataset.lastSuccess = f.last_success_ms ?? '';
  if (!f.joined) {
    box.replaceChildren(el('div', {}, 'not in a fleet (facestation fleet join)'));
    return;
  }
  const bg = f.background;
  const rows = [
    el('div', {}, `station ${f.station}`),
    el('div', { class: 'fleet-url' }, `centre ${f.central}`),
    el('div', { class: 'fleet-url' }, `store ${f.store} (bucket ${f.bucket})`),
    el('div', { 'data-field': 'backlog' }, `backlog: ${f.backlog.subjects} subject${f.backlog.subjects === 1 ? '' : 's'} (${mib(f.backlog.bytes)}), ${f.backlog.erasures} erasure${f.backlog.erasures === 1 ? '' : 's'}`),
    el('div', {}, `lag: ${f.lag_ms == null ? 'none' : `${(f.lag_ms / 1000).toFixed(1)} s`}`),
    el('div', {}, `last sync: ${ago(f.last_success_ms)}`),
    el('div', {}, `background sync: ${!bg.enabled ? 'off (--no-fleet-sync)' : bg.running ? (bg.in_pass ? 'sending' : 'on') : 'stopped'}` +
                  (bg.consecutive_failures ? `, ${bg.consecutive_failures} failed in a row, next try ${bg.next_retry_ms ? `in ${Math.max(0, Math.round((bg.next_retry_ms - Date.now()) / 1000))} s` : 'soon'}` : '')),
  ];
  if (f.last_error) rows.push(el('div', { class: 'fault', 'data-field': 'error' }, `last error (${ago(f.last_error_ms)}): ${f.last_error}`));
  box.replaceChildren(...rows);
}

async function live(action) {
  $('live-error').textContent = '';
  try {
    if (action === 'start') await api('/api/live/start', { method: 'POST', body: {} });
    else if (action === 'start-kiosk') await api('/api/live/start', { method: 'POST', body: { mode: 'kiosk' } });
    else await api('/api/live/decision', { method: 'POST', body: { decision: action } });
  } catch (e) { $('live-error').textContent = e.message; }
  refreshStatus();
}

function onEvent(e) {
  const log = $('log');
  log.append(el('div', {}, `${e.seq} ${e.event} ${e.message ?? e.step ?? ''}`));
  while (log.childNodes.length > 300) log.firstChild.remove();
  log.scrollTop = log.scrollHeight;
  if (['state', 'quality', 'operator', 'error', 'awaiting_operator', 'enrolment_finished'].includes(e.event)) refreshStatus();
  if (['enrolment_finished', 'processing'].includes(e.event)) refreshFleet();
  if (e.event === 'processing') {
    refreshJobs();
    if (e.step === 'done') document.body.dataset.processed = `${document.body.dataset.processed || ''} ${e.detail.subject}:${e.detail.job}`;
    if (subject && e.detail?.subject === subject.id) openSubject(subject.id);
  }
}

// ---------------------------------------------------------------- catalogue
async function search() {
  const q = $('search').value.trim();
  const r = await api('/api/subjects' + (q ? `?q=${encodeURIComponent(q)}` : ''));
  table($('subjects'), ['id', 'pseudonym', 'created', 'processed', ''], r.subjects.map((s) => [
    s.id, s.pseudonym, when(s.created_ms), s.processed ? 'yes' : 'no', el('button', { onclick: () => openSubject(s.id), 'data-open': s.pseudonym }, 'Open')]));
}

async function openSubject(id) {
  const s = await api(`/api/subjects/${id}`);
  subject = s;
  $('subject').classList.remove('hidden');
  $('subject-title').textContent = `${s.pseudonym} (subject ${s.id})`;
  table($('captures'), ['id', 'pose', 'attempt', 'verdict', 'landmark sets', 'landmarks', ''], s.captures.map((c) => [
    c.id, c.pose, c.attempt, c.verdict + (c.reason ? `: ${c.reason}` : ''), c.landmark_sets,
    el('span', { class: c.landmark_review === 'needed' ? 'needs-review' : '', 'data-review': c.landmark_review || '' },
       (c.landmark_source || '-') + (c.landmark_review === 'needed' ? ' (needs review)' : c.landmark_review === 'reviewed' ? ' (reviewed)' : '')),
    el('button', { onclick: () => openEditor(c), 'data-edit': c.pose + '-' + c.attempt }, 'Edit landmarks')]));
  $('consents').replaceChildren(...s.consents.map((c) => el('div', {}, `${c.purposes.join(', ')} given ${when(c.given_ms)} by ${c.operator}${c.withdrawn_ms ? ' (withdrawn)' : ''}`)));
  $('result-state').textContent = s.result_ms ? `${s.poses.length} poses, computed ${when(s.result_ms)}` : 'not processed yet';
  document.body.dataset.resultMs = s.result_ms;
  table($('audit'), ['time', 'actor', 'action', 'target'], s.audit.slice(0, 40).map((a) => [when(a.time_ms), a.actor, a.action, `${a.target} ${a.target_id}`]));
}

async function subjectAction(kind) {
  const msg = $('subject-message');
  msg.textContent = '';
  try {
    const r = await api(`/api/subjects/${subject.id}/${kind}`, { method: 'POST', body: { confirm: $('confirm').value.trim() } });
    if (kind === 'export') msg.textContent = `exported ${r.files.length} files to ${r.folder}`;
    if (kind === 'reprocess') msg.textContent = `job ${r.job} queued`;
    if (kind === 'erase') {
      msg.textContent = `subject ${r.erased} erased`;
      $('subject').classList.add('hidden');
      subject = null;
      search();
    }
    document.body.dataset.lastAction = kind;
  } catch (e) { msg.textContent = e.message; msg.className = 'error'; }
}

// ---------------------------------------------------------------- landmark editor
async function openEditor(capture) {
  if (!baseFace) baseFace = await api('/api/base-face');
  const lm = await api(`/api/captures/${capture.id}/landmarks`);
  $('editor').classList.remove('hidden');
  $('editor-title').textContent = `Landmarks of ${capture.pose} #${capture.attempt} (capture ${capture.id}; set ${lm.set} by ${lm.author})`;
  // An automatic fit: each landmark coloured by its confidence (red 0 -> green 1), and the review verdict.
  const confidence = lm.confidence || null;
  const review = $('editor-review');
  review.textContent = lm.source !== 'auto' ? '' :
    `Placed automatically (model ${lm.model}), confidence ${Math.round((lm.overall_confidence || 0) * 100)} %` +
    (lm.review === 'needed' ? `: NEEDS REVIEW${lm.review_reasons ? ' (' + lm.review_reasons + ')' : ''}` : lm.review === 'reviewed' ? ': reviewed' : '');
  review.className = lm.review === 'needed' ? 'needs-review' : '';
  document.body.dataset.review = lm.review || '';
  const confColour = (i) => {
    const c = Math.max(0, Math.min(1, confidence[i]));
    return new THREE.Color().setHSL(c / 3, 0.85, 0.45);  // hue 0 (red) .. 1/3 (green)
  };
  $('editor-colour').src = `/api/captures/${capture.id}/colour.png`;
  if (!editor) editor = new GlbViewer($('editor-view'));
  await editor.load(`/api/captures/${capture.id}/scan.glb`);
  const mm = 0.001;  // the .glb is in metres, the landmarks in mm
  const points = lm.positions.map((p) => new THREE.Vector3(p[0] * mm, p[1] * mm, p[2] * mm));
  const moved = new Set();
  let selected = 0;
  const group = new THREE.Group();
  editor.scene.add(group);
  if (editor.overlay) editor.scene.remove(editor.overlay);
  editor.overlay = group;
  const dots = points.map((p) => {
    const s = new THREE.Mesh(new THREE.SphereGeometry(1.6 * mm), new THREE.MeshBasicMaterial({ color: 0x1c6fd1, depthTest: false }));
    s.position.copy(p);
    s.renderOrder = 2;
    group.add(s);
    return s;
  });
  // The base mesh drawn over the scan as the landmarks move.
  const lineGeom = new THREE.BufferGeometry();
  const lines = new THREE.LineSegments(lineGeom, new THREE.LineBasicMaterial({ color: 0xffdd00, depthTest: false }));
  lines.renderOrder = 1;
  group.add(lines);
  const drawBase = () => {
    const v = [];
    for (const [a, b, c] of baseFace.triangles) for (const [i, j] of [[a, b], [b, c], [c, a]]) v.push(...points[i].toArray(), ...points[j].toArray());
    lineGeom.setAttribute('position', new THREE.Float32BufferAttribute(v, 3));
    dots.forEach((d, i) => {
      d.position.copy(points[i]);
      if (i === selected) d.material.color.set(0xe74c3c);
      else if (moved.has(i)) d.material.color.set(0x1e8449);
      else if (confidence) d.material.color.copy(confColour(i));
      else d.material.color.set(0x1c6fd1);
      d.scale.setScalar(i === selected ? 1.4 : 1);
    });
    editor.invalidate();
  };
  const list = $('editor-list');
  const drawList = () => list.replaceChildren(...baseFace.landmarks.map((l, i) =>
    el('div', { class: (i === selected ? 'sel ' : '') + (moved.has(i) ? 'moved' : ''), title: l.description, 'data-landmark': i,
                style: confidence && i !== selected ? `border-left: 6px solid #${confColour(i).getHexString()}` : '',
                onclick: () => { selected = i; drawList(); drawBase(); } },
       `${i + 1}. ${l.name}` + (confidence ? ` (${Math.round(confidence[i] * 100)} %)` : ''))));
  drawList();
  drawBase();
  // Landmarks far from where the landmarks model expects them, said before they are saved.
  const checkPlacement = async () => {
    const w = $('editor-warning');
    try {
      const r = await api(`/api/captures/${capture.id}/landmarks/check`, { method: 'POST', body: { positions: points.map((p) => [p.x / mm, p.y / mm, p.z / mm]) } });
      if (!r.model) w.textContent = r.model_error ? `placement not checked: ${r.model_error}` : '';
      else w.textContent = r.warnings.map((x) => `${x.landmark + 1}. ${x.name} is ${x.distance_mm.toFixed(0)} mm from where the landmarks model (${r.model}) expects it ` +
                                            `(more than ${x.limit_mm.toFixed(0)} mm): check it before saving`).join('\n');
      w.dataset.warnings = r.warnings.length;
      document.body.dataset.placementChecked = (+(document.body.dataset.placementChecked || 0) + 1);
    } catch (e) { w.textContent = `placement not checked: ${e.message}`; }
  };
  const raycaster = new THREE.Raycaster();
  const canvas = editor.renderer.domElement;
  let down = null;
  canvas.onpointerdown = (ev) => { down = [ev.clientX, ev.clientY]; };
  canvas.onpointerup = (ev) => {
    if (!down || Math.hypot(ev.clientX - down[0], ev.clientY - down[1]) > 4) return;  // a drag turns the view
    const r = canvas.getBoundingClientRect();
    raycaster.setFromCamera(new THREE.Vector2(((ev.clientX - r.left) / r.width) * 2 - 1, -((ev.clientY - r.top) / r.height) * 2 + 1), editor.camera);
    const hit = raycaster.intersectObject(editor.mesh, false)[0];
    if (!hit) return;
    points[selected].copy(hit.point);  // on the surface: the hit of the ray with the scan
    moved.add(selected);
    $('editor-message').textContent = `${moved.size} moved`;
    document.body.dataset.moved = moved.size;
    drawBase();
    drawList();
    checkPlacement();
  };
  const img = $('editor-colour');
  img.onclick = (ev) => {
    const r = img.getBoundingClientRect();
    const u = (ev.clientX - r.left) / r.width, v = (ev.clientY - r.top) / r.height;
    const g = editor.mesh.geometry, uv = g.attributes.uv, pos = g.attributes.position;
    if (!uv) return;
    let best = -1, bestD = Infinity;
    for (let k = 0; k < uv.count; ++k) {
      const d = (uv.getX(k) - u) ** 2 + (uv.getY(k) - v) ** 2;
      if (d < bestD) { bestD = d; best = k; }
    }
    if (best < 0 || bestD > 0.02 ** 2) return;  // a pixel the scan did not see
    points[selected].set(pos.getX(best), pos.getY(best), pos.getZ(best)).applyMatrix4(editor.mesh.matrixWorld);
    moved.add(selected);
    $('editor-message').textContent = `${moved.size} moved`;
    document.body.dataset.moved = moved.size;
    drawBase();
    drawList();
    checkPlacement();
  };
  $('editor-save').onclick = async () => {
    try {
      const r = await api(`/api/captures/${capture.id}/landmarks`, {
        method: 'POST', body: { positions: points.map((p) => [p.x / mm, p.y / mm, p.z / mm]), moved: moved.size } });
      $('editor-message').textContent = `saved as set ${r.set} (manual, reviewed); reprocessing (job ${r.job})`;
      review.textContent = lm.source === 'auto' ? 'Corrected: saved as a manual, reviewed set' : '';
      review.className = '';
      document.body.dataset.savedJob = r.job;
    } catch (e) { $('editor-message').textContent = e.message; }
  };
}

// ---------------------------------------------------------------- queue and viewer
async function refreshJobs() {
  const r = await api('/api/jobs');
  table($('jobs'), ['job', 'kind', 'subject', 'state', 'attempts', 'updated', 'error'],
        r.jobs.map((j) => [j.id, j.kind, j.subject, j.state, j.attempts, when(j.updated_ms), j.error]));
}

async function fillViewerSubjects() {
  const r = await api('/api/subjects');
  const sel = $('viewer-subject');
  const keep = sel.value;
  const processed = r.subjects.filter((s) => s.processed);
  sel.replaceChildren(...processed.map((s) => el('option', { value: s.id }, s.pseudonym)));
  if (keep) sel.value = keep;
  const from = $('viewer-from');
  const keepFrom = from.value;
  from.replaceChildren(el('option', { value: '' }, 'own'), ...processed.map((s) => el('option', { value: s.id }, s.pseudonym)));
  from.value = keepFrom;
}

async function loadViewer(id) {
  if (!viewer) viewer = new GlbViewer($('viewer-view'));
  $('viewer-message').textContent = 'loading...';
  const q = new URLSearchParams();
  if ($('viewer-from').value && $('viewer-from').value !== String(id)) q.set('transfer_from', $('viewer-from').value);
  if (+$('viewer-caricature').value !== 1) q.set('caricature', $('viewer-caricature').value);
  try {
    const res = await fetch(`/api/subjects/${id}/face.glb?${q}`);
    if (!res.ok) throw new Error((await res.json()).error.message);
    await viewer.load(URL.createObjectURL(await res.blob()));
  } catch (e) { $('viewer-message').textContent = e.message; return; }
  const mesh = viewer.mesh;
  const names = Object.keys(mesh.morphTargetDictionary);
  const weights = names.map(() => 0);
  let exaggeration = 1;
  // The eyes and the inner mouth are meshes of their own with the face's target names: all follow the sliders.
  const morphed = [];
  viewer.model.traverse((o) => { if (o.isMesh && o.morphTargetDictionary) morphed.push(o); });
  const apply = () => {
    for (const m of morphed) names.forEach((n, i) => { if (n in m.morphTargetDictionary) m.morphTargetInfluences[m.morphTargetDictionary[n]] = weights[i] * exaggeration; });
    viewer.invalidate();
  };
  const box = $('viewer-sliders');
  box.replaceChildren(el('h4', {}, 'Poses (blend several)'));
  names.forEach((n, i) => {
    const s = el('input', { type: 'range', min: 0, max: 1, step: 0.01, value: 0, 'data-pose': n });
    s.oninput = () => { viewer.mixer = null; weights[i] = +s.value; apply(); };
    box.append(el('div', {}, el('label', {}, `${n} `, s)));
  });
  const ex = el('input', { type: 'range', min: 1, max: 2, step: 0.05, value: 1 });
  ex.oninput = () => { exaggeration = +ex.value; apply(); };
  box.append(el('h4', {}, 'Exaggeration'), ex);
  $('viewer-message').textContent = `${names.length} morph targets`;
  document.body.dataset.viewer = names.length;
}

// The subject says the typed text (`facestation speak` on the server): the speech .glb replaces the
// viewer's model and plays with its WAV.
async function speak(id) {
  if (!viewer) viewer = new GlbViewer($('viewer-view'));
  $('speak-message').textContent = 'speaking...';
  try {
    const r = await api(`/api/subjects/${id}/speak`, { method: 'POST', body: { text: $('speak-text').value, lang: $('speak-lang').value } });
    await viewer.load(r.glb);
    $('viewer-sliders').replaceChildren(el('h4', {}, 'Speech'), el('p', {}, `${r.poses} visemes and poses, played with the audio`));
    viewer.play();
    new Audio(r.wav).play().catch(() => {});  // a browser may refuse sound before a gesture: the face still moves
    $('speak-message').textContent = `${r.duration_s.toFixed(1)} s, ${r.frames} frames`;
    document.body.dataset.speech = r.frames;
  } catch (e) { $('speak-message').textContent = e.message; }
}

// ---------------------------------------------------------------- start
async function enter(me) {
  setCsrf(me.csrf);
  $('login').classList.add('hidden');
  $('app').classList.remove('hidden');
  $('who').textContent = me.operator;
  subscribe(onEvent);
  $('live-preview').src = '/api/preview.mjpg';
  await refreshStatus();
  await refreshFleet();
  setInterval(refreshFleet, 5000);
  await search();
  document.body.dataset.ready = '1';
}

async function main() {
  for (const b of document.querySelectorAll('nav [data-tab]')) b.onclick = () => tab(b.dataset.tab);
  $('login-button').onclick = async () => {
    $('login-error').textContent = '';
    try {
      await enter(await api('/api/login', { method: 'POST', body: { name: $('name').value, password: $('password').value } }));
    } catch (e) { $('login-error').textContent = e.message; }
  };
  $('password').onkeydown = (e) => { if (e.key === 'Enter') $('login-button').click(); };
  $('logout').onclick = async () => { await api('/api/logout', { method: 'POST', body: {} }); location.reload(); };
  $('live-start').onclick = () => live('start');
  $('live-start-kiosk').onclick = () => live('start-kiosk');
  $('live-accept').onclick = () => live('accept_anyway');
  $('live-retake').onclick = () => live('retake');
  $('live-skip').onclick = () => live('skip');
  $('live-abort').onclick = () => live('abort');
  $('search-button').onclick = search;
  $('view-result').onclick = () => { tab('viewer'); fillViewerSubjects().then(() => { $('viewer-subject').value = subject.id; loadViewer(subject.id); }); };
  $('viewer-load').onclick = () => loadViewer($('viewer-subject').value);
  $('viewer-play').onclick = () => viewer?.play();
  $('speak').onclick = () => speak($('viewer-subject').value);
  $('viewer-caricature').oninput = () => { $('viewer-k').textContent = (+$('viewer-caricature').value).toFixed(1); };
  $('reprocess').onclick = () => subjectAction('reprocess');
  $('export').onclick = () => subjectAction('export');
  $('erase').onclick = () => subjectAction('erase');
  try { await enter(await api('/api/me')); } catch { /* not logged in: the form stays */ }
}
main();
