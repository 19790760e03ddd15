#!/usr/bin/env bash
# One GPU call for issue 19: the one-kernel engine (pallas), the unrolled scan (unroll) and
# today's XLA engine (planar) side by side in the same processes on the same card.  Stages in
# order of value, each under its own time limit (well inside 8 minutes together), each
# appending JSON lines to $OUT/results.jsonl, so a stage cut short or a kernel that fails to
# compile still leaves the others' figures and the error text:
#
#   bash tools/gpu_kernel_bench.sh            (carry .whl: mujoco, mujoco-mjx, evosax, cp312)
#
#   a   rollout: planar at batch 100 and 6800 (T_A1, default 70 s), then pallas at 100
#       (T_A2, 300 s: the kernel's Triton compile is the unknown; an error's text lands in
#       results.jsonl; an offline Triton 3.6 compile of it used 9.5 CPU minutes on this
#       2-core CPU without finishing)
#   u   the unrolled scan (unroll) at 100 and 6800                          T_U (60 s)
#   b   pallas at 6800 and 27200                                             T_B (100 s)
#   c   a real 100 x 60 s generation from the natural gait, sigma 0.02      T_C (90 s)
#   d   a CoMan sweep generation, 5 speeds x 4 repeats x 100 x 60 s         T_D (120 s)
#   e   rollout at 1 and 1600 (pallas and planar)                           T_E (80 s)
# STAGES (default "a,u", about 450 s) picks and orders them; b too once a2 shows the compile
# time.  Each pallas measurement
# compiles its own kernel (a new batch size, or the optimizer's jit, is a new Triton
# compile), so c, d, e go in a second call: STAGES=c,d,e.
# Files back: gpu.txt, results.jsonl, table.md, log.txt (stderr and stdout of every stage).
# Kernel settings: JAXWALK_KERNEL="block=32,k=500,warps=1" (sim/kernel.py).
set -u
source "$(dirname "$0")/gpu_env.sh"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | tee "$out/gpu.txt"
python3 -c "import jax; print('jax', jax.__version__, jax.devices())" 2>&1 | tee -a "$out/gpu.txt"
res="$out/results.jsonl"; log="$out/log.txt"
quiet() { grep --line-buffered -v "import warp\|mujoco_warp\|Failed to import"; }
stage() {   # stage NAME SECONDS ARGS...
  local name=$1 secs=$2; shift 2
  echo "== $name ($(date +%T), limit ${secs} s): $*" | tee -a "$log"
  timeout "$secs" python3 bench/bench_kernel.py "$@" --json "$res" 2>&1 | quiet >> "$log"
  local rc=${PIPESTATUS[0]}
  echo "== $name done rc=$rc ($(date +%T))" | tee -a "$log"
  if [ "$rc" = 124 ]; then   # cut at its limit: say so in the results (a compile that ran long)
    echo "{\"stage\": \"$name\", \"engine\": \"(stage)\", \"batch\": 0, \"error\": \"stage $name cut at its ${secs} s limit: $*\"}" >> "$res"
  fi
}
IFS=, read -ra todo <<< "${STAGES:-a,u}"
for st in "${todo[@]}"; do
  case "$st" in
    a) stage a1 ${T_A1:-70} rollout --engines planar --batches 100,6800
       stage a2 ${T_A2:-300} rollout --engines pallas --batches 100 ;;
    u) stage u ${T_U:-60} rollout --engines unroll --batches 100,6800 ;;
    b) stage b ${T_B:-100} rollout --engines pallas --batches 6800,27200 ;;
    c) stage c ${T_C:-90} generation --engines pallas,planar --popsize 100 ;;
    d) stage d ${T_D:-120} sweep --engines pallas,planar --popsize 100 ;;
    e) stage e ${T_E:-80} rollout --engines pallas,planar --batches 1,1600 ;;
    *) echo "unknown stage $st" | tee -a "$log" ;;
  esac
done
python3 bench/bench_kernel.py table "$res" > "$out/table.md" 2>> "$log"
cat "$out/table.md"
ls -la "$out"
