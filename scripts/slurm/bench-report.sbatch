#!/usr/bin/env bash
# The report of a split bench, after its cells and references (dependency afterok):
# OUT/results.csv, report.md, report.html from OUT/cells/.
#SBATCH --job-name=mlt-bench-report
#SBATCH --output=%x-%j.log
set -euo pipefail
: "${MLT:?}" "${MLT_BENCH_ARGS:?}"
read -r -a args <<< "$MLT_BENCH_ARGS"
exec "$MLT" bench "${args[@]}" --threads "${SLURM_CPUS_PER_TASK:-0}" --no-progress \
    --from-cells
