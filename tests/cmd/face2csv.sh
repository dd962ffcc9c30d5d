# Program tests for face2csv (issue 11 item 3): --help, usage errors, the CSV header (t, the
# ARKit names, qw..tz) and one row per FACE frame with its time, weights (the averaged ARKit
# shapes too) and pose; other frame types ignored; --json with the same keys and values;
# --model-names; --map; a FACE frame with the wrong number of weights; a corrupt stream.
. "$(dirname "$0")/lib.sh"

expect_model_filter_basics face2csv --map

model="$AVFACE_ROOT/data/face.model"
if [ ! -f "$model" ]; then skip model "no $model"; exit 0; fi

# DIR/std.in: a LABEL, 2 FACE frames at 0 and 0.5 s (weight j = (j + 1) / 100 + k / 2, pose
# (w, x, y, z) = (0.6, 0.8, 0, 0) and (0, 0, 0, 1), translation (1.5, -2, -55) + k), an
# AUDIO frame between them, END; DIR/bad52.in: one FACE with 52 weights; DIR/corrupt.in: a
# FACE frame with a wrong CRC.
cat >"$T/gen.py" <<'PY'
import sys, struct
sys.path.insert(0, sys.argv[2])
from frames import *
names = model_expr_names(sys.argv[3])
def face(seq, t, k, ne=53, crc=None):
    w = [(j + 1) / 100.0 + k / 2.0 for j in range(ne)]
    q = [(0.6, 0.8, 0, 0), (0, 0, 0, 1)][k]
    return frame('FACE', seq, t, face_payload(q, (1.5 + k, -2 + k, -55 + k), w), crc=crc)
out = [frame('LABEL', 0, 0, struct.pack('<III', 10000, 0, 3) + b'sil'), face(1, 0, 0),
       frame('AUDIO', 2, 100000, audio([0.0] * 160)), face(3, 500000, 1), frame('END', 4, 500000, end(4))]
open(sys.argv[1] + '/std.in', 'wb').write(b''.join(out))
open(sys.argv[1] + '/bad52.in', 'wb').write(face(0, 0, 0, ne=52))
open(sys.argv[1] + '/corrupt.in', 'wb').write(face(0, 0, 0, crc=12345))
PY
python3 "$T/gen.py" "$T" "$AVFACE_ROOT/tests" "$model"

"$BIN/face2csv" <"$T/std.in" >"$T/std.csv" 2>"$T/std.err"
check csv_exit test $? -eq 0
check csv_rows test "$(wc -l <"$T/std.csv")" -eq 3
check csv_quiet test ! -s "$T/std.err"
head -n 1 "$T/std.csv" | tr , '\n' >"$T/cols"
check csv_columns test "$(wc -l <"$T/cols")" -eq 59
check csv_first test "$(head -n 1 "$T/cols")" = t
check csv_pose_cols test "$(tail -n 7 "$T/cols" | tr '\n' ' ')" = "qw qx qy qz tx ty tz "
# The 51 names: ARKit's 52 (lib.sh's ARKIT_NAMES, from Apple's list) but tongueOut.
arkit=${ARKIT_NAMES% tongueOut}
check csv_names_arkit test "$(sed -n '2,52p' "$T/cols" | sort | tr '\n' ' ')" = \
    "$(echo $arkit | tr ' ' '\n' | sort | tr '\n' ' ')"
# column of a name in the header, and the value of that column in row R (1 = first data row)
col() { awk -v n="$1" '$0 == n { print NR; exit }' "$T/cols"; }
val() { sed -n "$(($2 + 1))p" "$T/std.csv" | cut -d, -f"$(col "$1")"; }
check csv_t0 test "$(val t 1)" = 0.000000
check csv_t1 test "$(val t 2)" = 0.500000
check csv_eye_blink_left test "$(val eyeBlinkLeft 1)" = 0.11
check csv_jaw_open_row2 test "$(val jawOpen 2)" = 0.77
check csv_brow_inner_up_mean test "$(val browInnerUp 1)" = 0.035
check csv_cheek_puff_mean test "$(val cheekPuff 2)" = 0.575
check csv_pose_row1 test "$(sed -n 2p "$T/std.csv" | cut -d, -f53-)" = "0.6,0.8,0,0,1.5,-2,-55"
check csv_pose_row2 test "$(sed -n 3p "$T/std.csv" | cut -d, -f53-)" = "0,0,0,1,2.5,-1,-54"

"$BIN/face2csv" --json <"$T/std.in" >"$T/std.json"
check json_exit test $? -eq 0
python3 - "$T/std.json" "$T/std.csv" >"$T/json.check" 2>&1 <<'PY'
import csv, json, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
table = list(csv.DictReader(open(sys.argv[2])))
assert len(rows) == 2 == len(table), (len(rows), len(table))
for r, c in zip(rows, table):
    assert list(r.keys()) == list(c.keys()), 'keys differ'
    for k in r:
        assert abs(r[k] - float(c[k])) < 1e-6, (k, r[k], c[k])
assert rows[1]['t'] == 0.5 and rows[0]['mouthSmileRight'] == 0.47 and rows[1]['tz'] == -54
print('ok')
PY
check json_matches_csv grep -qx ok "$T/json.check"

"$BIN/face2csv" --model-names <"$T/std.in" >"$T/names.csv"
check model_names_cols test "$(head -n 1 "$T/names.csv" | tr , '\n' | wc -l)" -eq 61
check model_names_brow head -n 1 "$T/names.csv" | grep -q ',browInnerUp_L,browInnerUp_R,'

printf 'jawOpen A\nmouthClose -\n' >"$T/rig.map"
"$BIN/face2csv" --map "$T/rig.map" <"$T/std.in" >"$T/map.csv"
check map_cols test "$(head -n 1 "$T/map.csv" | tr , '\n' | grep -c '^A$\|^mouthClose$\|^jawOpen$')" = 1
check map_jaw test "$(head -n 1 "$T/map.csv" | tr , '\n' | awk '$0 == "A" { print NR }')" = \
    "$(head -n 1 "$T/std.csv" | tr , '\n' | awk '$0 == "jawOpen" { print NR }')"
printf 'jawOpen A\nelbow_L B\n' >"$T/bad.map"
expect_error map_bad_line 2 "bad.map:2: 'elbow_L' is not one of the model's 53" -- \
    "$BIN/face2csv" --map "$T/bad.map" <"$T/std.in"

expect_error wrong_n_exp 1 "input frame 0: FACE frame has 52 expression weights, the face model .* 53" -- \
    "$BIN/face2csv" <"$T/bad52.in"
expect_error corrupt 1 "CRC" -- "$BIN/face2csv" <"$T/corrupt.in"
# no frames at all is a stream whose producer stopped (schemas/README.md "How a stream ends")
expect_error empty 1 "input ended without END" -- bash -c "'$BIN/face2csv' </dev/null"
