"""``sss sweep``: a real LocalCluster of two workers runs tiny cases; resuming, failures, a killed worker, a full disk.

One cluster is shared by the module (it costs seconds to start). Cases are
the sphere at resolution 8-12, 24x18 panels, compared with the dipole as the
reference (no path tracing here: the placement of references is a doctest of
:func:`sss_core.sweep.cases.placement`).

Bad input covered (one sentence each; the CLI's exit code 2 with one line on stderr): the spec's unknown axis, a
comparison setting given as an axis, an unknown table, a value sss render refuses (a resolution out of range, an
unknown material, an unknown coefficient mode, a vector that is not three numbers), an empty or non-list axis, a
value given twice, an option given in [scene] and [axes], a model that is neither built in nor a file, an unknown
method or reference, spp 0, an unknown [compare] key, options for a method not compared, an option a method does
not declare, TOML that does not parse, a missing spec file; on the command line: an unreachable scheduler (within
its timeout), --workers with --scheduler, no --out, --report of a folder without a sweep; and a full disk while a
case's files are written (that case fails, nothing half-written is left). Ctrl-C (a KeyboardInterrupt in the sweep's
own process as a case finishes) keeps what finished; that a LocalCluster's workers ignore the terminal's SIGINT was
checked by hand (a signal to the whole process group: exit code 130, "sss: interrupted.", no worker traceback).
"""

from __future__ import annotations

import errno
import json
import socket
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq
import pytest

from sss_core.atomic import atomic_open
from sss_core.commands.cli import add_scene_arguments, main, settings_from_args
from sss_core.errors import SSSInputError
from sss_core.sweep import results as results_module
from sss_core.sweep.cases import SweepCase, expand
from sss_core.sweep.results import CASE_JSON, ERROR_JSON, PANEL, case_folder
from sss_core.sweep.run import run_sweep, start_local_cluster
from sss_core.sweep.spec import SceneReader, parse_spec
from sss_core.sweep.task import TEST_EXIT_VARIABLE, worker_environment

from ..refusals import one_sentence

READER = SceneReader(add_scene_arguments, settings_from_args)
COMPARE = """
[compare]
methods = ["dijkstra"]
reference = "dipole"
width = 24
height = 18
"""


def spec_text(axes: str, scene: str = "size_mm = 20") -> str:
    if "model" not in axes:
        scene += "\nmodel = \"sphere\""
    return f"[scene]\n{scene}\n[axes]\n{axes}\n{COMPARE}"


def cases_of(axes: str) -> list[SweepCase]:
    return expand(parse_spec(spec_text(axes), READER), READER)


@pytest.fixture(scope="module")
def client() -> Iterator[Any]:
    from distributed import Client

    cluster = start_local_cluster(2, worker_environment())
    with Client(cluster) as shared:
        yield shared
    cluster.close()


def table(folder: Path) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = pq.read_table(folder / "results.parquet").to_pylist()
    return rows


def sweep(cases: list[SweepCase], folder: Path, client: Any, **kwargs: Any) -> Any:
    return run_sweep(cases, folder, client=client, progress=False, **kwargs)


def test_a_sweep_writes_the_table_then_a_rerun_runs_nothing_and_a_deleted_result_alone(tmp_path: Path,
                                                                                       client: Any) -> None:
    cases = cases_of("resolution = [8, 10, 12]")
    out = tmp_path / "sweep"
    first = sweep(cases, out, client)
    assert sorted(first.computed) == sorted(c.case_id for c in cases) and not first.failed and not first.reused
    rows = table(out)
    assert [(r["case_id"], r["method"], r["status"]) for r in rows] == [
        (c.case_id, m, "done") for c in cases for m in ("dijkstra", "dipole")]
    assert [r["resolution"] for r in rows] == [8, 8, 10, 10, 12, 12]
    for row in rows:
        assert row["model"] == "sphere" and row["size_mm"] == 20.0 and row["material"] == "marble"
        assert row["worker"].startswith("tcp://") and row["version_sss_explorer"] and row["version_python"]
        assert row["time_solve_ms"] >= 0 and row["time_case_ms"] >= row["time_scene_ms"] > 0
        if row["method"] == "dipole":
            assert row["note"] == "reference" and row["relative_rmse"] is None
        else:
            assert 0 < row["relative_rmse"] < 2 and row["best_scale"] > 0
    csv_lines = (out / "results.csv").read_text().splitlines()
    assert csv_lines[0].split(",") == list(rows[0]) and len(csv_lines) == 1 + len(rows)
    for case in cases:
        assert (case_folder(out, case.case_id) / PANEL).stat().st_size > 0
    assert (out / "plots" / "resolution.png").stat().st_size > 0

    written = {c.case_id: (case_folder(out, c.case_id) / CASE_JSON).stat().st_mtime_ns for c in cases}
    again = sweep(cases, out, client)
    assert again.computed == [] and sorted(again.reused) == sorted(written)
    assert {c.case_id: (case_folder(out, c.case_id) / CASE_JSON).stat().st_mtime_ns for c in cases} == written
    assert table(out) == rows

    (case_folder(out, cases[1].case_id) / CASE_JSON).unlink()
    third = sweep(cases, out, client, plots=False)
    assert third.computed == [cases[1].case_id] and len(third.reused) == 2
    completed = table(out)
    assert [r["status"] for r in completed] == ["done"] * 6

    (out / "results.parquet").unlink()
    (out / "plots" / "resolution.png").unlink()
    assert main(["sweep", "--report", str(out)]) == 0  # redrawn from the case files alone
    assert table(out) == completed and (out / "plots" / "resolution.png").stat().st_size > 0


def test_a_failing_case_is_recorded_and_the_others_finish(tmp_path: Path, client: Any) -> None:
    broken = tmp_path / "broken.ply"
    broken.write_text("this is not a mesh\n")
    cases = cases_of(f'model = ["sphere", "{broken}"]')
    out = tmp_path / "sweep"
    run = sweep(cases, out, client, plots=False)
    assert run.computed == [cases[0].case_id] and list(run.failed) == [cases[1].case_id]
    rows = table(out)
    assert [r["status"] for r in rows] == ["done", "done", "failed", "failed"]
    failed = rows[2]
    assert "broken.ply" in failed["error"] and failed["relative_rmse"] is None and failed["model"] == str(broken)
    assert json.loads((case_folder(out, cases[1].case_id) / ERROR_JSON).read_text())["error"] == failed["error"]
    assert not (case_folder(out, cases[1].case_id) / CASE_JSON).exists()


def test_a_worker_killed_during_a_case_leaves_a_table_a_rerun_completes(tmp_path: Path, client: Any,
                                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    cases = cases_of("resolution = [8, 9]")
    out = tmp_path / "sweep"
    monkeypatch.setenv(TEST_EXIT_VARIABLE, cases[0].case_id)  # the worker given this case ends its own process
    run = sweep(cases, out, client, plots=False)
    assert run.computed == [cases[1].case_id] and list(run.failed) == [cases[0].case_id]
    assert "worker died" in run.failed[cases[0].case_id]
    assert [r["status"] for r in table(out)] == ["failed", "failed", "done", "done"]
    assert not (case_folder(out, cases[0].case_id) / CASE_JSON).exists()

    monkeypatch.delenv(TEST_EXIT_VARIABLE)
    rerun = sweep(cases, out, client, plots=False)
    assert rerun.computed == [cases[0].case_id] and rerun.reused == [cases[1].case_id]
    assert [r["status"] for r in table(out)] == ["done"] * 4
    assert not (case_folder(out, cases[0].case_id) / ERROR_JSON).exists()


def test_a_full_disk_while_writing_a_case_fails_that_case_and_leaves_nothing_half_written(
        tmp_path: Path, client: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    cases = cases_of("resolution = [8, 11]")
    out = tmp_path / "sweep"
    victim = case_folder(out, cases[0].case_id) / PANEL
    real_write_bytes = results_module.write_bytes

    def full_disk(path: str | Path, data: bytes) -> Path:
        if Path(path) != victim:
            return real_write_bytes(path, data)
        with atomic_open(path, "wb") as stream:  # the disk fills halfway through the panel
            stream.write(data[: len(data) // 2])
            raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(results_module, "write_bytes", full_disk)
    run = sweep(cases, out, client, plots=False)
    assert list(run.failed) == [cases[0].case_id] and run.computed == [cases[1].case_id]
    assert "disk is full" in run.failed[cases[0].case_id]
    assert sorted(p.name for p in case_folder(out, cases[0].case_id).iterdir()) == [ERROR_JSON]
    assert [r["status"] for r in table(out)] == ["failed", "failed", "done", "done"]

    monkeypatch.setattr(results_module, "write_bytes", real_write_bytes)
    assert sweep(cases, out, client, plots=False).computed == [cases[0].case_id]


def test_ctrl_c_keeps_what_finished_and_a_rerun_does_the_rest(tmp_path: Path, client: Any,
                                                               monkeypatch: pytest.MonkeyPatch) -> None:
    from sss_core.sweep import run as run_module

    cases = cases_of("resolution = [8, 9, 10]")
    out = tmp_path / "sweep"
    keep = run_module._keep

    def interrupted_after_the_first(*args: Any) -> bool:
        keep(*args)
        raise KeyboardInterrupt  # Ctrl-C as the first case is kept

    monkeypatch.setattr(run_module, "_keep", interrupted_after_the_first)
    with pytest.raises(KeyboardInterrupt):
        sweep(cases, out, client, plots=False)
    statuses = [r["status"] for r in table(out)]
    assert sorted(statuses) == ["done"] * 2 + ["pending"] * 4
    finished = {r["case_id"] for r in table(out) if r["status"] == "done"}

    monkeypatch.setattr(run_module, "_keep", keep)
    rerun = sweep(cases, out, client, plots=False)
    assert rerun.reused == list(finished) and sorted(rerun.computed) == sorted({c.case_id for c in cases} - finished)
    assert [r["status"] for r in table(out)] == ["done"] * 6


@pytest.mark.parametrize(("text", "match"), [
    (spec_text("resolutoin = [8]"), r"'resolutoin' in \[axes\] is not a scene option of sss render"),
    (spec_text("spp = [4, 8]"), r"'spp' in \[axes\] is a setting of the comparison.*put it in \[compare\]"),
    ("[axis]\nresolution = [8]", r"'axis', which is not one of its tables"),
    (spec_text("resolution = [8, 4]"), r"axis resolution = 4 is refused: .*8"),
    (spec_text('material = ["marble", "cheese"]'), r"axis material = 'cheese' is refused: .*cheese"),
    (spec_text('coefficients = ["sideways"]'), r"axis coefficients = 'sideways' is refused: .*sideways"),
    (spec_text("light_dir = [[0, 1]]"), r"axis light_dir = \[0, 1\] is refused"),
    (spec_text("resolution = []"), r"axis resolution must be a non-empty list"),
    (spec_text("resolution = 8"), r"axis resolution must be a non-empty list"),
    (spec_text("resolution = [8, 8]"), r"axis resolution has a value twice"),
    (spec_text("size_mm = [10, 20]"), r"'size_mm' is given twice"),
    (spec_text('model = ["sphere", "no/such/mesh.ply"]'), r"model 'no/such/mesh.ply' is neither a built-in model"),
    (spec_text("resolution = [8]").replace('["dijkstra"]', '["dijkstra", "raytracer"]'), r"'raytracer', which is not"),
    (spec_text("resolution = [8]").replace('"dipole"', '"oracle"'), r"'oracle', which is not a comparison method"),
    (spec_text("resolution = [8]") + "spp = 0\n", r"spp must be a whole number from 1"),
    (spec_text("resolution = [8]") + "samples = 4\n", r"\[compare\] has 'samples'"),
    (spec_text("resolution = [8]") + "[compare.options.tet-diffusion]\ntarget_faces = 500\n",
     r"names 'tet-diffusion', which is not being compared"),
    (spec_text("resolution = [8]") + "[compare.options.dipole]\nsparkle = 1\n", r"sparkle"),
    ("[axes\nresolution = [8]", r"is not valid TOML"),
])
def test_spec_errors_are_one_sentence_naming_the_bad_part(text: str, match: str) -> None:
    with pytest.raises(SSSInputError, match=match):
        parse_spec(text, READER)


def one_line_error(capsys: pytest.CaptureFixture[str], argv: list[str]) -> str:
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("sss: "), err
    one_sentence(err)
    return err


def test_the_command_refuses_bad_input_before_starting_anything(tmp_path: Path,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    spec = tmp_path / "spec.toml"
    spec.write_text(spec_text("resolutoin = [8]"))
    out = tmp_path / "out"
    assert "not a scene option" in one_line_error(capsys, ["sweep", str(spec), "--out", str(out)])
    assert not out.exists()  # nothing started
    assert "does not exist" in one_line_error(capsys, ["sweep", str(tmp_path / "none.toml"), "--out", str(out)])
    spec.write_text(spec_text("resolution = [8, 12]"))
    assert "--out FOLDER" in one_line_error(capsys, ["sweep", str(spec)])
    assert "not both" in one_line_error(capsys, ["sweep", str(spec), "--out", str(out), "--workers", "2",
                                                 "--scheduler", "tcp://127.0.0.1:8786"])
    assert "no sweep results" in one_line_error(capsys, ["sweep", "--report", str(tmp_path)])

    with socket.socket() as probe:  # a port that nothing listens on
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    message = one_line_error(capsys, ["sweep", str(spec), "--out", str(out), "--scheduler",
                                      f"tcp://127.0.0.1:{port}", "--connect-timeout", "1"])
    assert f"tcp://127.0.0.1:{port}' did not answer within 1 s" in message

    assert main(["sweep", str(spec), "--dry-run"]) == 0
    listing = capsys.readouterr().out.splitlines()
    assert listing[-1] == "2 case(s)" and "resolution=12" in listing[1]


def test_the_example_spec_is_eight_cases_whose_shared_work_is_built_once() -> None:
    from sss_core.sweep.cases import PRIORITY_REFERENCE, placement
    from sss_core.sweep.spec import load_spec

    root = Path(__file__).resolve().parents[2]
    cases = expand(load_spec(root / "examples" / "sweep_small.toml", READER), READER)
    assert len(cases) == 8 and len({c.case_id for c in cases}) == 8
    plan = {p.case.label: p for p in placement(cases)}
    ids = {c.label: c.case_id for c in cases}
    first = "model=sphere, material=marble, resolution=12"
    # The four references (a model and material each) are built first; the first case of a mesh builds its
    # tetrahedral mesh too and waits for nobody.
    assert [label.endswith("resolution=12") for label in plan] == [True] * 4 + [False] * 4
    assert {plan[label].priority for label in list(plan)[:4]} == {PRIORITY_REFERENCE}
    assert plan[first].after == () and plan["model=torus, material=marble, resolution=12"].after == ()
    # Another material of that mesh waits for its tetrahedral mesh; another resolution for its reference image.
    assert plan["model=sphere, material=skin1, resolution=12"].after == (ids[first],)
    assert plan["model=sphere, material=skin1, resolution=16"].after == (
        ids["model=sphere, material=skin1, resolution=12"], ids[first])
    # Cases done before build nothing now: nobody waits for them.
    assert all(p.after == () for p in placement(cases, finished={ids[first]: []}) if "sphere, material=marble" in
               p.case.label)
