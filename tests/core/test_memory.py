"""A grid that will not fit in memory is refused before it is allocated, with an estimate."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from sss_core.backends.memory import available_memory_bytes, check_memory, scene_memory_bytes
from sss_core.errors import SSSInputError
from sss_core.pipeline import Pipeline
from sss_core.settings import SceneSettings

from ..refusals import assert_one_sentence_refusal

ROOT = Path(__file__).resolve().parents[2]


def run_limited(code: str, limit_gb: float) -> subprocess.CompletedProcess[str]:
    """Python code in a process whose address space is limited, as ``ulimit -v`` does."""
    script = textwrap.dedent(f"""
        import resource
        resource.setrlimit(resource.RLIMIT_AS, ({int(limit_gb * 1024**3)}, resource.RLIM_INFINITY))
    """) + textwrap.dedent(code)
    # Few threads and malloc arenas, so that importing the libraries fits the limit on a machine with many cores
    # (each thread's arena reserves 64 MB of address space).
    env = dict(os.environ, MALLOC_ARENA_MAX="2", NUMBA_NUM_THREADS="2", OMP_NUM_THREADS="2")
    return subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, cwd=ROOT,
                          env=env)


def test_resolution_512_under_a_3_gb_limit_is_refused_before_allocating(tmp_path):
    out = run_limited(f"""
        import sys
        from sss_core.commands.cli import main
        sys.exit(main(["render", "--model", "sphere", "--resolution", "512", "--json", {str(tmp_path / "s.json")!r}]))
    """, 3)
    assert out.returncode == 2, out.stderr
    assert_one_sentence_refusal(out.stderr, names="Resolution", value="512")
    assert out.stderr.startswith("sss: Resolution 512 needs about ") and "GB is available" in out.stderr
    assert "GB is available, so choose a lower resolution." in out.stderr
    assert not (tmp_path / "s.json").exists()


def test_the_process_limit_bounds_the_available_memory():
    out = run_limited("""
        from sss_core.backends.memory import available_memory_bytes
        print(available_memory_bytes())
    """, 3)
    assert out.returncode == 0, out.stderr
    available = int(out.stdout)
    assert 0 <= available < 3 * 1024**3
    unlimited = available_memory_bytes()
    assert unlimited is None or unlimited > 0


def test_the_estimate_grows_with_voxels_channels_and_a_heterogeneous_material():
    small = scene_memory_bytes((66, 52, 66))
    assert scene_memory_bytes((132, 104, 132)) == 8 * small
    assert scene_memory_bytes((66, 52, 66), channels=1) * 3 == small
    assert scene_memory_bytes((66, 52, 66), heterogeneous=True) > 1.5 * small
    # The bunny at R = 128 measured 106 bytes a voxel (see sss_core/backends/memory.py); the estimate covers it.
    assert 106 * 130 * 101 * 129 <= scene_memory_bytes((130, 101, 129)) < 1.5 * 106 * 130 * 101 * 129
    # The wider stencils cost more per voxel (measured: 98 about 40 bytes more, 290 about 180).
    base = scene_memory_bytes((130, 101, 129))
    wide, wider = (scene_memory_bytes((130, 101, 129), neighbourhood=n) for n in (98, 290))
    assert base + 37 * 130 * 101 * 129 <= wide < wider and wider >= base + 168 * 130 * 101 * 129


#: A scene's peak growth in its own process: warm-up runs of the bunny at R=24 and of another model at the same size
#: (every library imported, every kernel compiled or loaded from numba's cache, the split-channel solver included;
#: a cold cache's compilation alone peaks near 3 GB), the peak reset
#: (``/proc/self/clear_refs``), then the scene with its radiance and κ fields, as the estimate's constants were
#: measured. Exit 3 where the kernel cannot reset the peak.
PEAK_PROBE = """
import gc, json, sys
from dataclasses import replace
from sss_core.backends.memory import scene_memory_bytes
from sss_core.pipeline import run_scene
from sss_core.settings import SceneSettings

def status(key):
    with open("/proc/self/status") as stream:
        return next(int(line.split()[1]) * 1024 for line in stream if line.startswith(key + ":"))

settings = SceneSettings(model="bunny", resolution=int(sys.argv[2]), material=sys.argv[1])
for warm_up in (replace(settings, resolution=24), replace(settings, model="sphere")):  # the mesh's kernels, the solver's
    warm = run_scene(warm_up)
    warm.radiance, warm.kappa
    del warm
gc.collect()
try:
    with open("/proc/self/clear_refs", "w") as stream:
        stream.write("5")
except OSError:
    sys.exit(3)
before = status("VmRSS")
result = run_scene(settings)
result.radiance, result.kappa
peak = status("VmHWM")
grid, used = result.grid, result.settings
radius = 0.5 * float(max(grid.occupancy.shape)) * grid.voxel_size
estimate = scene_memory_bytes(grid.occupancy.shape, heterogeneous=used.material.kind != "preset",
                              shadow_map_side=used.shadow_map_side(grid.voxel_size, radius))
print(json.dumps({"measured": peak - before, "estimate": estimate}))
"""


@pytest.mark.parametrize("material", ["marble", "veined:marble+ketchup"])
def test_the_estimate_covers_the_measured_peak_and_is_not_far_above_it(material):
    """The guard's estimate against the peak a real scene reaches (bunny, R=128), uniform and heterogeneous.

    Above it, so that the guard never lets through a grid that will not fit; within 1.5× of it, so that it does
    not refuse grids that would (measured on the 2-core CI machine: 159 against 210 MB uniform, 269 against
    342 MB veined).
    """
    import json

    done = subprocess.run([sys.executable, "-c", PEAK_PROBE, material, "128"], capture_output=True, text=True,
                          timeout=300, cwd=ROOT, env=dict(os.environ, MALLOC_ARENA_MAX="2"))
    if done.returncode == 3:
        pytest.skip("This kernel cannot reset a process's peak memory (/proc/self/clear_refs).")
    assert done.returncode == 0, done.stderr
    figures = json.loads(done.stdout.strip().splitlines()[-1])
    assert figures["measured"] <= figures["estimate"] <= 1.5 * figures["measured"], figures


def test_a_grid_no_machine_holds_is_refused_and_a_small_one_is_not():
    check_memory((16, 16, 16), resolution=14)
    with pytest.raises(SSSInputError, match=r"^Resolution 99999 needs about [\d.]+ GB for the grid and its fields; "
                                            r"[\d.]+ GB is available, so choose a lower resolution\.$"):
        check_memory((100_000, 100_000, 100_000), resolution=99999)


def test_running_out_of_memory_anyway_is_one_sentence():
    def exhausted(name: str):
        raise MemoryError

    with pytest.raises(SSSInputError, match="The mesh stage ran out of memory; choose a lower resolution"):
        Pipeline(mesh_loader=exhausted).update(SceneSettings(model="bunny", resolution=16))


def test_the_shadow_map_counts_and_a_huge_one_is_named():
    assert scene_memory_bytes((10, 10, 10), shadow_map_side=1000) == scene_memory_bytes((10, 10, 10)) + 40 * 10**6
    with pytest.raises(SSSInputError, match=r"so choose a lower resolution or a smaller shadow map\.$"):
        check_memory((10, 10, 10), resolution=8, shadow_map_side=10_000_000)
