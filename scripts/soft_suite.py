"""The soft model against the path tracer over a few scenes and temperatures: the table of docs/benchmarks.md.

For each scene (a model lit from the ``front`` or the ``back``, as the accuracy suite lights them, in
``marble,eta=1``), the pipeline runs once; then :func:`sss_core.compare.compare` measures ``dijkstra``
(T = 0), ``voxel-diffusion`` and ``dijkstra-spreading`` against ``path-traced``, and ``dijkstra-soft`` at
each temperature and level (the reference is read back from the image cache after the first comparison).
Each scene's rows are written to ``OUT/soft-suite.csv`` as soon as it is done, and the Markdown table with
the best T per scene and overall is printed at the end (``OUT/soft-suite.md``).

Usage (from the repository root)::

    python scripts/soft_suite.py --out soft-suite --scenes bunny:back,bunny:front,sphere:back,sphere:front,torus:back \\
        --resolution 64 --width 160 --height 120 --spp 64 --temperatures 0.03,0.1,0.3,1

A scene already in the CSV is not run again (delete the file to start over).
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import sys
import time
from pathlib import Path
from typing import Any

COLUMNS = ("scene", "method", "temperature", "level", "relative_rmse", "relative_rmse_debiased",
           "correlation_log_luminance", "best_scale", "contrast_stops", "reference_contrast_stops",
           "reference_relative_noise", "time_s")


def _rows(comparison: Any, scene: str, names: dict[str, tuple[str, float | None, str]]) -> list[dict[str, Any]]:
    from sss_core.compare.suite_table import comparison_table

    out = []
    for row in comparison_table(comparison):
        if row["method"] not in names:
            continue
        method, temperature, level = names[row["method"]]
        out.append({**{key: row.get(key) for key in COLUMNS}, "scene": scene, "method": method,
                    "temperature": temperature, "level": level})
    return out


def run_scene(model: str, lighting: str, *, resolution: int, width: int, height: int, spp: int,
              temperatures: list[float], material: str) -> list[dict[str, Any]]:
    """Every row of one scene: the three reference methods and the soft model at each T and level."""
    from sss_core.compare import compare
    from sss_core.compare.suite import scene_light_direction
    from sss_core.lighting.light import Light
    from sss_core.medium.material import MaterialSpec
    from sss_core.pipeline import Pipeline
    from sss_core.settings import SceneSettings

    settings = SceneSettings(model=model, resolution=resolution, material=MaterialSpec.parse(material),
                             light=Light(direction=scene_light_direction(lighting)))  # type: ignore[arg-type]
    scene = Pipeline().update(settings)
    label = f"{model}, {lighting}-lit"
    traced = {"width": width, "height": height, "spp": spp}
    start = time.perf_counter()
    base = compare(scene, ["path-traced", "dijkstra", "dijkstra-spreading", "voxel-diffusion"],
                   reference="path-traced", options={"path-traced": traced})
    print(f"{label}: reference and the three methods in {time.perf_counter() - start:.1f} s", flush=True)
    rows = _rows(base, label, {"path-traced": ("path-traced", None, ""), "dijkstra": ("dijkstra-soft", 0.0, "paper"),
                               "dijkstra-spreading": ("dijkstra-spreading", None, ""),
                               "voxel-diffusion": ("voxel-diffusion", None, "")})
    for temperature in temperatures:
        for level in ("paper", "spreading"):
            start = time.perf_counter()
            soft = compare(scene, ["path-traced", "dijkstra-soft"], reference="path-traced",
                           options={"path-traced": traced, "dijkstra-soft": {"temperature": temperature, "level": level}})
            rows += _rows(soft, label, {"dijkstra-soft": ("dijkstra-soft", temperature, level)})
            print(f"{label}: T = {temperature:g}, {level} level in {time.perf_counter() - start:.1f} s", flush=True)
    return rows


def _cell(value: Any, digits: str = "{:.3f}") -> str:
    if value is None or value == "" or (isinstance(value, float) and math.isnan(value)):
        return ""
    return digits.format(float(value)) if isinstance(value, (int, float)) else str(value)


def markdown(rows: list[dict[str, Any]]) -> str:
    """The table, and the best T (least debiased rRMSE, then raw, paper level) per scene and overall (mean over scenes)."""
    lines = ["| scene | method | rRMSE | rRMSE debiased | best scale | contrast (stops) | reference (stops) |",
             "|---|---|---|---|---|---|---|"]
    for row in rows:
        if row["method"] == "path-traced":
            continue
        name = row["method"]
        if name == "dijkstra-soft":
            temperature = float(row["temperature"])
            name = "dijkstra (T = 0)" if temperature == 0 else f"soft T = {temperature:g}, {row['level']} level"
        lines.append(f"| {row['scene']} | {name} | {_cell(row['relative_rmse'])} | "
                     f"{_cell(row['relative_rmse_debiased'])} | {_cell(row['best_scale'])} | "
                     f"{_cell(row['contrast_stops'], '{:.1f}')} | {_cell(row['reference_contrast_stops'], '{:.1f}')} |")
    soft = [row for row in rows if row["method"] == "dijkstra-soft" and row["level"] == "paper"]
    scenes = list(dict.fromkeys(row["scene"] for row in soft))
    lines.append("")
    by_t: dict[float, list[float]] = {}
    for scene in scenes:
        mine = [row for row in soft if row["scene"] == scene]
        best = min(mine, key=lambda row: (float(row["relative_rmse_debiased"]), float(row["relative_rmse"])))
        lines.append(f"- {scene}: best T = {float(best['temperature']):g} "
                     f"(rRMSE {float(best['relative_rmse']):.3f}, debiased {float(best['relative_rmse_debiased']):.3f}; "
                     f"the reference's relative noise {_cell(best['reference_relative_noise'])})")
        for row in mine:
            by_t.setdefault(float(row["temperature"]), []).append(float(row["relative_rmse_debiased"]))
    if by_t:
        means = {t: sum(v) / len(v) for t, v in by_t.items() if len(v) == len(scenes)}
        best_t = min(means, key=lambda t: means[t])
        lines.append(f"- overall (mean debiased rRMSE over the scenes): best T = {best_t:g} ({means[best_t]:.3f}); "
                     + ", ".join(f"T = {t:g}: {m:.3f}" for t, m in sorted(means.items())))
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="folder for soft-suite.csv and soft-suite.md")
    parser.add_argument("--scenes", default="bunny:back,bunny:front,sphere:back,sphere:front,torus:back",
                        help="MODEL:front|back, comma-separated")
    parser.add_argument("--material", default="marble,eta=1")
    parser.add_argument("--resolution", type=int, default=64)
    parser.add_argument("--width", type=int, default=160)
    parser.add_argument("--height", type=int, default=120)
    parser.add_argument("--spp", type=int, default=64)
    parser.add_argument("--temperatures", default="0.03,0.1,0.3,1")
    args = parser.parse_args(argv)
    from sss_core.atomic import write_text

    args.out.mkdir(parents=True, exist_ok=True)
    table = args.out / "soft-suite.csv"
    rows: list[dict[str, Any]] = []
    if table.exists():
        with table.open(newline="") as handle:
            rows = list(csv.DictReader(handle))
    temperatures = [float(t) for t in args.temperatures.split(",") if t.strip()]
    for item in args.scenes.split(","):
        model, lighting = item.strip().split(":")
        if any(row["scene"] == f"{model}, {lighting}-lit" for row in rows):
            continue
        rows += run_scene(model, lighting, resolution=args.resolution, width=args.width, height=args.height,
                          spp=args.spp, temperatures=temperatures, material=args.material)
        buffer = io.StringIO()
        writer = csv.DictWriter(buffer, COLUMNS, extrasaction="ignore", lineterminator="\n")
        writer.writeheader()
        writer.writerows({key: _cell(row.get(key), "{:.6g}") for key in COLUMNS} for row in rows)
        write_text(table, buffer.getvalue())
    text = markdown(rows)
    write_text(args.out / "soft-suite.md", text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
