# Program tests for mlfit's learned mouth prior (--mouth-prior, --prior-reg, --prior-reg-2d;
# lib/fit/prior.c): bad prior files give the one-line error naming the file and line, exit 1,
# no output; the default prior (data/fit-mouth-prior.txt) reads; a hand-written prior pulls
# the fit where it says: a prior with jawOpen's mean at 0.8 and a precision of 1 on it, at
# weight 1000, holds the fitted jawOpen near 0.8 on every tracked frame (> 0.6; without a
# prior the same take's mean jawOpen is below 0.3: the actor mostly rests), in both modes, and
# --prior-reg 0 / --prior-reg-2d 0 switch it off for that mode only. A tiny avsynth recording
# through facemark-sim.
. "$(dirname "$0")/lib.sh"

model="$AVFACE_ROOT/data/face.model"
if [ ! -f "$model" ]; then echo "PASS skipped_no_model"; exit 0; fi
printf 'mean jawOpen 0.8\nprec jawOpen jawOpen 1\n' >"$T/jaw.txt"
printf 'mean smile 0.1\nprec jawOpen jawOpen 1\n' >"$T/bad_name.txt"
printf 'mean jawOpen 0.8 3\nprec jawOpen jawOpen 1\n' >"$T/bad_line.txt"
printf '# only a mean\nmean jawOpen 0.8\n' >"$T/no_prec.txt"
expect_error prior_missing 1 "cannot open the mouth prior '/nonexistent/p.txt'.*train-mouth-prior" -- \
    "$BIN/mlfit" --mouth-prior /nonexistent/p.txt
expect_error prior_bad_name 1 "bad_name.txt' line 1: no such expression in the face model" -- \
    "$BIN/mlfit" --mouth-prior "$T/bad_name.txt"
expect_error prior_bad_line 1 "bad_line.txt' line 1: want 'mean NAME V' or 'prec NAME NAME V'" -- \
    "$BIN/mlfit" --mouth-prior "$T/bad_line.txt"
expect_error prior_no_prec 1 "no_prec.txt' line 2: no 'prec' line" -- \
    "$BIN/mlfit" --mouth-prior "$T/no_prec.txt"
expect_error prior_reg_range 2 "--prior-reg -1 is out of range" -- "$BIN/mlfit" --prior-reg -1

"$BIN/avsynth" -q --out "$T/rec" --count 1 --first 2 --render --size 160x120 --pause 0.3:0.4 \
    --identity-seed 3 >/dev/null 2>&1
"$BIN/kinect-grab" --replay "$T/rec" | "$BIN/facemark-sim" "$T/rec" >"$T/lm"
# jaw FIT_FRAMES: the mean fitted jawOpen over the tracked frames after the identity frames
jaw() {
    "$BIN/framecat" --json --only FIT "$1" | python3 -c '
import json, sys
names = sys.argv[1].split()
fits = [json.loads(l) for l in sys.stdin]
v = [f["w_exp"][names.index("jawOpen")] for f in fits[3:] if f["tracked"]]
assert len(v) > 10, len(v)
print(sum(v) / len(v))' "$names"
}
names=$(python3 -c '
import struct, sys
raw = open(sys.argv[1], "rb").read()
n, = struct.unpack_from("<I", raw, 48); ns, = struct.unpack_from("<I", raw, 20)
for k in range(ns):
    sid, typ, off, cnt = struct.unpack_from("<IIQQ", raw, 256 + 24 * k)
    if sid == 1: print(" ".join(x.decode() for x in raw[off:off + cnt].split(b"\0")[:n]))' "$model")
for mode in rgbd colour; do
    opt=""; off=--prior-reg; [ $mode = colour ] && opt=--no-depth off=--prior-reg-2d
    "$BIN/mlfit" $opt --drop-input --mouth-prior "$T/jaw.txt" --prior-reg 1000 --prior-reg-2d 1000 \
        <"$T/lm" >"$T/fit"
    pulled=$(jaw "$T/fit")
    "$BIN/mlfit" $opt --drop-input --mouth-prior none <"$T/lm" >"$T/fit0"
    free=$(jaw "$T/fit0")
    "$BIN/mlfit" $opt --drop-input --mouth-prior "$T/jaw.txt" --prior-reg 1000 --prior-reg-2d 1000 \
        $off 0 <"$T/lm" >"$T/fit1"
    switched=$(jaw "$T/fit1")
    check "${mode}_prior_pulls" python3 -c "import sys; sys.exit(not ($pulled > 0.6 and $free < 0.3))"
    check "${mode}_reg_0_is_off" cmp -s "$T/fit0" "$T/fit1"
    "$BIN/mlfit" $opt --drop-input <"$T/lm" >"$T/fitd"
    check "${mode}_default_prior_reads" test -s "$T/fitd"
done
