#!/usr/bin/env bash
# The CUDA checks of the zoo in one run, sized for about 12 minutes on one GPU:
#   1. the test suite (its CUDA tests run where a GPU is present);
#   2. sparse conv and whole MinkUNet against spconv's CUDA build (when spconv imports);
#   3. MinkUNet with AMP off and on, and every family's full-size config: s/iter, peak memory.
# Usage: OUT=/some/dir bash tools/gpu_checks.sh   (OUT defaults to work_dirs/gpu_checks)
# Every step writes its log to $OUT; the benchmarks rewrite their sections of docs/benchmarks.md,
# which is copied to $OUT at the end. A step that fails or runs past its limit is logged and skipped.
set -u
cd "$(dirname "$0")/.."
OUT="${OUT:-work_dirs/gpu_checks}"
mkdir -p "$OUT"
PY="${PY:-python}"

step() {  # step NAME SECONDS CMD...
    local name="$1" limit="$2"
    shift 2
    echo "== $name (limit ${limit}s): $*" | tee -a "$OUT/summary.txt"
    local t0=$SECONDS
    timeout "$limit" "$@" > "$OUT/$name.log" 2>&1
    echo "   rc $? in $((SECONDS - t0)) s" | tee -a "$OUT/summary.txt"
}

nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv > "$OUT/gpu.txt" 2>&1
"$PY" -c "import torch; print(torch.__version__, torch.version.cuda, torch.cuda.get_device_name(0))" >> "$OUT/gpu.txt" 2>&1

step tests 240 "$PY" -m pytest -q -x tests
if "$PY" -c "import spconv.pytorch" 2> /dev/null; then
    "$PY" -c "import spconv; print('spconv', spconv.__version__)" >> "$OUT/gpu.txt" 2>&1
    step sparse_vs_spconv 120 "$PY" tools/benchmark.py sparse --device cuda --sizes 100000 300000 --channels 32 64
    step models_vs_spconv 150 "$PY" tools/benchmark.py models --vs-spconv --device cuda --repeat 3
else
    echo "spconv does not import here: the spconv comparisons are skipped" | tee -a "$OUT/summary.txt"
fi
step train_speed 240 "$PY" tools/benchmark.py train_speed --device cuda --iters 20 --warmup 3 --amp off,on
cp docs/benchmarks.md "$OUT/benchmarks.md"
