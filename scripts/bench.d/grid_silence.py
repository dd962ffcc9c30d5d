"""Shared by the acoustic benchmarks (acoustic.sh, silence-head.sh): score a PSPP stream's
speech/silence decision (silence element >= 0.4) on the GRID clip against its word alignment.
Not a benchmark itself (scripts/bench runs bench.d/*.sh only).

Usage: framecat --json | python3 grid_silence.py ALIGN NAME KEY VALUE
ALIGN: the clip's .align file (start end word, in 25 Hz units); prints one JSON line
{"name": NAME, "set": ..., KEY: VALUE, frame counts and rates}: word frames kept as speech,
silence frames called silence, and the lead-in before the first word called silence."""
import json
import sys


def main():
    align, name, key, value = sys.argv[1:5]
    spans = [(int(a) * 40, int(b) * 40, w) for a, b, w in (l.split() for l in open(align) if l.strip())]
    first_word = min(a for a, b, w in spans if w != "sil")
    n = {"sil": 0, "word": 0, "lead": 0}
    ok = {"sil": 0, "word": 0, "lead": 0}
    for line in sys.stdin:
        d = json.loads(line)
        if d["type"] != "PSPP":
            continue
        lab = [w for a, b, w in spans if a <= d["t_us"] < b]
        if not lab:
            continue
        k = "sil" if lab[0] == "sil" else "word"
        n[k] += 1
        ok[k] += (d["silence"] >= 0.4) == (k == "sil")
        if d["t_us"] < first_word:
            n["lead"] += 1
            ok["lead"] += d["silence"] >= 0.4
    print(json.dumps({"name": name, "set": "GRID id2_vcd_swwp2s (unseen speaker), reference = its word alignment",
                      key: value,
                      "speech_frames": n["word"], "speech_as_speech": round(ok["word"] / n["word"], 4),
                      "silence_frames": n["sil"], "silence_as_silence": round(ok["sil"] / n["sil"], 4),
                      "lead_in_frames": n["lead"], "lead_in_as_silence": round(ok["lead"] / n["lead"], 4)},
                     separators=(",", ":")))


if __name__ == "__main__":
    main()
