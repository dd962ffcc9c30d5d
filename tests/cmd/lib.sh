# Shared helpers for program tests (sourced by tests/cmd/*.sh). Each check prints
# "PASS name", "FAIL name: why" or "SKIP name: reason" (tests/run counts the three apart);
# $BIN holds the programs, $TESTDATA the canned inputs, $AVFACE_SHARED the team's shared data.
set -u
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT

pass() { echo "PASS $1"; }
fail() { echo "FAIL $1: $2"; }
# skip NAME REASON: a check that cannot run here (never a PASS).
skip() { echo "SKIP $1: $2"; }

# shared_path REL: the path of REL under the shared data directory ($AVFACE_SHARED, which
# tests/run exports; else ../shared beside the checkout, else /work/shared) on stdout, exit 0
# when it exists; exit 1 (and print the path looked at) when not. The one data lookup:
#   clip=$(shared_path av-real/bbaf2n.mpg) || skip real_clip "no $clip"
shared_path() {
    local d=${AVFACE_SHARED:-}
    if [ -z "$d" ]; then
        for d in "${AVFACE_ROOT:-.}/../shared" /work/shared; do [ -d "$d" ] && break; done
    fi
    echo "$d/$1"
    [ -e "$d/$1" ]
}

# expect_error NAME EXIT_CODE STDERR_REGEX -- command...
# The command must exit with EXIT_CODE, print one line matching STDERR_REGEX on stderr that
# starts with "PROG: ", and write nothing to stdout.
expect_error() {
    local name=$1 code=$2 re=$3; shift 4
    "$@" >"$T/out" 2>"$T/err"
    local rc=$?
    local lines; lines=$(wc -l <"$T/err")
    if [ "$rc" -ne "$code" ]; then fail "$name" "exit $rc, want $code ($(head -c 200 "$T/err"))"
    elif [ -s "$T/out" ]; then fail "$name" "wrote $(stat -c %s "$T/out") bytes to stdout"
    elif [ "$lines" -ne 1 ]; then fail "$name" "stderr has $lines lines, want 1: $(head -c 300 "$T/err")"
    elif ! grep -Eq "^[a-z0-9-]+: .*$re" "$T/err"; then fail "$name" "stderr '$(cat "$T/err")' does not match '$re'"
    else pass "$name"; fi
}

# expect_ok NAME -- command...   (exit 0)
expect_ok() {
    local name=$1; shift 2
    if "$@" >"$T/out" 2>"$T/err"; then pass "$name"; else fail "$name" "exit $?: $(head -c 300 "$T/err")"; fi
}

# expect_model_filter_basics PROG VALUE_OPT: the usage checks a frame filter reading a face
# model (-m) shares: help (its "Usage: PROG" line), bad_option, needs_value (VALUE_OPT last),
# extra_arg (a positional 'x'), missing_model (-m /nonexistent.model, stdin empty).
expect_model_filter_basics() {
    local prog=$1 opt=$2
    expect_ok help -- "$BIN/$prog" --help
    check help_usage grep -q "^Usage: $prog" "$T/out"
    expect_error bad_option 2 "unknown option '--bogus'" -- "$BIN/$prog" --bogus
    expect_error needs_value 2 "needs a value" -- "$BIN/$prog" "$opt"
    expect_error extra_arg 2 "unexpected argument 'x'" -- "$BIN/$prog" x
    expect_error missing_model 1 "/nonexistent.model" -- "$BIN/$prog" -m /nonexistent.model </dev/null
}

# ARKit's 52 blendshape names, written out from Apple's list (ARFaceAnchor.BlendShapeLocation),
# not from our code, for tests of what avatar outputs name; tongueOut last.
ARKIT_NAMES="eyeBlinkLeft eyeLookDownLeft eyeLookInLeft eyeLookOutLeft eyeLookUpLeft eyeSquintLeft
eyeWideLeft eyeBlinkRight eyeLookDownRight eyeLookInRight eyeLookOutRight eyeLookUpRight
eyeSquintRight eyeWideRight jawForward jawLeft jawRight jawOpen mouthClose mouthFunnel
mouthPucker mouthLeft mouthRight mouthSmileLeft mouthSmileRight mouthFrownLeft mouthFrownRight
mouthDimpleLeft mouthDimpleRight mouthStretchLeft mouthStretchRight mouthRollLower
mouthRollUpper mouthShrugLower mouthShrugUpper mouthPressLeft mouthPressRight
mouthLowerDownLeft mouthLowerDownRight mouthUpperUpLeft mouthUpperUpRight browDownLeft
browDownRight browInnerUp browOuterUpLeft browOuterUpRight cheekPuff cheekSquintLeft
cheekSquintRight noseSneerLeft noseSneerRight tongueOut"

# check NAME CONDITION-COMMAND...
check() {
    local name=$1; shift
    if "$@"; then pass "$name"; else fail "$name" "condition failed: $*"; fi
}
