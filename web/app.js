// app.js - the web client of `reflecta serve --web`: poses the avatar from
// the stream, shows the overlay, and sends its canvas back to the server as
// rendered images at the size and rate /config.json asks for (so the
// server's --frames-out and --window show the browser's reflection).
import * as THREE from 'three';
import { Connection, CT } from './net.js';
import { Solver } from './solve.js';
import { Figure, makeMannequin, loadAvatar } from './avatar.js';
import { Overlay } from './overlay.js';
import { rememberAvatar, recallAvatar, forgetAvatar } from './store.js';
import { CameraRig } from './camera.js';
import { Readback, flipContext, flipCamera } from './readback.js';

const config = await (await fetch('/config.json')).json();
const W = config.images.width;
const H = config.images.height;
const token = new URLSearchParams(location.hash.slice(1)).get('token') || '';
// ?readback=sync: the old way of reading the canvas back (bench/web compares).
const readMode = new URLSearchParams(location.search).get('readback') === 'sync' ? 'sync' : 'async';

// ---- the scene ----
// Async readback draws upside down (readback.js); the page shows it flipped back.
const canvas = document.getElementById('view');
const glAttributes = { alpha: false, depth: true, stencil: false, antialias: false,
  premultipliedAlpha: true, preserveDrawingBuffer: false, powerPreference: 'default' };
const context = readMode === 'async' ? flipContext(canvas, glAttributes) : canvas.getContext('webgl2', glAttributes);
if (readMode === 'async') canvas.classList.add('flipped');
const renderer = new THREE.WebGLRenderer({ canvas, context, antialias: false, alpha: false });
renderer.setPixelRatio(1);
renderer.setSize(W, H, false);
renderer.outputColorSpace = THREE.SRGBColorSpace;
const scene = new THREE.Scene();
scene.background = new THREE.Color(0x20242c);
scene.add(new THREE.HemisphereLight(0xffffff, 0x404050, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 1.6);
sun.position.set(1, 3, 2);
scene.add(sun);
const floor = new THREE.Mesh(new THREE.CircleGeometry(1.5, 48),
  new THREE.MeshStandardMaterial({ color: 0x2c323c, roughness: 1 }));
floor.rotation.x = -Math.PI / 2;
scene.add(floor);
const camera = new THREE.PerspectiveCamera(40, W / H, 0.05, 50);
if (readMode === 'async') flipCamera(camera);
const cameraRig = new CameraRig(camera);

// ---- the stream ----
const conn = new Connection(config, token);
let solver = new Solver([]);
let faceChannels = [];
let figure = null;
let avatar = null;
const state = {
  frames: 0, lastSeq: -1, gaps: 0, frameTimeUs: 0, shownTimeUs: 0, sendMonoNs: 0, joints: null,
  images: 0, recording: false, recordText: '', source: '', fpsIn: 0, fpsOut: 0, lagMs: 0,
  pending: null, weights: null, playback: null,
};
let bestOffset = Infinity; // receive time minus SendMonoNs, its least value
let solverFps = 30; // the stream's nominal rate (its Hello)

function show(av) {
  if (avatar) scene.remove(avatar.scene);
  avatar = av;
  scene.add(av.scene);
  figure = new Figure(av, faceChannels);
  overlay.setAvatar(av.name);
}

function onMessage(m) {
  const type = m.CommandType || 0;
  if (type === CT.Hello && m.Hello) {
    solver = new Solver(m.Hello.JointNames || []);
    faceChannels = m.Hello.FaceChannels || [];
    if (figure) figure.face.setChannels(faceChannels);
    state.source = m.Hello.Source || '';
    solverFps = m.Hello.NominalFps || 30;
    overlay.update(state);
    return;
  }
  if (type === CT.RecordEvent && m.Record) {
    const r = m.Record;
    const kind = r.Type || 0;
    state.recording = kind === 0 || kind === 2 ? true : kind === 1 || kind === 3 ? false : state.recording;
    state.recordText = ['recording', 'stopped', 'mark', 'failed'][kind] + (r.Path ? ` ${r.Path}` : '') +
      (r.Text ? `: ${r.Text}` : '');
    overlay.update(state);
    return;
  }
  if (type === CT.Playback && m.Playback) {
    const p = m.Playback;
    // The take's time of a frame: its TimeUs less the offset (a seek or a
    // loop moves the take's time; the stream's only goes forward).
    state.playback = { paused: !!p.Paused, t: Number(p.TimeUs || 0), start: Number(p.StartUs || 0),
      duration: Number(p.DurationUs || 0), period: 1e6 / (solverFps || 30),
      offset: Number(p.StreamUs || 0) - Number(p.TimeUs || 0) };
    overlay.setPlayback(state.playback);
    return;
  }
  if (type === CT.Viseme) {
    if (figure) figure.face.viseme(m.Viseme || 0, performance.now());
    return;
  }
  if (type === CT.VoiceCommand && m.VoiceCommand) {
    cameraRig.word(m.VoiceCommand);
    return;
  }
  if (m.FrameFlags === undefined && !m.Bodies) return;
  const seq = Number(m.Sequence || 0);
  if (state.lastSeq >= 0 && seq > state.lastSeq + 1) state.gaps += seq - state.lastSeq - 1;
  state.lastSeq = seq;
  state.frames++;
  state.frameTimeUs = Number(m.TimeUs || 0);
  if (state.playback) overlay.position(state.frameTimeUs);
  const send = Number(m.SendMonoNs || 0) / 1e6;
  const off = performance.now() - send;
  bestOffset = Math.min(bestOffset, off);
  state.lagMs = off - bestOffset;
  const bodies = m.Bodies || [];
  const body = bodies.find((b) => (b.BodyState || 0) > 0) || bodies[0];
  if (body && body.SkeletonTransforms) {
    state.joints = body.SkeletonTransforms.map((t, i) => {
      const st = body.JointStates ? body.JointStates[i] & 3 : 2;
      const p = t.Position;
      return st > 0 && p ? new THREE.Vector3(p.X || 0, p.Y || 0, p.Z || 0) : null;
    });
  }
  if (m.KinectFace && m.KinectFace.ExpressionWeights) state.weights = m.KinectFace.ExpressionWeights;
  state.pending = state.frameTimeUs;
}

conn.addEventListener('message', (e) => onMessage(e.detail));
conn.addEventListener('state', (e) => overlay.setConnection(e.detail));

// ---- the overlay and the avatar choice ----
const overlay = new Overlay({
  control: (what) => conn.control(what, what === 'mark' ? 'web' : ''),
  seek: (tUs) => conn.control('seek', '', tUs),
  pick: async (file) => {
    const buf = await file.arrayBuffer();
    try {
      const av = await loadAvatar(buf, file.name);
      await rememberAvatar(file.name, buf); // before it shows: a reload finds it
      show(av);
    } catch (err) {
      overlay.error(`${file.name}: ${err.message}`);
    }
  },
  mannequin: async () => {
    show(makeMannequin());
    await forgetAvatar();
  },
});

async function firstAvatar() {
  const q = new URLSearchParams(location.search).get('avatar');
  try {
    if (q && q !== 'mannequin') {
      const buf = await (await fetch(q)).arrayBuffer();
      return await loadAvatar(buf, q.split('/').pop());
    }
    if (!q) {
      const saved = await recallAvatar();
      if (saved) return await loadAvatar(saved.buffer, saved.name);
    }
  } catch (err) {
    overlay.error(`avatar: ${err.message}`);
  }
  return makeMannequin();
}
show(await firstAvatar());

// ---- render, and the images back ----
const period = 1000 / config.images.fps;
const record = conn.imageRecord(W, H);
const readback = new Readback(renderer.getContext(), W, H, record, readMode);
let lastRender = performance.now();
let nextImage = 0;
let outCount = 0;
let fpsWindow = { t: performance.now(), frames: 0, images: 0 };

// Where a frame's time goes (ms, summed; n images): pose and render (the
// draw calls), read (readPixels, and fetching the pixels once ready), send
// (the WebSocket's copy), wait (render to pixels fetched, async only).
// fetch: getBufferSubData once the fence is done (async only); ticks drawn.
const prof = { pose: 0, render: 0, read: 0, fetch: 0, send: 0, wait: 0, ticks: 0, n: 0, mode: readMode };
function sendImage(timeUs) {
  const t0 = performance.now();
  const ok = conn.sendImage(record, outCount, timeUs);
  if (window.reflecta.probe) window.reflecta.probe(record.subarray(36), W, H, timeUs);
  prof.send += performance.now() - t0;
  prof.n++;
  if (ok) {
    outCount++;
    state.images = outCount;
    fpsWindow.images++;
  }
}

function tick() {
  requestAnimationFrame(tick);
  const now = performance.now();
  // A read the GPU has finished goes out first.
  const done = readback.collect();
  if (done) {
    const t = performance.now();
    prof.fetch += t - now;
    prof.wait += t - done.at;
    sendImage(done.timeUs);
  }
  const imageDue = now >= nextImage && conn.state === 'connected' && conn.backlog() < 2 * W * H * 4 &&
    readback.free();
  const posed = state.pending !== null && state.joints;
  // Draw for a new frame, the camera or mouth moving, or every 100 ms; and
  // while the server takes images, only when one is due (a draw costs as
  // much as its image in software WebGL: draws between images would slow
  // the images down).
  const changed = posed || now - lastRender >= 100 || cameraRig.moving() || figure.face.moving(now);
  const feeding = conn.state === 'connected' && readMode === 'async';
  if (feeding ? !(imageDue && changed) : !changed && !imageDue) return;
  prof.ticks++;
  const dt = Math.min(0.1, (now - lastRender) / 1000);
  lastRender = now;
  const t0 = performance.now();
  if (posed) {
    const world = solver.solve(state.joints);
    figure.update(world, solver.hips, state.weights, dt, now);
    state.shownTimeUs = state.pending;
    state.shownJoints = state.joints;
    state.pending = null;
    fpsWindow.frames++;
  } else if (figure) {
    figure.update(null, null, state.weights, dt, now);
  }
  cameraRig.update(dt);
  const t1 = performance.now();
  prof.pose += t1 - t0;
  renderer.render(scene, camera);
  prof.render += performance.now() - t1;
  // An image when one is due, unless the socket still holds two.
  if (imageDue) {
    const t2 = performance.now();
    const ready = readback.start(state.shownTimeUs, t2);
    prof.read += performance.now() - t2;
    if (ready) sendImage(state.shownTimeUs);
    nextImage = Math.max(nextImage + period, now - period);
  }
  if (now - fpsWindow.t >= 1000) {
    state.fpsIn = (fpsWindow.frames * 1000) / (now - fpsWindow.t);
    state.fpsOut = (fpsWindow.images * 1000) / (now - fpsWindow.t);
    fpsWindow = { t: now, frames: 0, images: 0 };
    overlay.update(state);
  }
}

// For the tests and the curious: the page's state and scene graph.
window.reflecta = { state, scene, camera, renderer, conn, get avatar() { return avatar; },
  get figure() { return figure; }, solver: () => solver, config, prof };

// The first render compiles the shaders (seconds in software WebGL): done
// before the Hello, so a server holding its source for us (--wait-clients)
// starts when the page can show it.
renderer.render(scene, camera);
renderer.getContext().readPixels(0, 0, 1, 1, renderer.getContext().RGBA,
  renderer.getContext().UNSIGNED_BYTE, new Uint8Array(4));
await conn.open();
requestAnimationFrame(tick);
