# avsynth's second coarticulation model (--coart gestural) and its look options: bad values,
# defaults still byte-identical to the renders before these options existed, a look changes
# the colour images only, the gestural actor changes the truth only.
. "$(dirname "$0")/lib.sh"
A="$BIN/avsynth"
cd "$AVFACE_ROOT"

expect_ok looks_help -- "$A" --help
check looks_help_names bash -c "grep -q -- '--coart M' '$T/out' && grep -q -- '--shading S' '$T/out'"
expect_error coart_bad 2 "--coart wants cohen-massaro or gestural, got 'ohman'" -- "$A" --out "$T/x" --coart ohman
expect_error shading_bad 2 "--shading wants lambert, specular or flat, got 'glossy'" -- "$A" --out "$T/x" --shading glossy
expect_error skin_two_values 2 "--skin wants three numbers a,b,c, got '0.5,0.4'" -- "$A" --out "$T/x" --skin 0.5,0.4
expect_error skin_out_of_range 2 "--skin value 1.5 is out of range" -- "$A" --out "$T/x" --skin 1.5,0.4,0.3
expect_error light_dir_zero 2 "--light-dir wants a non-zero direction, got '0,0,0'" -- "$A" --out "$T/x" --light-dir 0,0,0
expect_error light_level_range 2 "--light-level 0 is out of range" -- "$A" --out "$T/x" --light-level 0
expect_error blur_range 2 "--blur 11 is out of range" -- "$A" --out "$T/x" --blur 11

# Defaults unchanged: md5 of a short default run made with avsynth at 5a8aa8b, before --coart
# and the look options (same face model; another model or flite gives other bytes, so the
# check skips then).
ref_model=1f10c29bce354bfe3d0e9e21122452f7
if [ "$(md5sum <data/face.model | cut -d' ' -f1)" != "$ref_model" ]; then
    skip defaults_byte_identical "data/face.model is not the model the reference was made with"
else
    "$A" -q --out "$T/def" --count 1 --seed 9001 --render --size 160x120 --occlude 0.5:1.5 \
        --light-change 1:2 2>"$T/def.err"
    (cd "$T/def" && md5sum truth.frames audio.wav markers.c3d color/000040.png depth/000040.exr) >"$T/def.md5"
    cat >"$T/ref.md5" <<'EOF'
357bf7564cdd80f7ae5d5ded84cbb632  truth.frames
c17e695b725acaaf791c989ae1fb90bc  audio.wav
8531f6958eada1b58b660118884d4f85  markers.c3d
4c14e3d51ca2c5efb9829503d22cc21a  color/000040.png
1226934742342252a2104d10ac219a97  depth/000040.exr
EOF
    check defaults_byte_identical cmp -s "$T/def.md5" "$T/ref.md5"
fi

# A look: the same performance and depth, other colour.
common=(-q --count 1 --seed 77 --render --size 64x48 --occlude 1:2)
"$A" "${common[@]}" --out "$T/plain"
"$A" "${common[@]}" --out "$T/look" --skin 0.5,0.35,0.25 --skin-texture 0.6 --shading specular \
    --light-dir -1,0.5,0.6 --light-color 1,0.9,0.8 --light-level 0.6 --exposure -0.5 \
    --camera-noise 4 --blur 0.8 --wall 0.3,0.4,0.5
check look_same_truth cmp -s "$T/plain/truth.frames" "$T/look/truth.frames"
check look_same_depth cmp -s "$T/plain/depth/000020.exr" "$T/look/depth/000020.exr"
check look_other_colour bash -c "! cmp -s '$T/plain/color/000020.png' '$T/look/color/000020.png'"
check look_recorded grep -q '^look_shading specular$' "$T/look/recording.txt"
check plain_no_look_lines bash -c "! grep -q '^look_\|^coart' '$T/plain/recording.txt'"
# darker: the look's light level 0.6 and -0.5 EV lower the mean grey of the frame
mean() { ffmpeg -loglevel error -i "$1" -f rawvideo -pix_fmt rgb24 - | python3 -c '
import sys; d = sys.stdin.buffer.read(); print(sum(d) / max(len(d), 1))'; }
check look_darker python3 -c "import sys; a=float(sys.argv[1]); b=float(sys.argv[2]); sys.exit(0 if 0 <= b < a - 10 else 1)" \
    "$(mean "$T/plain/color/000020.png")" "$(mean "$T/look/color/000020.png")"

# The gestural actor: the same speech, another (deterministic) mouth.
"$A" -q --count 1 --seed 77 --out "$T/g1" --coart gestural
"$A" -q --count 1 --seed 77 --out "$T/g2" --coart gestural
"$A" -q --count 1 --seed 77 --out "$T/cm"
check gestural_same_audio cmp -s "$T/g1/audio.wav" "$T/cm/audio.wav"
check gestural_other_truth bash -c "! cmp -s '$T/g1/truth.frames' '$T/cm/truth.frames'"
check gestural_deterministic cmp -s "$T/g1/truth.frames" "$T/g2/truth.frames"
check gestural_recorded grep -q '^coart gestural$' "$T/g1/recording.txt"
