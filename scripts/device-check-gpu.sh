#!/usr/bin/env bash
# One short run on a machine with an NVIDIA GPU: install the gpu extra, run the GPU tests, then time the bunny at
# R = 128 and 256 on the gpu backend and, in the same run, on the cpu backend, and print the figures.
#
#   bash scripts/device-check-gpu.sh            # everything
#   SKIP_INSTALL=1 bash scripts/device-check-gpu.sh   # the environment is ready: tests and figures only
#   RESOLUTIONS=16,24 KEEP_WARP_DEVICE=1 SSS_WARP_DEVICE=cpu SKIP_INSTALL=1 PYTHON=.venv/bin/python \
#       bash scripts/device-check-gpu.sh            # a dry run of the script itself on a machine with no GPU
#
# It uses $PYTHON if set, else .venv/bin/python, else makes .venv (installing python3-venv and the system
# libraries first where it can, as `make setup` does), and installs the project with its gpu and test extras from
# the package registries. The figures go to out/device-check/ (JSON) and to stdout. Exit code: that of the tests.
set -uo pipefail
cd "$(dirname "$0")/.."
OUT=${DEVICE_CHECK_OUT:-out/device-check}
mkdir -p "$OUT"
step() { printf '\n== %s (%s)\n' "$1" "$(date -u +%H:%M:%S)"; }

step "machine"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader 2>/dev/null || echo "nvidia-smi: not found"
nproc; python3 --version 2>/dev/null || true

PY=${PYTHON:-}
if [ -z "$PY" ]; then
  if [ ! -x .venv/bin/python ]; then
    step "virtual environment"
    if ! python3 -m venv .venv 2>/dev/null; then
      bash scripts/install-system-deps.sh || true
      python3 -m venv .venv || { echo "device-check: cannot make a virtual environment (python3-venv)"; exit 3; }
    fi
  fi
  PY=.venv/bin/python
fi
if [ -z "${SKIP_INSTALL:-}" ]; then
  step "install (gpu and test extras)"
  bash scripts/install-system-deps.sh >/dev/null 2>&1 || echo "device-check: system libraries not installed (no root?); going on"
  "$PY" -m pip install --quiet --upgrade pip
  "$PY" -m pip install --quiet -e '.[gpu,test]' || { echo "device-check: pip install failed"; exit 3; }
fi
RESOLUTIONS=${RESOLUTIONS:-128,256}
FIRST=${RESOLUTIONS%%,*}
# The gpu backend on the real GPU: no CPU-device override.
[ -n "${KEEP_WARP_DEVICE:-}" ] || unset SSS_WARP_DEVICE

step "Warp"
"$PY" - <<'PYEOF'
from sss_core.backends.gpu.device import cuda_device_count, resolve_backend, warp_module
from sss_core.backends.gpu.memory import device_memory_report
wp = warp_module()
print("warp", wp.__version__ if wp else None, "cuda devices", cuda_device_count(), "auto ->", resolve_backend("auto"))
if wp is not None and cuda_device_count():
    d = wp.get_device("cuda:0")
    print(d.name, f"total {d.total_memory / 1e9:.1f} GB, free {d.free_memory / 1e9:.1f} GB")
print("device memory needed (GB):", device_memory_report())
PYEOF

step "GPU tests (Warp on CUDA; the CPU-device ones too)"
timeout 900 "$PY" -m pytest -q -p no:randomly -p no:xvfb tests/core/test_gpu_backend.py
tests=$?

bench() {  # name, then the bench options
  local name=$1; shift
  step "bench $name"
  timeout 900 "$PY" -m sss_core.commands.cli bench --models bunny "$@" --json "$OUT/$name.json" || echo "device-check: bench $name failed"
}
bench gpu --backend gpu --resolutions "$RESOLUTIONS" --repeats 5 --no-scipy
bench cpu --backend cpu --resolutions "$RESOLUTIONS" --repeats 5 --no-scipy
# Exactness on the GPU against scipy on the same graph, at the first resolution (scipy at 256 takes minutes).
bench gpu-vs-scipy --backend gpu --resolutions "$FIRST" --repeats 1

step "solver sweeps per round at the last resolution (same result; rounds and ms, median of 5)"
timeout 600 "$PY" - "${RESOLUTIONS##*,}" <<'PYEOF' || echo "device-check: the sweeps timing failed"
import statistics, sys, time
from sss_core.backends.gpu.device import warp_device, warp_module
from sss_core.backends.gpu.solver import SWEEPS_PER_ROUND, prepare_device_medium, solve_on_device
from sss_core.pipeline import SceneSettings, run_scene
result = run_scene(SceneSettings(model="bunny", resolution=int(sys.argv[1]), backend="gpu"))
grid, seeds, wp, device = result.grid, result.seeds, warp_module(), warp_device()
medium = prepare_device_medium(grid.occupancy, result.kappa, grid.voxel_size,
                               device_occupancy=getattr(grid, "device_occupancy", None))
print("default", SWEEPS_PER_ROUND, "device", device)
for sweeps in (2, 4, 8, 16):
    times = []
    for _ in range(5):
        start = time.perf_counter()
        paths = solve_on_device(medium, seeds.voxel_index, seeds.initial_depth, sweeps_per_round=sweeps)
        wp.synchronize_device(device)
        times.append((time.perf_counter() - start) * 1000.0)
    print(f"sweeps {sweeps:2d}: rounds {paths.rounds:4d}, solve {statistics.median(times):8.2f} ms")
PYEOF

step "figures (ms, medians; goal at R=256 on the GPU: light change <= 16, full recompute <= 50)"
"$PY" - "$OUT" <<'PYEOF'
import json, pathlib, sys
out = pathlib.Path(sys.argv[1])
rows = []
for name in ("gpu", "cpu", "gpu-vs-scipy"):
    path = out / f"{name}.json"
    if path.exists():
        rows += [dict(r, run=name) for r in json.loads(path.read_text())["results"]]
keys = ("run", "backend", "resolution", "occupied_voxels", "seeds", "full_ms", "relight_ms", "grid_ms", "medium_ms",
        "shadow_ms", "seeds_ms", "solve_ms", "shade_ms", "max_rel_diff_vs_scipy")
print("  ".join(f"{k:>13}" for k in keys))
for r in rows:
    print("  ".join(f"{r[k]:>13.4g}" if isinstance(r.get(k), float) else f"{str(r.get(k, '-')):>13}" for k in keys))
by = {(r["run"], r["resolution"]): r for r in rows}
for res in sorted({r["resolution"] for r in rows}):
    g, c = by.get(("gpu", res)), by.get(("cpu", res))
    if g and c:
        print(f"R={res}: relight gpu {g['relight_ms']:.1f} vs cpu {c['relight_ms']:.1f} ms "
              f"({c['relight_ms'] / g['relight_ms']:.1f}x), full gpu {g['full_ms']:.1f} vs cpu {c['full_ms']:.1f} ms, "
              f"solve gpu {g['solve_ms']:.1f} vs cpu {c['solve_ms']:.1f} ms")
g = by.get(("gpu", 256))
if g:
    print(f"goal R=256: light change {g['relight_ms']:.1f} ms ({'met' if g['relight_ms'] <= 16 else 'not met'}), "
          f"full recompute {g['full_ms']:.1f} ms ({'met' if g['full_ms'] <= 50 else 'not met'})")
PYEOF
exit $tests
