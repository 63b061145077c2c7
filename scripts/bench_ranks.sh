#!/usr/bin/env bash
# Interleaved timing of the confined benchmark (shared/bench/confined29k) on 1 and 2 MPI
# ranks: dem_benchmark, LIGGGHTS and LAMMPS in turn, ROUNDS rounds (default 3), then
# dem_benchmark on 3 ranks (oversubscribed on 2 cores) once for the scaling model of
# docs/benchmarks.md. Prints one line per run: program, ranks, loop time (s), and for
# dem_benchmark its communication time range per rank.
#
#   scripts/bench_ranks.sh BENCH_DIR [ROUNDS]
#   env: GB_BENCHMARK (dem_benchmark, default build/scenarios/benchmark/dem_benchmark),
#        LIGGGHTS, LMP (the peers' executables; a peer is skipped when not found),
#        STEPS (timed steps, default 2000)
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bench=$(cd "${1:?usage: bench_ranks.sh BENCH_DIR [ROUNDS]}" && pwd)
rounds=${2:-3}
steps=${STEPS:-2000}
ours=${GB_BENCHMARK:-$root/build/scenarios/benchmark/dem_benchmark}
liggghts=${LIGGGHTS:-$(command -v liggghts || true)}
lmp=${LMP:-$(command -v lmp || true)}
top=0.035478581202732
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
zcat "$bench/confined29k.data.gz" > "$work/confined29k.data"
cd "$work"
run_ours() {  # ranks (1: started on its own, as a serial run is)
  local out launch=(mpirun -np "$1")
  [ "$1" = 1 ] && launch=()
  out=$("${launch[@]}" "$ours" --bench "$bench" --case confined --steps "$steps")
  echo "dem_benchmark ranks=$1 loop=$(sed -n 's/^loop time *\([0-9.]*\) s.*/\1/p' <<<"$out") s" \
       "comm=$(sed -n 's/^communication *\([0-9.]* - [0-9.]*\) s.*/\1/p' <<<"$out") s" \
       "load=$(cut -d' ' -f1 /proc/loadavg)"
}
run_peer() {  # name executable input ranks
  [ -n "$2" ] || return 0
  local out launch=(mpirun -np "$4")
  [ "$4" = 1 ] && launch=()
  out=$("${launch[@]}" "$2" -var STEPS "$steps" -var TOP "$top" -var PX "$4" -in "$bench/$3" -log none)
  echo "$1 ranks=$4 loop=$(grep 'Loop time' <<<"$out" | tail -1 | awk '{print $4}') s load=$(cut -d' ' -f1 /proc/loadavg)"
}
for r in $(seq 1 "$rounds"); do
  echo "== round $r ($(date -u +%H:%M:%S) UTC)"
  for np in 1 2; do
    run_ours "$np"
    run_peer LIGGGHTS "$liggghts" liggghts_confined.in "$np"
    run_peer LAMMPS "$lmp" lammps_confined.in "$np"
  done
done
echo "== 3 ranks on 2 cores (oversubscribed)"
run_ours 3
