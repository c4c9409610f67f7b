#!/usr/bin/env bash
# it_web_exit: a slow WebSocket client that sends images back all along
# (tests/web_slow_client.py: 20 KB/s, an 8 KiB receive buffer, a 160x90
# image every 50 ms, as a browser on a loaded machine) gets every frame of
# a replay of Ges01 and the close frame when `serve --exit-at-end` stops.
# It lost 116 of the 154 before: the server closed the WebSocket with the
# client's images unread, the kernel reset the connection and dropped
# what the client had not received yet (docs/web.md).
set -uo pipefail
. "$(dirname "$0")/live_lib.sh"
. "$(dirname "$0")/web_lib.sh"

rows=$(grep -c . "$take")
web_serve "$live_dir/e" --source "replay:$take" --wait-clients 1 --exit-at-end || live_finish
port=$(grep -o 'http://127.0.0.1:[0-9]*' "$live_dir/e.log" | head -n 1 | sed 's/.*://')
out=$(timeout 120 python3 "$SRC/tests/web_slow_client.py" 127.0.0.1 "$port" 20000)
check $? "the slow client ran"
echo "$out"
wait_pid "$WEB_PID" 60
check $? "the server stopped at the take's end"
grep -E "client [0-9]+ .*(sent|left)" "$live_dir/e.log"
python3 - "$out" "$rows" <<'PY'
import json, sys
r, rows = json.loads(sys.argv[1]), int(sys.argv[2])
ok = r["frames"] == rows and r["gaps"] == 0 and r["first"] == 0 and r["last"] == rows - 1 and r["closed"]
print(("ok   " if ok else "FAIL ") + "every frame (%d of %d, sequences %s..%s, %d gaps), then the close frame (%s)"
      % (r["frames"], rows, r["first"], r["last"], r["gaps"], r["end"]))
sys.exit(not ok)
PY
check $? "a slow client gets the whole stream at the server's exit"
live_finish
