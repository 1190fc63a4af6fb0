#!/usr/bin/env bash
# A real Slurm run of docs/cluster/dataset-slurm.sh (issue 20): Debian's slurm-wlm with munge as a
# one-node cluster on this machine (slurmctld + slurmd, its own config, ports and state under a temporary
# folder), the job script submitted as an array of 3 shards into one folder, one task killed with
# SIGKILL mid-shard (a node failure, as far as the task sees), that shard resubmitted alone, the shards
# merged, and the result compared byte for byte with the unsharded run. Needs root (slurmd runs jobs as
# their user) and the slurm-wlm and munge packages (scripts/debian-packages.txt); without them it is
# skipped (exit 77). About 2 minutes. Usage: slurm_test.sh HMDSIM SOURCE_DIR
set -u
hmdsim=$(cd "$(dirname "$1")" && pwd)/$(basename "$1")
src=$(cd "$2" && pwd)
if [ "$(id -u)" -ne 0 ] || ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  echo "slurm test skipped: needs root and the slurm-wlm and munge packages (scripts/install-deps.sh)"
  exit 77
fi
tmp=$(mktemp -d /tmp/hmdsim-slurm.XXXXXX)
chmod 755 "$tmp"
failures=0
passes=0
check() {  # check NAME STATUS MESSAGE
  if [ "$2" -eq 0 ]; then passes=$((passes + 1)); else failures=$((failures + 1)); echo "FAIL: $1: $3"; fi
}
stop_cluster() {
  for pidfile in "$tmp"/slurmd.pid "$tmp"/slurmctld.pid "$tmp"/munged.pid; do
    [ -f "$pidfile" ] && kill "$(cat "$pidfile")" 2>/dev/null
  done
  sleep 1
  for pidfile in "$tmp"/slurmd.pid "$tmp"/slurmctld.pid "$tmp"/munged.pid; do
    [ -f "$pidfile" ] && kill -9 "$(cat "$pidfile")" 2>/dev/null
  done
}
trap 'stop_cluster; rm -rf "$tmp"' EXIT

# munge: its own key, socket and state, so that a munged the machine may run is left alone.
mkdir -p "$tmp/munge" && chmod 700 "$tmp/munge"
dd if=/dev/urandom of="$tmp/munge/munge.key" bs=1024 count=1 status=none && chmod 400 "$tmp/munge/munge.key"
munged --force --key-file="$tmp/munge/munge.key" --socket="$tmp/munge/socket" --pid-file="$tmp/munged.pid" \
  --log-file="$tmp/munge/munged.log" --seed-file="$tmp/munge/seed" 2>"$tmp/munge/start.err"
check munged $? "munged did not start: $(cat "$tmp/munge/start.err")"

# One node: this machine with its cores and memory; ports away from the defaults.
host=$(hostname -s)
memory_mb=$(awk '/MemTotal/ {print int($2 / 1024 * 0.9)}' /proc/meminfo)
mkdir -p "$tmp/state" "$tmp/spool" "$tmp/out"
cat >"$tmp/slurm.conf" <<CONF
ClusterName=hmdsimtest
SlurmctldHost=$host
SlurmctldPort=16817
SlurmdPort=16818
AuthType=auth/munge
AuthInfo=socket=$tmp/munge/socket
CredType=cred/munge
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/slurmctld.log
SlurmdLogFile=$tmp/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SwitchType=switch/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
NodeName=$host CPUs=$(nproc) RealMemory=$memory_mb State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$tmp/slurm.conf
slurmctld -i 2>"$tmp/slurmctld.err"; check slurmctld $? "slurmctld did not start: $(cat "$tmp/slurmctld.err")"
slurmd 2>"$tmp/slurmd.err"; check slurmd $? "slurmd did not start: $(cat "$tmp/slurmd.err")"
for _ in $(seq 1 60); do sinfo -h -o %t 2>/dev/null | grep -q idle && break; sleep 1; done
sinfo -h -o %t 2>/dev/null | grep -q idle
check node_idle $? "the node is not idle: $(sinfo 2>&1 | tail -2); $(tail -3 "$tmp/slurmctld.log" 2>/dev/null)"
if [ "$failures" -ne 0 ]; then echo "slurm test: $passes passed, $failures failed (no cluster)"; exit 1; fi

# Nine samples, three a shard (about a second each at 1 spp).
spec=$tmp/spec.json
cat >"$spec" <<EOF
{"format": "hmdsim.dataset/1", "name": "slurm", "headset": "$src/scenes/stengel2015.json", "samples": 9, "seed": 5,
 "gaze": {"yaw_deg": {"uniform": [-15, 15]}, "pitch_deg": {"uniform": [-10, 10]}},
 "eyelids": {"openness": {"uniform": [0.5, 1]}, "blink_probability": 0.2}}
EOF
"$hmdsim" dataset "$spec" -o "$tmp/reference" --threads 1 -q >/dev/null 2>"$tmp/err"
check unsharded $? "$(cat "$tmp/err")"

# The array as the docs submit it; the job script's own resources, scaled down to this node.
submit() {  # submit ARRAY [VAR=VALUE...]: the job id
  local array=$1; shift
  (cd "$tmp/out" && env "$@" SPEC="$spec" OUT="$tmp/dataset" HMDSIM="$hmdsim" \
    sbatch --parsable --array="$array" --cpus-per-task=1 --mem=1500M "$src/docs/cluster/dataset-slurm.sh")
}
job=$(submit 0-2)
check submitted $? "sbatch failed"
# Kill shard 1 (its hmdsim process: a node failure) once it has finished a sample and before it ends.
victim=""
for _ in $(seq 1 1200); do
  victim=$(pgrep -f -- "--shard 1/3" | head -1)
  [ -n "$victim" ] && [ -n "$(ls "$tmp/dataset/samples/0000" 2>/dev/null | grep -E '^[0-9]+$' | awk '$1 % 3 == 1' )" ] && break
  sleep 0.1
done
kill -9 "$victim" 2>/dev/null
check killed_a_task $? "shard 1 was not found running"
for _ in $(seq 1 600); do [ -z "$(squeue -h -j "$job" 2>/dev/null)" ] && break; sleep 1; done
state=$(sacct -n -X -j "${job}_1" -o State 2>/dev/null | head -1 | tr -d ' ')
[ -z "$state" ] && state=$(scontrol show job "${job}_1" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' | head -1)
check killed_task_failed $(( ${#state} == 0 || $(echo "$state" | grep -c FAILED) == 0 )) "shard 1's state is '$state'"
test -f "$tmp/dataset/manifest-00001-of-00003.jsonl"
check killed_left_no_manifest $(( $? == 0 )) "the killed shard wrote its manifest"
for i in 0 2; do
  test -f "$tmp/dataset/manifest-0000$i-of-00003.jsonl"; check "shard_${i}_done" $? "no manifest of shard $i: $(cat "$tmp"/out/*_"$i".log 2>/dev/null | tail -3)"
done

# Shard 1 resubmitted alone (SHARDS=3 keeps its place: index 1 of 3); --resume keeps its samples.
job2=$(submit 1 SHARDS=3)
for _ in $(seq 1 600); do [ -z "$(squeue -h -j "$job2" 2>/dev/null)" ] && break; sleep 1; done
test -f "$tmp/dataset/manifest-00001-of-00003.jsonl"
check resubmitted_shard_done $? "$(cat "$tmp"/out/hmdsim-dataset-"$job2"_1.log 2>/dev/null | tail -3)"
"$hmdsim" dataset merge "$tmp/dataset" -o "$tmp/dataset" >/dev/null 2>"$tmp/err"; check merge $? "$(cat "$tmp/err")"
rm -f "$tmp/dataset"/manifest-*.jsonl "$tmp/dataset"/.shard-*.lock
diff -r "$tmp/reference" "$tmp/dataset" >"$tmp/diff" 2>&1
check slurm_equals_unsharded $? "$(head -5 "$tmp/diff")"

echo "slurm test: $passes passed, $failures failed"
[ "$failures" -eq 0 ]
