#!/usr/bin/env bash
# vmc-send throughput (issue 11 target: >= 1000 FACE frames/s): FACE frames of the face
# model's 53 weights through bin/vmc-send (decode, ARKit mapping, VMC OSC bundle of 51
# Blend/Val + Apply + Bone/Pos, UDP send, frame pass-through to /dev/null) into a local
# receiver on 127.0.0.1 (Python, counting datagrams). Frames/s = (N - 1) / (time for N frames
# - time for 1), so start-up (model load) is excluded. One line of JSON.
set -euo pipefail
cd "${AVFACE_ROOT:-$(cd "$(dirname "$0")/../.." && pwd)}"
BIN=${BIN:-bin}
model=data/face.model
if [ ! -f "$model" ] || [ ! -x "$BIN/vmc-send" ]; then
    echo '{"name":"vmc-send","error":"no data/face.model or bin/vmc-send"}'
    exit 0
fi
tmp=$(mktemp -d)
rpid=
trap '[ -n "$rpid" ] && kill "$rpid" 2>/dev/null; rm -rf "$tmp"' EXIT
N=5000
PYTHONPATH=tests python3 - "$tmp" "$model" "$N" <<'PY'
import sys, struct, math
from frames import frame
d, data, n = sys.argv[1], open(sys.argv[2], 'rb').read(), int(sys.argv[3])
i = data.index(b'browDown_L\0')
ne = len(data[i:i + 53 * 64].split(b'\0')[:53])
for count in (1, n):
    out = []
    for k in range(count):
        a = 0.3 * math.sin(k * 0.05)
        w = [0.5 + 0.5 * math.sin(0.1 * k + j) for j in range(ne)]
        p = struct.pack('<4f3fI', math.cos(a / 2), 0, math.sin(a / 2), 0, 1, -2, -60, ne)
        out.append(frame('FACE', k, k * 33333, p + struct.pack('<%df' % ne, *w)))
    open('%s/in%d' % (d, count), 'wb').write(b''.join(out))
PY
python3 - "$tmp/port" "$tmp/count" <<'PY' &
import os, socket, sys
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 24)
s.bind(('127.0.0.1', 0))
open(sys.argv[1] + '.tmp', 'w').write(str(s.getsockname()[1]))
os.rename(sys.argv[1] + '.tmp', sys.argv[1])
n = 0
while True:
    d = s.recv(65536)
    if d == b'STOP':
        break
    n += 1
open(sys.argv[2], 'w').write(str(n))
PY
rpid=$!
k=0
while [ ! -s "$tmp/port" ] && [ $k -lt 400 ]; do sleep 0.05; k=$((k + 1)); done
port=$(cat "$tmp/port")
t() { local s e; s=$(date +%s%N); "$BIN/vmc-send" --port "$port" <"$1" >/dev/null; e=$(date +%s%N); echo $((e - s)); }
t1=$(t "$tmp/in1"); tn=$(t "$tmp/in$N")
printf STOP >"/dev/udp/127.0.0.1/$port"
wait "$rpid"; rpid=
got=$(cat "$tmp/count")
awk -v a="$t1" -v b="$tn" -v n="$N" -v got="$got" 'BEGIN {
    printf "{\"name\":\"vmc-send\",\"face_frames_per_s\":%.0f,\"frames\":%d,\"datagrams_received\":%d,\"target_frames_per_s\":1000,\"includes\":\"FACE decode, ARKit mapping, OSC bundle (51 Blend/Val + Apply + Bone/Pos) via liblo, UDP send to 127.0.0.1, pass-through\"}\n", (n - 1) / ((b - a) / 1e9), n, got }'
