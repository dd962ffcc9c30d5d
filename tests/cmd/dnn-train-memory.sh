# dnn-train's network size cap (issue 12): the cap comes from what training allocates (4 copies
# of every weight plus the batch's activations, lib/dnn dnn_train_bytes), so the largest network
# it accepts really trains within 1 GB, and the first one over it is refused before anything is
# read or allocated, with the sizes and the fix.
. "$(dirname "$0")/lib.sh"
P="$BIN/dnn-train"

# 12 labelled PLP frames, one utterance: one training step at --batch 1 per frame.
PYTHONPATH="$AVFACE_ROOT/tests" python3 - "$T/in.frames" <<'PY'
import struct, sys
from frames import frame, end
b, seq = b'', 0
for blk, name in enumerate((b'aa', b'iy')):
    b += frame('LABEL', seq, 60000 * blk, struct.pack('<III', 60000, 1, len(name)) + name); seq += 1
for i in range(12):
    b += frame('PLP', seq, 10000 * i + 5000, struct.pack('<II13f', 1, 13, *([1.0 - 2 * (i >= 6)] + [0.1 * i] * 12))); seq += 1
b += frame('END', seq, 120000, end(seq))
open(sys.argv[1], 'wb').write(b)
PY

# 143 -> 9000 -> 9000 -> 120: 83 M weights, 1.3 GB of training state (the fuzz run's case).
expect_error refuse_9000 2 "training would allocate 1325 MB \\(83385120 weights, 4 copies" -- \
    "$P" --hidden 9000,9000 -o "$T/big.model" "$T/in.frames"
check refuse_9000_message grep -q "give smaller widths or a smaller --batch" "$T/err"
check refuse_9000_no_file test ! -e "$T/big.model"
# The batch's activations count: a network that fits at --batch 1 does not at --batch 8192.
expect_error refuse_batch 2 "with --batch 8192: training would allocate" -- \
    "$P" --hidden 4096,4096 --batch 8192 -o "$T/b.model" "$T/in.frames"
# --resume loads two more copies (the checkpoint and its file bytes).
expect_error refuse_resume 2 "6 copies" -- \
    "$P" --hidden 6500,6500 --batch 1 --epochs 1 --val-frac 0 --checkpoint "$T/ck" --resume \
    -o "$T/r.model" "$T/in.frames"

# The estimate is what training really takes: 143 -> 2000 -> 2000 -> 120 at --batch 1 (4.4 M
# weights; 4 copies = 67 MiB, counted here from the widths, not by the program) trains with a
# peak resident memory within 16 MiB of it (the program and OpenBLAS themselves: 6 MiB for a
# tiny network). So the largest network under the 900 MiB cap stays under 1 GiB.
/usr/bin/time -f '%M' -o "$T/rss" "$P" --hidden 2000,2000 --batch 1 --epochs 1 --val-frac 0 \
    -o "$T/ok.model" "$T/in.frames" 2>"$T/ok.err"
echo "$?" >"$T/ok.rc"
check trains grep -qx 0 "$T/ok.rc"
check trained_model test -s "$T/ok.model"
est_kib=$(python3 -c "
d = [143, 2000, 2000, 120]
p = sum(d[l] * d[l + 1] + d[l + 1] for l in range(3))
print(int((4 * p + 1 * (sum(d) + 4 * max(d))) * 4 / 1024))")
# (Not under AddressSanitizer: its shadow memory and quarantine add to the resident size on
# purpose, so the peak says nothing about what training allocates.)
if ldd "$P" 2>/dev/null | grep -q libasan; then
    skip rss_matches_estimate "built with AddressSanitizer: resident memory includes its shadow and quarantine"
else
    check rss_matches_estimate bash -c "kb=\$(tail -1 '$T/rss'); [ \"\$kb\" -gt \$(($est_kib * 9 / 10)) ] && [ \"\$kb\" -lt \$(($est_kib + 16384)) ]"
fi
