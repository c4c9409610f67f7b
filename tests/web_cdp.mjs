// web_cdp.mjs - the page of `reflecta serve --web` in headless Debian
// Chromium (software WebGL: ANGLE on SwiftShader), driven over the DevTools
// protocol itself (--remote-debugging-pipe) with only the Runtime domain on,
// for figures of the page's own cost: playwright-core (it_web_page.mjs)
// turns on the Network domain, so Chromium copies every WebSocket message,
// each image back included, base64-encoded to the driver (measured: 56 ms of
// CPU an image in the browser process and node, more than the page's draw).
//
//   node web_cdp.mjs URL [OPTIONS_JSON]
//
// Prints one JSON line when the server closes the stream or after
// opts.seconds (default 60): the page's frames, gaps, images and its
// profile (window.reflecta.prof), the errors it raised. opts.actions: a
// list of {at: seconds after the first frame, js: expression} run in the
// page (e.g. pause, seek), each answer kept in the result's `actions`.
import { spawn } from 'child_process';
import fs from 'fs';
import os from 'os';
import path from 'path';

const [url, optsText] = process.argv.slice(2);
const opts = optsText ? JSON.parse(optsText) : {};
const seconds = opts.seconds || 60;
const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'rf-cdp-'));
const chrome = spawn(process.env.RF_CHROMIUM || '/usr/bin/chromium', [
  '--headless', '--remote-debugging-pipe', '--no-sandbox', '--no-first-run', '--no-default-browser-check',
  '--use-gl=angle', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
  '--disable-background-timer-throttling', '--disable-renderer-backgrounding',
  '--disable-backgrounding-occluded-windows', '--disable-extensions', '--mute-audio',
  `--user-data-dir=${profile}`, '--window-size=800,480', 'about:blank',
], { stdio: ['ignore', 'ignore', 'pipe', 'pipe', 'pipe'] });
let stderr = '';
chrome.stderr.on('data', (d) => { stderr = (stderr + d).slice(-4000); });

// The pipe: JSON messages, each ended by a NUL byte.
const toChrome = chrome.stdio[3];
const fromChrome = chrome.stdio[4];
let nextId = 1;
const waiting = new Map();
const errors = [];
let rest = Buffer.alloc(0);
fromChrome.on('data', (d) => {
  rest = Buffer.concat([rest, d]);
  for (let i; (i = rest.indexOf(0)) >= 0;) {
    const msg = JSON.parse(rest.subarray(0, i).toString());
    rest = rest.subarray(i + 1);
    if (msg.id && waiting.has(msg.id)) {
      const { resolve, reject } = waiting.get(msg.id);
      waiting.delete(msg.id);
      if (msg.error) reject(new Error(`${msg.error.message}`));
      else resolve(msg.result);
    } else if (msg.method === 'Runtime.exceptionThrown') {
      const d = msg.params.exceptionDetails;
      errors.push((d.exception && d.exception.description) || d.text);
    } else if (msg.method === 'Runtime.consoleAPICalled' && msg.params.type === 'error') {
      errors.push(msg.params.args.map((a) => a.value ?? a.description).join(' '));
    }
  }
});
function send(method, params = {}, sessionId = undefined) {
  const id = nextId++;
  toChrome.write(JSON.stringify({ id, method, params, sessionId }) + '\0');
  return new Promise((resolve, reject) => waiting.set(id, { resolve, reject }));
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

async function evaluate(session, expression) {
  const r = await send('Runtime.evaluate', { expression, awaitPromise: true, returnByValue: true }, session);
  if (r.exceptionDetails) throw new Error(r.exceptionDetails.exception?.description || r.exceptionDetails.text);
  return r.result.value;
}

let result;
try {
  const { targetInfos } = await send('Target.getTargets');
  const page = targetInfos.find((t) => t.type === 'page');
  const { sessionId } = await send('Target.attachToTarget', { targetId: page.targetId, flatten: true });
  await send('Runtime.enable', {}, sessionId);
  await send('Page.navigate', { url }, sessionId);
  const until = Date.now() + 60000;
  for (;;) {
    let ok = false;
    try {
      ok = await evaluate(sessionId, '!!(window.reflecta && window.reflecta.avatar)');
    } catch { /* the page is still loading */ }
    if (ok) break;
    if (Date.now() > until) throw new Error(`the page did not come up: ${errors.slice(0, 3)}`);
    await sleep(200);
  }
  const actions = opts.actions || [];
  const started = Date.now();
  let firstFrame = 0;
  let closedAt = 0;
  const answers = [];
  let s;
  for (;;) {
    s = await evaluate(sessionId, `(() => { const r = window.reflecta, s = r.state;
      return { frames: s.frames, gaps: s.gaps, lastSeq: s.lastSeq, images: s.images, shownTimeUs: s.shownTimeUs,
        conn: r.conn.state, prof: r.prof }; })()`);
    const now = Date.now();
    if (s.frames > 0 && !firstFrame) firstFrame = now;
    if (firstFrame && s.conn !== 'connected' && !closedAt) closedAt = now;
    while (firstFrame && actions.length && now - firstFrame >= actions[0].at * 1000) {
      const a = actions.shift();
      answers.push({ at: (now - firstFrame) / 1000, js: a.js, value: await evaluate(sessionId, a.js) });
    }
    if ((closedAt && now - closedAt > 300) || now - started > seconds * 1000) break;
    await sleep(opts.poll || 100);
  }
  result = { ...s, actions: answers, errors };
} catch (err) {
  result = { error: err.message, errors, stderr: stderr.slice(-600) };
  process.exitCode = 1;
} finally {
  try {
    await Promise.race([send('Browser.close'), sleep(3000)]);
  } catch { /* gone already */ }
  const running = chrome.exitCode === null && chrome.signalCode === null;
  const gone = running ? new Promise((r) => chrome.once('exit', r)) : Promise.resolve();
  if (running) chrome.kill('SIGKILL');
  await Promise.race([gone, sleep(3000)]);
  for (let i = 0; i < 5; i++) {
    try {
      fs.rmSync(profile, { recursive: true, force: true });
      break;
    } catch { await sleep(200); } // a child of Chromium still writing
  }
}
console.log(JSON.stringify(result));
process.exit();
