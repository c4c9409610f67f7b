// vmc_recv.js - a VMC receiver that is not liblo: npm `osc` on UDP.
//   node vmc_recv.js PORT OUT [SECONDS [IDLE]]
// Prints "ready" once listening on 127.0.0.1:PORT; then writes OUT, one JSON
// line a datagram: {"size": BYTES, "tt": [SECONDS, FRACTION] or null,
// "msgs": [[ADDRESS, ARG...], ...]}. Stops IDLE s (1.5) after the last
// datagram, after SECONDS (30) in all, or at a /reflecta/end message (not
// written: a test sends it once its sender is done, so that every datagram
// before it has been written, however late the machine's load makes them).
"use strict";
const fs = require("fs");
const osc = require("osc");

const [portArg, outPath, secondsArg, idleArg] = process.argv.slice(2);
const idleMs = 1000 * parseFloat(idleArg || "1.5");
const out = fs.openSync(outPath, "w");
let sizes = [];
let idle = null;
const port = new osc.UDPPort({localAddress: "127.0.0.1", localPort: parseInt(portArg, 10),
                              metadata: false});
function finish() {
    fs.closeSync(out);
    port.close();
    process.exit(0);
}
port.on("raw", (data) => sizes.push(data.length));
port.on("osc", (packet) => {
    const size = sizes.shift();
    const flat = (p) => (p.packets ? p.packets.flatMap(flat) : [[p.address, ...p.args]]);
    const line = {size: size, tt: packet.timeTag ? packet.timeTag.raw : null, msgs: flat(packet)};
    if (line.msgs.length === 1 && line.msgs[0][0] === "/reflecta/end")
        finish();
    fs.writeSync(out, JSON.stringify(line) + "\n");
    clearTimeout(idle);
    idle = setTimeout(finish, idleMs);
});
port.on("error", (e) => {
    // A malformed datagram is the sender's fault: record it, go on.
    fs.writeSync(out, JSON.stringify({error: String(e.message || e)}) + "\n");
});
port.on("ready", () => console.log("ready"));
setTimeout(finish, 1000 * parseFloat(secondsArg || "30"));
port.open();
