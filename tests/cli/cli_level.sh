#!/bin/sh
# --level: rigid writes I_o and no modal keys; first adds I5 and I8; second
# adds I9 (top-level keys, two-space indent); an unknown level is a usage error (exit 2) that writes nothing.
#   usage: cli_level.sh FLEXINV DATA_DIR WORK_DIR
set -u
cli=$1 data=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
fail=0
run() { "$cli" eval --mass "$data/rod/M.mtx" --stiffness "$data/rod/K.mtx" \
        --nodes "$data/rod/nodes.csv" --layout ux --modes 2 --quiet "$@"; }
has() { grep -q "^  \"$2\"" "$1" || { echo "FAIL: $1 lacks $2"; fail=1; }; }
lacks() { ! grep -q "^  \"$2\"" "$1" || { echo "FAIL: $1 has $2"; fail=1; }; }
run --level rigid --output "$work/rigid.json" || { echo "FAIL: rigid exit $?"; fail=1; }
run --level first --output "$work/first.json" || { echo "FAIL: first exit $?"; fail=1; }
run --level second --output "$work/second.json" || { echo "FAIL: second exit $?"; fail=1; }
has "$work/rigid.json" I_o; lacks "$work/rigid.json" M_of; lacks "$work/rigid.json" I5
has "$work/first.json" I5; has "$work/first.json" I8; lacks "$work/first.json" I9
has "$work/second.json" I5; has "$work/second.json" I9
run --level third --output "$work/bad.json" 2>"$work/bad.err"
rc=$?
[ "$rc" -eq 2 ] || { echo "FAIL: bad level exit $rc, want 2"; fail=1; }
[ ! -e "$work/bad.json" ] || { echo "FAIL: bad level wrote output"; fail=1; }
grep -q "level" "$work/bad.err" || { echo "FAIL: message does not name --level"; fail=1; }
[ $fail -eq 0 ] && echo "cli_level: 12 checks, 0 failed" || echo "cli_level: failed"
exit $fail
