# -h/--help for the bash scripts of scripts/ (sourced, never run). The usage text is the
# script's own header: the comment lines after its #! line up to the first line that is not a
# comment, each without its leading "# ", read from the file itself so that it cannot drift.
# Sourced first thing, before any work (no build, no apt, no git, no files written):
#   . "$(dirname "$0")/lib/help.sh"
#   help_check "$@"             # -h or --help among the arguments: the header on stdout, exit 0
#   help_check_no_options "$@"  # the same, and any other argument starting with "-" is a
#                               # usage error: "NAME: unknown option '-x' (see --help)" on
#                               # stderr, exit 2 (for scripts whose arguments are only names,
#                               # files and directories)
#   help_check_no_args "$@"     # the same, and any argument at all is a usage error:
#                               # "NAME: takes no arguments (got 'X'; see --help)", exit 2
#                               # (for scripts with no arguments, some set by environment
#                               # variables, where a stray `--force` or `train` would
#                               # otherwise be ignored silently)
# tests/cmd/scripts-help.sh runs every script with --help.

help_print() {
    awk 'NR == 1 && /^#!/ { next } /^#/ { sub(/^# ?/, ""); print; next } { exit }' "$0"
}

help_check() {
    local a
    for a in "$@"; do
        case $a in -h | --help) help_print; exit 0 ;; esac
    done
}

help_check_no_options() {
    help_check "$@"
    local a
    for a in "$@"; do
        case $a in -?*) echo "${0##*/}: unknown option '$a' (see --help)" >&2; exit 2 ;; esac
    done
}

help_check_no_args() {
    help_check "$@"
    [ $# -eq 0 ] && return 0
    echo "${0##*/}: takes no arguments (got '$1'; see --help)" >&2
    exit 2
}
