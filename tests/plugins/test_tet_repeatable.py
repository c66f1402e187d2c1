"""The same surface gives the same tetrahedral mesh, bit for bit, in every fresh meshing (issue 20).

fTetWild seeds its triangle order from ``std::random_device``; without the
fixed seed the small torus below comes out with a different number of tets
almost every time (1134, 1107, 1132 in three runs).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from plugins.tet_diffusion import ftetwild_worker
from plugins.tet_diffusion.mesher import TetSettings, tetrahedralize
from sss_core.geometry.mesh import scale_to_mm
from sss_core.geometry.models import load_torus

pytest.importorskip("pytetwild")


@pytest.mark.slow
def test_two_fresh_meshings_of_a_torus_are_identical(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SSS_CACHE_DIR", str(tmp_path))
    torus = scale_to_mm(load_torus(segments=24, rings=12), size_mm=10.0)
    settings = TetSettings(target_faces=0, edge_length_fac=0.3)
    first, first_info = tetrahedralize(torus, settings, use_cache=False)  # each in a new child process
    second, second_info = tetrahedralize(torus, settings, use_cache=False)
    if not sys.platform.startswith("linux"):
        pytest.skip("fTetWild's seed is fixed on Linux only")
    assert first_info["repeatable"] and second_info["repeatable"]
    assert first.n_tets > 0
    assert first.vertices.dtype == second.vertices.dtype and first.vertices.tobytes() == second.vertices.tobytes()
    assert first.tets.dtype == second.tets.dtype and first.tets.tobytes() == second.tets.tobytes()


def test_the_seed_is_left_alone_where_it_cannot_be_fixed(tmp_path: Path) -> None:
    text = tmp_path / "not-a-library.so"
    text.write_text("not an ELF file\n")
    assert not ftetwild_worker.fix_random_device(str(tmp_path / "missing.so"))
    assert not ftetwild_worker.fix_random_device(str(text))
    # A real, loaded shared object that never draws from std::random_device: nothing to fix, nothing changed.
    import _ctypes

    assert not ftetwild_worker.fix_random_device(_ctypes.__file__)
