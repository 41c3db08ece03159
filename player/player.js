// Plays an STGT glTF export (`host-tools sign --text BERLIN --gltf berlin.glb`) on a loop, full
// screen, framed on the signer's upper body (crown to chest, where the hands sign) for whatever
// shape the screen has: portrait or landscape. `?src=FILE.glb` picks the file (default berlin.glb).
// `window.stgtPlayer` reports progress for tests: { state: 'loading' | 'playing' | 'error', ... }.
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';

const status = document.getElementById('status');
const report = (fields) => {
  window.stgtPlayer = { ...(window.stgtPlayer ?? {}), ...fields };
};
report({ state: 'loading' });

const src = new URLSearchParams(location.search).get('src') ?? 'berlin.glb';
const renderer = new THREE.WebGLRenderer({ antialias: true });
renderer.setPixelRatio(Math.min(window.devicePixelRatio, 2));
renderer.outputColorSpace = THREE.SRGBColorSpace;
document.body.prepend(renderer.domElement);

const scene = new THREE.Scene();
scene.background = new THREE.Color('#181a20');
scene.add(new THREE.HemisphereLight(0xffffff, 0x404050, 1.6));
const key = new THREE.DirectionalLight(0xffffff, 2.2);
// Key light from the upper front left of the viewer, as the device raster lights the avatar.
key.position.set(-0.35, 0.45, 1.0);
scene.add(key);
const camera = new THREE.PerspectiveCamera(25, 1, 0.05, 50);

let mixer = null;
let frame = null; // { center, width, height } of the region to show, metres
const clock = new THREE.Clock();

// Fits the camera so the framed region fills the screen's limiting side (glTF is y up, the
// signer faces +z).
function fit() {
  const w = window.innerWidth;
  const h = window.innerHeight;
  renderer.setSize(w, h, false);
  camera.aspect = w / h;
  if (frame) {
    const halfV = THREE.MathUtils.degToRad(camera.fov / 2);
    const needH = frame.height / 2 / Math.tan(halfV);
    const needW = frame.width / 2 / (Math.tan(halfV) * camera.aspect);
    const d = 1.08 * Math.max(needH, needW);
    // A tall screen shows more than the region's height: keep the crown near the top and give
    // the extra room to the body below (where the hands travel), not to empty space overhead.
    const seen = 2 * d * Math.tan(halfV);
    const y = frame.center.y + frame.height / 2 + 0.04 * frame.height - seen / 2;
    camera.position.set(frame.center.x, y, frame.center.z + d);
    camera.lookAt(frame.center.x, y, frame.center.z);
  }
  camera.updateProjectionMatrix();
}
window.addEventListener('resize', fit);

new GLTFLoader().load(
  src,
  (gltf) => {
    scene.add(gltf.scene);
    // Upper-body framing from the rest pose: the top 40 % of the figure's height, its
    // shoulders' width plus room for the hands either side.
    const box = new THREE.Box3().setFromObject(gltf.scene, true);
    const size = box.getSize(new THREE.Vector3());
    const top = box.max.y;
    const height = 0.4 * size.y;
    const center = new THREE.Vector3((box.min.x + box.max.x) / 2, top - height / 2, (box.min.z + box.max.z) / 2);
    frame = { center, width: Math.min(size.x, 0.45 * size.y), height };
    fit();
    mixer = new THREE.AnimationMixer(gltf.scene);
    const clip = gltf.animations[0];
    if (clip) mixer.clipAction(clip).setLoop(THREE.LoopRepeat, Infinity).play();
    status.remove();
    report({ state: 'playing', duration: clip ? clip.duration : 0, tracks: clip ? clip.tracks.length : 0 });
  },
  undefined,
  (err) => {
    status.textContent = `${src}: ${err.message ?? err}`;
    report({ state: 'error', error: String(err.message ?? err) });
  },
);

renderer.setAnimationLoop(() => {
  if (mixer) mixer.update(clock.getDelta());
  renderer.render(scene, camera);
  if (mixer) report({ time: mixer.time, frames: (window.stgtPlayer.frames ?? 0) + 1 });
});
fit();
