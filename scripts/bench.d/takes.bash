# Sourced by the benchmarks that score held-out takes (fusion*.sh, fit-*.sh, colour-front13.sh;
# not a benchmark itself: scripts/bench runs bench.d/*.sh only). Each session's held-out set has
# its own directory; the other takes of scripts/make-take live in build/bench/takes.
# take_dir NAME: the take's recording directory (relative to the repository root).
take_dir() {
    case $1 in
    n7-*) echo "build/fusion7/takes/$1" ;;
    n8-*) echo "build/fusion8/takes/$1" ;;
    n9-* | n9b-*) echo "build/fusion9/takes/$1" ;;
    n10-* | n10b-*) echo "build/fusion10/takes/$1" ;;
    n11*) echo "build/fusion11/takes/$1" ;;
    n12-* | n12b-*) echo "build/fusion12/takes/$1" ;;
    n13-* | n13b-*) echo "build/fusion13/takes/$1" ;;
    n13c-*) echo "build/h14/takes/$1" ;;
    n14-* | n14b-*) echo "build/fusion14/takes/$1" ;;
    n15-* | n15b-*) echo "build/fusion15/takes/$1" ;;
    n16-* | n16b-*) echo "build/fusion16/takes/$1" ;;
    n17-* | n17b-*) echo "build/fusion17/takes/$1" ;;
    *) echo "build/bench/takes/$1" ;;
    esac
}

# heldout_takes_ready BENCH NAME...: renders each held-out take that is missing (scripts/make-take,
# the n7- ones bench.d/fusion_takes; with $TAKE_BIN's programs, else $B's). A tuning take (tune,
# gtune, cathy-tune, train-N, look-N) is refused: one {"name":BENCH,"error":...} line on stdout
# and status 1 (the caller exits 0 after it, as every benchmark does on a line it printed).
heldout_takes_ready() {
    local bench=$1 t
    shift
    for t in "$@"; do
        case $t in tune | gtune | cathy-tune | train-* | look-*)
            echo '{"name":"'"$bench"'","error":"'"$t"' is a tuning take, not a held-out one"}'
            return 1 ;;
        esac
    done
    for t in "$@"; do
        [ -s "$(take_dir "$t")/take.mp4" ] && [ -s "$(take_dir "$t")/truth.frames" ] && continue
        case $t in
        n7-*) TAKE_BIN=${TAKE_BIN:-$B} scripts/bench.d/fusion_takes "$t" "$(take_dir "$t")" >&2 ;;
        *) TAKE_BIN=${TAKE_BIN:-$B} scripts/make-take "$t" "$(take_dir "$t")" >&2 ;;
        esac
    done
}
