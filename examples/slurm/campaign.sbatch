#!/bin/bash
# One shard of a Monte Carlo campaign per array task (the README's Slurm job):
#   sbatch --array=1-N campaign.sbatch
# with the command line in $HQ_BIN (default ./hinged-quad), the campaign in $HQ_RUNS draws
# (default 100000) from $HQ_SEED (default 7), and the shards' reports under $HQ_OUT
# (default shards/). Afterwards (e.g. sbatch --dependency=afterok:<array job id>):
#   hinged-quad merge --out campaign shards/*/campaign.json
#SBATCH --job-name=hinged-quad-campaign
#SBATCH --cpus-per-task=1
#SBATCH --time=00:30:00
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail
bin=${HQ_BIN:-./hinged-quad}
out=${HQ_OUT:-shards}
"$bin" compare --monte-carlo "${HQ_RUNS:-100000}" --seed "${HQ_SEED:-7}" \
  --shard "${SLURM_ARRAY_TASK_ID}/${SLURM_ARRAY_TASK_COUNT}" \
  --jobs "${SLURM_CPUS_PER_TASK:-1}" --no-plots --out "$out/${SLURM_ARRAY_TASK_ID}" > /dev/null 2>&1
