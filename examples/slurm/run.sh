#!/usr/bin/env bash
# The README's Slurm array job for real on a one-node Slurm: a small campaign (12 draws in
# 4 shards of 3) as an array job of campaign.sbatch, merged with `hinged-quad merge`, and
# compared byte for byte with the same campaign flown unsharded. Usage:
#   examples/slurm/run.sh [path/to/hinged-quad]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
bin=${1:-$repo/target/release/hinged-quad}
[ -x "$bin" ] || (cd "$repo" && cargo build --release --bin hinged-quad)
bin=$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")
runs=12 seed=5 shards=4
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
chmod 0755 "$work"

"$here/start-slurm.sh"
cd "$work"
started=$(date +%s)
HQ_BIN="$bin" HQ_RUNS=$runs HQ_SEED=$seed HQ_OUT="$work/shards" \
  sbatch --wait --array=1-$shards --export=ALL --chdir="$work" "$here/campaign.sbatch" \
  || { cat "$work"/slurm-*.out >&2 || true; "$here/stop-slurm.sh"; echo "error: the array job failed" >&2; exit 1; }
"$here/stop-slurm.sh"
echo "slurm: $shards array tasks done in $(( $(date +%s) - started )) s"
"$bin" merge --out "$work/merged" --no-plots "$work"/shards/*/campaign.json > /dev/null 2> "$work/merge.log"
"$bin" compare --monte-carlo $runs --seed $seed --no-plots --out "$work/whole" > /dev/null 2> "$work/whole.log"
cmp "$work/whole/campaign.json" "$work/merged/campaign.json"
echo "slurm: the merged campaign.json of $shards array tasks equals the unsharded one byte for byte ($runs draws)"
