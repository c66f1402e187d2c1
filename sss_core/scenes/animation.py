"""Objects that move: frame sources for deformers, the merging ``blobs`` and mesh sequences.

An :class:`AnimationSpec` says what moves (validated once, when it is made);
an :class:`Animation` built from it and the scene's size gives any frame as an
:class:`AnimationFrame`: the mesh in mm, the map from that frame back to the
rest pose (deformers only) and the rest pose's size, which fixes the voxel size
of every frame. :func:`update_frame` runs the whole pipeline on a frame, so
the CLI (``sss animate``), benchmarks and the explorer share one path::

    animation = Animation.from_settings(AnimationSpec(deformer="twist"), settings)
    pipeline = Pipeline()
    for index in range(animation.n_frames):
        result = update_frame(pipeline, settings, animation.frame(index))

Frames are ``1 / fps`` seconds apart. Deformers and blobs move periodically at
``speed`` cycles per second, by default one cycle over the whole animation, so
a movie of it loops; a sequence plays one file per frame.

The material moves with the object: for a deformer, every frame's
heterogeneous material (``layered``, ``veined``) is evaluated at the voxels'
rest positions (:func:`sss_core.medium.material.build_material`). The blobs and
sequences have no rest pose; their material is evaluated where the voxels are.

The Stanford Dragon and Buddha are never animated: their licence asks that
they are not deformed or morphed, so an animation of them is refused.
"""

from __future__ import annotations

import statistics
from collections import OrderedDict
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError
from sss_core.geometry.deform import DEFORMERS, Deformation, check_amplitude, get_deformer
from sss_core.geometry.mesh import Mesh, check_and_repair, scale_to_mm
from sss_core.geometry.models import load_blobs, load_box, load_model
from sss_core.geometry.sequence import SequenceFrame, load_frame, sequence_frames
from sss_core.geometry.voxelize import VoxelGrid
from sss_core.outputs.movie import MAX_FPS
from sss_core.pipeline import Pipeline
from sss_core.result import SceneResult
from sss_core.settings import SceneSettings

AnimationKind = Literal["deform", "blobs", "sequence"]
ANIMATION_KINDS: tuple[str, ...] = ("deform", "blobs", "sequence")
#: Models whose licence forbids animating, morphing or deforming them.
UNANIMATABLE_MODELS: tuple[str, ...] = ("dragon", "buddha")
#: The model name a frame is registered under in a :class:`~sss_core.pipeline.Pipeline`.
FRAME_MODEL = "<animation frame>"
DEFAULT_FRAMES = 48
MAX_FRAMES = 10_000
#: Cycles per second: beyond this, frames 1/240 s apart sample the motion at random.
MAX_SPEED = 1000.0


def _refuse_unanimatable(name: str) -> None:
    stem = Path(name).stem.lower() if name else ""
    for model in UNANIMATABLE_MODELS:
        if model in stem:
            raise SSSInputError(
                f"The Stanford {model.capitalize()} ('{name}') may not be animated, deformed or morphed (its licence "
                "asks this); animate the bunny, the armadillo or a procedural shape instead."
            )


@dataclass(frozen=True)
class AnimationSpec:
    """What moves, and how; every value is checked when the spec is made.

    Parameters
    ----------
    kind : {"deform", "blobs", "sequence"}, default: "deform"
        A deformer on a model, the built-in merging blobs, or mesh files.
    model : str, default: "bunny"
        The model to deform (``kind="deform"``): a built-in name or a mesh file.
    deformer : str, default: "twist"
        One of :data:`sss_core.geometry.deform.DEFORMERS` (twist, bend, squash, wave).
    amplitude : float, optional
        The deformer's amplitude (its meaning and range are in
        :data:`~sss_core.geometry.deform.DEFORMERS`); None means its default. Deformers only.
    speed : float, optional
        Cycles per second of a deformer or the blobs; None means one cycle over
        the animation. Not for sequences, which play one file per frame.
    path : str, optional
        A folder of mesh frames or a ParaView ``.pvd`` file (``kind="sequence"``).
    n_frames : int, optional
        Number of frames; None means 48, or a sequence's number of files.
    fps : float, default: 24.0
        Frames per second.

    Examples
    --------
    >>> from sss_core.scenes.animation import AnimationSpec
    >>> AnimationSpec(deformer="bend", amplitude=0.4).deformer
    'bend'
    >>> AnimationSpec(deformer="melt")
    Traceback (most recent call last):
    ...
    sss_core.errors.SSSInputError: Unknown deformer 'melt'; use one of twist, bend, squash, wave.
    """

    kind: AnimationKind = "deform"
    model: str = "bunny"
    deformer: str = "twist"
    amplitude: float | None = None
    speed: float | None = None
    path: str | None = None
    n_frames: int | None = None
    fps: float = 24.0

    def __post_init__(self) -> None:
        if self.kind not in ANIMATION_KINDS:
            raise SSSInputError(f"Unknown animation kind '{self.kind}'; use one of {', '.join(ANIMATION_KINDS)}.")
        if not (isinstance(self.fps, (int, float)) and np.isfinite(self.fps) and 0 < self.fps <= MAX_FPS):
            raise SSSInputError(f"The frame rate must be more than 0 and at most {MAX_FPS:g} frames per second; "
                                f"got {self.fps}.")
        if self.n_frames is not None and not (
            isinstance(self.n_frames, (int, np.integer)) and 1 <= self.n_frames <= MAX_FRAMES
        ):
            raise SSSInputError(f"The number of frames must be a whole number from 1 to {MAX_FRAMES}; got {self.n_frames}.")
        if self.speed is not None and not (np.isfinite(self.speed) and 0 <= self.speed <= MAX_SPEED):
            raise SSSInputError(
                f"The speed must be a non-negative number of cycles per second, at most {MAX_SPEED:g}; got {self.speed}."
            )
        if self.kind == "deform":
            get_deformer(self.deformer)
            if self.amplitude is not None:
                check_amplitude(self.deformer, self.amplitude)
            if self.model == "blobs":
                raise SSSInputError("The blobs move on their own; animate them without a deformer (kind 'blobs').")
            _refuse_unanimatable(self.model)
            return
        if self.amplitude is not None:
            raise SSSInputError(f"An amplitude applies to deformers only, not to {self.kind}; leave it out.")
        if self.kind == "sequence":
            if not self.path:
                raise SSSInputError("A sequence needs a path: a folder of mesh frames or a ParaView .pvd file.")
            if self.speed is not None:
                raise SSSInputError("A sequence plays one file per frame; set its pace with the frame rate, not a speed.")
            _refuse_unanimatable(self.path)

    @property
    def description(self) -> str:
        """A short label: ``bunny twist``, ``blobs``, or the sequence's file name."""
        if self.kind == "deform":
            return f"{Path(self.model).stem} {self.deformer}"
        if self.kind == "sequence":
            return Path(self.path or "sequence").name
        return "blobs"


@dataclass(frozen=True, eq=False)
class AnimationFrame:
    """One frame: the mesh in mm and what the pipeline needs to treat it as a moving object.

    Parameters
    ----------
    index : int
        The frame's number, from 0.
    time_s : float
        Its time in seconds.
    mesh_mm : Mesh
        The surface at that time, in mm (not to be rescaled).
    rest_position : callable or None
        Maps ``(k, 3)`` points of this frame (mm) to the rest pose; None when
        the object has no rest pose (blobs, sequences).
    rest_size_mm : float
        The rest pose's longest bounding-box side: every frame's voxel size is
        ``rest_size_mm / resolution``.
    label : str
        For titles and progress: the time, or the sequence file's name.
    """

    index: int
    time_s: float
    mesh_mm: Mesh
    rest_position: Callable[[NDArray[np.float64]], NDArray[np.float64]] | None
    rest_size_mm: float
    label: str

    def voxel_size(self, resolution: int) -> float:
        """The voxel size in mm at a resolution, the rest pose's."""
        return self.rest_size_mm / resolution


class Animation:
    """Frames of an :class:`AnimationSpec`, in mm, for a scene's size.

    Parameters
    ----------
    spec : AnimationSpec
    size_mm : float, default: 50.0
        The rest pose's longest side, as for a still model.
    mm_per_unit : float, optional
        Millimetres per file unit instead of ``size_mm``.
    loader : callable, default: :func:`sss_core.geometry.models.load_model`
        Reads the model to deform.

    Attributes
    ----------
    spec : AnimationSpec
    rest_mesh : Mesh
        The rest pose in mm: the undeformed model, the blobs apart (phase 0),
        or a sequence's first frame. Its bounding box frames the camera and
        its longest side fixes every frame's voxel size.
    n_frames : int
    fps : float
    speed : float
        Cycles per second of a deformer or the blobs (0 for a sequence).

    Examples
    --------
    >>> from sss_core.scenes.animation import Animation, AnimationSpec
    >>> animation = Animation(AnimationSpec(model="sphere", deformer="squash", n_frames=8, fps=4.0))
    >>> animation.n_frames, animation.duration_s, animation.speed
    (8, 2.0, 0.5)
    >>> frame = animation.frame(2)
    >>> frame.time_s, round(frame.mesh_mm.longest_side / animation.rest_mesh.longest_side, 2)
    (0.5, 1.3)
    """

    def __init__(self, spec: AnimationSpec, *, size_mm: float = 50.0, mm_per_unit: float | None = None,
                 loader: Callable[[str], Mesh] = load_model) -> None:
        self.spec = spec
        self._sequence: list[SequenceFrame] = []
        self._cache: OrderedDict[int, Mesh] = OrderedDict()
        self._deformation: Deformation | None = None
        if spec.kind == "sequence":
            self._sequence = sequence_frames(spec.path or "")
            first = load_frame(self._sequence[0])
        elif spec.kind == "blobs":
            first = load_blobs(phase=0.0)
        else:
            first = check_and_repair(loader(spec.model))
        self.rest_mesh: Mesh = scale_to_mm(first, size_mm=size_mm, mm_per_unit=mm_per_unit)
        lower, upper = first.bounds
        self._centre = (lower + upper) / 2.0
        self._factor = float(mm_per_unit) if mm_per_unit is not None else float(size_mm) / first.longest_side
        if spec.kind == "sequence":
            self._cache[0] = self.rest_mesh
        frames = spec.n_frames if spec.n_frames is not None else (
            len(self._sequence) if spec.kind == "sequence" else DEFAULT_FRAMES)
        self.n_frames: int = int(frames)
        self.fps: float = float(spec.fps)
        self.speed: float = 0.0 if spec.kind == "sequence" else (
            spec.speed if spec.speed is not None else 1.0 / self.duration_s)
        if spec.kind == "deform":
            self._deformation = Deformation.for_mesh(self.rest_mesh, spec.deformer, amplitude=spec.amplitude,
                                                     speed=self.speed)

    @staticmethod
    def from_settings(spec: AnimationSpec, settings: SceneSettings, *,
                      loader: Callable[[str], Mesh] = load_model) -> Animation:
        """The animation at a scene's size (``size_mm``, ``mm_per_unit``)."""
        return Animation(spec, size_mm=settings.size_mm, mm_per_unit=settings.mm_per_unit, loader=loader)

    @property
    def duration_s(self) -> float:
        """``n_frames / fps``: the length of one pass."""
        return self.n_frames / self.fps

    @property
    def deformation(self) -> Deformation | None:
        """The deformer bound to the rest pose (None unless ``kind="deform"``)."""
        return self._deformation

    def times(self) -> NDArray[np.float64]:
        """Every frame's time in seconds."""
        return np.arange(self.n_frames) / self.fps

    def frame(self, index: int | None = None, *, time_s: float | None = None) -> AnimationFrame:
        """The frame at ``index`` (0 to ``n_frames - 1``) or at ``time_s`` (seconds, any time ≥ 0).

        At a time, deformers and blobs are exact at that time; a sequence shows
        the file of frame ``floor(time_s · fps)``, looping after its last.
        """
        if (index is None) == (time_s is None):
            raise ValueError("give a frame index or a time, not both")
        if index is not None:
            if not 0 <= index < self.n_frames:
                raise SSSInputError(f"The frame number must be 0 to {self.n_frames - 1}; got {index}.")
            time = index / self.fps
        else:
            if time_s is None or not np.isfinite(time_s) or time_s < 0:
                raise SSSInputError(f"The time must be a non-negative number of seconds; got {time_s}.")
            time = float(time_s)
            index = int(np.floor(time * self.fps + 1e-9)) % self.n_frames
        rest_size = self.rest_mesh.longest_side
        if self.spec.kind == "deform":
            assert self._deformation is not None
            mesh = self._deformation.apply(self.rest_mesh, time)
            return AnimationFrame(index, time, mesh, partial(self._deformation.inverse, time_s=time), rest_size,
                                  f"t = {time:.2f} s")
        if self.spec.kind == "blobs":
            phase = (self.speed * time) % 1.0
            return AnimationFrame(index, time, self._to_mm(load_blobs(phase=phase)), None, rest_size,
                                  f"t = {time:.2f} s")
        file_index = index % len(self._sequence)
        return AnimationFrame(index, time, self._sequence_mesh(file_index), None, rest_size,
                              self._sequence[file_index].label)

    def _to_mm(self, mesh: Mesh) -> Mesh:
        # The rest frame's scale and centre for every frame, so the motion between frames is kept.
        return Mesh((mesh.vertices - self._centre) * self._factor, mesh.faces, mesh.name, mesh.notes)

    def _sequence_mesh(self, file_index: int) -> Mesh:
        if file_index in self._cache:
            self._cache.move_to_end(file_index)
            return self._cache[file_index]
        mesh = self._to_mm(load_frame(self._sequence[file_index]))
        self._cache[file_index] = mesh
        while len(self._cache) > 16:  # scrubbing back and forth re-reads no file it just read
            self._cache.popitem(last=False)
        return mesh

    def framing_box(self, *, margin: float = 1.1) -> Mesh:
        """A box around the rest pose, ``margin`` times its size: frame a fixed camera on it.

        A camera that stays put over the animation (so the object does not
        jump) is ``default_camera(animation.framing_box())``.
        """
        lower, upper = self.rest_mesh.bounds
        width, depth, height = ((upper - lower) * margin).tolist()
        box = load_box(size=(width, depth, height), divisions=1, name="framing")
        return Mesh(box.vertices + (lower + upper) / 2.0, box.faces, box.name)


def occupancy_components(grid: VoxelGrid) -> int:
    """The number of connected parts of the occupied voxels (26-connected).

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.scenes.animation import occupancy_components
    >>> from sss_core.geometry.voxelize import VoxelGrid
    >>> occupancy = np.zeros((6, 4, 4), dtype=bool)
    >>> occupancy[1, 1, 1] = occupancy[2, 2, 2] = occupancy[4, 1, 1] = True
    >>> occupancy_components(VoxelGrid(occupancy, np.zeros(3), 1.0))
    2
    """
    from scipy.ndimage import label

    _, count = label(grid.occupancy, structure=np.ones((3, 3, 3), dtype=bool))
    return int(count)


def update_frame(pipeline: Pipeline, settings: SceneSettings, frame: AnimationFrame, *,
                 should_stop: Callable[[str], bool] | None = None) -> SceneResult:
    """Run the whole pipeline on one frame: its mesh in mm, the rest pose's voxel size, the rest-pose material.

    ``settings`` is the scene (resolution, material, light, ...); its model is
    replaced by the frame. Every stage runs, since the object changed.

    Examples
    --------
    >>> from sss_core.scenes.animation import Animation, AnimationSpec, update_frame
    >>> from sss_core.pipeline import Pipeline
    >>> from sss_core.settings import SceneSettings
    >>> settings = SceneSettings(resolution=16, shadow_map_resolution=64, material="veined")
    >>> animation = Animation.from_settings(AnimationSpec(model="box", deformer="twist", n_frames=4), settings)
    >>> pipeline = Pipeline()
    >>> result = update_frame(pipeline, settings, animation.frame(1))
    >>> result.grid.voxel_size == animation.rest_mesh.longest_side / 16, result.recomputed[0]
    (True, 'mesh')
    """
    pipeline.set_mesh(FRAME_MODEL, frame.mesh_mm, in_mm=True, voxel_size=frame.voxel_size(settings.resolution),
                      rest_position=frame.rest_position)
    return pipeline.update(replace(settings, model=FRAME_MODEL), should_stop=should_stop)


@dataclass(frozen=True)
class FrameStatistics:
    """What one frame cost and how its object looked."""

    index: int
    time_s: float
    label: str
    frame_ms: float
    components: int
    occupied_voxels: int
    grid_shape: tuple[int, int, int]
    timings_ms: dict[str, float]


def frame_statistics(frame: AnimationFrame, result: SceneResult) -> FrameStatistics:
    """The figures of a frame's result: the full recompute's total ms and the occupancy's parts."""
    return FrameStatistics(frame.index, frame.time_s, frame.label, result.timings_ms["total"],
                           occupancy_components(result.grid), result.grid.n_occupied, result.grid.shape,
                           dict(result.timings_ms))


def run_animation(animation: Animation, settings: SceneSettings, *,
                  pipeline: Pipeline | None = None) -> Iterator[tuple[AnimationFrame, SceneResult]]:
    """Every frame in order with its result, each one a full run of the pipeline."""
    pipeline = pipeline or Pipeline()
    for index in range(animation.n_frames):
        frame = animation.frame(index)
        yield frame, update_frame(pipeline, settings, frame)


def summarize(frames: list[FrameStatistics]) -> dict[str, Any]:
    """Per-frame lists (frame time, components, voxels, grid shape, label, each stage's time) and the median,
    min and max frame time, JSON-ready.

    Examples
    --------
    >>> from sss_core.scenes.animation import FrameStatistics, summarize
    >>> frames = [FrameStatistics(i, i / 24, f"t={i}", ms, 1, 100, (10, 10, 10), {"grid": 1.0, "total": ms})
    ...           for i, ms in enumerate([30.0, 10.0, 20.0])]
    >>> figures = summarize(frames)
    >>> figures["frames"], figures["median_frame_ms"], figures["max_frame_ms"]
    (3, 20.0, 30.0)
    """
    times = [f.frame_ms for f in frames]
    stages = sorted({name for f in frames for name in f.timings_ms if name != "total"})
    return {
        "frames": len(frames),
        "frame_ms": times,
        "median_frame_ms": statistics.median(times) if times else None,
        "min_frame_ms": min(times) if times else None,
        "max_frame_ms": max(times) if times else None,
        "components": [f.components for f in frames],
        "occupied_voxels": [f.occupied_voxels for f in frames],
        "grid_shapes": [list(f.grid_shape) for f in frames],
        "labels": [f.label for f in frames],
        "median_stage_ms": {name: statistics.median(f.timings_ms.get(name, 0.0) for f in frames) for name in stages},
        "stage_ms": {name: [f.timings_ms.get(name, 0.0) for f in frames] for name in stages},
    }


def warm_up(animation: Animation, settings: SceneSettings) -> None:
    """Run the first frame once, untimed, so that no frame's time includes compiling kernels.

    numba compiles a kernel once per argument type, and an array's memory
    layout is part of its type, so the warm-up runs the real scene rather
    than a coarse copy of it.
    """
    update_frame(Pipeline(), settings, animation.frame(0))


def benchmark_animation(settings: SceneSettings, spec: AnimationSpec) -> dict[str, Any]:
    """Per-frame full-recompute figures of an animation, after a warm-up (compilation is not counted).

    Returns the figures of :func:`summarize` plus model, kind, deformer,
    amplitude, speed and resolution.
    """
    animation = Animation.from_settings(spec, settings)
    warm_up(animation, settings)
    frames = [frame_statistics(frame, result) for frame, result in run_animation(animation, settings)]
    return {
        "model": Path(spec.model).stem if spec.kind == "deform" else spec.description,
        "kind": spec.kind,
        "deformer": spec.deformer if spec.kind == "deform" else None,
        "amplitude": animation.deformation.amplitude if animation.deformation else None,
        "speed": animation.speed,
        "fps": animation.fps,
        "resolution": settings.resolution,
        "material": str(settings.material),
        "voxel_size_mm": animation.rest_mesh.longest_side / settings.resolution,
        **summarize(frames),
    }


def format_benchmark(rows: list[dict[str, Any]]) -> str:
    """Animation figures as lines for people."""
    lines = []
    for row in rows:
        what = row["model"] + (f" {row['deformer']}" if row["deformer"] else "")
        parts = sorted(set(row["components"]))
        stages = ", ".join(f"{name} {ms:.0f}" for name, ms in row["median_stage_ms"].items())
        lines.append(
            f"{what} at resolution {row['resolution']}: {row['frames']} frames, full recompute per frame "
            f"median {row['median_frame_ms']:.0f} ms (min {row['min_frame_ms']:.0f}, max {row['max_frame_ms']:.0f}); "
            f"components {parts if len(parts) > 1 else parts[0]}\n  median stages (ms): {stages}"
        )
    return "\n".join(lines)


__all__ = [
    "ANIMATION_KINDS", "DEFORMERS", "FRAME_MODEL", "UNANIMATABLE_MODELS", "Animation", "AnimationFrame",
    "AnimationSpec", "FrameStatistics", "benchmark_animation", "format_benchmark", "frame_statistics",
    "occupancy_components", "run_animation", "summarize", "update_frame", "warm_up",
]
