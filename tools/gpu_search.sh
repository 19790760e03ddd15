#!/usr/bin/env bash
# One GPU call for a robot's first gait: tools/search.py with 100-particle instances for
# SECONDS, the run folder packed into $OUT/run.tgz every 15 s (so a call cut short still
# brings back its latest checkpoint) and at the end.  Continue it on the CPU with --resume.
#   bash tools/gpu_search.sh SECONDS ROBOT RUN_DIR [search.py options]
set -u
source "$(dirname "$0")/gpu_env.sh"
secs=$1 robot=$2 dir=$3; shift 3
nvidia-smi --query-gpu=name --format=csv,noheader | tee "$out/gpu.txt"
( while sleep 15; do [ -d "$dir" ] && tar czf "$out/run.tmp.tgz" "$dir" 2>/dev/null \
    && mv "$out/run.tmp.tgz" "$out/run.tgz"; done ) &
packer=$!
python3 tools/search.py "$robot" "$dir" --time-budget "$secs" "$@" 2>&1 \
  | grep -v "cuda_executor\|Source Location\|external/xla\|import warp\|mujoco_warp" | tee "$out/search.txt"
kill $packer
tar czf "$out/run.tgz" "$dir"
ls -la "$out"
