// net.js - the page's connection to `reflecta serve --web`: a WebSocket
// (subprotocol "reflecta") carrying the live protocol's records
// (docs/protocol.md), one record a WebSocket message each way: the 4-byte
// little-endian length word (bit 31: a rendered image), then the payload,
// a CommandMessage decoded with protobufjs from proto/protocol.proto.

const IMAGE_BIT = 0x80000000;
export const CT = { Viseme: 0, VoiceCommand: 1, KinectBody: 2, KinectFace: 3, Hello: 8,
  RecordEvent: 9, Control: 10, Playback: 11 };
export const CONTROL = { start: 0, stop: 1, mark: 2, toggle: 3, pause: 4, resume: 5, seek: 6 };

export class Connection extends EventTarget {
  constructor(config, token) {
    super();
    this.config = config;
    this.token = token || '';
    this.state = 'connecting';
    this.ws = null;
    this.type = null;
  }

  async open() {
    let text = '';
    for (let i = 0; i < 3 && !text.startsWith('//'); i++) {
      const r = await fetch('/proto/protocol.proto', { cache: 'no-store' });
      text = r.ok ? await r.text() : '';
    }
    const root = protobuf.parse(text, { keepCase: true }).root;
    this.type = root.lookupType('reflecta.protocol.CommandMessage');
    this.connect();
  }

  connect() {
    const url = `${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}${this.config.ws}`;
    const ws = new WebSocket(url, 'reflecta');
    ws.binaryType = 'arraybuffer';
    this.ws = ws;
    this.setState('connecting');
    ws.onopen = () => {
      this.send({ CommandType: CT.Hello, Hello: { Version: 2, Software: 'reflecta-web 0.1.0',
        Role: 'web', Token: this.token } });
      this.setState('connected');
    };
    ws.onmessage = (ev) => this.receive(ev.data);
    ws.onclose = () => {
      this.setState('disconnected');
      setTimeout(() => this.connect(), 1000);
    };
  }

  setState(s) {
    this.state = s;
    this.dispatchEvent(new CustomEvent('state', { detail: s }));
  }

  receive(buf) {
    const view = new DataView(buf);
    if (buf.byteLength < 4) return;
    const len = view.getUint32(0, true);
    if (len & IMAGE_BIT || len !== buf.byteLength - 4) return;
    let msg;
    try {
      msg = this.type.decode(new Uint8Array(buf, 4, len));
    } catch {
      return;
    }
    this.dispatchEvent(new CustomEvent('message', { detail: msg }));
  }

  send(obj) {
    if (!this.ws || this.ws.readyState !== WebSocket.OPEN) return false;
    const body = this.type.encode(this.type.fromObject(obj)).finish();
    const out = new Uint8Array(4 + body.length);
    new DataView(out.buffer).setUint32(0, body.length, true);
    out.set(body, 4);
    this.ws.send(out);
    return true;
  }

  // A control: start, stop, mark, toggle (recording); pause, resume, seek
  // (a replay; seek to timeUs, the frame time in microseconds).
  control(type, label, timeUs) {
    const c = { Type: CONTROL[type], Label: label || '' };
    if (type === 'seek') c.TimeUs = Math.round(timeUs);
    return this.send({ CommandType: CT.Control, Control: c });
  }

  // Bytes the browser has not sent yet (images wait while this is high).
  backlog() {
    return this.ws ? this.ws.bufferedAmount : 0;
  }

  // A record for one rendered image of width x height RGBA pixels: its
  // length word and 32-byte RFPX header; the pixels go at offset 36.
  imageRecord(width, height) {
    const n = 32 + width * height * 4;
    const out = new Uint8Array(4 + n);
    const v = new DataView(out.buffer);
    v.setUint32(0, (n | IMAGE_BIT) >>> 0, true);
    v.setUint32(4, 0x58504652, true);
    v.setUint16(8, 32, true);
    v.setUint16(10, 2, true); // RGBA8
    v.setUint32(12, width, true);
    v.setUint32(16, height, true);
    return out;
  }

  // Sends an image record (imageRecord) with its sequence and the frame
  // time it shows (microseconds).
  sendImage(record, seq, timeUs) {
    if (!this.ws || this.ws.readyState !== WebSocket.OPEN) return false;
    const v = new DataView(record.buffer);
    v.setBigUint64(20, BigInt(seq), true);
    v.setBigInt64(28, BigInt(Math.round(timeUs)), true);
    this.ws.send(record);
    return true;
  }
}
