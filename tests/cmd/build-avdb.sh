# scripts/build-avdb's settings that stop it before any session is built (a whole build is
# `make avdb`, minutes: not a test): ENSEMBLE members must be model files.
. "$(dirname "$0")/lib.sh"
cd "$AVFACE_ROOT"
shared_path speech/cathy/arctic_a0001.flac >/dev/null || { skip ensemble_not_a_file "no shared speech"; exit 0; }
expect_error ensemble_not_a_file 2 "ENSEMBLE member '/nonexistent.model' is not a file" -- \
    env OUT="$T/db" ENSEMBLE=data/acoustic.model,/nonexistent.model BIN="$BIN" scripts/build-avdb
check ensemble_nothing_built test ! -e "$T/db/default.avdb"
