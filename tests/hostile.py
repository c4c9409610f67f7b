#!/usr/bin/env python3
"""hostile.py - hostile clients of the live protocol for the hardening
tests (it_live_harden.sh, it_live_soak.sh). Loopback only, bounded.

  hostile.py prefix ADDR N DECLARED SECONDS [--hello]   N clients each declaring a
        record of DECLARED bytes (hex or decimal, the raw length word) and
        sending up to 60 MiB of it within SECONDS
  hostile.py idle ADDR N SECONDS          N connections that never say Hello
  hostile.py hello ADDR ROLE SECONDS      one client that sends a Hello and reads
  hostile.py stale-socket PATH            leaves a bound, closed unix socket at PATH
"""
import os, socket, sys, time


def connect(addr):
    if addr.startswith("unix:"):
        s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        s.connect(addr[5:])
    elif addr.startswith("tcp:"):
        host, port = addr[4:].rsplit(":", 1)
        s = socket.create_connection((host or "127.0.0.1", int(port)))
    else:
        raise SystemExit("hostile.py: unix: or tcp: only")
    return s


def varint(v):
    out = bytearray()
    while True:
        b = v & 0x7F
        v >>= 7
        if v:
            out.append(b | 0x80)
        else:
            out.append(b)
            return bytes(out)


def hello(role="hostile", token=""):
    # LiveMessage { Type = Hello (8), Hello = HelloMessage { Version 2, Role, Token } }
    inner = b"\x08" + varint(2)
    if token:
        t = token.encode()
        inner += b"\x1a" + varint(len(t)) + t
    r = role.encode()
    inner += b"\x4a" + varint(len(r)) + r
    msg = b"\x08" + varint(8) + b"\x72" + varint(len(inner)) + inner
    return len(msg).to_bytes(4, "little") + msg


def prefix(addr, n, declared, seconds, with_hello):
    socks = []
    for _ in range(n):
        s = connect(addr)
        s.setblocking(False)
        head = (hello() if with_hello else b"") + declared.to_bytes(4, "little")
        socks.append([s, head, 0])
    chunk = b"\xab" * 65536
    limit = 60 << 20
    until = time.time() + seconds
    sent_total = 0
    while time.time() < until and socks:
        progress = False
        for e in list(socks):
            s, head, sent = e
            try:
                if head:
                    k = s.send(head)
                    e[1] = head[k:]
                elif sent < limit:
                    k = s.send(chunk)
                    e[2] += k
                    sent_total += k
                else:
                    continue
                progress = True
            except BlockingIOError:
                pass
            except OSError:
                socks.remove(e)
                s.close()
        if not progress:
            time.sleep(0.01)
    print("prefix: %d clients, %d bytes sent, %d still open" % (n, sent_total, len(socks)))
    for e in socks:
        e[0].close()


def idle(addr, n, seconds):
    socks, refused = [], 0
    for _ in range(n):
        try:
            socks.append(connect(addr))
        except OSError:
            refused += 1
    time.sleep(seconds)
    closed = 0
    for s in socks:
        s.setblocking(False)
        try:
            while True:
                d = s.recv(65536)
                if not d:
                    closed += 1
                    break
        except BlockingIOError:
            pass
        except OSError:
            closed += 1
        s.close()
    print("idle: %d connected, %d refused, %d closed by the server" % (len(socks), refused, closed))


def stale_socket(path):
    s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    s.bind(path)
    s.close()  # the file stays; nobody listens


def main():
    cmd = sys.argv[1]
    if cmd == "prefix":
        prefix(sys.argv[2], int(sys.argv[3]), int(sys.argv[4], 0), float(sys.argv[5]),
               "--hello" in sys.argv)
    elif cmd == "idle":
        idle(sys.argv[2], int(sys.argv[3]), float(sys.argv[4]))
    elif cmd == "stale-socket":
        stale_socket(sys.argv[2])
    else:
        raise SystemExit(__doc__)


if __name__ == "__main__":
    main()
