// What the kiosk screen and the operator console share: JSON calls with the session's CSRF token,
// the live event stream (Server-Sent Events) with the engine-to-browser latency of every event, and a
// three.js viewer for the station's .glb files (scans, faces with morph targets and animations).
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

let csrf = '';
export function setCsrf(token) { csrf = token; }

// fetch() a JSON API route; throws an Error carrying the server's message and status.
export async function api(path, { method = 'GET', body } = {}) {
  const init = { method, headers: {}, credentials: 'same-origin' };
  if (method !== 'GET') {
    init.headers['Content-Type'] = 'application/json';
    init.headers['X-CSRF-Token'] = csrf;
    init.body = JSON.stringify(body ?? {});
  }
  const res = await fetch(path, init);
  const text = await res.text();
  let data = {};
  try { data = text ? JSON.parse(text) : {}; } catch { data = { error: { message: text } }; }
  if (!res.ok) {
    const err = new Error(data.error?.message ?? `HTTP ${res.status}`);
    err.status = res.status;
    throw err;
  }
  return data;
}

// Engine-to-browser latency of each event, in ms (the engine stamps ts_us when it emits).
export const latencies = [];
window.__fsLatencies = latencies;

// Subscribes to the live events from `path`; `after` is the sequence number to start after (nothing is
// missed between a request that starts something and the subscription). A lost or ended stream is
// reopened after the last event received, with a backoff (1 s, doubling, 15 s at most); `onState`
// hears of each loss ({ up: false, retryInMs }) and recovery ({ up: true }); `check()`, when given,
// runs before each reopening and stops the retries by returning false. Returns { close() }.
export function subscribe(onEvent, after, { path = '/api/events', onState = () => {}, check = null } = {}) {
  let last = after, source = null, delay = 1000, timer = null, stopped = false;
  const open = () => {
    source = new EventSource(last !== undefined ? `${path}?after=${last}` : path);
    source.onopen = () => { delay = 1000; onState({ up: true }); };
    source.onmessage = (m) => {
      const e = JSON.parse(m.data);
      if (e.seq) last = e.seq;
      const nowUs = (performance.timeOrigin + performance.now()) * 1000;
      if (e.ts_us) latencies.push((nowUs - e.ts_us) / 1000);
      onEvent(e);
    };
    source.addEventListener('gap', () => onEvent({ event: 'gap' }));
    source.onerror = () => {
      source.close();
      if (stopped) return;
      const wait = delay;
      delay = Math.min(delay * 2, 15000);
      onState({ up: false, retryInMs: wait });
      timer = setTimeout(async () => {
        if (stopped) return;
        if (check && !(await check())) return;
        if (!stopped) open();
      }, wait);
    };
  };
  open();
  return { close() { stopped = true; clearTimeout(timer); source?.close(); } };
}

export function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === 'class') e.className = v;
    else if (k.startsWith('on')) e.addEventListener(k.slice(2), v);
    else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  return e;
}

// A three.js view in `container`: load(url) shows a .glb framed from the side its surface faces.
export class GlbViewer {
  constructor(container, { background = 0xf0f0f3 } = {}) {
    this.container = container;
    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(1);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(background);
    this.camera = new THREE.PerspectiveCamera(30, 1, 0.001, 100);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x444455, 1.2));
    const key = new THREE.DirectionalLight(0xffffff, 1.5);
    this.camera.add(key);
    key.position.set(0.3, 0.5, 1);
    this.scene.add(this.camera);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    // Rendered on demand (a change of view or model) or every frame while an animation plays: a
    // kiosk's or console's CPU serves the station too.
    this.controls.addEventListener('change', () => this.invalidate());
    this.dirty = true;
    this.clock = new THREE.Clock();
    this.mixer = null;
    this.model = null;
    container.append(this.renderer.domElement);
    new ResizeObserver(() => this.resize()).observe(container);
    this.resize();
    this.renderer.setAnimationLoop(() => this.frame());
  }
  resize() {
    const w = this.container.clientWidth || 320, h = this.container.clientHeight || 240;
    this.renderer.setSize(w, h);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.invalidate();
  }
  invalidate() { this.dirty = true; }
  frame() {
    const dt = this.clock.getDelta();
    if (this.mixer) { this.mixer.update(dt); this.dirty = true; }
    if (!this.dirty) return;
    this.dirty = false;
    this.renderer.render(this.scene, this.camera);
    this.rendered = (this.rendered || 0) + 1;
  }
  async load(url) {
    const gltf = await new GLTFLoader().loadAsync(url);
    if (this.model) this.scene.remove(this.model);
    this.model = gltf.scene;
    this.scene.add(this.model);
    this.mesh = null;
    this.model.traverse((o) => { if (o.isMesh && !this.mesh) this.mesh = o; });
    if (this.mesh && !this.mesh.material.map) this.mesh.material = new THREE.MeshStandardMaterial({ color: 0xd0a890, roughness: 0.7 });
    if (this.mesh) this.mesh.material.side = THREE.DoubleSide;
    this.frameModel();
    this.mixer = null;
    this.clips = gltf.animations;
    return gltf;
  }
  play() {
    if (!this.clips?.length) return;
    this.mixer = new THREE.AnimationMixer(this.model);
    this.mixer.clipAction(this.clips[0]).play();
  }
  frameModel() {
    const box = new THREE.Box3().setFromObject(this.model);
    const centre = box.getCenter(new THREE.Vector3());
    const size = box.getSize(new THREE.Vector3()).length();
    // The side the surface faces: the mean of its vertex normals.
    const dir = new THREE.Vector3(0, 0, 1);
    const g = this.mesh?.geometry;
    if (g) {
      if (!g.attributes.normal) g.computeVertexNormals();
      const n = g.attributes.normal, sum = new THREE.Vector3();
      for (let i = 0; i < n.count; i += 7) sum.add(new THREE.Vector3(n.getX(i), n.getY(i), n.getZ(i)));
      if (sum.length() > 0) dir.copy(sum.normalize());
    }
    this.camera.position.copy(centre).addScaledVector(dir, size * 1.6);
    // Up: the direction of the face's +y where the face looks along z, else +z.
    this.camera.up.set(0, Math.abs(dir.y) > 0.9 ? 0 : (this.flipUp ? -1 : 1), Math.abs(dir.y) > 0.9 ? 1 : 0);
    this.camera.near = size / 100;
    this.camera.far = size * 20;
    this.camera.updateProjectionMatrix();
    this.controls.target.copy(centre);
    this.controls.update();
    this.invalidate();
  }
}
