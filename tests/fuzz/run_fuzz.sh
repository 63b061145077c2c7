#!/usr/bin/env bash
# Runs every fuzz target of BUILD_DIR (built with -DGB_FUZZ=ON, target gb_fuzz) from its seed
# corpus, one target at a time, and prints the executions and findings of each.
#   tests/fuzz/run_fuzz.sh BUILD_DIR --time SECONDS   (per target)
#   tests/fuzz/run_fuzz.sh BUILD_DIR --runs N         (per target)
#   [--only TARGET]
# The working corpus grows in BUILD_DIR/fuzz_corpus/<target>; a crashing input is kept as
# BUILD_DIR/fuzz_artifacts/<target>-crash-*. Exit status 1 if any target found a crash.
set -u
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
build=$(cd "$1" && pwd); shift
limit="-max_total_time=60"
only=""
while [ $# -gt 0 ]; do
  case $1 in
    --time) limit="-max_total_time=$2"; shift 2 ;;
    --runs) limit="-runs=$2"; shift 2 ;;
    --only) only=$2; shift 2 ;;
    *) echo "run_fuzz.sh: unknown option '$1'" >&2; exit 2 ;;
  esac
done
bin="$build/tests/fuzz"
# Campaign speed: no allocation stacks, no malloc fill, a smaller quarantine (ASan still
# catches every bad access; re-run a crashing input without these for the allocation stack).
export ASAN_OPTIONS=${ASAN_OPTIONS:-malloc_context_size=0:max_malloc_fill_size=0:quarantine_size_mb=16}
mkdir -p "$build/fuzz_artifacts"
failed=0
for t in stl data_file prm lab_csv checkpoint; do
  [ -n "$only" ] && [ "$only" != "$t" ] && continue
  exe="$bin/fuzz_$t"
  if [ ! -x "$exe" ]; then echo "fuzz_$t: not built"; failed=1; continue; fi
  corpus="$build/fuzz_corpus/$t"
  mkdir -p "$corpus"
  [ -d "$here/corpus/$t" ] && cp -n "$here/corpus/$t"/* "$corpus"/ 2>/dev/null
  if [ "$t" = checkpoint ] && [ -z "$(ls -A "$corpus")" ]; then
    GB_FUZZ_WRITE_SEEDS="$corpus" "$exe" -runs=0 "$corpus" >/dev/null 2>&1
  fi
  log="$build/fuzz_artifacts/fuzz_$t.log"
  opts=$ASAN_OPTIONS
  # The checkpoint target counts std::bad_alloc of a corrupted count as a finding (see
  # fuzz_checkpoint.cc); .prm parsing is dominated by deal.II's allocations: no quarantine.
  [ "$t" = checkpoint ] && opts="$opts:allocator_may_return_null=1:max_allocation_size_mb=2048"
  [ "$t" = prm ] && opts="$opts:quarantine_size_mb=0:thread_local_quarantine_size_kb=0"
  start=$(date +%s)
  # -close_fd_mask=3: the targets' own output (none expected) is not interleaved.
  # GB_FUZZ_EXTRA: more libFuzzer options, e.g. "-fork=1 -ignore_crashes=1 -ignore_timeouts=1"
  # to go on past findings and count them.
  ASAN_OPTIONS=$opts "$exe" $limit ${GB_FUZZ_EXTRA:-} -malloc_limit_mb=4096 -max_len=1024 -timeout=20 -rss_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix="$build/fuzz_artifacts/$t-" "$corpus" >"$log" 2>&1
  rc=$?
  secs=$(( $(date +%s) - start ))
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  [ -z "$runs" ] && runs=$(sed -n 's/^Done \([0-9]*\) runs.*/\1/p' "$log" | tail -1)
  # Fork mode: the last progress line "#N: cov: ... oom/timeout/crash: a/b/c ...".
  [ -z "$runs" ] && runs=$(sed -n 's/^#\([0-9]*\): cov:.*/\1/p' "$log" | tail -1)
  grep -h "oom/timeout/crash" "$log" | tail -1 | sed 's/.*\(oom\/timeout\/crash: [0-9\/]*\).*/  \1/' 
  if [ $rc -ne 0 ]; then
    failed=1
    echo "fuzz_$t: FAILED after ${runs:-?} executions in ${secs} s (exit $rc); see $log and $build/fuzz_artifacts/$t-*"
    grep -m3 -E "ERROR|SUMMARY|runtime error|deadly signal" "$log"
  else
    echo "fuzz_$t: ${runs:-?} executions in ${secs} s, no crash ($(ls "$corpus" | wc -l) corpus files)"
    grep -h "findings:" "$log" | tail -1
  fi
done
exit $failed
