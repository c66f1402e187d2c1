"""Deformers: smooth maps that make any mesh move, each with its exact inverse.

Every deformer is a pure function of points in mm and a time in s,
``deformer(points_mm, time_s, *, amplitude, speed, centre, half_size,
inverse=False)``. ``centre`` and ``half_size`` are the rest mesh's
bounding-box centre and half extent (mm) per axis; the deformation happens
around that centre. ``speed`` is in cycles per second: the motion repeats
every ``1 / speed`` seconds. With ``inverse=True`` the function maps deformed
points back to the rest pose, which is where a heterogeneous material is
evaluated, so veins and layers move with the object.

With p = (x, y, z) relative to ``centre``, (H_x, H_y, H_z) = ``half_size``,
S = max(H) and a(t) = amplitude · sin(2π · speed · t):

``twist``
    A rotation about the z axis by θ = a(t) · z / H_z: the top turns by a(t)
    radians, the bottom by −a(t). Volume preserving (det J = 1).
``bend``
    The z axis bends into a circular arc in the xz plane, of curvature
    k = a(t) / S, with the axis through the centre keeping its length:
    x' = x cos kz + (1 − cos kz) / k, z' = sin kz / k − x sin kz. det J = 1 − k x,
    positive while |a| < 1 (so |k x| < 1).
``squash``
    Squash and stretch: z scaled by s = 1 + a(t), x and y by 1 / √s, so the
    volume is kept (det J = 1).
``wave``
    A wave travelling up the object: x' = x + amplitude · S · sin(π z / H_z − 2π · speed · t),
    one wavelength over the height. A shear: det J = 1.

All four are bijections with a positive Jacobian determinant for the allowed
amplitudes (:data:`DEFORMERS` gives each one's range), so a closed, outward
mesh stays closed and outward: same faces, positive signed volume. Their
inverses are analytic.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sss_core.errors import SSSInputError, unknown_name
from sss_core.geometry.mesh import Mesh


class DeformFunction(Protocol):
    """The signature every deformer has."""

    def __call__(
        self,
        points_mm: ArrayLike,
        time_s: float,
        *,
        amplitude: float,
        speed: float,
        centre: ArrayLike,
        half_size: ArrayLike,
        inverse: bool = False,
    ) -> NDArray[np.float64]: ...


def _frame(points_mm: ArrayLike, centre: ArrayLike, half_size: ArrayLike) -> tuple[NDArray[np.float64], ...]:
    points = np.asarray(points_mm, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(f"points_mm must be an (n, 3) array; got shape {points.shape}.")
    middle = np.asarray(centre, dtype=np.float64).reshape(3)
    half = np.asarray(half_size, dtype=np.float64).reshape(3)
    if not np.all(np.isfinite(half)) or half.max() <= 0:
        raise ValueError(f"half_size must be finite with a positive largest side; got {half.tolist()}.")
    # A flat side (a slab seen edge-on) still gets a finite scale.
    half = np.maximum(half, 1e-6 * half.max())
    return points - middle, middle, half


def _strength(amplitude: float, speed: float, time_s: float) -> float:
    return float(amplitude * np.sin(2.0 * np.pi * speed * time_s))


def twist(points_mm: ArrayLike, time_s: float, *, amplitude: float = 0.6, speed: float = 0.5,
          centre: ArrayLike = (0.0, 0.0, 0.0), half_size: ArrayLike = (25.0, 25.0, 25.0),
          inverse: bool = False) -> NDArray[np.float64]:
    """Twist about the vertical axis: the top turns by up to ``amplitude`` radians.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.geometry.deform import twist
    >>> top = np.array([[10.0, 0.0, 25.0]])
    >>> np.round(twist(top, 0.5, amplitude=np.pi / 2, speed=0.5), 6)  # a quarter turn at the top
    array([[ 0., 10., 25.]])
    >>> np.allclose(twist(twist(top, 0.3), 0.3, inverse=True), top)
    True
    """
    p, middle, half = _frame(points_mm, centre, half_size)
    angle = _strength(amplitude, speed, time_s) * p[:, 2] / half[2]
    if inverse:
        angle = -angle
    cos, sin = np.cos(angle), np.sin(angle)
    out = p.copy()
    out[:, 0] = cos * p[:, 0] - sin * p[:, 1]
    out[:, 1] = sin * p[:, 0] + cos * p[:, 1]
    return out + middle


def bend(points_mm: ArrayLike, time_s: float, *, amplitude: float = 0.5, speed: float = 0.5,
         centre: ArrayLike = (0.0, 0.0, 0.0), half_size: ArrayLike = (25.0, 25.0, 25.0),
         inverse: bool = False) -> NDArray[np.float64]:
    """Bend the vertical axis into an arc towards +x (curvature ``amplitude`` / longest half side).

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.geometry.deform import bend
    >>> axis = np.array([[0.0, 0.0, 25.0]])
    >>> bent = bend(axis, 0.5, amplitude=0.5, speed=0.5)  # the top of the axis, bent by 0.5 rad
    >>> np.round(bent, 4)  # on the circle of radius 25 / 0.5 = 50 mm round (50, 0, 0), 0.5 rad up
    array([[ 6.1209,  0.    , 23.9713]])
    >>> round(float(np.arctan2(bent[0, 2], 50.0 - bent[0, 0])), 6)
    0.5
    >>> np.allclose(bend(bent, 0.5, amplitude=0.5, speed=0.5, inverse=True), axis)
    True
    """
    p, middle, half = _frame(points_mm, centre, half_size)
    k = _strength(amplitude, speed, time_s) / half.max()
    if abs(k) < 1e-15:
        return p + middle
    x, z = p[:, 0], p[:, 2]
    out = p.copy()
    if not inverse:
        theta = k * z
        out[:, 0] = x * np.cos(theta) + 2.0 * np.sin(theta / 2.0) ** 2 / k
        out[:, 2] = np.sin(theta) / k - x * np.sin(theta)
    else:
        # k·(R − x) = 1 − k x > 0 for the allowed amplitudes, so the angle and radius need no branch on k's sign;
        # x is written without 1/k so small curvatures lose no digits.
        theta = np.arctan2(k * z, 1.0 - k * x)
        out[:, 0] = (2.0 * x - k * (x * x + z * z)) / (1.0 + np.hypot(1.0 - k * x, k * z))
        out[:, 2] = theta / k
    return out + middle


def squash(points_mm: ArrayLike, time_s: float, *, amplitude: float = 0.3, speed: float = 0.5,
           centre: ArrayLike = (0.0, 0.0, 0.0), half_size: ArrayLike = (25.0, 25.0, 25.0),
           inverse: bool = False) -> NDArray[np.float64]:
    """Squash and stretch, volume preserving: z scaled by s = 1 + a(t), x and y by 1/√s.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.geometry.deform import squash
    >>> np.round(squash(np.array([[4.0, 0.0, 10.0]]), 0.5, amplitude=0.44, speed=0.5), 6)
    array([[ 3.333333,  0.      , 14.4     ]])
    """
    p, middle, _ = _frame(points_mm, centre, half_size)
    stretch = 1.0 + _strength(amplitude, speed, time_s)
    if inverse:
        stretch = 1.0 / stretch
    scale = np.array([1.0 / np.sqrt(stretch), 1.0 / np.sqrt(stretch), stretch])
    return p * scale + middle


def wave(points_mm: ArrayLike, time_s: float, *, amplitude: float = 0.08, speed: float = 0.5,
         centre: ArrayLike = (0.0, 0.0, 0.0), half_size: ArrayLike = (25.0, 25.0, 25.0),
         inverse: bool = False) -> NDArray[np.float64]:
    """A sideways (x) wave travelling up the object, ``amplitude`` × the longest half side high.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.geometry.deform import wave
    >>> np.round(wave(np.array([[0.0, 0.0, 12.5]]), 0.0, amplitude=0.1), 6)  # a crest a quarter up
    array([[ 2.5,  0. , 12.5]])
    """
    p, middle, half = _frame(points_mm, centre, half_size)
    shift = amplitude * half.max() * np.sin(np.pi * p[:, 2] / half[2] - 2.0 * np.pi * speed * time_s)
    out = p.copy()
    out[:, 0] += -shift if inverse else shift
    return out + middle


@dataclass(frozen=True)
class Deformer:
    """A deformer's function and its amplitude: what it means, its default and the largest allowed."""

    name: str
    function: DeformFunction
    default_amplitude: float
    max_amplitude: float
    amplitude_meaning: str


#: The deformers by name.
DEFORMERS: dict[str, Deformer] = {
    "twist": Deformer("twist", twist, 0.6, 1.5, "radians the top turns"),
    "bend": Deformer("bend", bend, 0.5, 0.9, "radians the axis bends over half the longest side"),
    "squash": Deformer("squash", squash, 0.3, 0.6, "the largest relative change of height"),
    "wave": Deformer("wave", wave, 0.08, 0.25, "the wave's height over half the longest side"),
}


def get_deformer(name: str) -> Deformer:
    """The deformer called ``name``, or one sentence naming the known ones.

    Examples
    --------
    >>> from sss_core.geometry.deform import get_deformer
    >>> get_deformer("twist").default_amplitude
    0.6
    """
    if name not in DEFORMERS:
        raise SSSInputError(unknown_name(f"Unknown deformer '{name}'", name, DEFORMERS,
                                         f"use one of {', '.join(DEFORMERS)}"))
    return DEFORMERS[name]


def check_amplitude(name: str, amplitude: float) -> float:
    """``amplitude`` when the deformer allows it (|amplitude| up to its maximum), else one sentence."""
    deformer = get_deformer(name)
    if not np.isfinite(amplitude) or abs(amplitude) > deformer.max_amplitude:
        raise SSSInputError(
            f"The {name} amplitude must be a number from -{deformer.max_amplitude} to {deformer.max_amplitude} "
            f"({deformer.amplitude_meaning}), so the mesh stays closed and outward; got {amplitude}."
        )
    return float(amplitude)


@dataclass(frozen=True)
class Deformation:
    """A deformer bound to a rest pose (its bounding box) and an amplitude and speed.

    Parameters
    ----------
    deformer : str
        One of :data:`DEFORMERS`.
    amplitude : float
    speed : float
        Cycles per second.
    centre, half_size : tuple of float
        The rest mesh's bounding-box centre and half extent in mm.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.geometry.models import load_box
    >>> from sss_core.geometry.deform import Deformation
    >>> from sss_core.geometry.mesh import scale_to_mm
    >>> box = scale_to_mm(load_box(), size_mm=20.0)
    >>> twisting = Deformation.for_mesh(box, "twist", amplitude=0.5, speed=1.0)
    >>> moved = twisting.apply(box, 0.25)
    >>> round(moved.volume() / box.volume(), 2)  # volume preserving, up to the flat triangles
    1.0
    >>> np.allclose(twisting.inverse(moved.vertices, 0.25), box.vertices)
    True
    """

    deformer: str
    amplitude: float
    speed: float
    centre: tuple[float, float, float]
    half_size: tuple[float, float, float]

    def __post_init__(self) -> None:
        check_amplitude(self.deformer, self.amplitude)
        if not np.isfinite(self.speed) or self.speed < 0:
            raise SSSInputError(f"The speed must be a non-negative number of cycles per second; got {self.speed}.")

    @staticmethod
    def for_mesh(mesh_mm: Mesh, deformer: str, *, amplitude: float | None = None, speed: float = 0.5) -> Deformation:
        """The deformation of ``mesh_mm`` (its rest pose, in mm), around its bounding-box centre."""
        lower, upper = mesh_mm.bounds
        chosen = get_deformer(deformer).default_amplitude if amplitude is None else amplitude
        return Deformation(deformer, float(chosen), float(speed), _triple((lower + upper) / 2.0),
                           _triple((upper - lower) / 2.0))

    def _call(self, points_mm: ArrayLike, time_s: float, inverse: bool) -> NDArray[np.float64]:
        return DEFORMERS[self.deformer].function(points_mm, time_s, amplitude=self.amplitude, speed=self.speed,
                                                 centre=self.centre, half_size=self.half_size, inverse=inverse)

    def forward(self, points_mm: ArrayLike, time_s: float) -> NDArray[np.float64]:
        """Rest-pose points (mm) to where they are at ``time_s``."""
        return self._call(points_mm, time_s, False)

    def inverse(self, points_mm: ArrayLike, time_s: float) -> NDArray[np.float64]:
        """Points at ``time_s`` (mm) back to the rest pose."""
        return self._call(points_mm, time_s, True)

    def apply(self, mesh_mm: Mesh, time_s: float) -> Mesh:
        """The rest mesh deformed to ``time_s``: the same faces, moved vertices."""
        return Mesh(self.forward(mesh_mm.vertices, time_s), mesh_mm.faces, mesh_mm.name, mesh_mm.notes)


def _triple(values: Sequence[float] | NDArray[np.float64]) -> tuple[float, float, float]:
    return float(values[0]), float(values[1]), float(values[2])
