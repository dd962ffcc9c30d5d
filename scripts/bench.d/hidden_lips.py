"""The times (s, 4 decimals, one a line) of the LANDMARKS frames on stdin (`framecat --json
--only LANDMARKS`) whose RGB-D landmarks have at least 20 of the 40 lip points zeroed by
facemark's depth test: the frames the visual-fit benchmarks count as "hidden lips"
(fit-heldout.sh, fit-colour11.sh, fit-cv11.sh)."""
import json
import sys

# MediaPipe face-mesh indices of the outer and inner lip contours (20 each)
LIPS = [61, 185, 40, 39, 37, 0, 267, 269, 270, 409, 291, 375, 321, 405, 314, 17, 84, 181, 91, 146,
        78, 191, 80, 81, 82, 13, 312, 311, 310, 415, 308, 324, 318, 402, 317, 14, 87, 178, 88, 95]

for line in sys.stdin:
    j = json.loads(line)
    c = j["confidence"]
    if len(c) == 468 and sum(c[i] == 0 for i in LIPS) >= 20:
        print("%.4f" % (j["t_us"] / 1e6))
