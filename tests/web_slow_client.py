#!/usr/bin/env python3
"""web_slow_client.py HOST PORT RATE - a WebSocket client of `serve --web`
that reads slowly (RATE bytes a second, a small receive buffer) and sends
small images back all along, as a browser on a loaded machine does: it
says Hello, counts the frames of the
stream (their Sequence), and prints one JSON line when the server closes
the WebSocket: frames, the first and last sequence, gaps, whether a close
frame came. The WebSocket and protobuf framing are done by hand (RFC 6455;
the CommandMessage's top-level fields only) to depend on nothing."""
import base64, json, os, socket, struct, sys, time

host, port, rate = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
s = socket.socket()
s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8192)
s.connect((host, port))
key = base64.b64encode(os.urandom(16)).decode()
s.sendall(("GET /ws HTTP/1.1\r\nHost: %s:%d\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
           "Sec-WebSocket-Key: %s\r\nSec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: reflecta\r\n\r\n"
           % (host, port, key)).encode())
buf = b""
while b"\r\n\r\n" not in buf:
    d = s.recv(4096)
    if not d:
        sys.exit("no upgrade")
    buf += d
head, buf = buf.split(b"\r\n\r\n", 1)
if b" 101 " not in head.split(b"\r\n")[0]:
    sys.exit("refused: %r" % head[:80])

def send_record(payload, image=False):
    rec = struct.pack("<I", len(payload) | (0x80000000 if image else 0)) + payload
    mask = os.urandom(4)
    if len(rec) < 126:
        hdr = bytes([0x82, 0x80 | len(rec)])
    elif len(rec) < 65536:
        hdr = bytes([0x82, 0xFE]) + struct.pack(">H", len(rec))
    else:
        hdr = bytes([0x82, 0xFF]) + struct.pack(">Q", len(rec))
    body = (int.from_bytes(rec, "little") ^ int.from_bytes((mask * (len(rec) // 4 + 1))[:len(rec)], "little"))
    s.sendall(hdr + mask + body.to_bytes(len(rec), "little"))

role = b"slow-test"
hello = b"\x08\x02" + b"\x4a" + bytes([len(role)]) + role  # Version 2, Role
send_record(b"\x08\x08" + b"\x72" + bytes([len(hello)]) + hello)  # CommandType Hello, Hello

def varint(b, i):
    v = shift = 0
    while True:
        c = b[i]; i += 1
        v |= (c & 0x7F) << shift; shift += 7
        if not c & 0x80:
            return v, i

def fields(b):
    i, out = 0, {}
    while i < len(b):
        tag, i = varint(b, i)
        f, wt = tag >> 3, tag & 7
        if wt == 0:
            v, i = varint(b, i)
        elif wt == 1:
            v, i = b[i:i + 8], i + 8
        elif wt == 2:
            n, i = varint(b, i); v, i = b[i:i + n], i + n
        elif wt == 5:
            v, i = b[i:i + 4], i + 4
        else:
            break
        out.setdefault(f, v)
    return out

# Images back while it reads, as a page does: W x H RGBA8 every 50 ms.
W, H = 160, 90
image_no = 0
def send_image():
    global image_no
    hdr = struct.pack("<IHHIIQq", 0x58504652, 32, 2, W, H, image_no, 0)
    image_no += 1
    try:
        send_record(hdr + bytes(W * H * 4), image=True)
    except OSError:
        pass

frames, seqs, closed, end = 0, [], False, "close frame"
chunk = max(1, int(rate / 20))
while True:
    while True:  # whole WebSocket frames in buf
        if len(buf) < 2:
            break
        op, n, i = buf[0] & 0x0F, buf[1] & 0x7F, 2
        if n == 126:
            if len(buf) < 4: break
            n, i = struct.unpack(">H", buf[2:4])[0], 4
        elif n == 127:
            if len(buf) < 10: break
            n, i = struct.unpack(">Q", buf[2:10])[0], 10
        if len(buf) < i + n:
            break
        payload, buf = buf[i:i + n], buf[i + n:]
        if op == 8:
            closed = True
        elif op == 2 and len(payload) >= 4:
            f = fields(payload[4:])
            if 13 in f or 9 in f:  # FrameFlags or Bodies: a frame
                frames += 1
                seqs.append(f.get(10, 0))
    if closed:
        break
    try:
        d = s.recv(chunk)
    except OSError as e:
        end = e.strerror
        break
    if not d:
        end = "end of stream"
        break
    buf += d
    if not closed and image_no < 10000:
        send_image()
    time.sleep(0.05)
gaps = sum(b - a - 1 for a, b in zip(seqs, seqs[1:]) if b > a + 1)
print(json.dumps({"frames": frames, "first": seqs[0] if seqs else None, "last": seqs[-1] if seqs else None,
                  "gaps": gaps, "closed": closed, "end": end}))
