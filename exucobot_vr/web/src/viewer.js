// exuCobot's headset view: the mirrored simulation from vr_sync's WebSocket, drawn with
// three.js on the desktop (the Exudyn window's camera) or in an immersive WebXR session.
import * as THREE from "three";
import { desktopCamera, setAspect } from "./desktop_camera.js";
import { buildItems, setPose } from "./scene_build.js";
import { Stream } from "./stream.js";

const canvas = document.getElementById("view");
const statusLine = document.getElementById("status");
const enterButton = document.getElementById("enter");

const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(1);
renderer.xr.enabled = true;
const world = new THREE.Scene(); // the VR frame (y up) once vr_sync placed the model
world.add(new THREE.HemisphereLight(0xffffff, 0x888888, 2.0));
const sun = new THREE.DirectionalLight(0xffffff, 1.5);
sun.position.set(1, 3, 2);
world.add(sun);
const mbs = new THREE.Group(); // the MBS frame, placed by the frame's world_from_mbs
mbs.matrixAutoUpdate = false;
world.add(mbs);

let view = null;
let camera = null;
let items = {};
let pendingFrame = null;
// the background as vr_sync's Exudyn window shows it (sRGB values)
const srgb = (rgba) => new THREE.Color().setRGB(rgba[0], rgba[1], rgba[2], THREE.SRGBColorSpace);
let liveColour = srgb([1, 1, 1]);
let staleColour = srgb([0.55, 0.55, 0.9]);

// what the tests and the benchmark read (Runtime.evaluate): contracts, not internals
const exposed = {
  state: "connecting", statusText: "connecting", sceneItems: [], framesReceived: 0,
  framesDrawn: 0, lastSeq: -1, lastStep: -1, xr: false,
};
window.exucobotViewer = exposed;

function onScene(msg) {
  for (const group of Object.values(items)) mbs.remove(group);
  items = buildItems(msg.items, mbs);
  view = msg.view;
  liveColour = srgb(view.background_rgba);
  staleColour = srgb(view.stale_background_rgba);
  if (camera) mbs.remove(camera);
  camera = desktopCamera(view, canvas.clientWidth / canvas.clientHeight);
  mbs.add(camera);
  exposed.sceneItems = Object.keys(items);
}

function applyFrame(msg) {
  setPose(mbs.matrix, msg.world_from_mbs);
  for (const [name, pose] of Object.entries(msg.poses)) {
    const group = items[name];
    if (!group) continue;
    group.visible = pose !== null;
    if (pose !== null) setPose(group.matrix, pose);
  }
  mbs.updateMatrixWorld(true);
}

function onStatus(state, text) {
  exposed.state = state;
  exposed.statusText = text;
  document.body.dataset.state = state;
  statusLine.textContent = state === "stale" ? `STALE: ${text}` : text;
}

const scheme = location.protocol === "https:" ? "wss:" : "ws:";
const stream = new Stream(`${scheme}//${location.host}/ws`, {
  scene: onScene,
  frame: (msg) => { pendingFrame = msg; exposed.framesReceived += 1; },
  status: onStatus,
});
stream.connect();

function resize() {
  const width = canvas.clientWidth;
  const height = canvas.clientHeight;
  if (canvas.width !== width || canvas.height !== height) {
    renderer.setSize(width, height, false);
    if (camera && view) setAspect(camera, view, width / height);
  }
}

function draw(timeMs) {
  stream.check(performance.now());
  resize();
  const frame = pendingFrame;
  pendingFrame = null;
  if (frame) applyFrame(frame);
  renderer.setClearColor(exposed.state === "live" ? liveColour : staleColour);
  if (camera) renderer.render(world, camera); // in a WebXR session three.js uses the headset
  if (frame) {
    exposed.framesDrawn += 1;
    exposed.lastSeq = frame.seq;
    exposed.lastStep = frame.step;
    // the frame's draw time on the wall clock: requestAnimationFrame's (or the XR frame's) time
    const shownUnixNs = Math.round((performance.timeOrigin + timeMs) * 1e6);
    stream.send({ type: "shown", seq: frame.seq, stamp_ns: frame.stamp_ns,
      shown_unix_ns: shownUnixNs });
  }
}
renderer.setAnimationLoop(draw);

async function offerImmersive() {
  if (!navigator.xr) return;
  for (const mode of ["immersive-ar", "immersive-vr"]) {
    if (await navigator.xr.isSessionSupported(mode).catch(() => false)) {
      enterButton.textContent = mode === "immersive-ar" ? "Enter AR" : "Enter VR";
      enterButton.style.display = "block";
      enterButton.onclick = async () => {
        const session = await navigator.xr.requestSession(mode,
          { optionalFeatures: ["local-floor", "hand-tracking"] });
        renderer.xr.setReferenceSpaceType("local-floor");
        await renderer.xr.setSession(session);
        exposed.xr = true;
        session.addEventListener("end", () => { exposed.xr = false; });
      };
      return;
    }
  }
}
offerImmersive();
