#!/usr/bin/env bash
# One GPU call: a 100-particle warm-up search (20 s walks, obstacles and pushes as in the
# search proper) for each robot named, each for its share of the seconds given, then pack
# the run folders into $OUT/runs.tgz.  Continue any of them on the CPU with --init RUN/best.json.
#   bash tools/gpu_warmup.sh SECONDS robot[:share] ...
set -u
source "$(dirname "$0")/gpu_env.sh"
total=$1; shift
start=$(date +%s)
for spec in "$@"; do
  robot=${spec%%:*}; share=${spec#*:}; [ "$share" = "$spec" ] && share=25
  left=$(( total - ($(date +%s) - start) ))
  budget=$(( total * share / 100 )); [ $budget -gt $left ] && budget=$left
  [ $budget -lt 30 ] && break
  echo "== $robot: ${budget}s"
  python3 -m jaxwalk.cli optimize --robot "$robot" --popsize 100 --generations 400 --duration 20 \
    --sigma 0.2 --out "runs/$robot-gpu-warm" --time-budget "$budget" --reevaluations 0 2>&1 \
    | grep -v "cuda_executor\|Source Location\|external/xla" | tail -4
  python3 -m jaxwalk.cli best "runs/$robot-gpu-warm" --out "runs/$robot-gpu-warm/snapshot.json" 2>&1 | tail -1
done
tar czf "$out/runs.tgz" runs/*-gpu-warm
ls -la "$out"
