# Tests for the scripts' usage (every executable in scripts/ is a user entry point): --help and
# -h print the usage on stdout and exit 0 before doing any work, and the scripts whose
# arguments are only names and files reject an unknown option with a one-line usage error, and
# those that take no arguments reject any argument the same way (not ignore it); the Python
# scripts' usage errors are one line too (scripts/lib/one_line_args.py, not argparse's block).
# "No work" is checked from outside: each runs from a scratch copy of scripts/ (its root, where
# the scripts cd, holds nothing else: no bin/, no data/, no git) with a scratch HOME, TMPDIR and
# working directory, and with make, git, apt-get, npm, mktemp, the compilers and dpkg-query on
# PATH replaced by stubs that note the call and fail, under a 30 s timeout; the copy must be
# unchanged after it (no file or directory new, gone or touched), the scratch directories
# empty and no stub called. A --help that is gone or starts building fails here, fast, and
# never builds or writes in the checkout. A script using scripts/lib/help.sh prints its header
# comment exactly (the comment lines after #!, without the leading "# "), once.
. "$(dirname "$0")/lib.sh"
S="$AVFACE_ROOT/scripts"
# The scripts whose arguments are only names, files and directories (help_check_no_options).
NO_OPTIONS="bench fit-takes make-take train-cv train-mouth-prior"
# The scripts that take no arguments at all (help_check_no_args).
NO_ARGS="align-cathy build-avdb fetch-face-models fuzz install-deps plp-prior test train-acoustic"

R="$T/root"
mkdir -p "$R" "$T/stub"
cp -a "$S" "$R/scripts"
for tool in make git apt-get apt npm mktemp cc gcc clang clang++ dpkg-query sudo; do
    printf '#!/bin/sh\necho "%s $*" >>"%s"\nexit 1\n' "$tool" "$T/calls" >"$T/stub/$tool"
    chmod +x "$T/stub/$tool"
done
state() { (cd "$T" && find root home tmp cwd -printf '%y %p %s %T@\n' | sort); }
# run_script NAME ARGS...: runs the copy of scripts/NAME in the sandbox; $T/out, $T/err, $rc,
# $ms, and $touched (what it did that it should not; empty when nothing).
run_script() {
    local name=$1; shift
    rm -rf "${T:?}/home" "$T/tmp" "$T/cwd" "$T/calls"
    mkdir -p "$T/home" "$T/tmp" "$T/cwd"
    local before; before=$(state)
    local t0; t0=$(date +%s%N)
    (cd "$T/cwd" && env HOME="$T/home" TMPDIR="$T/tmp" PATH="$T/stub:$PATH" \
        timeout 30 "$R/scripts/$name" "$@" >"$T/out" 2>"$T/err" </dev/null)
    rc=$?
    ms=$((($(date +%s%N) - t0) / 1000000))
    touched=""
    [ -s "$T/calls" ] && touched+="ran $(head -c 200 "$T/calls" | tr '\n' ';') "
    local after; after=$(state)
    [ "$after" = "$before" ] ||
        touched+="changed files: $(diff <(echo "$before") <(echo "$after") | grep '^[<>]' | head -5 | tr '\n' ' ')"
}
header() { # the header comment of script $1, as scripts/lib/help.sh prints it
    awk 'NR == 1 && /^#!/ { next } /^#/ { sub(/^# ?/, ""); print; next } { exit }' "$S/$1"
}

n=0
for f in "$S"/*; do
    [ -f "$f" ] && [ -x "$f" ] || continue
    name=$(basename "$f") n=$((n + 1))
    run_script "$name" --help
    if [ "$rc" -ne 0 ]; then fail "$name.help" "exit $rc, want 0 ($(head -c 200 "$T/err"))"
    elif [ -n "$touched" ]; then fail "$name.help" "did work: $touched"
    elif [ -s "$T/err" ]; then fail "$name.help" "stderr: $(head -c 200 "$T/err")"
    elif ! grep -qiE "(scripts/|usage: )$name\b" "$T/out"; then
        fail "$name.help" "stdout names neither scripts/$name nor 'usage: $name': $(head -c 200 "$T/out")"
    elif [ "$ms" -gt 10000 ]; then fail "$name.help" "took $ms ms"
    else pass "$name.help"; fi
    cp "$T/out" "$T/help"
    if grep -q 'lib/help\.sh' "$f"; then
        check "$name.help_is_header" cmp -s "$T/help" <(header "$name")
    fi
    run_script "$name" -h
    if [ "$rc" -ne 0 ] || [ -n "$touched" ] || [ -s "$T/err" ]; then
        fail "$name.h" "exit $rc, ${touched:-nothing touched}, stderr: $(head -c 200 "$T/err")"
    else check "$name.h" cmp -s "$T/out" "$T/help"; fi
done
check found_scripts test "$n" -ge 20

# check_usage_error CASE WANT: the last run_script refused its arguments: exit 2, nothing done,
# nothing on stdout, exactly the one line WANT on stderr.
check_usage_error() {
    local case=$1 want=$2
    if [ "$rc" -ne 2 ]; then fail "$case" "exit $rc, want 2 ($(head -c 200 "$T/err"))"
    elif [ -n "$touched" ]; then fail "$case" "did work: $touched"
    elif [ -s "$T/out" ]; then fail "$case" "wrote to stdout: $(head -c 200 "$T/out")"
    elif [ "$(cat "$T/err")" != "$want" ]; then
        fail "$case" "stderr '$(head -c 300 "$T/err")', want '$want'"
    else pass "$case"; fi
}

for name in $NO_OPTIONS; do
    for opt in --bogus -x; do
        run_script "$name" "$opt" some-arg
        check_usage_error "$name.unknown_option$opt" "$name: unknown option '$opt' (see --help)"
    done
done

for name in $NO_ARGS; do
    grep -q '^help_check_no_args "\$@"' "$S/$name" || fail "$name.no_args_declared" "does not call help_check_no_args"
    for arg in --force train; do
        run_script "$name" "$arg"
        check_usage_error "$name.stray_argument.$arg" "$name: takes no arguments (got '$arg'; see --help)"
    done
done
# Every script using help.sh is in one of the lists or takes arguments of its own (mutants: a
# selection of mutant numbers): a new script must say which.
for f in "$S"/*; do
    [ -f "$f" ] && grep -q 'lib/help\.sh' "$f" || continue
    name=$(basename "$f")
    case " $NO_OPTIONS $NO_ARGS mutants " in
        *" $name "*) pass "$name.argument_kind_listed" ;;
        *) fail "$name.argument_kind_listed" "uses scripts/lib/help.sh but is in neither NO_OPTIONS nor NO_ARGS of this test" ;;
    esac
done

# The Python scripts with argparse options: an unknown option or a missing value is one line
# "NAME: what (see --help)", exit 2, before any work.
for f in "$S"/*; do
    [ -f "$f" ] && grep -q 'one_line_args.Parser(' "$f" || continue
    name=$(basename "$f")
    for args in "--bogus" "--work"; do
        run_script "$name" $args
        if [ "$rc" -ne 2 ]; then fail "$name.usage_one_line.$args" "exit $rc, want 2 ($(head -c 200 "$T/err"))"
        elif [ -n "$touched" ]; then fail "$name.usage_one_line.$args" "did work: $touched"
        elif [ "$(wc -l <"$T/err")" -ne 1 ] || ! grep -qE "^$name: .*$args.* \(see --help\)$" "$T/err"; then
            fail "$name.usage_one_line.$args" "stderr not one line '$name: ... $args ... (see --help)': $(head -c 300 "$T/err")"
        else pass "$name.usage_one_line.$args"; fi
    done
done
# No script builds a bare argparse parser (its usage errors are several lines).
check no_bare_argparse bash -c "! grep -l 'argparse.ArgumentParser(' '$S'/* 2>/dev/null | grep -q ."
