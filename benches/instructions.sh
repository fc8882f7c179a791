#!/usr/bin/env bash
# Instructions per allocator call (callgrind, x86-64-v3), pooled over the benchmark's four
# request kinds and five configurations, and per kind. Needs valgrind (apt-get install valgrind).
# CONFIGURATION=unfolded (a configuration name) restricts the count to one configuration.
set -euo pipefail
cd "$(dirname "$0")/.."
# x86-64-v3 code has VEX encodings valgrind 3.19 does not decode (vmovq xmm, xmm): the
# counts are for the baseline x86-64 target (SSE2), the same code as `cargo bench` runs.
export RUSTFLAGS=""
cargo build --release --example allocation_instructions >/dev/null 2>&1
bin=${CARGO_TARGET_DIR:-target}/release/examples/allocation_instructions
count() { # method passes [kind] -> total instructions
  valgrind --tool=callgrind --callgrind-out-file=/dev/null "$bin" "$@" 2>&1 >/dev/null |
    awk '/Collected :/ { print $4 }'
}
printf '| method | requests | instructions per call |\n|---|---|---|\n'
for m in pinv hierarchical qp_active_set qp_active_set_f32; do
  for kind in all hover aggressive saturated infeasible; do
    k=(); [ "$kind" = all ] || k=("$kind")
    calls=$("$bin" "$m" 1 ${k[@]+"${k[@]}"})
    one=$(count "$m" 1 ${k[@]+"${k[@]}"})
    two=$(count "$m" 2 ${k[@]+"${k[@]}"})
    printf '| %s | %s | %s |\n' "$m" "$kind" "$(( (two - one) / calls ))"
  done
done
