// readback.js - the rendered canvas read back for the images the page sends
// the server, without stalling the render loop (WebGL2, software or not).
//
// The scene is drawn upside down (a flipped projection, the winding flipped
// with it: flipContext), so GL's bottom-up rows are the record's top-down
// ones and the pixels go straight into the image record: no flip pass and
// no copy. readPixels goes into a pixel-pack buffer with a fence after it;
// the buffer is fetched (getBufferSubData, into the record) on a later frame,
// once the fence says the GPU is done, so reading back never waits for the
// rasterizer. Two buffers in turn: one being filled while the other waits.
//
// mode 'sync' is the page's old way, kept for bench/web's side by side:
// readPixels at once, then the rows flipped into the record.

// The context three.js is given: frontFace inverted, since the flipped
// projection turns every triangle's winding around (three.js sets it per
// material and never learns of the flip). gl_FrontFacing stays true for
// front faces, so double-sided materials light as before.
export function flipContext(canvas, attributes) {
  const gl = canvas.getContext('webgl2', attributes);
  if (!gl) throw new Error('WebGL2 is needed');
  const frontFace = gl.frontFace.bind(gl);
  gl.frontFace = (mode) => frontFace(mode === gl.CW ? gl.CCW : gl.CW);
  return gl;
}

// The camera's projection with y negated (row 1 of the matrix), kept so
// whenever three.js or the page recomputes it.
export function flipCamera(camera) {
  const update = camera.updateProjectionMatrix.bind(camera);
  camera.updateProjectionMatrix = () => {
    update();
    const e = camera.projectionMatrix.elements;
    e[1] = -e[1];
    e[5] = -e[5];
    e[9] = -e[9];
    e[13] = -e[13];
    camera.projectionMatrixInverse.copy(camera.projectionMatrix).invert();
  };
  camera.updateProjectionMatrix();
}

export class Readback {
  // gl: the renderer's context; record: the image record (pixels at 36).
  constructor(gl, width, height, record, mode) {
    this.gl = gl;
    this.w = width;
    this.h = height;
    this.record = record;
    this.mode = mode === 'sync' ? 'sync' : 'async';
    this.bytes = width * height * 4;
    this.slots = [];
    if (this.mode === 'async') {
      for (let i = 0; i < 2; i++) {
        const buf = gl.createBuffer();
        gl.bindBuffer(gl.PIXEL_PACK_BUFFER, buf);
        gl.bufferData(gl.PIXEL_PACK_BUFFER, this.bytes, gl.STREAM_READ);
        this.slots.push({ buf, fence: null, timeUs: 0, at: 0 });
      }
      gl.bindBuffer(gl.PIXEL_PACK_BUFFER, null);
    } else {
      this.pixels = new Uint8Array(this.bytes);
    }
    this.next = 0;
  }

  // A slot free for a new read (none: both still wait for the GPU).
  free() {
    return this.mode === 'sync' || this.slots.some((s) => !s.fence);
  }

  // Starts reading the frame just rendered, showing frame time timeUs.
  // Sync mode: the record is filled now, and start returns true.
  start(timeUs, now) {
    const gl = this.gl;
    if (this.mode === 'sync') {
      gl.readPixels(0, 0, this.w, this.h, gl.RGBA, gl.UNSIGNED_BYTE, this.pixels);
      const row = this.w * 4;
      // GL's rows are bottom-up; the record's top-down.
      for (let y = 0; y < this.h; y++) {
        this.record.set(this.pixels.subarray((this.h - 1 - y) * row, (this.h - y) * row), 36 + y * row);
      }
      this.readyTimeUs = timeUs;
      return true;
    }
    const s = this.slots.find((x) => !x.fence);
    if (!s) return false;
    gl.bindBuffer(gl.PIXEL_PACK_BUFFER, s.buf);
    gl.readPixels(0, 0, this.w, this.h, gl.RGBA, gl.UNSIGNED_BYTE, 0);
    gl.bindBuffer(gl.PIXEL_PACK_BUFFER, null);
    s.fence = gl.fenceSync(gl.SYNC_GPU_COMMANDS_COMPLETE, 0);
    s.timeUs = timeUs;
    s.at = now;
    s.order = this.next++;
    gl.flush();
    return false;
  }

  // The oldest read the GPU has finished, fetched into the record: its
  // frame time, or null when none is ready.
  collect() {
    if (this.mode === 'sync') return null;
    const gl = this.gl;
    let s = null;
    for (const x of this.slots) if (x.fence && (!s || x.order < s.order)) s = x;
    if (!s) return null;
    const st = gl.clientWaitSync(s.fence, 0, 0);
    if (st !== gl.ALREADY_SIGNALED && st !== gl.CONDITION_SATISFIED) return null;
    gl.deleteSync(s.fence);
    s.fence = null;
    gl.bindBuffer(gl.PIXEL_PACK_BUFFER, s.buf);
    gl.getBufferSubData(gl.PIXEL_PACK_BUFFER, 0, this.record, 36, this.bytes);
    gl.bindBuffer(gl.PIXEL_PACK_BUFFER, null);
    return { timeUs: s.timeUs, at: s.at };
  }
}
