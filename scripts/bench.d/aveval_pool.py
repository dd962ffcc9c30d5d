"""Shared by the fusion benchmarks (fusion.sh, avdb-variants.sh): read aveval --json output
and pool it over takes. Not a benchmark itself (scripts/bench runs bench.d/*.sh only)."""
import json


def load(path):
    """aveval --json lines of one file, keyed by segment ({} when missing or unreadable)."""
    out = {}
    try:
        for line in open(path):
            j = json.loads(line)
            out[j.get("segment", "all")] = j
    except (OSError, ValueError):
        pass
    return out


def pool(rows, segments=None):
    """Frame-weighted Avd and Cor over takes, per segment (only SEGMENTS when given)."""
    acc = {}
    for r in rows:
        for seg, j in r.items():
            n = j.get("frames", 0)
            if not n or (segments is not None and seg not in segments):
                continue
            a = acc.setdefault(seg, [0, 0.0, 0.0, 0])
            a[0] += n; a[1] += n * j["avd_cm"]
            if j.get("cor") is not None:
                a[2] += n * j["cor"]; a[3] += n
    return {seg: {"frames": a[0], "avd_cm": round(a[1] / a[0], 4),
                  "cor": round(a[2] / a[3], 3) if a[3] else None} for seg, a in acc.items()}
