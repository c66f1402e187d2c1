"""The accuracy suite: a fixed list of scenes, every available method against the path-traced reference, one table.

``sss compare --suite standard --out FOLDER`` runs :data:`SUITES` ``["standard"]``:
the bunny, the sphere, the torus and (when its file is present, see
:func:`sss_core.geometry.models.find_large_model`) the armadillo, in marble, skin1 and a
veined marble, lit from the front (the camera's side) and from behind, and the
``ushape`` and the ``gap`` (light that must go round a bend or cross air) in marble lit
from one side. Each
scene is compared (:func:`sss_core.compare.compare`) in the reference's image
space, and the suite writes (``standard`` renders each reference until its
relative noise is 0.05, from a 128-spp pilot)

``FOLDER/suite.csv``, ``FOLDER/suite.json``
    One row per scene and method (:data:`~sss_core.compare.suite_table.TABLE_COLUMNS`): rRMSE (raw and with
    the reference's noise taken out), correlation of log luminance and best scale against the reference,
    the method's and the reference's contrast in stops (and whether noise inflates the reference's), the
    reference's relative noise, the method's wall time (for ``dijkstra``,
    the whole pipeline: voxels, shadow map, seeds, shortest paths, shading),
    and a note where a method is absent or failed. The JSON adds the suite's settings, the machine
    and which scenes are still to be computed.
``FOLDER/<scene>.png``, ``FOLDER/<scene>.json``
    The comparison panel and the comparison's own JSON (with the suite's key
    and rows under ``"suite"``) for each scene.

Resuming. A scene whose JSON in FOLDER carries the same key (a hash of its
settings, camera, methods and their options, see :func:`scene_key`) and whose
panel is there too is read back, not recomputed; change anything and it is
computed again. Every file is written atomically (:mod:`sss_core.atomic`) and the
two tables are rewritten after each scene, so an interrupted suite (Ctrl-C)
leaves a consistent table of the scenes finished so far, and running the same
command again picks up where it stopped.

Methods. The suite runs whichever of :data:`SUITE_METHODS` are available
(:func:`sss_core.plugins.available_methods`); an absent one gets a row with a
note instead of figures, as does one that failed on a scene.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from sss_core.atomic import write_text
from sss_core.compare.case import compute_case, read_finished_rows, write_case_json
from sss_core.compare.result import plain
from sss_core.compare.suite_table import TABLE_COLUMNS, format_csv, summarize_rows
from sss_core.errors import SSSInputError, unknown_name
from sss_core.plugins import ProgressCallback, available_methods, no_progress

if TYPE_CHECKING:
    from sss_core.settings import SceneSettings

Lighting = Literal["front", "back", "side"]

#: The methods a suite compares, in table order; the last is the reference.
SUITE_METHODS: tuple[str, ...] = ("dijkstra", "dijkstra-spreading", "voxel-diffusion", "dipole", "tet-diffusion",
                                  "path-traced")
REFERENCE = "path-traced"
TABLE_CSV, TABLE_JSON = "suite.csv", "suite.json"


@dataclass(frozen=True)
class SuiteScene:
    """One scene of a suite: a model, a material and where the light comes from.

    Parameters
    ----------
    model : str
        A built-in model or a large scan's name (``armadillo``).
    material : str
        A material's text form (``marble``, ``veined:marble+ketchup``).
    lighting : {"front", "back", "side"}
        ``back``: the default light, from behind and a little above
        (:data:`sss_core.lighting.light.DEFAULT_LIGHT_DIRECTION`); ``front``: the opposite
        azimuth at the same elevation, from the camera's side; ``side``: from +x (the
        camera's right) at the same elevation, across the ``ushape``'s and the ``gap``'s
        parts, so that light must go round the bend or cross the air.
    size_mm : float, optional
        The model's longest side, instead of the suite's (``ushape`` and ``gap`` are
        a few mm, so that their air gaps are one or two of marble's mean free paths).
    """

    model: str
    material: str
    lighting: Lighting
    size_mm: float | None = None

    @property
    def label(self) -> str:
        """``"bunny, marble, back-lit"``."""
        return f"{self.model}, {self.material}, {self.lighting}-lit"

    @property
    def slug(self) -> str:
        """A file name stem: ``"bunny-marble-back"``.

        Examples
        --------
        >>> from sss_core.compare.suite import SuiteScene
        >>> SuiteScene("torus", "veined:marble+ketchup", "front").slug
        'torus-veined-marble-ketchup-front'
        """
        material = "".join(c if c.isalnum() else "-" for c in self.material).strip("-")
        return f"{self.model}-{material}-{self.lighting}"


@dataclass(frozen=True)
class Suite:
    """A fixed list of scenes and the sizes they are computed at.

    Parameters
    ----------
    name : str
    scenes : tuple of SuiteScene
    resolution : int
        Voxels along the longest side.
    width, height : int
        The reference's image, pixels (the others are compared in it).
    spp : int
        The reference's samples per pixel (its pilot's, with a ``target_noise``).
    size_mm : float, default: 50.0
        The longest bounding-box side of every model.
    options : dict, optional
        Options per method (as ``--method-option`` gives them), under those of the command line.
    smoke_test : bool, default: False
        The suite shows that every method runs, and its figures measure nothing: its reference is too noisy
        (``quick``'s 4 samples per pixel). Its report says so beside them.
    target_noise : float, optional
        The reference renders until its relative noise is at most this (the path tracer's ``target_noise``).
    """

    name: str
    scenes: tuple[SuiteScene, ...]
    resolution: int
    width: int
    height: int
    spp: int
    size_mm: float = 50.0
    options: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    smoke_test: bool = False
    target_noise: float | None = None


def _cross(models: Sequence[str], materials: Sequence[str], lightings: Sequence[Lighting]) -> tuple[SuiteScene, ...]:
    return tuple(SuiteScene(m, mat, lit) for m in models for mat in materials for lit in lightings)


#: The suites by name. ``standard``: each model in marble front- and back-lit, and in skin1 and a veined
#: marble back-lit (where translucency shows most); ``quick``: two tiny scenes for CI (seconds).
SUITES: dict[str, Suite] = {
    "standard": Suite(
        "standard",
        # eta=1: the boundary the path-traced reference and the dipole have by default (index-matched), so that
        # every method models the same physics; with each preset's own η the diffusion methods' boundary differs.
        _cross(("bunny", "sphere", "torus", "armadillo"), ("marble,eta=1",), ("front", "back"))
        + _cross(("bunny", "sphere", "torus", "armadillo"), ("skin1,eta=1", "veined:marble+ketchup,eta=1"), ("back",))
        # Light that must go round a bend or cross air (issue 23, item 4): the U's arms 0.7 mm apart, the two
        # boxes 0.3 mm apart (18 and 10 voxels across at R=128), lit from one side.
        + (SuiteScene("ushape", "marble,eta=1", "side", size_mm=5.0), SuiteScene("gap", "marble,eta=1", "side", size_mm=4.0)),
        # The reference renders until its noise is 5 % (from a 128-spp pilot): at a fixed 128 spp it was 7-25 %,
        # as large as the differences between the methods it was to tell apart (issue 23).
        resolution=128, width=160, height=120, spp=128, target_noise=0.05,
    ),
    "quick": Suite(
        "quick",
        (SuiteScene("sphere", "marble", "back"), SuiteScene("torus", "skin1", "front")),
        resolution=12, width=24, height=18, spp=4, size_mm=20.0,
        # fTetWild's default mesh costs seconds even on a tiny scene; a coarse one is enough to see it run.
        options={"tet-diffusion": {"target_faces": 500, "edge_length_fac": 0.1}},
        smoke_test=True,
    ),
}


def get_suite(name: str) -> Suite:
    """The suite called ``name``; one sentence naming the known ones otherwise.

    Examples
    --------
    >>> from sss_core.compare.suite import get_suite
    >>> get_suite("quick").resolution
    12
    >>> get_suite("huge")
    Traceback (most recent call last):
    ...
    sss_core.errors.SSSInputError: There is no suite called 'huge'; the suites are quick, standard.
    """
    if name not in SUITES:
        raise SSSInputError(unknown_name(f"There is no suite called '{name}'", name, sorted(SUITES),
                                         f"the suites are {', '.join(sorted(SUITES))}"))
    return SUITES[name]


def scene_light_direction(lighting: Lighting) -> tuple[float, float, float]:
    """The direction towards the light of a ``front``- or ``back``-lit suite scene.

    Examples
    --------
    >>> from sss_core.compare.suite import scene_light_direction
    >>> from sss_core.lighting.light import DEFAULT_LIGHT_DIRECTION
    >>> scene_light_direction("back") == DEFAULT_LIGHT_DIRECTION
    True
    """
    from sss_core.lighting.light import (
        DEFAULT_LIGHT_AZIMUTH_DEG,
        DEFAULT_LIGHT_DIRECTION,
        DEFAULT_LIGHT_ELEVATION_DEG,
        light_direction,
    )

    if lighting == "back":
        return DEFAULT_LIGHT_DIRECTION
    if lighting == "front":
        return light_direction(DEFAULT_LIGHT_AZIMUTH_DEG - 180.0, DEFAULT_LIGHT_ELEVATION_DEG)
    if lighting == "side":
        return light_direction(0.0, DEFAULT_LIGHT_ELEVATION_DEG)
    raise SSSInputError(f"A suite scene is lit from the 'front', the 'back' or the 'side'; got {lighting!r}.")


def scene_settings(suite: Suite, scene: SuiteScene) -> SceneSettings:
    """The :class:`~sss_core.pipeline.SceneSettings` of one suite scene (the defaults for all else).

    Examples
    --------
    >>> from sss_core.compare.suite import SUITES, scene_settings
    >>> settings = scene_settings(SUITES["quick"], SUITES["quick"].scenes[0])
    >>> settings.model, settings.resolution, str(settings.material)
    ('sphere', 12, 'marble')
    """
    from sss_core.lighting.light import Light
    from sss_core.medium.material import MaterialSpec
    from sss_core.settings import SceneSettings

    size_mm = suite.size_mm if scene.size_mm is None else scene.size_mm
    return SceneSettings(model=scene.model, size_mm=size_mm, resolution=suite.resolution,
                         material=MaterialSpec.parse(scene.material), light=Light(direction=scene_light_direction(scene.lighting)))


def scene_options(settings: SceneSettings, options: Mapping[str, Mapping[str, Any]],
                  methods: Sequence[str]) -> dict[str, dict[str, Any]]:
    """The method options for one scene: ``options``, and the dipole on a heterogeneous material's mean coefficients.

    The dipole models a homogeneous medium and refuses a veined or layered one
    unless told ``heterogeneous="mean"``; a suite wants its figure all the same
    (with a note in the table), unless the command line said otherwise.

    Examples
    --------
    >>> from sss_core.compare.suite import SUITES, SuiteScene, scene_options, scene_settings
    >>> veined = scene_settings(SUITES["quick"], SuiteScene("sphere", "veined:marble+ketchup", "back"))
    >>> scene_options(veined, {"path-traced": {"spp": 4}}, ["dipole", "path-traced"])["dipole"]
    {'heterogeneous': 'mean'}
    >>> "dipole" in scene_options(veined, {}, ["dijkstra", "path-traced"])
    False
    """
    from sss_core.medium.material import HETEROGENEOUS_KINDS

    chosen = {name: dict(values) for name, values in options.items()}
    if settings.material.kind in HETEROGENEOUS_KINDS and "dipole" in methods:
        chosen.setdefault("dipole", {}).setdefault("heterogeneous", "mean")
    return chosen


def scene_key(settings: SceneSettings, methods: Sequence[str], options: Mapping[str, Mapping[str, Any]],
              panel: tuple[int, int]) -> str:
    """A short hash of everything a suite scene's results depend on.

    The scene's settings, the methods and their options (the reference's image
    size and samples among them) and the panel's size; the camera is the
    default framing of the model, which the settings fix. Equal inputs give
    equal keys in any process.

    Examples
    --------
    >>> from sss_core.compare.suite import SUITES, scene_key, scene_settings
    >>> settings = scene_settings(SUITES["quick"], SUITES["quick"].scenes[0])
    >>> key = scene_key(settings, ["dijkstra", "path-traced"], {}, (24, 18))
    >>> key == scene_key(settings, ["dijkstra", "path-traced"], {}, (24, 18)), len(key)
    (True, 16)
    >>> key == scene_key(settings, ["dijkstra", "path-traced"], {"path-traced": {"spp": 8}}, (24, 18))
    False
    """
    from sss_core.scenes import defaults

    document = {
        "settings": settings.to_dict(), "methods": list(methods), "panel": list(panel),
        "options": {name: dict(values) for name, values in sorted(options.items())},
        "camera": [defaults.CAMERA_AZIMUTH_DEG, defaults.CAMERA_ELEVATION_DEG, defaults.CAMERA_VIEW_ANGLE_DEG,
                   defaults.CAMERA_ZOOM],
    }
    text = json.dumps(plain(document), sort_keys=True, allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def check_suite_folder(path: str | os.PathLike[str], *, what: str = "suite") -> Path:
    """``path`` as the folder of results, created if missing; one sentence when it is a file or cannot be made.

    ``what`` names the command in the sentences (the sweep uses it too).

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from sss_core.compare.suite import check_suite_folder
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     check_suite_folder(Path(folder) / "suite").is_dir()
    True
    """
    from sss_core.atomic import describe_os_error

    folder = Path(path)
    if folder.exists() and not folder.is_dir():
        raise SSSInputError(f"The {what} writes a folder of results, but '{folder}' is a file; give --out a folder.")
    if not folder.exists():
        if not folder.parent.is_dir():
            raise SSSInputError(f"The folder '{folder.parent}' does not exist; create it or choose another --out "
                                f"folder for the {what}.")
        try:
            folder.mkdir()
        except OSError as error:
            raise SSSInputError(describe_os_error(error, folder)) from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise SSSInputError(f"The {what} cannot write in '{folder}'; choose a folder you can write to.")
    return folder


def _absent_rows(scene: SuiteScene, note: str) -> list[dict[str, Any]]:
    row: dict[str, Any] = dict.fromkeys(TABLE_COLUMNS)
    row.update(scene=scene.label, method="", note=note)
    return [row]


def _labelled(note: Callable[[str], None] | None, label: str) -> Callable[[str], None] | None:
    """``note`` with the scene's label before each text (None stays None)."""
    if note is None:
        return None
    return lambda text: note(f"{label}: {text}")


@dataclass(frozen=True)
class SuiteRun:
    """What :func:`run_suite` did.

    Parameters
    ----------
    rows : list of dict
        The table (:data:`~sss_core.compare.suite_table.TABLE_COLUMNS`).
    computed, reused : list of str
        Scene labels computed now and read back from the folder.
    csv_path, json_path : Path
    """

    rows: list[dict[str, Any]]
    computed: list[str]
    reused: list[str]
    csv_path: Path
    json_path: Path


def run_suite(
    suite: Suite,
    folder: str | os.PathLike[str],
    *,
    methods: Sequence[str] | None = None,
    options: Mapping[str, Mapping[str, Any]] | None = None,
    exposure: float = 0.0,
    progress: ProgressCallback | None = None,
    note: Callable[[str], None] | None = None,
) -> SuiteRun:
    """Run every scene of ``suite`` not already in ``folder``, and write the table and the panels there.

    Parameters
    ----------
    suite : Suite
        E.g. ``SUITES["quick"]``; :func:`dataclasses.replace` it for other sizes.
    folder : path
        Created if missing (its parent must exist).
    methods : sequence of str, optional
        A subset of :data:`SUITE_METHODS` (``dijkstra`` and the reference are
        always run); default all of them.
    options : dict, optional
        Options per method, as for :func:`sss_core.compare.compare`; the
        reference's ``width``, ``height`` and ``spp`` default to the suite's.
    exposure : float, default: 0.0
        Of the panels, stops.
    progress : callable, optional
        ``progress(fraction, message)`` over the whole suite.
    note : callable, optional
        Called with each note of a scene's mesh (repairs and the like).

    Returns
    -------
    SuiteRun

    Examples
    --------
    >>> import dataclasses, tempfile
    >>> from sss_core.compare.suite import SUITES, run_suite
    >>> one_scene = dataclasses.replace(SUITES["quick"], scenes=SUITES["quick"].scenes[:1])
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     first = run_suite(one_scene, folder, methods=["dijkstra"])
    ...     again = run_suite(one_scene, folder, methods=["dijkstra"])
    >>> first.computed, again.computed, again.reused
    (['sphere, marble, back-lit'], [], ['sphere, marble, back-lit'])
    >>> [row["method"] for row in again.rows]
    ['dijkstra', 'path-traced']
    """
    from sss_core.compare.engine import UNDER_TEST
    from sss_core.geometry.models import LARGE_MODELS, find_large_model

    report = progress or no_progress
    target = check_suite_folder(folder)
    chosen = list(SUITE_METHODS if methods is None else methods)
    unknown = [m for m in chosen if m not in SUITE_METHODS]
    if unknown:
        raise SSSInputError(f"The suite compares {', '.join(SUITE_METHODS)}; '{unknown[0]}' is not one of them.")
    known = set(available_methods())
    absent = [m for m in SUITE_METHODS if m in chosen and m not in known]
    if REFERENCE in absent:
        raise SSSInputError(f"The suite measures every method against '{REFERENCE}', which is not installed; "
                            "install Mitsuba 3 (pip install mitsuba) to run it.")
    run_methods = [m for m in SUITE_METHODS if (m in chosen or m in (UNDER_TEST, REFERENCE)) and m in known]
    method_options = {name: dict(values) for name, values in suite.options.items() if name in run_methods}
    for name, values in (options or {}).items():
        method_options.setdefault(name, {}).update(values)
    traced = method_options.setdefault(REFERENCE, {})
    traced.setdefault("width", suite.width)
    traced.setdefault("height", suite.height)
    traced.setdefault("spp", suite.spp)
    if suite.target_noise is not None:
        traced.setdefault("target_noise", suite.target_noise)
    panel = (int(traced["width"]), int(traced["height"]))

    rows: list[dict[str, Any]] = []
    computed: list[str] = []
    reused: list[str] = []
    pending = [scene.label for scene in suite.scenes]
    csv_path, json_path = target / TABLE_CSV, target / TABLE_JSON
    settings_of_suite = {"suite": suite.name, "resolution": suite.resolution, "size_mm": suite.size_mm,
                         "reference": REFERENCE, "methods": run_methods, "absent_methods": absent,
                         "options": method_options, "smoke_test": suite.smoke_test,
                         "target_noise": traced.get("target_noise")}

    def write_tables() -> None:
        write_text(csv_path, format_csv(rows))
        write_text(json_path, json.dumps(plain({
            **settings_of_suite, "complete": not pending, "pending": pending, "columns": list(TABLE_COLUMNS),
            "rows": rows, "summary": summarize_rows(rows), "machine": {"platform": platform.platform(), "cpu_count": os.cpu_count(),
                                      "processor": platform.processor() or platform.machine(),
                                      "python": platform.python_version()},
        }), indent=2, allow_nan=False))

    for index, scene in enumerate(suite.scenes):
        low, high = index / len(suite.scenes), (index + 1) / len(suite.scenes)
        heading = f"scene {index + 1}/{len(suite.scenes)}: {scene.label}"
        if scene.model in LARGE_MODELS and find_large_model(scene.model) is None:
            report(low, f"{heading}: skipped, its mesh is not present")
            rows.extend(_absent_rows(scene, f"skipped: {scene.model}.ply is not in $SSS_DATA_DIR or ../shared/data"))
            pending.remove(scene.label)
            write_tables()
            continue
        settings = scene_settings(suite, scene)
        options_here = scene_options(settings, method_options, run_methods)
        key = scene_key(settings, run_methods, options_here, panel)
        json_file, panel_file = target / f"{scene.slug}.json", target / f"{scene.slug}.png"
        finished = read_finished_rows(json_file, panel_file, key)
        if finished is not None:
            report(high, f"{heading}: already in {target}, not recomputed")
            rows.extend(finished)
            reused.append(scene.label)
            pending.remove(scene.label)
            write_tables()
            continue

        def scene_progress(fraction: float, message: str, low: float = low, high: float = high,
                           heading: str = heading) -> None:
            report(low + (high - low) * fraction, f"{heading}: {message}")

        case = compute_case(settings, run_methods, reference=REFERENCE, options=options_here, label=scene.label,
                            panel_path=panel_file, panel_size=panel, table_methods=SUITE_METHODS, absent=absent,
                            exposure=exposure, progress=scene_progress, note=_labelled(note, scene.label))
        scene_rows = case.rows
        # The scene's JSON is written last: a scene interrupted before it is computed again next time.
        write_case_json(json_file, case.comparison, "suite",
                        {"key": key, "suite": suite.name, "scene": scene.label, "rows": scene_rows})
        rows.extend(scene_rows)
        computed.append(scene.label)
        pending.remove(scene.label)
        write_tables()
    if not suite.scenes:
        write_tables()
    report(1.0, f"suite {suite.name} done: {len(computed)} computed, {len(reused)} read back")
    return SuiteRun(rows, computed, reused, csv_path, json_path)


def resized(suite: Suite, *, resolution: int | None = None, width: int | None = None, height: int | None = None,
            spp: int | None = None, target_noise: float | None = None) -> Suite:
    """``suite`` at other sizes where given (a reduced ``standard`` on a small machine).

    Examples
    --------
    >>> from sss_core.compare.suite import SUITES, resized
    >>> resized(SUITES["standard"], resolution=64, spp=32).resolution
    64
    """
    return replace(suite, resolution=suite.resolution if resolution is None else resolution,
                   width=suite.width if width is None else width, height=suite.height if height is None else height,
                   spp=suite.spp if spp is None else spp,
                   target_noise=suite.target_noise if target_noise is None else target_noise)
