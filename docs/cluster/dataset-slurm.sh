#!/usr/bin/env bash
# A Slurm job array rendering one hmdsim dataset in N shards (docs/dataset.md, "On a cluster").
# Every array task renders shard $SLURM_ARRAY_TASK_ID of N into the shared folder; a requeued or
# re-submitted task resumes its shard. When all tasks are done, join the shards' manifests:
#   sbatch --dependency=afterok:<jobid> --wrap "hmdsim dataset merge $OUT -o $OUT"
#
# Submit:  SPEC=train.json OUT=/shared/datasets/train sbatch --array=0-31 docs/cluster/dataset-slurm.sh
#SBATCH --job-name=hmdsim-dataset
#SBATCH --cpus-per-task=8
#SBATCH --mem=4G
#SBATCH --time=04:00:00
#SBATCH --requeue
#SBATCH --output=hmdsim-dataset-%A_%a.log
set -euo pipefail
: "${SPEC:?set SPEC to the dataset SPEC file}"
: "${OUT:?set OUT to the dataset folder on a shared file system}"
HMDSIM=${HMDSIM:-hmdsim}
# Shard i of N from the task's place in the array (any first index; the step must be 1); with SHARDS=N
# the task id is the shard itself, to resubmit some shards alone: SHARDS=32 sbatch --array=7,19 ...
# (tests/slurm_test.sh runs this script on a one-node cluster: an array of 3, one task killed and
# resubmitted so, merged, byte-identical to the unsharded run).
if [ -n "${SHARDS:-}" ]; then
  N=$SHARDS
  I=${SLURM_ARRAY_TASK_ID:?run as a job array (sbatch --array=...)}
else
  N=${SLURM_ARRAY_TASK_COUNT:?run as a job array (sbatch --array=0-(N-1))}
  I=$(( SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN ))
fi
# --resume: a task that was killed, preempted or requeued keeps the samples it finished.
exec "$HMDSIM" dataset "$SPEC" -o "$OUT" --shard "$I/$N" --resume --threads "${SLURM_CPUS_PER_TASK:-0}" --quiet
