#!/usr/bin/env bash
# The paper's sweep as a Slurm array job: one task per shard, each into its own database on
# shared storage, then one dependent job that merges them.
#
#   sbatch --array=1-8 examples/cluster/slurm.sh            # 8 shards
#   sbatch --dependency=afterok:<array job id> --export=ALL,MERGE=1,SHARDS=8 examples/cluster/slurm.sh
#
# A shard killed part way (pre-emption, time limit) resumes where it stopped when resubmitted:
# `sweep` stores each chunk with its completion mark in one transaction. Set OUT to a directory
# every node can read and write, BIN to the built binary (cargo build --release), GRID to a grid
# file for another grid than the paper's.
#SBATCH --job-name=origami-crawl-sweep
#SBATCH --cpus-per-task=8
#SBATCH --mem=2G
#SBATCH --time=01:00:00
#SBATCH --output=origami-crawl-%A_%a.log
set -euo pipefail
BIN=${BIN:-target/release/origami-crawl}
OUT=${OUT:-sweep-shards}
mkdir -p "$OUT"
if [[ -n "${MERGE:-}" ]]; then
  shards=()
  for i in $(seq 1 "${SHARDS:?set SHARDS to the array size}"); do shards+=("$OUT/shard-$i.db"); done
  "$BIN" merge "${shards[@]}" --into "$OUT/sweep.db"
else
  count=${SLURM_ARRAY_TASK_COUNT:?run as an array job: sbatch --array=1-N}
  index=${SLURM_ARRAY_TASK_ID}
  "$BIN" sweep --grid "${GRID:-paper}" --shard "$index/$count" --threads "${SLURM_CPUS_PER_TASK:-1}" --db "$OUT/shard-$index.db"
fi
