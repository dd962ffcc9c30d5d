#!/usr/bin/env bash
# Database variants (issue 9, paper Sec. 4.2's content): which AV database makes the audio
# half better. Each variant is scripts/build-avdb with some of its variant options (built under
# AVDB_VAR_WORK/NAME, its unchanged shards hard-linked from build/avdb; never touching
# build/avdb/default.avdb); each is scored by the same saved streams up to lipregress
# (PSPP + FIT, as fusion.sh and alt-takes.sh make them) through
#   lipregress --db DB --tuned [--audio-only] | compose | aveval
# Takes: `tune` (the one to choose on), the three old held-out ones (awb-hand cathy-box
# awb-far: Cohen-Massaro actors of other identities, the deciding test) and the alt- ones
# (gestural coarticulation: no longer an unseen model for a variant with gestural actors).
# Lines:
#   {"name":"avdb-variant","variant":V,"take":T,"camera":C,"mode":M,"segment":S,"frames":..,
#    "avd_cm":..,"cor":..}                     per take, camera (rgbd, colour), mode (fused =
#                                              --tuned, audio-only = --tuned --audio-only,
#                                              rgbd only: it does not see the camera), segment
#                                              (all, clear, occluded)
#   {"name":"avdb-variant-pool","variant":V,"set":"old"|"alt","camera":C,"mode":M,
#    "segments":{seg:{frames,avd_cm,cor}}}     frame-weighted over the set's takes
#   {"name":"avdb-variant-db","variant":V,"frames":N,"sessions":S,"build_s":..}
#                                              build_s: build-avdb's last full build time
#                                              (a variant's own sessions only; shards linked
#                                              from build/avdb cost nothing)
# Environment:
#   AVDB_VARIANTS  "NAME:VAR=VAL,VAR=VAL ..." (scripts/build-avdb's variables; default: the
#                  ones below); NAME default is build/avdb/default.avdb itself
#   AVDB_VAR_WORK  variants and scores (default build/bench/avdb-variants)
#   AVDB_VAR_FRONTS  where the saved streams are (TAKE-CAMERA.front; made there when missing:
#                  ~2 min per take and camera)
#   AVDB_VAR_TAKES (default "tune awb-hand cathy-box awb-far alt-hand alt-box")
# Building the default variants from nothing: about 12 CPU minutes (seal is a whole database,
# mix and voices 20 sessions each); under this session's load (15-20) 43, 19 and ~20 minutes
# of wall time. Scoring: about 2 CPU minutes per variant (11 minutes of wall time at load 18).
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
cd "$root"
export OPENBLAS_NUM_THREADS=1
B=${BIN:-bin}
W=${AVDB_VAR_WORK:-build/bench/avdb-variants}
F=${AVDB_VAR_FRONTS:-$W/fronts}
# the default variants: seal = every actor of the default list sealed (a full build); mix =
# the default database + 20 gestural sessions; seal-mix = seal + the same 20 (linked from mix:
# a merge only); voices = the default + 20 sessions in four espeak-ng voices. @W is AVDB_VAR_WORK.
add="SYN_SESSIONS=0,CATHY_EVERY=0,BASE_DB"
read -r -a variants <<<"${AVDB_VARIANTS:-default seal:CM_SEAL=1 mix:$add=build/avdb/default.avdb,GESTURAL=5,GST_FIRST=400 seal-mix:$add=@W/seal/default.avdb,GESTURAL=5,GST_FIRST=400,REUSE=@W/mix voices:$add=build/avdb/default.avdb,GST_FIRST=600,EXTRA_SESSIONS=5,EXTRA_VOICES=espeak:en-us@espeak:en-gb@espeak:en-us+f3@espeak:en-us-nyc}"
read -r -a takes <<<"${AVDB_VAR_TAKES:-tune awb-hand cathy-box awb-far alt-hand alt-box}"
[ -s build/models/face_landmark.tflite ] || . scripts/bench.d/needs.bash
needs_models avdb-variant || exit 0
mkdir -p "$W" "$F"
scripts/build-avdb >&2

# the stream up to lipregress, as fusion.sh's front()
for t in "${takes[@]}"; do
    d=build/bench/takes/$t
    scripts/make-take "$t" "$d" >&2
    for cam in rgbd colour; do
        out=$F/$t-$cam.front
        [ -s "$out" ] && continue
        if [ $cam = rgbd ]; then
            "$B/kinect-grab" --replay "$d" | "$B/facemark" | "$B/mlfit" --drop-input |
                "$B/plp-extract" | "$B/dnn-pspp" >"$out.tmp"
        else
            "$B/kinect-grab" --replay "$d/take.mp4" --fov "$(cat "$d/fov.txt")" 2>/dev/null |
                "$B/facemark" | "$B/mlfit" --no-depth --drop-input | "$B/plp-extract" |
                "$B/dnn-pspp" >"$out.tmp"
        fi
        mv "$out.tmp" "$out"
    done
done

for v in "${variants[@]}"; do
    name=${v%%:*} opts=""
    [ "$v" = "$name" ] || opts=${v#*:}
    if [ "$name" = default ]; then
        db=build/avdb/default.avdb dir=build/avdb
    else
        dir=$W/$name db=$dir/default.avdb
        mkdir -p "$dir/phones"
        # cathy's alignments are the default build's (same two-sided model)
        cp -pn build/avdb/phones/*.txt "$dir/phones/" 2>/dev/null || true
        # VAR=VAL pairs split at ',', @W -> the work directory, '@' between list items -> ' '
        IFS=, read -r -a env_opts <<<"${opts//@W/$W}"
        env REUSE=build/avdb "${env_opts[@]//@/ }" OUT="$dir" scripts/build-avdb >&2
    fi
    for t in "${takes[@]}"; do
        d=build/bench/takes/$t
        for cam in rgbd colour; do
            for m in fused audio-only; do
                [ $m = audio-only ] && [ $cam = colour ] && continue
                o=(--db "$db" --tuned); [ $m = audio-only ] && o+=(--audio-only)
                "$B/lipregress" "${o[@]}" <"$F/$t-$cam.front" | "$B/compose" |
                    "$B/aveval" --truth "$d/truth.frames" --recording "$d" --json >"$W/$name-$t-$cam-$m.json"
            done
        done
    done
    n=$("$B/avdb-build" --info "$db" 2>/dev/null | sed -n 's/^ *frames[ :]*\([0-9]*\).*/\1/p' | head -1)
    python3 - "$W" "$name" "$dir" "${n:-0}" "${takes[@]}" <<'PY'
import json, os, sys
W, name, d, n = sys.argv[1:5]
takes = sys.argv[5:]
sys.path.insert(0, "scripts/bench.d")
from aveval_pool import load, pool  # noqa: E402
def pool(rows, _pool=pool):
    return _pool(rows, ("all", "clear", "occluded"))
modes = (("rgbd", "fused"), ("colour", "fused"), ("rgbd", "audio-only"))
for t in takes:
    for cam, m in modes:
        for seg, j in load(f"{W}/{name}-{t}-{cam}-{m}.json").items():
            if seg in ("all", "clear", "occluded"):
                print(json.dumps({"name": "avdb-variant", "variant": name, "take": t, "camera": cam,
                                  "mode": m, "segment": seg, "frames": j["frames"],
                                  "avd_cm": j["avd_cm"], "cor": j.get("cor")}))
sets = {"old": [t for t in takes if t in ("awb-hand", "cathy-box", "awb-far")],
        "alt": [t for t in takes if t.startswith("alt-")]}
for s, ts in sets.items():
    if not ts:
        continue
    for cam, m in modes:
        print(json.dumps({"name": "avdb-variant-pool", "variant": name, "set": s, "takes": ts,
                          "camera": cam, "mode": m,
                          "segments": pool([load(f"{W}/{name}-{t}-{cam}-{m}.json") for t in ts])}))
sessions = sum(1 for _ in open(os.path.join(d, "sessions.txt"))) if os.path.exists(os.path.join(d, "sessions.txt")) else None
secs = None
try:
    secs = int(open(os.path.join(d, "default.seconds")).read().split()[0])
except (OSError, ValueError, IndexError):
    pass
print(json.dumps({"name": "avdb-variant-db", "variant": name, "frames": int(n), "sessions": sessions,
                  "build_s": secs}))
PY
done
