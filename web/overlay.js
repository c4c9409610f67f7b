// overlay.js - the page's small overlay: connection state, frames in and
// images out per second, the lag, the recording state, the start / stop /
// mark buttons (the same controls as the server's keys r, s, m; they need
// the token, in the page's address as #token=...), and the avatar choice
// (a file picked or dropped onto the page; the mannequin); for a replay
// source, play / pause and a scrub bar over the take (pause, resume and
// seek controls, which need the token too).
export class Overlay {
  constructor(actions) {
    this.el = document.getElementById('overlay');
    this.status = document.getElementById('status');
    this.rec = document.getElementById('rec');
    this.err = document.getElementById('error');
    this.av = document.getElementById('avatar-name');
    for (const what of ['start', 'stop', 'mark']) {
      document.getElementById(what).addEventListener('click', () => actions.control(what));
    }
    const input = document.getElementById('file');
    input.addEventListener('change', () => input.files[0] && actions.pick(input.files[0]));
    document.getElementById('mannequin').addEventListener('click', () => actions.mannequin());
    this.play = document.getElementById('play');
    this.playpause = document.getElementById('playpause');
    this.scrub = document.getElementById('scrub');
    this.playtime = document.getElementById('playtime');
    this.playback = null;
    this.scrubbing = false;
    this.playpause.addEventListener('click', () => {
      if (this.playback) actions.control(this.playback.paused ? 'resume' : 'pause');
    });
    // While the bar is dragged, each move seeks (the server shows the frame
    // there, paused or not); the position shown follows the frames again after.
    this.scrub.addEventListener('pointerdown', () => { this.scrubbing = true; });
    this.scrub.addEventListener('change', () => { this.scrubbing = false; });
    this.scrub.addEventListener('input', () => {
      if (this.playback) actions.seek(this.playback.start + Number(this.scrub.value) * 1e6);
    });
    document.body.addEventListener('dragover', (e) => e.preventDefault());
    document.body.addEventListener('drop', (e) => {
      e.preventDefault();
      const f = e.dataTransfer && e.dataTransfer.files[0];
      if (f) actions.pick(f);
    });
    this.connection = 'connecting';
  }

  setConnection(s) {
    this.connection = s;
    this.el.dataset.connection = s;
    this.status.textContent = s;
  }

  // The server's play state: {paused, start, duration, t, offset, period}
  // (microseconds; take time = frame time - offset, plus laps of a loop).
  setPlayback(p) {
    this.playback = p;
    this.play.hidden = false;
    this.playpause.textContent = p.paused ? 'play' : 'pause';
    this.scrub.max = String(p.duration / 1e6);
    this.position(p.t + p.offset);
  }

  // The position shown: a frame time (microseconds).
  position(tUs) {
    const p = this.playback;
    if (!p) return;
    let at = (tUs - p.offset - p.start) / 1e6;
    const d = p.duration / 1e6;
    if (at > d && p.period) at %= d + p.period / 1e6; // a looping replay
    if (!this.scrubbing) this.scrub.value = String(Math.max(0, Math.min(d, at)));
    this.playtime.textContent = `${Math.max(0, at).toFixed(2)} / ${d.toFixed(2)} s`;
  }

  setAvatar(name) {
    this.av.textContent = name;
  }

  error(text) {
    this.err.textContent = text;
  }

  update(s) {
    this.status.textContent = `${this.connection} · ${s.source || 'no source'} · ` +
      `${s.fpsIn.toFixed(1)} frames/s in · ${s.fpsOut.toFixed(1)} images/s out · ` +
      `lag ${s.lagMs.toFixed(0)} ms · t ${(s.frameTimeUs / 1e6).toFixed(2)} s` +
      (s.gaps ? ` · ${s.gaps} frames dropped` : '');
    this.rec.textContent = s.recordText || 'not recording';
    this.rec.className = s.recording ? 'on' : '';
  }
}
