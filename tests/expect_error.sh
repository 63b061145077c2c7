#!/usr/bin/env bash
# Runs a command that must fail on bad input: non-zero exit, exactly one line on stderr
# matching REGEX, (optionally) the given exit status, and (optionally) no output folder left
# behind.
#   expect_error.sh REGEX [--exit N] [--no-folder DIR] -- command args...
set -u
regex=$1; shift
nofolder=""
status=""
if [ "${1:-}" = "--exit" ]; then status=$2; shift 2; fi
if [ "${1:-}" = "--no-folder" ]; then nofolder=$2; shift 2; fi
[ "${1:-}" = "--" ] && shift
[ -n "$nofolder" ] && rm -rf "$nofolder"
err=$("$@" 2>&1 >/dev/null)
rc=$?
if [ $rc -eq 0 ]; then echo "FAIL: expected a non-zero exit status, got 0"; exit 1; fi
if [ -n "$status" ] && [ "$rc" -ne "$status" ]; then echo "FAIL: expected exit status $status, got $rc: $err"; exit 1; fi
lines=$(printf '%s\n' "$err" | grep -c .)
if [ "$lines" -ne 1 ]; then echo "FAIL: expected a one-line error, got $lines lines:"; printf '%s\n' "$err"; exit 1; fi
if ! printf '%s\n' "$err" | grep -Eq -- "$regex"; then echo "FAIL: error does not match /$regex/: $err"; exit 1; fi
if [ -n "$nofolder" ] && [ -e "$nofolder" ]; then echo "FAIL: $nofolder was created before the error"; exit 1; fi
echo "ok (exit $rc): $err"
