#!/bin/bash
# One step of a kiln bake shared out over a Slurm job array: either a shard of the light map
# (as one task of the array) or the merge of all the shards (as a job that runs after the
# array). slurm-submit.sh submits both; this script is what each job runs.
#
#   sbatch --array=0-$((N-1)) slurm-bake.sh bake  SCENE N SHARDS [kiln bake flags...]
#   sbatch --dependency=afterok:ARRAY_JOB_ID slurm-bake.sh merge N SHARDS OUT
#
# Arguments:
#   SCENE   the glTF scene (.gltf or .glb), on a file system every node sees
#   N       how many shards the bake is split into (the array's size, 0-(N-1)). It is an
#           argument rather than $SLURM_ARRAY_TASK_COUNT so that one failed task resubmitted
#           alone (sbatch --array=2 ...) still bakes share 2 of N, not 2 of 1
#   SHARDS  the shared folder the shards go into: task I writes SHARDS/I/ (shard.json and
#           tiles/) and keeps its checkpoint in SHARDS/.I.checkpoint/ while it runs
#   OUT     the merged bake's folder: what `kiln bake SCENE [flags] --out OUT` on one machine
#           would write (light maps, scene.glb, report.json), bit for bit
#   flags   kiln bake's flags (--quality, --method, --seed, ...): the same for every task
#
# Environment:
#   KILN                   the kiln binary [kiln, from PATH]; slurm-submit.sh makes it absolute
#   SLURM_ARRAY_TASK_ID    set by Slurm: which shard this task bakes
#   SLURM_CPUS_PER_TASK    set by Slurm from --cpus-per-task: kiln's --threads (a --threads in
#                          the flags comes later on the command line and wins)
#
# Requeue: --requeue lets Slurm run a task again after a node failure or a preemption. The
# bake runs with --resume, so the new run reads the tiles the old one checkpointed in SHARDS/
# (a shared folder) and bakes only the rest; the result is the same bits. The logs are opened
# for appending, so a requeued task's log keeps the earlier run's lines.
#
# The directives below are defaults; options on sbatch's command line override them.
#SBATCH --job-name=kiln
#SBATCH --cpus-per-task=4
#SBATCH --requeue
#SBATCH --open-mode=append
set -euo pipefail

kiln=${KILN:-kiln}
usage="usage: slurm-bake.sh bake SCENE N SHARDS [kiln bake flags...] | merge N SHARDS OUT"
step=${1:?$usage}
shift

threads=()
if [[ -n ${SLURM_CPUS_PER_TASK:-} ]]; then
  threads=(--threads "$SLURM_CPUS_PER_TASK")
fi

case $step in
  bake)
    [[ $# -ge 3 ]] || { echo "$usage" >&2; exit 2; }
    scene=$1 n=$2 shards=$3
    shift 3
    i=${SLURM_ARRAY_TASK_ID:?"slurm-bake.sh bake runs as a task of a job array (sbatch --array=0-$((n - 1)))"}
    echo "kiln shard $i/$n of $scene on $(hostname) (job ${SLURM_JOB_ID:-?}, restart ${SLURM_RESTART_COUNT:-0})"
    exec "$kiln" bake "$scene" "${threads[@]}" "$@" --shard "$i/$n" --resume --out "$shards/$i"
    ;;
  merge)
    [[ $# -eq 3 ]] || { echo "$usage" >&2; exit 2; }
    n=$1 shards=$2 out=$3
    dirs=()
    for ((i = 0; i < n; i++)); do
      dirs+=("$shards/$i")
    done
    echo "kiln merge of $n shards in $shards on $(hostname) (job ${SLURM_JOB_ID:-?})"
    exec "$kiln" merge "${dirs[@]}" "${threads[@]}" --out "$out"
    ;;
  *)
    echo "$usage" >&2
    exit 2
    ;;
esac
