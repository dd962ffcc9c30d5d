# Program tests for vmc-send (issue 11 item 3): --help, usage errors (options, host, port,
# map lines with file:line), a FACE frame with the wrong number of weights; then against an
# OSC receiver on 127.0.0.1 (an ephemeral UDP port; Python's socket module, OSC 1.0 parsed by
# hand here, not by liblo): the VMC messages of a hand-made FACE stream (names, values, the
# averaged ARKit shapes, the order, the head pose converted to Unity's convention), frames
# passed through byte-identical, --map, --model-names, --max-rate (sends dropped, frames
# kept), --no-bundle, --no-position, --realtime, and a receiver that is not running.
. "$(dirname "$0")/lib.sh"

expect_model_filter_basics vmc-send --port
expect_error port_zero 2 "port.*0.*1, 65535" -- "$BIN/vmc-send" --port 0
expect_error port_high 2 "port.*70000" -- "$BIN/vmc-send" --port 70000
expect_error port_text 2 "port.*abc" -- "$BIN/vmc-send" --port abc
expect_error bad_host 2 "bad host name 'no such host'" -- "$BIN/vmc-send" --host 'no such host'
expect_error ipv6_host 2 "IPv6 address '::1'" -- "$BIN/vmc-send" --host ::1
expect_error unresolvable 1 "cannot resolve host 'nonexistent.invalid'" -- \
    "$BIN/vmc-send" --host nonexistent.invalid </dev/null
expect_error bad_rate 2 "max-rate" -- "$BIN/vmc-send" --max-rate 0

model="$AVFACE_ROOT/data/face.model"
if [ ! -f "$model" ]; then skip model "no $model"; exit 0; fi

# gen.py DIR writes DIR/MODE.in for each MODE. Frames at 30 Hz: a LABEL first, then FACE frames whose weight j is
# (j + 1) / 100 (so browInnerUp_L/_R = 0.03 / 0.04, cheekPuff_L/_R = 0.07 / 0.08), the head
# turned 30 degrees to the performer's left (+30 about our +y) at (10, -5, -60) cm, an END.
#   std    3 FACE frames      long  12 FACE frames      bad52  one FACE with 52 weights
#   (and no LABEL: nothing precedes the bad frame, so nothing may reach stdout)
cat >"$T/gen.py" <<'PY'
import sys, struct, math
sys.path.insert(0, sys.argv[2])
from frames import *
names = model_expr_names(sys.argv[3])
for mode in 'std', 'long', 'bad52':
    ne = 52 if mode == 'bad52' else len(names)
    n = {'std': 3, 'long': 12, 'bad52': 1}[mode]
    a = math.radians(30)
    out = [] if mode == 'bad52' else [frame('LABEL', 0, 0, struct.pack('<III', 10000, 0, 3) + b'sil')]
    for k in range(n):
        w = [(j + 1) / 100.0 for j in range(ne)]
        p = face_payload((math.cos(a / 2), 0, math.sin(a / 2), 0), (10, -5, -60), w)
        out.append(frame('FACE', len(out), k * 33333, p))
    out.append(frame('END', len(out), n * 33333, end(len(out))))
    open(sys.argv[1] + '/' + mode + '.in', 'wb').write(b''.join(out))
PY
python3 "$T/gen.py" "$T" "$AVFACE_ROOT/tests" "$model"

expect_error wrong_n_exp 1 "input frame 0: FACE frame has 52 expression weights, the face model .* 53" -- \
    "$BIN/vmc-send" --port 9 <"$T/bad52.in"

printf 'jawOpen A\nnoseWrinkle_L B\n' >"$T/unknown.map"
expect_error map_unknown 2 "unknown.map:2: 'noseWrinkle_L' is not one of the model's 53" -- \
    "$BIN/vmc-send" --map "$T/unknown.map" <"$T/std.in"
printf '# ok\njawOpen\n' >"$T/short.map"
expect_error map_no_target 2 "short.map:2: 'jawOpen' has no target" -- \
    "$BIN/vmc-send" --map "$T/short.map" <"$T/std.in"
printf 'jawOpen A B\n' >"$T/long.map"
expect_error map_fields 2 "long.map:1: more than two fields" -- \
    "$BIN/vmc-send" --map "$T/long.map" <"$T/std.in"
printf 'jawOpen A\njawOpen B\n' >"$T/twice.map"
expect_error map_twice 2 "twice.map:2: 'jawOpen' is mapped twice" -- \
    "$BIN/vmc-send" --map "$T/twice.map" <"$T/std.in"
expect_error map_missing 1 "cannot open map file '/nonexistent.map'" -- \
    "$BIN/vmc-send" --map /nonexistent.map <"$T/std.in"

# recv.py PORTFILE OUT: bind 127.0.0.1 on an ephemeral port (written to PORTFILE) and write
# each OSC message of each datagram as one line "D<datagram number> path,tags args..." to OUT
# (flushed per datagram), until killed. OSC 1.0 by hand: a bundle's elements share their
# datagram's number and its time tag must be "immediate" (1). One receiver serves every run
# (Python starts slowly here).
cat >"$T/recv.py" <<'PY'
import os, socket, struct, sys
portfile, outfile = sys.argv[1], sys.argv[2]
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.bind(('127.0.0.1', 0))
out = open(outfile, 'w')
open(portfile + '.tmp', 'w').write(str(s.getsockname()[1]))
os.rename(portfile + '.tmp', portfile)
def ostr(b, o):
    e = b.index(b'\0', o)
    return b[o:e].decode(), (e + 4) & ~3
def message(b):
    path, o = ostr(b, 0)
    tags, o = ostr(b, o)
    assert tags[0] == ','
    args = []
    for t in tags[1:]:
        if t == 's':
            v, o = ostr(b, o); args.append(v)
        elif t == 'f':
            args.append('%.7g' % (struct.unpack('>f', b[o:o + 4])[0] + 0.0)); o += 4  # -0 as 0
        elif t == 'i':
            args.append(str(struct.unpack('>i', b[o:o + 4])[0])); o += 4
        else:
            raise ValueError('tag ' + t)
    assert o == len(b), 'trailing bytes'
    return path + tags + ' ' + ' '.join(args)
n = 0
while True:
    d, _ = s.recvfrom(65536)
    if d.startswith(b'END '):  # the test's marker after each run
        out.write('S %s\n' % d[4:].decode()); out.flush()
        continue
    lines = []
    try:
        if d.startswith(b'#bundle\0'):
            assert struct.unpack('>Q', d[8:16])[0] == 1, 'time tag not immediate'
            o = 16
            while o < len(d):
                (size,) = struct.unpack('>i', d[o:o + 4])
                lines.append('D%d %s' % (n, message(d[o + 4:o + 4 + size])))
                o += 4 + size
        else:
            lines.append('D%d %s' % (n, message(d)))
    except Exception as e:
        lines = ['D%d BAD %s' % (n, e)]
    out.write(''.join(l + '\n' for l in lines)); out.flush()
    n += 1
PY
python3 "$T/recv.py" "$T/port" "$T/all.osc" &
rpid=$!
trap '[ -n "$rpid" ] && kill "$rpid" 2>/dev/null; rm -rf "$T"' EXIT
k=0
while [ ! -s "$T/port" ] && [ $k -lt 400 ]; do sleep 0.05; k=$((k + 1)); done
port=$(cat "$T/port")

# run_vmc NAME INPUT ARGS...: vmc-send into the receiver; $T/NAME.osc the messages of this
# run (datagrams numbered from 0), $T/NAME.out the frames passed on, $T/NAME.err, $T/NAME.rc.
# After the run a marker datagram "END NAME" goes to the same port (loopback UDP keeps one
# socket's queue in order), so this run's messages are the lines before its marker.
run_vmc() {
    local name=$1 input=$2; shift 2
    "$BIN/vmc-send" --port "$port" "$@" <"$input" >"$T/$name.out" 2>"$T/$name.err"
    echo $? >"$T/$name.rc"
    printf 'END %s' "$name" >"/dev/udp/127.0.0.1/$port"
    local k=0
    while ! grep -qx "S $name" "$T/all.osc" && [ $k -lt 100 ]; do sleep 0.05; k=$((k + 1)); done
    awk -v name="$name" '/^S / { if ($2 == name) { for (i = 0; i < m; i++) print buf[i]; exit }
                                  m = 0; base = -1; next }
        { n = substr($1, 2) + 0; if (m == 0) base = n; $1 = "D" (n - base); buf[m++] = $0 }' \
        "$T/all.osc" >"$T/$name.osc"
}

run_vmc std "$T/std.in" --stats
check std_exit test "$(cat "$T/std.rc")" -eq 0
check std_passthrough cmp -s "$T/std.in" "$T/std.out"
check std_stats grep -q '^vmc-send: 3 FACE frames, 3 sent to 127.0.0.1:[0-9]*, 0 skipped by --max-rate, 0 failed sends$' "$T/std.err"
check std_datagrams test "$(cut -d' ' -f1 "$T/std.osc" | sort -u | wc -l)" -eq 3
# per frame: 51 Blend/Val, then Apply, then Bone/Pos
check std_count test "$(grep -c '^D0 ' "$T/std.osc")" -eq 53
check std_val_count test "$(grep -c '^D1 /VMC/Ext/Blend/Val,sf ' "$T/std.osc")" -eq 51
check std_order test "$(grep '^D2 ' "$T/std.osc" | sed -n '1p;51p;52p;53p' | cut -d' ' -f2 | tr '\n' ' ')" = \
    "/VMC/Ext/Blend/Val,sf /VMC/Ext/Blend/Val,sf /VMC/Ext/Blend/Apply, /VMC/Ext/Bone/Pos,sfffffff "
check eye_blink_left grep -qx 'D0 /VMC/Ext/Blend/Val,sf eyeBlinkLeft 0.11' "$T/std.osc"
check mouth_smile_right grep -qx 'D0 /VMC/Ext/Blend/Val,sf mouthSmileRight 0.47' "$T/std.osc"
check jaw_open grep -qx 'D0 /VMC/Ext/Blend/Val,sf jawOpen 0.27' "$T/std.osc"
check brow_inner_up_mean grep -qx 'D0 /VMC/Ext/Blend/Val,sf browInnerUp 0.035' "$T/std.osc"
check cheek_puff_mean grep -qx 'D0 /VMC/Ext/Blend/Val,sf cheekPuff 0.075' "$T/std.osc"
check no_underscore_names test "$(grep -c '_[LR] ' "$T/std.osc")" -eq 0
check no_tongue test "$(grep -c tongueOut "$T/std.osc")" -eq 0
# Every name is one of ARKit's 52 (lib.sh's ARKIT_NAMES, from Apple's list, not from the code).
arkit=$ARKIT_NAMES
echo $arkit | tr ' ' '\n' | sort >"$T/arkit.txt"
grep '^D0 /VMC/Ext/Blend/Val' "$T/std.osc" | cut -d' ' -f3 | sort >"$T/sent.txt"
check names_are_arkit test "$(comm -23 "$T/sent.txt" "$T/arkit.txt" | wc -l)" -eq 0
check arkit_missing_only_tongue test "$(comm -13 "$T/sent.txt" "$T/arkit.txt" | tr '\n' ' ')" = "tongueOut "
# Head: (10, -5, -60) cm -> (-0.1, -0.05, -0.6) m; +30 deg about our +y, (w, x, y, z) =
# (cos 15, 0, sin 15, 0) -> Unity (x, y, z, w) = (0, -sin 15, 0, cos 15): the avatar turns to
# its left (-x) as the performer did. sin 15 = 0.2588190, cos 15 = 0.9659258.
check head_pose grep -qx 'D1 /VMC/Ext/Bone/Pos,sfffffff Head -0.1 -0.05 -0.6 0 -0.258819 0 0.9659258' "$T/std.osc"

# --map: a VRM-style rig; unlisted shapes keep their ARKit names, '-' leaves one out.
printf '# rig\njawOpen A\nmouthClose -\neyeBlink_L Blink_L   # left eye\n' >"$T/rig.map"
run_vmc map "$T/std.in" --map "$T/rig.map"
check map_exit test "$(cat "$T/map.rc")" -eq 0
check map_renamed grep -qx 'D0 /VMC/Ext/Blend/Val,sf A 0.27' "$T/map.osc"
check map_renamed_side grep -qx 'D0 /VMC/Ext/Blend/Val,sf Blink_L 0.11' "$T/map.osc"
check map_dropped test "$(grep -c 'mouthClose\|jawOpen\|eyeBlinkLeft' "$T/map.osc")" -eq 0
check map_kept grep -qx 'D0 /VMC/Ext/Blend/Val,sf eyeBlinkRight 0.12' "$T/map.osc"
check map_count test "$(grep -c '^D0 /VMC/Ext/Blend/Val' "$T/map.osc")" -eq 50

run_vmc names "$T/std.in" --model-names
check model_names_count test "$(grep -c '^D0 /VMC/Ext/Blend/Val' "$T/names.osc")" -eq 53
check model_names grep -qx 'D0 /VMC/Ext/Blend/Val,sf browInnerUp_R 0.04' "$T/names.osc"

# --max-rate 10 on 12 frames at 30 Hz: sent at 0, 0.1, 0.2, 0.3 s; every frame passes on.
run_vmc rate "$T/long.in" --max-rate 10 --stats
check rate_stats grep -q '^vmc-send: 12 FACE frames, 4 sent to .* 8 skipped by --max-rate, 0 failed' "$T/rate.err"
check rate_received test "$(grep -c 'Blend/Apply' "$T/rate.osc")" -eq 4
check rate_passthrough cmp -s "$T/long.in" "$T/rate.out"

# --no-bundle: each message its own datagram (51 + Apply + Bone/Pos per frame).
run_vmc nob "$T/std.in" --no-bundle
check no_bundle_datagrams test "$(cut -d' ' -f1 "$T/nob.osc" | sort -u | wc -l)" -eq 159
check no_bundle_head grep -q '^D52 /VMC/Ext/Bone/Pos,sfffffff Head ' "$T/nob.osc"

run_vmc nopos "$T/std.in" --no-position
check no_position grep -qx 'D0 /VMC/Ext/Bone/Pos,sfffffff Head 0 0 0 0 -0.258819 0 0.9659258' "$T/nopos.osc"

# --realtime (3 frames over 67 ms of stream time; the pace itself is not timed here): all sent,
# all passed on.
run_vmc rt "$T/std.in" --realtime --stats
check realtime_sent grep -q '^vmc-send: 3 FACE frames, 3 sent ' "$T/rt.err"
check realtime_received test "$(grep -c 'Blend/Apply' "$T/rt.osc")" -eq 3
check realtime_passthrough cmp -s "$T/std.in" "$T/rt.out"

check no_bad_datagrams test "$(grep -c ' BAD ' "$T/all.osc")" -eq 0
# No receiver: the receiver's port once it has stopped; the frames flow on, exit 0.
kill "$rpid"; wait "$rpid" 2>/dev/null; rpid=''
"$BIN/vmc-send" --port "$port" --stats <"$T/long.in" >"$T/none.out" 2>"$T/none.err"
check no_receiver_exit test $? -eq 0
check no_receiver_passthrough cmp -s "$T/long.in" "$T/none.out"
check no_receiver_stats grep -q '^vmc-send: 12 FACE frames, ' "$T/none.err"

# Mid-pipe: downstream closing early is not an error.
"$BIN/vmc-send" --port "$port" <"$T/long.in" | head -c 10 >/dev/null
check epipe_quiet test "${PIPESTATUS[0]}" -eq 0
