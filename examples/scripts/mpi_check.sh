#!/usr/bin/env bash
# Data-parallel optimize (README "MPI"): the same short job run alone, under mpirun with
# 1, 2 and 4 ranks, and resumed on 1 rank from a checkpoint written by 2, must end with
# byte-identical grids. Installs MPICH (and libclang, for the mpi crate's bindings) where
# it can; where MPI cannot be installed it says so and skips. Run from .ci/run.
set -euo pipefail
cd "$(dirname "$0")/../.."

if ! command -v mpicc >/dev/null 2>&1 || ! ldconfig -p 2>/dev/null | grep -q libclang; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
        echo "mpi check: installing MPICH and libclang"
        { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq mpich libmpich-dev libclang-dev; } >/dev/null 2>&1 || true
    fi
fi
if ! command -v mpirun >/dev/null 2>&1 || ! command -v mpicc >/dev/null 2>&1; then
    echo "mpi check: SKIPPED: no MPI (mpirun, mpicc) and it could not be installed here (apt-get install mpich libmpich-dev libclang-dev)"
    exit 0
fi
flags=()
if mpirun --version 2>&1 | grep -q "Open MPI"; then
    flags=(--oversubscribe)
    [ "$(id -u)" = 0 ] && flags+=(--allow-run-as-root)
fi

cargo build --quiet --profile ci -p isopath-examples --bin optimize
cp target/ci/optimize target/ci/optimize-single
cargo build --quiet --profile ci -p isopath-examples --features mpi --bin optimize

job=(--stages 0:16,3:24 --views 4 --width 24 --height 24 --reference_res 32 --target_spp 8 --batch 3
     --redistance_every 2 --checkpoint_every 0 --preview_every 0)
out=$(mktemp -d)
run() { "$@" >"$out/log" 2>&1 || { cat "$out/log"; echo "mpi check: failed: $*"; exit 1; }; }
run target/ci/optimize-single "${job[@]}" --iterations 6 --fresh --out "$out/single"
run mpirun "${flags[@]}" -n 1 target/ci/optimize "${job[@]}" --iterations 6 --fresh --out "$out/n1"
run env RAYON_NUM_THREADS=1 mpirun "${flags[@]}" -n 2 target/ci/optimize "${job[@]}" --iterations 6 --fresh --out "$out/n2"
run env RAYON_NUM_THREADS=1 mpirun "${flags[@]}" -n 4 target/ci/optimize "${job[@]}" --iterations 6 --fresh --out "$out/n4"
run env RAYON_NUM_THREADS=1 mpirun "${flags[@]}" -n 2 target/ci/optimize "${job[@]}" --iterations 4 --fresh --out "$out/resumed"
run target/ci/optimize "${job[@]}" --iterations 6 --out "$out/resumed"

passed=0
failed=0
for other in n1 n2 n4 resumed; do
    if cmp -s "$out/single/result.vol" "$out/$other/result.vol"; then
        echo "mpi check: $other: parameters identical to the single process"
        passed=$((passed + 1))
    else
        echo "mpi check: $other: parameters DIFFER from the single process"
        failed=$((failed + 1))
    fi
done
if grep -q "^ranks 2; gradient exchange" "$out/n2/summary.txt"; then
    passed=$((passed + 1))
else
    echo "mpi check: the 2-rank run did not report its gradient exchange"
    failed=$((failed + 1))
fi
rm -rf "$out"
echo "mpi check: $passed passed, $failed failed"
[ "$failed" = 0 ]
