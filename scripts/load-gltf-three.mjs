// Loads a .glb with three.js's GLTFLoader (as a web viewer would) and prints what it found as JSON:
// meshes, vertex counts, morph target names and counts, animations and their tracks. Node has no
// image decoder, so the texture is reported from the glTF itself (the loader's image step is skipped).
// Usage: node scripts/load-gltf-three.mjs FILE.glb   (exit 0 loaded, 1 failed, 2 usage, 3 three missing)
import { readFileSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const tools = process.env.FACESTATION_TOOLS || join(here, '..', '.tools');
const file = process.argv[2];
if (!file) {
  console.error('usage: node scripts/load-gltf-three.mjs FILE.glb');
  process.exit(2);
}
let THREE, GLTFLoader;
try {
  const threeDir = join(tools, 'node_modules', 'three');
  THREE = await import(join(threeDir, 'build', 'three.module.js'));
  ({ GLTFLoader } = await import(join(threeDir, 'examples', 'jsm', 'loaders', 'GLTFLoader.js')));
} catch (e) {
  console.error(`three.js is not installed in ${tools}: run scripts/setup (${e.message})`);
  process.exit(3);
}
const bytes = readFileSync(file);
const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
const loader = new GLTFLoader();
// No DOM here: images are not decoded; the texture's presence is read from the file's JSON below.
loader.register((parser) => ({ name: 'facestation_no_images', loadTexture: () => Promise.resolve(null) }));
loader.parse(buffer, '', (gltf) => {
  const meshes = [];
  gltf.scene.traverse((o) => {
    if (!o.isMesh) return;
    const g = o.geometry;
    meshes.push({
      name: o.name,
      vertices: g.attributes.position.count,
      triangles: g.index ? g.index.count / 3 : g.attributes.position.count / 3,
      morph_targets: (g.morphAttributes.position || []).length,
      target_names: Object.keys(o.morphTargetDictionary || {}),
      has_uv: !!g.attributes.uv,
    });
  });
  const animations = gltf.animations.map((a) => ({ name: a.name, duration: a.duration, tracks: a.tracks.length }));
  const json = gltf.parser.json;
  console.log(JSON.stringify({ loaded: true, meshes, animations, textures: (json.textures || []).length }));
  process.exit(0);
}, (error) => {
  console.log(JSON.stringify({ loaded: false, error: String(error && error.message ? error.message : error) }));
  process.exit(1);
});
