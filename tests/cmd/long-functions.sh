# Tests for scripts/long-functions (issue 13: no function over 120 lines in lib/ or cmd/): on
# hand-made sources it lists exactly the functions longer than the limit, with their length
# (opening to closing brace), file, line and name, longest first; --check fails when it lists
# any; bad options are usage errors. It also reports, without failing, what the tree has today.
. "$(dirname "$0")/lib.sh"

LF=${AVFACE_ROOT:-.}/scripts/long-functions
# body N: a function body of N lines from '{' to '}' (N - 2 statements).
body() { echo "{"; for ((k = 0; k < $1 - 2; k++)); do echo "    x += $k;"; done; echo "}"; }
mkdir -p "$T/src/sub"
{
    echo "/* a comment { with a brace */"
    echo "static const int table[] = {"
    echo "    1, 2,"
    echo "};"
    echo "static int short_one(int x)"; body 120
    echo "int long_one(int x,"
    echo "             int y)"; body 121
    echo "struct s { int a; };"
} >"$T/src/a.c"
{ echo "void *longest(void)"; body 200; echo "int main(void)"; body 10; } >"$T/src/sub/b.c"

"$LF" --max 120 "$T/src" >"$T/out" 2>"$T/err"
check lists_two test "$(wc -l <"$T/out")" -eq 2
check longest_first grep -q "^200 $T/src/sub/b.c:1 longest\$" <(head -1 "$T/out")
check multiline_signature grep -q "^121 $T/src/a.c:126 long_one\$" "$T/out"
check at_limit_not_listed bash -c "! grep -q short_one '$T/out'"
"$LF" --max 199 "$T/src" >"$T/out2"
check max_option test "$(cat "$T/out2")" = "200 $T/src/sub/b.c:1 longest"
"$LF" --check --max 120 "$T/src" >/dev/null
check check_fails test $? -eq 1
"$LF" --check --max 200 "$T/src" >"$T/out3"
check check_passes test $? -eq 0 -a ! -s "$T/out3"
"$LF" --max x >/dev/null 2>"$T/err"
check bad_max test $? -eq 2
check bad_max_message grep -q "^long-functions: --max wants a number, got 'x'" "$T/err"
"$LF" --bogus >/dev/null 2>"$T/err"
check bad_option test $? -eq 2
# The tree today: a count, not a verdict (other sessions are still cutting).
n=$("$LF" | wc -l)
pass "tree_listed ($n functions over 120 lines in lib/ and cmd/)"
