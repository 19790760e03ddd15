#!/usr/bin/env bash
# One GPU call that runs several searches side by side on the one card, each in its own
# process, for SECONDS each.  A generation of up to ~1600 walks costs about the same ~70 us
# per step as one of 100 (BENCHMARKS.md: the card waits on kernel launches), so jobs that
# would each leave it idle between launches share it.  Each job's folder is packed into
# $OUT/<folder name>.tgz every 20 s and at the end, so a call cut short still brings back
# the latest checkpoints; a job whose folder already holds a run is resumed.
#
#   bash tools/gpu_session.sh SECONDS JOB [JOB ...]
#     JOB = search:ROBOT:RUN_DIR[:search.py options]    (tools/search.py)
#         | sweep:RUN_DIR[:jaxwalk sweep options]        (python -m jaxwalk.cli sweep)
#
# Wheels: carry .whl (mujoco, mujoco-mjx, evosax and their needs, cp312), see README; carry
# the run folders that are to be resumed.
set -u
source "$(dirname "$0")/gpu_env.sh"
secs=$1; shift
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$out/gpu.txt"
quiet() { grep --line-buffered -v "cuda_executor\|Source Location\|external/xla\|import warp\|mujoco_warp\|Failed to import"; }
dirs=(); pids=()
for job in "$@"; do
  IFS=: read -r kind a b c <<< "$job"
  case "$kind" in
    search) robot=$a dir=$b args=${c:-}   # (search.py options hold no ':')
            if [ -f "$dir/config.json" ]; then args="--resume"; fi
            cmd="python3 tools/search.py $robot $dir --time-budget $secs $args" ;;
    sweep)  dir=$a args=${b:-}${c:+:$c}
            if [ -f "$dir/config.json" ]; then
              cmd="python3 -m jaxwalk.cli sweep --resume $dir --time-budget $secs"
            else
              cmd="python3 -m jaxwalk.cli sweep --out $dir --time-budget $secs $args"
            fi ;;
    *)      echo "unknown job $job"; exit 2 ;;
  esac
  name=$(basename "$dir")
  echo "== $name: $cmd" | tee "$out/$name.txt"
  ( timeout $((secs + 60)) $cmd 2>&1 | quiet >> "$out/$name.txt" ) &
  pids+=($!); dirs+=("$dir")
done
pack() { for d in "${dirs[@]}"; do [ -d "$d" ] && tar czf "$out/$(basename "$d").tmp" "$d" 2>/dev/null \
           && mv "$out/$(basename "$d").tmp" "$out/$(basename "$d").tgz"; done; }
( while sleep 20; do pack; done ) &
packer=$!
( while sleep 60; do nvidia-smi --query-gpu=utilization.gpu,memory.used --format=csv,noheader \
    | sed "s/^/$(date +%T) /" >> "$out/gpu.txt"; done ) &
smi=$!
wait "${pids[@]}"
kill $packer $smi 2>/dev/null
pack
tail -n 3 "$out"/*.txt
ls -la "$out"
