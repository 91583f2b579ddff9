// exuCobot's headset view: the mirrored simulation from vr_sync's WebSocket, drawn with
// three.js on the desktop (the Exudyn window's camera) or in an immersive WebXR session.
import * as THREE from "three";
import { desktopCamera, setAspect } from "./desktop_camera.js";
import { buildItems, setPose } from "./scene_build.js";
import { Stream } from "./stream.js";

const canvas = document.getElementById("view");
const statusLine = document.getElementById("status");
const enterButton = document.getElementById("enter");

const renderer = new THREE.WebGLRenderer({
  canvas, antialias: true, alpha: true, preserveDrawingBuffer: true,
});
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
  framesDrawn: 0, lastSeq: -1, lastStep: -1, xr: false, xrMode: null, xrFrames: 0,
  registration: null, registrationSent: null, devicesSent: 0, knobWorld: null,
  handVisible: false,
};
const xrCamera = new THREE.PerspectiveCamera(); // the headset: three.js poses it, not a parent
const DEVICE_PERIOD_MS = 1000 / 30; // registered device poses go to vr_sync at 30 Hz
let lastDevicesMs = -Infinity;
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
  const knob = items.knob; // the end effector, where the user touches to register
  if (knob && knob.visible) {
    const e = new THREE.Matrix4().multiplyMatrices(mbs.matrix, knob.matrix).elements;
    exposed.knobWorld = [e[12], e[13], e[14]];
  } else {
    exposed.knobWorld = null;
  }
  exposed.handVisible = Boolean(items.hand && items.hand.visible); // the tracked hand's model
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
  registration: (msg) => {
    exposed.registration = { accepted: msg.accepted, text: msg.text };
    statusLine.textContent = `${msg.accepted ? "registered" : "registration refused"}: ${msg.text}`;
  },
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

function poseOf(transform) {
  const p = transform.position;
  const q = transform.orientation;
  return { position_m: [p.x, p.y, p.z], orientation_xyzw: [q.x, q.y, q.z, q.w] };
}

function sendDevices(xrFrame, timeMs) {
  if (timeMs - lastDevicesMs < DEVICE_PERIOD_MS) return;
  const space = renderer.xr.getReferenceSpace();
  const poses = {};
  const viewer = xrFrame.getViewerPose(space);
  if (viewer) poses.headset = poseOf(viewer.transform);
  for (const source of xrFrame.session.inputSources) {
    if (!["left", "right"].includes(source.handedness)) continue;
    const kind = source.hand ? "hand" : "controller";
    const pose = xrFrame.getPose(touchSpace(source), space);
    if (pose) poses[`${kind}_${source.handedness}`] = poseOf(pose.transform);
  }
  lastDevicesMs = timeMs;
  exposed.devicesSent += 1;
  stream.send({ type: "devices", poses });
}

// a controller's tip and pointing direction is its target ray; a hand's pose is its palm (grip)
function touchSpace(source) {
  return source.hand && source.gripSpace ? source.gripSpace : source.targetRaySpace;
}

// a controller touches with its tip; a hand pinches the knob between thumb and index tips
function touchPose(frame, source, space) {
  const pose = frame.getPose(touchSpace(source), space);
  if (!pose || !source.hand) return pose ? poseOf(pose.transform) : null;
  const thumb = frame.getJointPose(source.hand.get("thumb-tip"), space);
  const index = frame.getJointPose(source.hand.get("index-finger-tip"), space);
  const touch = poseOf(pose.transform);
  if (thumb && index) {
    const a = thumb.transform.position;
    const b = index.transform.position;
    touch.position_m = [(a.x + b.x) / 2, (a.y + b.y) / 2, (a.z + b.z) / 2];
  }
  return touch;
}

// the trigger (or a pinch) while the controller's tip touches the knob: that pose registers
function onSelectStart(event) {
  const touch = touchPose(event.frame, event.inputSource, renderer.xr.getReferenceSpace());
  if (touch) {
    exposed.registrationSent = touch;
    stream.send({ type: "registration", controller: touch,
      touch: event.inputSource.hand ? "pinch" : "tip" });
  }
}

function draw(timeMs, xrFrame) {
  stream.check(performance.now());
  resize();
  const frame = pendingFrame;
  pendingFrame = null;
  if (frame) applyFrame(frame);
  if (exposed.xrMode === "immersive-ar") {
    renderer.setClearColor(0x000000, 0); // passthrough: the room itself is the background
  } else {
    renderer.setClearColor(exposed.state === "live" ? liveColour : staleColour, 1);
  }
  if (xrFrame) {
    exposed.xrFrames += 1;
    sendDevices(xrFrame, timeMs);
    renderer.render(world, xrCamera); // three.js draws both eyes from the headset's pose
  } else if (camera) {
    renderer.render(world, camera);
  }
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

async function enter(mode) {
  const session = await navigator.xr.requestSession(mode,
    { requiredFeatures: ["local-floor"], optionalFeatures: ["hand-tracking"] });
  renderer.xr.setReferenceSpaceType("local-floor");
  await renderer.xr.setSession(session);
  session.addEventListener("selectstart", onSelectStart);
  session.addEventListener("end", () => { exposed.xr = false; exposed.xrMode = null; });
  exposed.xr = true;
  exposed.xrMode = mode;
}

// immersive-ar (passthrough) where the headset offers it, else immersive-vr
async function offerImmersive() {
  if (!navigator.xr) return;
  for (const mode of ["immersive-ar", "immersive-vr"]) {
    if (await navigator.xr.isSessionSupported(mode).catch(() => false)) {
      enterButton.textContent = mode === "immersive-ar" ? "Enter AR" : "Enter VR";
      enterButton.dataset.mode = mode;
      enterButton.style.display = "block";
      enterButton.onclick = () => enter(mode).catch((error) => {
        statusLine.textContent = `cannot enter ${mode}: ${error}`;
      });
      return;
    }
  }
}
offerImmersive();
