# cpu.py SERVERPID Y4M - bench/web/run.sh's CPU sampler: until SERVERPID exits, the CPU
# time (/proc) of the server's threads, the Chromium processes by type and the driver (node),
# every 0.25 s, with the .y4m's image count; prints JSON: the images, seconds and fps, and the
# CPU ms an image and % of a core, from 4 s after the first image to the last one.
import os, sys, time, json, re
spid, y4m = int(sys.argv[1]), sys.argv[2]
hz = os.sysconf('SC_CLK_TCK')
FR = 6 + 640 * 360 * 3
def cpu(path):
    try:
        f = open(path).read(); f = f[f.rindex(')')+2:].split()
        return (int(f[11]) + int(f[12])) * 1000 / hz
    except Exception:
        return None
samples = []
while os.path.exists('/proc/%d' % spid):
    cur = {}
    for p in os.listdir('/proc'):
        if not p.isdigit(): continue
        try: cmd = open('/proc/%s/cmdline' % p).read()
        except Exception: continue
        if 'chromium' in cmd and ('--type=' in cmd or 'swiftshader' in cmd):
            m = re.search(r'--type=([a-z-]+)', cmd); t = m.group(1) if m else 'browser'
            if t == 'utility':
                m2 = re.search(r'--utility-sub-type=([a-zA-Z.]+)', cmd); t = 'util:' + (m2.group(1).split('.')[-1] if m2 else '?')
            c = cpu('/proc/%s/stat' % p)
            if c is not None: cur[t] = cur.get(t, 0) + c
        elif 'it_web_page.mjs' in cmd or 'web_cdp.mjs' in cmd or ('reflecta' in cmd and ' view' in cmd.replace('\0', ' ')):
            c = cpu('/proc/%s/stat' % p)
            if c is not None: cur['client'] = cur.get('client', 0) + c
    c = cpu('/proc/%d/stat' % spid)  # the whole process: ended threads too
    if c is not None: cur['server'] = c
    try: n = max(0, (os.path.getsize(y4m) - 60) // FR)
    except Exception: n = 0
    samples.append((time.time(), n, cur))
    time.sleep(0.25)
first = next((s for s in samples if s[1] > 0), None)
res = {}
if first:
    a = next((s for s in samples if s[0] >= first[0] + 4), None)
    b = max((s for s in samples if s[2]), key=lambda s: s[1]) if samples else None
    b = next(s for s in samples if s[1] == b[1])  # the first sample with the final count
    if a and b and b[1] > a[1]:
        dn = b[1] - a[1]; dt = b[0] - a[0]
        res = {'images': dn, 'secs': round(dt, 1), 'fps': round(dn / dt, 1),
               'cpu_ms_per_image': {k: round((b[2].get(k, 0) - a[2].get(k, 0)) / dn, 1) for k in sorted(b[2])},
               'cpu_pct': {k: round((b[2].get(k, 0) - a[2].get(k, 0)) / dt / 10, 1) for k in sorted(b[2])}}
print(json.dumps(res))
