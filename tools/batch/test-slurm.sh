#!/bin/bash
# Tests slurm-submit.sh and slurm-bake.sh on a real single-node Slurm: installs Slurm and
# MUNGE from Debian's packages if they are missing, starts munged, slurmctld and slurmd on
# this host (directly, no systemd), and bakes the Cornell box through slurm-submit.sh twice:
#   preview  --quality preview in N shards;
#   requeue  --quality preview --texels-per-unit 550 --max-atlas 512 in 2 shards, task 0 requeued (scontrol
#            requeue) once it has checkpointed tiles: its second run must resume them.
# Each merged bake is compared, file by file with cmp, with one `kiln bake` of the same flags.
# Prints PASS or FAIL on its last line and exits 0 or 1. Not run in CI: it needs root, starts
# daemons and takes two minutes or so.
#
#   tools/batch/test-slurm.sh
#   KILN=/path/to/kiln KILN_TEST_SHARDS=4 tools/batch/test-slurm.sh
#
# Environment:
#   KILN               the kiln binary [target/release/kiln of this checkout]; copied into the
#                      test folder first, so a rebuild during the test cannot mix two builds
#   KILN_TEST_SHARDS   N for the preview bake [3]
#   KILN_TEST_REQUEUE  0 skips the requeue bake [1]
#   KILN_TEST_DIR      the test folder [/tmp/kiln-slurm-test]; replaced at each run
#   KILN_TEST_PORT     slurmctld's port; slurmd listens on the next one [6817]
#   KILN_TEST_TIMEOUT  seconds to wait for each merge job [1800: on a shared machine a job
#                      may wait long for a slot]
#
# The test folder holds everything, so nothing in /etc is changed and the logs stay after
# the run: etc/slurm.conf, munge/ (key, munged.out), run/ (munged's socket), slurm/ (state,
# spool, slurmctld.log, slurmd.log), and for each bake NAME (preview, requeue): NAME.single/
# (the one-machine bake), NAME/ (the merged bake) and NAME.shards/ (the shards, their
# checkpoints while they run, and logs/ with each job's output). The daemons are stopped when
# the script exits, however it exits; should it be killed with SIGKILL, stop them by the pids
# in slurm/*.pid and munge/munged.pid.
#
# Slurm's jobs use at most 2 CPUs in all: the node offers what `slurmd -C` reports, and each
# job asks for one CPU (kiln --threads 1). Where /work/bin/slot exists (a machine shared by
# several builders, which allows two heavy jobs at once), every kiln run takes a slot.
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
n=${KILN_TEST_SHARDS:-3}
dir=${KILN_TEST_DIR:-/tmp/kiln-slurm-test}
port=${KILN_TEST_PORT:-6817}
timeout=${KILN_TEST_TIMEOUT:-1800}
scene=$repo/scenes/cornell-box.gltf
flags=(--quality preview)

say() { echo "test-slurm: $*"; }
since() { awk -v a="$1" -v b="$EPOCHREALTIME" 'BEGIN { printf "%.1f", b - a }'; }
fail() {
  say "$*"
  echo FAIL
  exit 1
}

[[ $(id -u) -eq 0 ]] || fail "needs root (to install packages and run slurmd)"
[[ -f $scene ]] || fail "$scene is missing"
kiln_built=${KILN:-$repo/target/release/kiln}
[[ -x $kiln_built ]] || fail "$kiln_built is missing: build it (cargo build --release) or set KILN"

# Slurm and MUNGE from Debian's packages.
if ! command -v slurmctld > /dev/null || ! command -v slurmd > /dev/null ||
  ! command -v sbatch > /dev/null || ! command -v munged > /dev/null; then
  say "installing slurmctld slurmd slurm-client munge"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
    slurmctld slurmd slurm-client munge > /dev/null
fi

# A fresh test folder (only ever one this script made, marked by .kiln-slurm-test).
if [[ -e $dir ]]; then
  [[ -f $dir/.kiln-slurm-test ]] || fail "$dir exists and is not a test folder of this script"
  rm -rf "$dir"
fi
mkdir -p "$dir"/{etc,munge,run,slurm/state,slurm/spool}
touch "$dir/.kiln-slurm-test"
cp "$kiln_built" "$dir/kiln"
kiln=$dir/kiln
if [[ -x /work/bin/slot ]]; then
  printf '#!/bin/sh\nexec /work/bin/slot %q "$@"\n' "$kiln" > "$dir/kiln-slot"
  chmod +x "$dir/kiln-slot"
  kiln=$dir/kiln-slot
fi

# The daemons this script starts, stopped on exit (after cancelling the test's jobs, should
# it stop before they end).
pids=()
array_id='' merge_id=''
stop_daemons() {
  local pid
  if [[ -n $array_id && -n $(squeue -h -j "$array_id${merge_id:+,$merge_id}" 2> /dev/null) ]]; then
    scancel "$array_id" ${merge_id:+"$merge_id"} || true
    sleep 2
  fi
  for pid in "${pids[@]}"; do
    kill "$pid" 2> /dev/null || true
  done
  for pid in "${pids[@]}"; do
    wait "$pid" 2> /dev/null || true
  done
  [[ ${#pids[@]} -eq 0 ]] || say "stopped munged, slurmctld, slurmd (pids ${pids[*]}); logs in $dir"
}
trap stop_daemons EXIT

# MUNGE, Slurm's authentication: a key of our own and a socket of our own, so that a munged
# already running on the host is neither used nor disturbed. munged wants its key folder
# private and its socket folder open to all.
chown munge:munge "$dir/munge" "$dir/run"
chmod 700 "$dir/munge"
chmod 755 "$dir/run"
runuser -u munge -- mungekey --create --keyfile="$dir/munge/munge.key"
setpriv --reuid=munge --regid=munge --init-groups munged --foreground --socket="$dir/run/munge.socket" \
  --key-file="$dir/munge/munge.key" --pid-file="$dir/munge/munged.pid" \
  --log-file="$dir/munge/munged.log" --seed-file="$dir/munge/munged.seed" \
  > "$dir/munge/munged.out" 2>&1 &
pids+=($!)
for _ in $(seq 50); do
  [[ -S $dir/run/munge.socket ]] && break
  sleep 0.2
done
munge -S "$dir/run/munge.socket" -n | unmunge -S "$dir/run/munge.socket" > /dev/null ||
  fail "munged does not answer; see $dir/munge/munged.log"

# slurm.conf: this host is the controller and the one node, with the CPUs and memory that
# slurmd -C finds (its first line, without UpTime). Root runs everything; no cgroups, no
# accounting database. MinJobAge keeps finished jobs visible to scontrol for an hour;
# cred_expire (the job credential's lifetime, 120 s by default) is also how long a requeued
# job waits before it may start again, and a job started sooner is refused ("Job credential
# revoked"), so it is shortened to 20 s for the requeue bake.
node=$(slurmd -C | head -n 1)
host=$(sed -n 's/^NodeName=\([^ ]*\).*/\1/p' <<< "$node")
[[ -n $host ]] || fail "slurmd -C printed no NodeName: $node"
cat > "$dir/etc/slurm.conf" << EOF
ClusterName=kilntest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/run/munge.socket,cred_expire=20
StateSaveLocation=$dir/slurm/state
SlurmdSpoolDir=$dir/slurm/spool
SlurmctldPidFile=$dir/slurm/slurmctld.pid
SlurmdPidFile=$dir/slurm/slurmd.pid
SlurmctldLogFile=$dir/slurm/slurmctld.log
SlurmdLogFile=$dir/slurm/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
MailProg=/bin/true
ReturnToService=2
MinJobAge=3600
$node NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=kiln Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$dir/etc/slurm.conf

slurmctld -D -f "$SLURM_CONF" > "$dir/slurm/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" > "$dir/slurm/slurmd.out" 2>&1 &
pids+=($!)
state=
for _ in $(seq 60); do
  state=$(sinfo -h -n "$host" -o %T 2> /dev/null || true)
  [[ $state == idle ]] && break
  sleep 1
done
[[ $state == idle ]] || fail "node $host is '$state', not idle; see $dir/slurm/*.log"
version=$(sinfo --version)
say "$version: controller and node $host ($(sed 's/ RealMemory.*//; s/^NodeName=[^ ]* //' <<< "$node")); load $(cut -d ' ' -f 1-3 /proc/loadavg)"

job_state() { scontrol show job -o "$1" 2> /dev/null | sed -n 's/.* JobState=\([A-Z_]*\).*/\1/p'; }

# single NAME FLAGS...: the reference, one bake on one machine into NAME.single/.
single() {
  local name=$1 t0=$EPOCHREALTIME
  shift
  "$kiln" bake "$scene" "$@" --threads 1 --out "$dir/$name.single" -q
  say "$name: single bake $(since "$t0") s"
}

# submit NAME N FLAGS...: the bake through Slurm, N shard tasks of one CPU each into
# NAME.shards/, then the merge into NAME/. Sets array_id, merge_id and t0.
submit() {
  local name=$1 shards=$2
  shift 2
  t0=$EPOCHREALTIME
  read -r array_id merge_id < <(KILN=$kiln KILN_CPUS=1 \
    "$repo/tools/batch/slurm-submit.sh" "$scene" "$shards" "$dir/$name" "$@")
  [[ -n $merge_id ]] || fail "slurm-submit.sh printed no job ids"
  say "$name: submitted array job $array_id (tasks 0-$((shards - 1))) and merge job $merge_id"
}

# finish NAME: waits for the merge, prints each job's state, exit code and run time as the
# controller recorded them, and compares NAME/ with NAME.single/: every light map (photon/)
# and scene.glb, byte for byte (report.json and report.html differ: timings, and the merge's
# own report).
finish() {
  local name=$1 merge_state='' line id task job st code run restarts log secs ok=true
  for _ in $(seq "$timeout"); do
    merge_state=$(job_state "$merge_id")
    case $merge_state in
      PENDING | RUNNING | CONFIGURING | COMPLETING | REQUEUED | "") sleep 1 ;;
      *) break ;;
    esac
  done
  say "$name: submit to merge $merge_state in $(since "$t0") s; load $(cut -d ' ' -f 1-3 /proc/loadavg)"
  while read -r line; do
    id=$(sed -n 's/^JobId=\([0-9]*\).*/\1/p' <<< "$line")
    task=$(sed -n 's/.* ArrayTaskId=\([0-9]*\).*/\1/p' <<< "$line")
    job=$(sed -n 's/.* JobName=\([^ ]*\).*/\1/p' <<< "$line")
    st=$(sed -n 's/.* JobState=\([A-Z_]*\).*/\1/p' <<< "$line")
    code=$(sed -n 's/.* ExitCode=\([0-9:]*\).*/\1/p' <<< "$line")
    run=$(sed -n 's/.* RunTime=\([0-9:-]*\).*/\1/p' <<< "$line")
    restarts=$(sed -n 's/.* Restarts=\([0-9]*\).*/\1/p' <<< "$line")
    log=$dir/$name.shards/logs/$job-$id.out
    [[ -z $task ]] || log=$dir/$name.shards/logs/$job-${array_id}_$task.out
    # kiln's own time, from its last line ("baked ... in 2.73 s ->", "merged ... in 2.31 s,"):
    # the rest of the job's run time is spent starting, and waiting for a slot
    secs=$(sed -n 's/^\(baked\|merged\) .* in \([0-9.]*\) s[ ,].*/\2/p' "$log" 2> /dev/null | tail -n 1 || true)
    say "  job $id${task:+ (${array_id}_$task)} $job: $st, exit $code, ran $run${secs:+, kiln $secs s}, restarts ${restarts:-?}"
    [[ $st == COMPLETED && $code == 0:0 ]] || ok=false
  done < <(scontrol show job -o "$array_id"; scontrol show job -o "$merge_id")
  $ok || fail "$name: a job did not complete; logs in $dir/$name.shards/logs/"

  local f rel compared=0 extra
  for f in "$dir/$name.single"/photon/* "$dir/$name.single/scene.glb"; do
    rel=${f#"$dir/$name.single/"}
    cmp "$f" "$dir/$name/$rel" || ok=false
    compared=$((compared + 1))
  done
  extra=$(cd "$dir/$name" && find photon scene.glb -type f | sort |
    comm -13 <(cd "$dir/$name.single" && find photon scene.glb -type f | sort) -)
  [[ -z $extra ]] || { say "only in $name/: $extra"; ok=false; }
  $ok || fail "$name: the merged bake differs from the single bake"
  say "$name: $compared files identical (photon/*, scene.glb) in $name/ and $name.single/"
}

# 1. The Cornell box in preview, N shards.
single preview "${flags[@]}"
submit preview "$n" "${flags[@]}"
finish preview

# 2. A requeued task resumes its checkpoint. kiln checkpoints a band of up to 32 tiles of one
# page at a time, so the Cornell box is baked finer and on small pages (--texels-per-unit 550
# --max-atlas 512: a band per 512-row page, about 20 tiles and 3 bands a shard, a few seconds
# on one thread) in 2 shards; as soon as task 0 has checkpointed its first band, it is
# requeued (Slurm stops it with SIGTERM and runs it again). Its second run must say it resumed
# those tiles, and the merge must still give the single bake's bits.
requeue_flags=(--quality preview --texels-per-unit 550 --max-atlas 512)
if [[ ${KILN_TEST_REQUEUE:-1} == 1 ]]; then
  single requeue "${requeue_flags[@]}"
  submit requeue 2 "${requeue_flags[@]}"
  checkpoint=$dir/requeue.shards/.0.checkpoint
  tiles=0
  for _ in $(seq $((timeout * 10))); do
    tiles=$(find "$checkpoint" -name '*.tile' 2> /dev/null | wc -l || true)
    [[ $tiles -eq 0 ]] || break
    [[ $(job_state "${array_id}_0") != COMPLETED ]] ||
      fail "requeue: task ${array_id}_0 finished before a tile of its checkpoint was seen"
    sleep 0.1
  done
  scontrol requeue "${array_id}_0"
  say "requeue: requeued task ${array_id}_0, tiles in its checkpoint: $tiles"
  finish requeue
  resumed=$(sed -n 's/^resuming: \([0-9]*\) finished tiles .*/\1/p' \
    "$dir/requeue.shards/logs/kiln-bake-${array_id}_0.out" | tail -n 1 || true)
  [[ ${resumed:-0} -ge 1 ]] || fail "requeue: the second run of task ${array_id}_0 resumed ${resumed:-no} tiles"
  say "requeue: the second run of ${array_id}_0 resumed $resumed finished tiles"
fi
echo PASS
