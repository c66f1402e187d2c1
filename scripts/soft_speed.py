"""Time the soft model's D_T in two source trees at once, alternating call by call (docs/benchmarks.md, the soft model).

One worker process per tree (``PYTHONPATH`` set to it) runs the marble bunny at R once, then answers, call by
call, ``soft_optical_depth`` at a temperature on the same paths (with the tree's ``SoftRows`` kept where it has
them: a change of T, as the window's slider makes) and, with ``--light``, a light change through the pipeline
with the soft model at T = 0.3 (the light's azimuth moved 10°: shadow map, seeds, exact solve, D_T, shading).
The trees take turns, the order flipped every round, so both see the same load; it prints the least and the
median wall time and the least CPU time (all threads) of each. Usage::

    git archive <old-commit> | tar -x -C /tmp/old
    python scripts/soft_speed.py --trees old=/tmp/old,new=. --resolution 64 --temperatures 0.01,0.1,0.3,1 \\
        --rounds 3 --light
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path


def worker(resolution: int, light: bool) -> None:
    """Answer "T value" and "L" lines on stdin with one JSON line of timings each."""
    from dataclasses import replace

    from sss_core.lighting.light import Light, light_direction
    from sss_core.pipeline import Pipeline
    from sss_core.settings import SceneSettings
    from sss_core.solver import soft, soft_voxels

    scene = Pipeline().update(SceneSettings(model="bunny", resolution=resolution))
    adjacency = soft_voxels.voxel_adjacency(scene.grid.occupancy, scene.grid.voxel_size, neighbourhood=26)
    inputs = (adjacency, scene.attenuation, scene.paths, scene.seeds.voxel_index, scene.seeds.initial_depth)
    rows = {"rows": soft.SoftRows()} if hasattr(soft, "SoftRows") else {}
    soft_voxels.soft_optical_depth(*inputs, temperature=0.5, **rows)  # kernels loaded, rows laid out
    moving = Pipeline()
    settings = SceneSettings(model="bunny", resolution=resolution, radiance_model="soft", temperature=0.3)
    if light:
        moving.update(settings)
    print("ready", flush=True)
    azimuth = 0.0
    for line in sys.stdin:
        command, value = line.split()
        wall, cpu = time.perf_counter(), time.process_time()
        extra: dict[str, float] = {}
        if command == "T":
            soft_voxels.soft_optical_depth(*inputs, temperature=float(value), **rows)
        else:
            azimuth += 10.0
            result = moving.update(replace(settings, light=Light(direction=light_direction(azimuth, 20.0))))
            extra = {"shade": result.timings_ms["shade"], "solve": result.timings_ms["solve"]}
        print(json.dumps({"wall": 1e3 * (time.perf_counter() - wall), "cpu": 1e3 * (time.process_time() - cpu),
                          **extra}), flush=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trees", default="new=.", help="NAME=PATH,... source trees to time side by side")
    parser.add_argument("--resolution", type=int, default=64)
    parser.add_argument("--temperatures", default="0.01,0.1,0.3,1")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--light", action="store_true", help="also time a light change at T = 0.3")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        worker(args.resolution, args.light)
        return 0
    trees = dict(item.split("=", 1) for item in args.trees.split(","))
    procs = {}
    for name, tree in trees.items():
        command = [sys.executable, str(Path(__file__).resolve()), "--worker", "--resolution", str(args.resolution)]
        procs[name] = subprocess.Popen(command + (["--light"] if args.light else []), text=True,
                                       env={**os.environ, "PYTHONPATH": str(Path(tree).resolve())},
                                       stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    for proc in procs.values():
        if proc.stdout is None or proc.stdout.readline().strip() != "ready":
            print("a worker did not start", file=sys.stderr)
            return 1
    print(time.strftime("%H:%M:%S"), "load", " ".join(Path("/proc/loadavg").read_text().split()[:3]), flush=True)
    jobs = [("T", t) for t in args.temperatures.split(",")] + ([("L", "0")] if args.light else [])
    times: dict[tuple[str, tuple[str, str]], list[dict[str, float]]] = {(n, j): [] for n in trees for j in jobs}
    names = list(trees)
    for round_number in range(args.rounds):
        for job in jobs:
            for name in names if round_number % 2 == 0 else names[::-1]:
                proc = procs[name]
                assert proc.stdin is not None and proc.stdout is not None
                proc.stdin.write(f"{job[0]} {job[1]}\n")
                proc.stdin.flush()
                times[(name, job)].append(json.loads(proc.stdout.readline()))
    for proc in procs.values():
        assert proc.stdin is not None
        proc.stdin.close()
        proc.wait()
    print(time.strftime("%H:%M:%S"), "load", " ".join(Path("/proc/loadavg").read_text().split()[:3]))
    for job in jobs:
        cells = []
        for name in names:
            runs = times[(name, job)]
            walls = sorted(run["wall"] for run in runs)
            text = f"{name}: {walls[0]:.0f} ms (median {walls[len(walls) // 2]:.0f}, cpu {min(r['cpu'] for r in runs):.0f})"
            if "shade" in runs[0]:
                text += f" [shade {min(r['shade'] for r in runs):.0f}, exact solve {min(r['solve'] for r in runs):.0f}]"
            cells.append(text)
        label = f"T = {job[1]}" if job[0] == "T" else "light change at T = 0.3"
        print(f"R={args.resolution} {label}: " + " | ".join(cells))
    return 0


if __name__ == "__main__":
    sys.exit(main())
