#!/usr/bin/env bash
# The GPU benchmark (issue #18, target 6): one short prepared run on a machine with an NVIDIA GPU, with the
# CPU baseline beside it in the same run.  Figures go to docs/benchmarks.md (section "GPU").
#
#   bash benchmarks/gpu.sh [OUT_DIR]        # ~10 min on one H100; writes OUT_DIR/*.log
#
# Until a GPU machine has run it, cuda_ad_spectral is tested only on CPU builds (the variant is refused in
# one line where there is no GPU); see docs/benchmarks.md.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-${OUT:-out/gpu-bench}}
mkdir -p "$OUT"
PY=${PYTHON:-.venv/bin/python}
export PYROSYNTH=${PYROSYNTH:-.venv/bin/pyrosynth}
export DRJIT_LIBLLVM_PATH=${DRJIT_LIBLLVM_PATH:-$(bash .ci/libllvm.sh)}
{ nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv || true; nproc; uptime; } > "$OUT/machine.log" 2>&1
# 1. bench_volume: quadrature vs volpath, CUDA and the CPU baseline (one round each: the device time is short)
for v in cuda_ad_spectral llvm_ad_spectral; do
  timeout 300 "$PY" benchmarks/bench_volume.py --variant "$v" --repeat 1 > "$OUT/bench_volume_$v.log" 2>&1 || echo "bench_volume $v failed: $?" >> "$OUT/errors.log"
done
# 2. the R29-like raw of the ethylene preset at 16 spp, products included (target < 10 s on one H100)
/usr/bin/time -v timeout 300 "${PYROSYNTH:-.venv/bin/pyrosynth}" render scenes/presets/ethylene_lightfield.toml --spp 16 \
  --variant cuda_ad_spectral --out "$OUT/r29_cuda" > "$OUT/r29_cuda.log" 2>&1 || echo "r29 cuda failed: $?" >> "$OUT/errors.log"
rm -rf "$OUT/r29_cuda"  # 0.5 GB of files: only the timing comes back
# 3. bench_plenoptic (R8-like raw vs perspective) on CUDA
timeout 300 "$PY" benchmarks/bench_plenoptic.py --variant cuda_ad_spectral > "$OUT/bench_plenoptic_cuda.log" 2>&1 || echo "bench_plenoptic cuda failed: $?" >> "$OUT/errors.log"
tail -n 5 "$OUT"/*.log
