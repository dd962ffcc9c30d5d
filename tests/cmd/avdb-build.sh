# Program tests for avdb-build (Sec. 4.2 database): --help, usage errors, missing session files
# (one-line error, exit 1, no output file left), then a tiny real session from avsynth built
# through wav2frames | plp-extract | dnn-pspp into a shard whose w matches truth.frames (read
# here from the file by an independent Python reader of schemas/avdb.md), --sentences, --info,
# --merge of shards (sentences kept, indices built), and bad databases. File-format details
# and KD-tree recall: tests/unit/test_avdb.c; marker repairs: tests/unit/test_tracks.c.
. "$(dirname "$0")/lib.sh"

P="$BIN/avdb-build"
expect_ok help -- "$P" --help
check help_usage grep -q '^Usage: wav2frames' "$T/out"
expect_error no_mode 2 "nothing to do" -- "$P"
expect_error bad_option 2 "unknown option '--bogus'" -- "$P" --bogus
expect_error needs_value 2 "needs a value" -- "$P" --session
expect_error no_output 2 "no output file" -- "$P" --session "$T"
expect_error two_modes 2 "only one of" -- "$P" --session "$T" --info x.avdb -o x
expect_error merge_nothing 2 "needs the database files" -- "$P" --merge -o "$T/x.avdb"
expect_error bad_pause 2 "pause-silence" -- "$P" --session "$T" -o "$T/x.avdb" --pause-silence 2
expect_error stray_arg 2 "unexpected argument 'foo'" -- "$P" foo --session "$T" -o "$T/x.avdb"
expect_error no_session_dir 1 "$T/nope is not a directory" -- "$P" --session "$T/nope" -o "$T/x.avdb"
check no_session_dir_file test ! -e "$T/x.avdb"
expect_error info_missing 1 "cannot open $T/none.avdb" -- "$P" --info "$T/none.avdb"
head -c 1000 /dev/zero >"$T/zero.avdb"
expect_error info_garbage 1 "not an AV database" -- "$P" --info "$T/zero.avdb"

model="$AVFACE_ROOT/data/face.model"
acoustic="$AVFACE_ROOT/data/acoustic.model"
if [ ! -f "$model" ] || [ ! -f "$acoustic" ]; then skip session "no $model or $acoustic"; exit 0; fi

# a tiny real session: two utterances (~10 s) with a pause of 1-1.2 s between them
S="$T/sess"
if ! "$BIN/avsynth" --out "$S" --count 2 --pause 1:1.2 --seed 3 -q >"$T/avsynth.log" 2>&1; then
    fail avsynth "$(head -c 300 "$T/avsynth.log")"; exit 0
fi
"$BIN/wav2frames" "$S/audio.wav" | "$BIN/plp-extract" | "$BIN/dnn-pspp" >"$T/pspp.frames"

# missing session files: one line naming the file, exit 1, no shard left behind
for f in markers.c3d marker_map.txt neutral.obj; do
    rm -rf "$T/broken"; cp -r "$S" "$T/broken"; rm "$T/broken/$f"
    expect_error "missing_$f" 1 "$f" -- "$P" --session "$T/broken" -o "$T/broken.avdb" -q \
        <"$T/pspp.frames"
    check "missing_${f}_no_output" test ! -e "$T/broken.avdb"
done
rm -rf "$T/broken"; cp -r "$S" "$T/broken"; echo "M001 99999999" >"$T/broken/marker_map.txt"
expect_error bad_marker_map 1 "marker_map.txt:1: .*vertex below" -- \
    "$P" --session "$T/broken" -o "$T/broken.avdb" -q <"$T/pspp.frames"
expect_error missing_model 1 "/nonexistent.model" -- \
    "$P" --session "$S" -m /nonexistent.model -o "$T/x.avdb" -q <"$T/pspp.frames"
# a stream of nothing but END (an empty input is the frame reader's own error now)
python3 -c "import sys; sys.path.insert(0, '$AVFACE_ROOT/tests'); from frames import frame, end
sys.stdout.buffer.write(frame('END', 0, 0, end(0)))" >"$T/end_only.frames"
expect_error no_pspp 1 "no PSPP frames" -- "$P" --session "$S" -o "$T/x.avdb" -q <"$T/end_only.frames"
check no_pspp_no_output test ! -e "$T/x.avdb"
expect_error bad_neutral_value 2 "neutral-frame" -- "$P" --session "$S" -o "$T/x.avdb" \
    --neutral-frame first
expect_error bad_neutral 2 "neutral-frame 100000" -- \
    "$P" --session "$S" -o "$T/x.avdb" --neutral-frame 100000 -q <"$T/pspp.frames"

# planted marker faults, written into the C3D's float point data by an editor that follows the
# C3D spec (header word 2 = points, words 7-8 = scale < 0 for floats, word 9 = data block):
# a gap (M006, frames 100-104 not seen), a 6 cm jump (M008, frame 200), swapped labels (M011
# and M012, frames 300-339), planted into the session before the build below: each repair is
# one line on stderr, and w still matches the truth.
cat >"$T/plant.py" <<'PY'
import struct, sys
b = bytearray(open(sys.argv[1], 'rb').read())
npts, = struct.unpack_from('<H', b, 2)
scale, = struct.unpack_from('<f', b, 12)
ds, = struct.unpack_from('<H', b, 16)
assert scale < 0, 'float storage expected'
base = (ds - 1) * 512
def at(f, i, k): return base + ((f * npts + i) * 4 + k) * 4
def get(f, i, k): return struct.unpack_from('<f', b, at(f, i, k))[0]
def put(f, i, k, v): struct.pack_into('<f', b, at(f, i, k), v)
for f in range(100, 105): put(f, 5, 3, -1.0)        # residual < 0: not seen
put(200, 7, 0, get(200, 7, 0) + 60.0)               # mm
for f in range(300, 340):
    for k in range(3):
        x, y = get(f, 10, k), get(f, 11, k); put(f, 10, k, y); put(f, 11, k, x)
open(sys.argv[2], 'wb').write(b)
PY
python3 "$T/plant.py" "$S/markers.c3d" "$T/faulty.c3d" && mv "$T/faulty.c3d" "$S/markers.c3d"

# the shard
if "$P" --session "$S" -o "$T/s.avdb" --no-index --note "test run" <"$T/pspp.frames" \
    >"$T/out" 2>"$T/err"
then pass build; else fail build "$(head -c 400 "$T/err")"; fi
check build_no_stdout test ! -s "$T/out"
check build_progress grep -q 'frames/s' "$T/err"
check build_neutral_auto grep -q '^avdb-build: neutral frame [0-9]* .*within 0\.0[0-9]* cm of the scan' "$T/err"
check build_repairs_summary grep -q 'markers: 100 tracks x [0-9]* frames; 0 non-finite, 1 jumps, 1 swaps, 2 gaps filled, 0 gaps kept' "$T/err"
check repair_swap grep -q "^avdb-build: markers M011 and M012, frames 300\.\.339 .*swapped back" "$T/err"
check repair_gap grep -q "^avdb-build: marker M006, frames 100\.\.104 .*gap interpolated" "$T/err"
check repair_jump grep -q "^avdb-build: marker M008, frames 200\.\.200 .*jump over the speed" "$T/err"

# w against the ground truth, through an independent reader of the file format
cat >"$T/cmp.py" <<'PY'
import bisect, math, struct, sys
db = open(sys.argv[1], 'rb').read()
truth = open(sys.argv[2], 'rb').read()
assert db[:8] == b'AVFAVDB1', 'magic'
N, = struct.unpack_from('<Q', db, 32)
ne, = struct.unpack_from('<I', db, 48)
def sec(i):
    return struct.unpack_from('<QQ', db, 256 + (i - 1) * 32 + 8)
o, s = sec(1)
names = [x.decode() for x in db[o:o + s].split(b'\0')[:ne]]
t = struct.unpack_from('<%dq' % N, db, sec(4)[0])
sil = struct.unpack_from('<%df' % N, db, sec(5)[0])
ns, = struct.unpack_from('<I', db, 52)
firsts = [struct.unpack_from('<Q', db, sec(2)[0] + 80 * k)[0] for k in range(ns)]
w = struct.unpack_from('<%df' % (N * ne), db, sec(8)[0])
tt, tw, p = [], [], 0
while p + 32 <= len(truth):   # frames: 32-byte header (schemas/README.md), FACE = type 9
    ty, ln = struct.unpack_from('<HI', truth, p + 6)
    if ty == 9:
        n, = struct.unpack_from('<I', truth, p + 32 + 28)
        tt.append(struct.unpack_from('<q', truth, p + 24)[0])
        tw.append(struct.unpack_from('<%df' % n, truth, p + 32 + 32))
    p += 32 + ln
mouth = [j for j, nm in enumerate(names) if nm.startswith(('jaw', 'mouth'))]
jaw = names.index('jawOpen')
err, cnt, xs, ys = 0.0, 0, [], []
for i in range(N):
    k = bisect.bisect_right(tt, t[i]) - 1   # truth at or before the frame's time
    for j in mouth:
        err += abs(w[i * ne + j] - tw[k][j]); cnt += 1
    xs.append(w[i * ne + jaw]); ys.append(tw[k][jaw])
mx, my = sum(xs) / N, sum(ys) / N
corr = sum((a - mx) * (b - my) for a, b in zip(xs, ys)) / math.sqrt(
    sum((a - mx) ** 2 for a in xs) * sum((b - my) ** 2 for b in ys) + 1e-12)
# sentence boundaries must fall inside pauses: silence on both sides of each cut
cut_ok = all(sil[f - 1] > 0.4 and sil[f] > 0.4 for f in firsts[1:])
print('%d %.4f %.3f %.3f %d %d' % (N, err / cnt, corr, max(ys), ns, cut_ok))
PY
read -r n mae corr jawmax nsent cut_ok < <(python3 "$T/cmp.py" "$T/s.avdb" "$S/truth.frames")
frames100=$(awk '$1 == "frames_100hz" {print $2}' "$S/recording.txt")
check frames_count test "$n" -ge $((frames100 - 5)) -a "$n" -le "$frames100"
check truth_has_motion awk -v x="$jawmax" 'BEGIN { exit !(x > 0.1) }'
check w_matches_truth awk -v e="$mae" 'BEGIN { exit !(e < 0.05) }'
check jaw_follows_truth awk -v c="$corr" 'BEGIN { exit !(c > 0.9) }'
check pause_splits_sentences test "$nsent" -eq 2
check cut_inside_pause test "$cut_ok" -eq 1

# --info
expect_ok info -- "$P" --info "$T/s.avdb"
check info_frames grep -q "^frames $n " "$T/out"
check info_dims grep -q "^dim_v 147" "$T/out"
check info_noindex grep -q "^index no" "$T/out"
check info_sentence grep -q "^  sess/000 frames 0\.\." "$T/out"
check info_sentence2 grep -q "^  sess/001 frames " "$T/out"
check info_notes grep -q "^face_model .*size [0-9]* crc32 [0-9a-f]*" "$T/out"
check info_note_given grep -q "^note test run" "$T/out"
# head_crc32: CRC-32 of all but the last 4 bytes (models end in their own CRC-32, so their
# whole-file CRC is the residue 2144df1c whatever the model), computed here independently
check info_head_crc python3 - "$T/out" <<'PYEOF'
import re, sys, zlib
seen = 0
for line in open(sys.argv[1]):
    m = re.match(r"^(face|acoustic)_model (\S+) size (\d+) crc32 ([0-9a-f]{8}) head_crc32 ([0-9a-f]{8})", line)
    if m:
        data = open(m.group(2), "rb").read()
        assert int(m.group(3)) == len(data)
        assert m.group(4) == "%08x" % (zlib.crc32(data) & 0xffffffff), line
        assert m.group(5) == "%08x" % (zlib.crc32(data[:-4]) & 0xffffffff), line
        seen += 1
assert seen >= 1, "no model line with head_crc32"
PYEOF

# --sentences: two named ranges, frames outside dropped
printf '# start end name\n0.5 2.0 first\n2.5 4.0 second\n' >"$T/sent.txt"
expect_ok sentences -- "$P" --session "$S" -o "$T/sent.avdb" --sentences "$T/sent.txt" -q \
    --no-index <"$T/pspp.frames"
"$P" --info "$T/sent.avdb" >"$T/info"
check sentences_two grep -q "^sentences 2" "$T/info"
check sentences_named grep -q "^  second frames 150\.\.299 " "$T/info"
check sentences_frames grep -q "^frames 300 " "$T/info"
printf '2.0 3.0 a\n1.0 2.5 b\n' >"$T/overlap.txt"
expect_error sentences_overlap 1 "overlap.txt:2: .*before the previous one ends" -- \
    "$P" --session "$S" -o "$T/x.avdb" --sentences "$T/overlap.txt" -q <"$T/pspp.frames"

# --merge: shard + shard with its two sentences -> one database, boundaries kept, indexed
expect_ok merge -- "$P" --merge "$T/s.avdb" "$T/sent.avdb" -o "$T/all.avdb" -q
check merge_quiet test ! -s "$T/err"
"$P" --info "$T/all.avdb" >"$T/info"
check merge_frames grep -q "^frames $((n + 300)) " "$T/info"
check merge_sentences grep -q "^sentences 4" "$T/info"
check merge_boundary grep -q "^  first frames $n\.\.$((n + 149)) " "$T/info"
check merge_index grep -q "^index yes" "$T/info"
check merge_notes grep -q "^shard $T/sent.avdb frames 300 sentences 2" "$T/info"
expect_error merge_garbage 1 "zero.avdb: not an AV database" -- \
    "$P" --merge "$T/s.avdb" "$T/zero.avdb" -o "$T/bad.avdb"
check merge_garbage_no_output test ! -e "$T/bad.avdb"
# a truncated shard
head -c 5000 "$T/s.avdb" >"$T/trunc.avdb"
expect_error merge_truncated 1 "trunc.avdb: truncated" -- \
    "$P" --merge "$T/s.avdb" "$T/trunc.avdb" -o "$T/bad.avdb"

# The weighted lip-vector index (issue 9, schemas/avdb.md section 11): --merge stores the one
# lipregress --tuned --no-depth searches (x, y weight 1, z 0) by default, so its start-up loads
# it instead of building it; read back here by an independent reader of the layout: version 2,
# 11 sections, u32 dim_v, u32 kept, the weights, then FLANN's KD-tree-single header (rows N,
# cols = the components kept). A shard (--no-index) stays version 1 with 10 sections.
check merge_vindex_info grep -q "^index_vw yes (KD-tree over the weighted lip vectors: x, y 1, z 0)" "$T/info"
check merge_vindex_note grep -q "^index_vw flann kdtree_single leaf_max_size 10 weights x 1 y 1 z 0" "$T/info"
cat >"$T/vw.py" <<'PY'
import struct, sys
db = open(sys.argv[1], 'rb').read()
z, want_version = float(sys.argv[2]), int(sys.argv[3])
version, nsec = struct.unpack_from('<I', db, 8)[0], struct.unpack_from('<I', db, 16)[0]
assert (version, nsec) == ((2, 11) if want_version == 2 else (1, 10)), (version, nsec)
if want_version == 1:
    sys.exit(0)
N, = struct.unpack_from('<Q', db, 32)
dv, = struct.unpack_from('<I', db, 44)
o, s = struct.unpack_from('<QQ', db, 256 + 10 * 32 + 8)
assert o % 64 == 0 and o + s == len(db), (o, s, len(db))
d, kept = struct.unpack_from('<II', db, o)
wt = struct.unpack_from('<%df' % dv, db, o + 8)
assert d == dv and wt == tuple(z if c % 3 == 2 else 1.0 for c in range(dv)), wt[:6]
assert kept == sum(w > 0 for w in wt), kept
f = o + 8 + 4 * dv
assert db[f:f + 15] == b'FLANN_INDEX_v1.', db[f:f + 24]
dtype, algo, rows, cols = struct.unpack_from('<IIQQ', db, f + 40)
assert (dtype, algo, rows, cols) == (8, 4, N, kept), (dtype, algo, rows, cols)   # float32, KD-tree single
PY
check merge_vindex_layout python3 "$T/vw.py" "$T/all.avdb" 0 2
check shard_stays_version_1 python3 "$T/vw.py" "$T/s.avdb" 0 1
expect_ok merge_vindex_quarter -- "$P" --merge "$T/s.avdb" --vindex-z-weight 0.25 -o "$T/vq.avdb" -q
check merge_vindex_quarter_layout python3 "$T/vw.py" "$T/vq.avdb" 0.25 2
"$P" --info "$T/vq.avdb" >"$T/info"
check merge_vindex_quarter_info grep -q "^index_vw yes (KD-tree over the weighted lip vectors: x, y 1, z 0.25)" "$T/info"
expect_ok merge_no_vindex -- "$P" --merge "$T/s.avdb" --no-vindex -o "$T/nv.avdb" -q
check merge_no_vindex_version_1 python3 "$T/vw.py" "$T/nv.avdb" 0 1
"$P" --info "$T/nv.avdb" >"$T/info"
check merge_no_vindex_info grep -q "^index_vw no" "$T/info"
check merge_no_vindex_note grep -q "^index_vw none" "$T/info"
check merge_no_vindex_index grep -q "^index yes" "$T/info"
expect_error vindex_weight_1 2 "--vindex-z-weight 1 is the plain v-tree" -- \
    "$P" --merge "$T/s.avdb" --vindex-z-weight 1 -o "$T/bad.avdb"
expect_error vindex_weight_negative 2 "--vindex-z-weight -1 is out of range" -- \
    "$P" --merge "$T/s.avdb" --vindex-z-weight -1 -o "$T/bad.avdb"
expect_error vindex_weight_word 2 "--vindex-z-weight" -- \
    "$P" --merge "$T/s.avdb" --vindex-z-weight zero -o "$T/bad.avdb"
check vindex_bad_no_output test ! -e "$T/bad.avdb"
# a corrupt section 11: one line naming it, exit 1
python3 - "$T/all.avdb" "$T/vbad.avdb" <<'PY'
import struct, sys
b = bytearray(open(sys.argv[1], 'rb').read())
o, s = struct.unpack_from('<QQ', b, 256 + 10 * 32 + 8)
b[o + s // 2] ^= 0x40
open(sys.argv[2], 'wb').write(b)
PY
expect_error info_vindex_corrupt 1 "vbad.avdb: section index_vw CRC mismatch" -- "$P" --info "$T/vbad.avdb"
# --add-vindex: a database without section 11 (merged before it existed, or --no-vindex) gets
# it, every other section byte for byte but the notes (so its randomized KD-trees stay);
# written over itself too; usage errors
expect_ok add_vindex -- "$P" --add-vindex "$T/nv.avdb" -o "$T/av.avdb" -q
check add_vindex_layout python3 "$T/vw.py" "$T/av.avdb" 0 2
check add_vindex_sections_kept python3 - "$T/nv.avdb" "$T/av.avdb" <<'PY'
import struct, sys
a, b = (open(p, 'rb').read() for p in sys.argv[1:3])
def sec(d, i):
    o, s = struct.unpack_from('<QQ', d, 256 + (i - 1) * 32 + 8)
    return d[o:o + s]
for i in range(1, 11):
    if i == 3:   # the notes: the old ones, then the new lines
        assert sec(b, 3).startswith(sec(a, 3)[:-1]) and b'program avdb-build --add-vindex' in sec(b, 3)
    else:
        assert sec(a, i) == sec(b, i), i
PY
"$P" --info "$T/av.avdb" >"$T/info"
check add_vindex_info grep -q "^index_vw yes (KD-tree over the weighted lip vectors: x, y 1, z 0)" "$T/info"
check add_vindex_note grep -q "^index_vw flann kdtree_single leaf_max_size 10 weights x 1 y 1 z 0" "$T/info"
expect_ok add_vindex_in_place -- "$P" --add-vindex "$T/av.avdb" --vindex-z-weight 0.5 -o "$T/av.avdb" -q
check add_vindex_in_place_layout python3 "$T/vw.py" "$T/av.avdb" 0.5 2
expect_error add_vindex_no_vindex 2 "--add-vindex adds .*drop --no-vindex" -- \
    "$P" --add-vindex "$T/nv.avdb" --no-vindex -o "$T/bad.avdb"
expect_error add_vindex_two_modes 2 "only one of" -- \
    "$P" --add-vindex "$T/nv.avdb" --info "$T/nv.avdb" -o "$T/bad.avdb"
expect_error add_vindex_no_output 2 "no output file" -- "$P" --add-vindex "$T/nv.avdb"
expect_error add_vindex_garbage 1 "zero.avdb: not an AV database" -- \
    "$P" --add-vindex "$T/zero.avdb" -o "$T/bad.avdb"
check add_vindex_bad_no_output test ! -e "$T/bad.avdb"
