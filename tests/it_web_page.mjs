// it_web_page.mjs - the browser side of it_web*.sh: headless Debian
// Chromium (software WebGL: ANGLE on SwiftShader) driven by playwright-core
// from web/node_modules, on a page of `reflecta serve --web`.
//
//   node it_web_page.mjs URL MODE [OPTIONS_JSON]
//
// Modes print one JSON line of what the page showed; the shell test checks it:
//   arm      the top of the figure in every image the page sent back, with
//            the frame time it shows (the mannequin's raised arm)
//   hands    the avatar's hand and shoulder bones, read back from the scene
//            graph, with the capture's joints of the frame shown
//   mouth    how open the avatar's mouth is in each frame drawn, and when
//            each viseme came (page clock, seconds); with opts.quiet the
//            page is left that many seconds after the last viseme
// In hands mode, opts.cover ends the page once its samples span that many
// seconds of frame time (a whole take) and number 20 or more.
// opts.busyMs makes the page as slow as on a loaded machine: its main
// thread is kept busy that long every busyMs + 40 ms (a few frames a
// second; what comes over the socket meanwhile arrives in bursts).
//   watch    the frames received (sequence numbers, gaps)
// The page is left when the server closes the stream (--exit-at-end), when
// opts.until frames have come, or after opts.seconds.
import { createRequire } from 'module';
import path from 'path';
import { fileURLToPath } from 'url';

const here = path.dirname(fileURLToPath(import.meta.url));
const require = createRequire(path.join(here, '..', 'web', 'package.json'));
const { chromium } = require('playwright-core');

const [url, mode, optsText] = process.argv.slice(2);
const opts = optsText ? JSON.parse(optsText) : {};
const seconds = opts.seconds || 60;

const browser = await chromium.launch({
  executablePath: process.env.RF_CHROMIUM || '/usr/bin/chromium',
  args: ['--no-sandbox', '--use-gl=angle', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
    '--disable-background-timer-throttling', '--disable-renderer-backgrounding'],
});
async function runPage(context) {
  const errors = [];
  const page = await context.newPage();
  page.on('pageerror', (e) => errors.push(e.message));
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  if (opts.avatarFile) {
    // The avatar as a user picks it: the file input (remembered for reloads).
    await page.goto(url);
    await page.waitForFunction(() => window.reflecta && window.reflecta.avatar, null, { timeout: 60000 });
    await page.setInputFiles('#file', opts.avatarFile);
    await page.waitForFunction((n) => window.reflecta.avatar.name === n,
      path.basename(opts.avatarFile), { timeout: 60000 });
    if (opts.reload) {
      await page.reload();
      await page.waitForFunction(() => window.reflecta && window.reflecta.avatar, null, { timeout: 60000 });
    }
  } else {
    await page.goto(url);
    await page.waitForFunction(() => window.reflecta && window.reflecta.avatar, null, { timeout: 60000 });
  }
  const result = await page.evaluate(async ({ mode, seconds, until, quiet, busyMs, cover }) => {
    const r = window.reflecta;
    const out = { mode, avatar: r.avatar.name, kind: r.avatar.kind, samples: [] };
    const started = performance.now();
    let seenFrames = false;
    let closedAt = 0;
    if (mode === 'arm') {
      // Topmost row with figure-coloured pixels (the mannequin is light on a
      // dark stage), per image sent back.
      r.probe = (px, w, h, tUs) => {
        let top = -1;
        for (let y = 0; y < h && top < 0; y++) {
          let n = 0;
          for (let x = 0; x < w; x++) {
            const i = (y * w + x) * 4;
            if (px[i] > 120 && px[i + 1] > 105 && px[i + 2] > 85) n++;
          }
          if (n >= 3) top = y;
        }
        out.samples.push({ t: tUs / 1e6, top });
      };
    }
    const ids = ['LeftHand', 'RightHand', 'LeftUpperArm', 'RightUpperArm', 'LeftLowerArm', 'RightLowerArm'];
    const kin = { LeftHand: 7, RightHand: 11, LeftUpperArm: 4, RightUpperArm: 8, LeftLowerArm: 5, RightLowerArm: 9,
      LeftWrist: 6, RightWrist: 10 };
    let lastT = -1;
    if (busyMs) {
      setInterval(() => {
        const end = performance.now() + busyMs;
        while (performance.now() < end);
      }, busyMs + 40);
    }
    if (mode === 'mouth') {
      // Every frame drawn and every viseme, as the face sees them.
      const face = r.figure.face;
      const update = face.update.bind(face);
      const viseme = face.viseme.bind(face);
      out.visemes = [];
      face.update = (w, nowMs) => {
        update(w, nowMs);
        out.samples.push({ t: (nowMs - started) / 1e3, open: face.openness() });
      };
      face.viseme = (id, nowMs) => {
        viseme(id, nowMs);
        out.visemes.push({ t: (nowMs - started) / 1e3, id });
      };
    }
    await new Promise((resolve) => {
      const step = () => {
        const s = r.state;
        if (s.frames > 0) seenFrames = true;
        if (seenFrames && r.conn.state !== 'connected' && !closedAt) closedAt = performance.now();
        if (mode === 'hands' && s.shownJoints && s.shownTimeUs !== lastT) {
          lastT = s.shownTimeUs;
          const av = r.avatar;
          const bones = {};
          for (const id of ids) {
            const n = av.raw ? av.raw(id) : av.nodes.get(id);
            if (n) { const v = n.getWorldPosition(n.position.clone()); bones[id] = [v.x, v.y, v.z]; }
          }
          const joints = {};
          for (const [k, i] of Object.entries(kin)) {
            const j = s.shownJoints[i];
            if (j) joints[k] = [j.x, j.y, j.z];
          }
          out.samples.push({ t: s.shownTimeUs / 1e6, bones, joints });
        }
        if (mode === 'watch') out.frames = s.frames;
        out.gaps = s.gaps;
        out.lastSeq = s.lastSeq;
        out.frames = s.frames;
        out.images = s.images;
        if (r.prof) out.prof = r.prof;
        const now = performance.now();
        const enough = (until && s.frames >= until && now - (out.doneAt || (out.doneAt = now)) > 300) ||
          (quiet && out.visemes.length && (now - started) / 1e3 - out.visemes[out.visemes.length - 1].t > quiet) ||
          (cover && out.samples.length >= 20 && out.samples[out.samples.length - 1].t - out.samples[0].t >= cover);
        if ((closedAt && now - closedAt > 300) || enough || now - started > seconds * 1000) resolve();
        else setTimeout(step, 30);
      };
      step();
    });
    return out;
  }, { mode, seconds, until: opts.until || 0, quiet: opts.quiet || 0, busyMs: opts.busyMs || 0,
    cover: opts.cover || 0 });
  result.errors = errors;
  return result;
}

try {
  // opts.pages > 1: that many browsers (isolated contexts) on one server.
  const n = opts.pages || 1;
  const contexts = [];
  for (let i = 0; i < n; i++) contexts.push(await browser.newContext({ viewport: { width: 800, height: 480 } }));
  const results = await Promise.all(contexts.map((c) => runPage(c)));
  console.log(JSON.stringify(n === 1 ? results[0] : results));
} finally {
  await browser.close();
}
