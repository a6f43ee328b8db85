#!/bin/bash
# Submits a kiln bake shared out over Slurm: a job array of N shard bakes, then a merge job
# that starts once every task of the array has succeeded.
#
#   tools/batch/slurm-submit.sh SCENE N OUT [kiln bake flags...]
#   tools/batch/slurm-submit.sh level.glb 8 /shared/baked/level --quality production
#
# Arguments:
#   SCENE   the glTF scene; every node must see it at the same path (a shared file system)
#   N       how many shards (array tasks 0 to N-1)
#   OUT     the merged bake's folder, on the shared file system: the same bits as
#           `kiln bake SCENE [flags] --out OUT` on one machine
#   flags   kiln bake's flags, passed to every shard (not --out, --shard or --resume: this
#           script sets them)
#
# Where things go (SHARDS is OUT.shards unless KILN_SHARDS says otherwise):
#   SHARDS/I/                  shard I (shard.json, tiles/); kept after the merge, remove the
#                              folder once OUT is in place
#   SHARDS/.I.checkpoint/      shard I's checkpoint while it bakes (a requeued task resumes it)
#   SHARDS/logs/kiln-bake-A_I.out, SHARDS/logs/kiln-merge-M.out
#                              the jobs' output (A the array job's id, M the merge's)
#   OUT/                       the merged bake
#
# Environment:
#   KILN          the kiln binary the jobs run [kiln from PATH]; made absolute here
#   KILN_SHARDS   the shards' folder [OUT.shards]
#   KILN_CPUS     CPUs per job (sbatch --cpus-per-task, and kiln's --threads) [4]
#   KILN_SBATCH   more sbatch options for both jobs, split at spaces, e.g.
#                 "--partition=long --time=12:00:00 --mem=16G"
#   SLURM_CONF    as for any Slurm command, where a non-default slurm.conf is
#
# Prints "ARRAY_JOB_ID MERGE_JOB_ID" on stdout (everything else goes to stderr), so a script
# can wait for them: the merged bake is done when the merge job has COMPLETED.
set -euo pipefail

usage="usage: slurm-submit.sh SCENE N OUT [kiln bake flags...]"
[[ $# -ge 3 ]] || { echo "$usage" >&2; exit 2; }
scene=$1 n=$2 out=$3
shift 3
[[ $n =~ ^[1-9][0-9]*$ ]] || { echo "slurm-submit.sh: N must be a positive integer, not '$n'" >&2; exit 2; }
for flag in "$@"; do
  case $flag in
    --out | --out=* | --shard | --shard=* | --resume)
      echo "slurm-submit.sh: $flag is set by this script; pass kiln bake's other flags" >&2
      exit 2
      ;;
  esac
done
[[ -f $scene ]] || { echo "slurm-submit.sh: $scene: no such scene file" >&2; exit 2; }

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
kiln=$(command -v "${KILN:-kiln}") || { echo "slurm-submit.sh: kiln not found (set KILN)" >&2; exit 2; }
kiln=$(realpath "$kiln")
# The jobs may start in another folder, or on another node: every path is made absolute.
scene=$(realpath "$scene")
out=$(realpath -m "$out")
shards=$(realpath -m "${KILN_SHARDS:-$out.shards}")
cpus=${KILN_CPUS:-4}
read -r -a extra <<< "${KILN_SBATCH:-}"

# Slurm opens the log files on the node before the script runs: their folder must exist.
mkdir -p "$shards/logs"

array_id=$(KILN=$kiln sbatch --parsable --export=ALL "${extra[@]}" \
  --job-name=kiln-bake --cpus-per-task="$cpus" --array="0-$((n - 1))" \
  --output="$shards/logs/%x-%A_%a.out" \
  "$here/slurm-bake.sh" bake "$scene" "$n" "$shards" "$@")
array_id=${array_id%%;*} # --parsable prints "id;cluster" on a multi-cluster setup

# afterok on the array's id waits for all its tasks; --kill-on-invalid-dep cancels the merge
# when a task fails for good instead of leaving it pending on a dependency never satisfied.
merge_id=$(KILN=$kiln sbatch --parsable --export=ALL "${extra[@]}" \
  --job-name=kiln-merge --cpus-per-task="$cpus" \
  --dependency="afterok:$array_id" --kill-on-invalid-dep=yes \
  --output="$shards/logs/%x-%j.out" \
  "$here/slurm-bake.sh" merge "$n" "$shards" "$out")
merge_id=${merge_id%%;*}

echo "kiln-bake: array job $array_id, $n shards of $scene into $shards/" >&2
echo "kiln-merge: job $merge_id after it, into $out/ (logs in $shards/logs/)" >&2
echo "$array_id $merge_id"
