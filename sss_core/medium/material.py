"""Materials: measured scattering presets, per-voxel fields, and the edge attenuation κ.

Coefficients are in mm⁻¹ per RGB channel: reduced scattering σs' and
absorption σa, from the table of Jensen, Marschner, Levoy and Hanrahan, "A
Practical Model for Subsurface Light Transport" (SIGGRAPH 2001), the same
values as pbrt-v4's named media.

The attenuation κ put on graph edges has two modes:

``transport`` (default)
    κ = σtr = sqrt(3 σa (σa + σs')), the decay rate of multiply scattered light
    in diffusion theory. Marble keeps light for centimetres.
``extinction``
    κ = σt' = σa + σs', the paper's literal wording. This is the decay of light
    that has not scattered at all: marble is black (exp(-22) in red) after one
    centimetre, so only thin features show any translucency.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numba
import numpy as np
from numpy.typing import NDArray

from sss_core.errors import SSSInputError, unknown_name
from sss_core.geometry.voxelize import VoxelGrid
from sss_core.medium.optics import check_eta, transport_coefficient

CoefficientMode = Literal["transport", "extinction"]
COEFFICIENT_MODES: tuple[str, ...] = ("transport", "extinction")


@dataclass(frozen=True)
class Preset:
    """Measured coefficients of one material, mm⁻¹ per RGB channel, and its relative index of refraction."""

    sigma_s_prime: tuple[float, float, float]
    sigma_a: tuple[float, float, float]
    eta: float = 1.3


#: Jensen et al. 2001, Table 2 (σs', σa in mm⁻¹ for R, G, B). Their table is for η = 1.3, which every preset
#: takes but marble, which keeps the 1.5 of calcite that the comparison methods have always used for it.
PRESETS: dict[str, Preset] = {
    "apple": Preset((2.29, 2.39, 1.97), (0.0030, 0.0034, 0.046)),
    "chicken1": Preset((0.15, 0.21, 0.38), (0.015, 0.077, 0.19)),
    "chicken2": Preset((0.19, 0.25, 0.32), (0.018, 0.088, 0.20)),
    "cream": Preset((7.38, 5.47, 3.15), (0.0002, 0.0028, 0.0163)),
    "ketchup": Preset((0.18, 0.07, 0.03), (0.061, 0.97, 1.45)),
    "marble": Preset((2.19, 2.62, 3.00), (0.0021, 0.0041, 0.0071), eta=1.5),
    "potato": Preset((0.68, 0.70, 0.55), (0.0024, 0.0090, 0.12)),
    "skimmilk": Preset((0.70, 1.22, 1.90), (0.0014, 0.0025, 0.0142)),
    "skin1": Preset((0.74, 0.88, 1.01), (0.032, 0.17, 0.48)),
    "skin2": Preset((1.09, 1.59, 1.79), (0.013, 0.070, 0.145)),
    "spectralon": Preset((11.6, 20.4, 14.9), (0.0, 0.0, 0.0)),
    "wholemilk": Preset((2.55, 3.21, 3.77), (0.0011, 0.0024, 0.014)),
}

#: Procedural heterogeneous materials: a mix of two presets over the grid.
HETEROGENEOUS_KINDS: tuple[str, ...] = ("layered", "veined")

#: The kinds of :class:`MaterialSpec`.
MATERIAL_KINDS: tuple[str, ...] = ("preset", *HETEROGENEOUS_KINDS)

#: The pair a bare ``layered`` or ``veined`` means.
DEFAULT_MIXES: dict[str, tuple[str, str]] = {"layered": ("skin1", "marble"), "veined": ("marble", "ketchup")}

_DEFAULT_SCALE_MM = 6.0
_DEFAULT_SEED = 7


@dataclass(frozen=True)
class MaterialSpec:
    """What material to build: a preset, or a layered or veined mix of two; validated when made.

    The text form, read by :meth:`parse` and written by ``str()``, is a
    preset (``marble``), a mix (``layered:skin1+marble``, ``veined:marble+ketchup``;
    a bare ``layered`` or ``veined`` means those two pairs), then optional
    ``,key=value`` options: ``eta=`` the relative index of refraction (default
    the primary preset's own), and for mixes ``scale=`` the feature size in mm
    (``layered``: three times the skin's thickness; ``veined``: the noise's
    feature size), and for ``veined`` ``seed=`` the noise's seed. ``str()``
    gives the canonical text, leaving out values at their defaults, and
    ``MaterialSpec.parse(str(spec)) == spec``.

    Parameters
    ----------
    kind : {"preset", "layered", "veined"}, default: "preset"
    primary : str, default: "marble"
        The preset, or the mix's first preset (the skin of ``layered``, the bulk of ``veined``).
    secondary : str, default: "ketchup"
        The mix's second preset (unused by ``preset``).
    scale_mm : float, default: 6.0
    seed : int, default: 7
    eta : float, optional
        Relative index of refraction from 1 to 3, for methods with a refracting
        boundary; default the primary preset's (:attr:`Preset.eta`).
    """

    kind: str = "preset"
    primary: str = "marble"
    secondary: str = "ketchup"
    scale_mm: float = _DEFAULT_SCALE_MM
    seed: int = _DEFAULT_SEED
    eta: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in MATERIAL_KINDS:
            raise SSSInputError(
                f"Unknown material kind '{self.kind}'; use {', '.join(MATERIAL_KINDS)}."
            )
        for name in (self.primary, self.secondary):
            if name not in PRESETS:
                raise SSSInputError(_unknown_preset(name))
        scale = self.scale_mm
        if (isinstance(scale, bool) or not isinstance(scale, (int, float)) or not math.isfinite(scale) or scale <= 0
                or scale > 1e6):
            raise SSSInputError(f"The material's scale must be a positive length in mm, at most 1e6 (a km); "
                                f"got {scale!r}.")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise SSSInputError(f"The material's seed must be a whole number from 0; got {self.seed!r}.")
        eta = PRESETS[self.primary].eta if self.eta is None else check_eta(self.eta, what="material's eta")
        object.__setattr__(self, "scale_mm", float(scale))
        object.__setattr__(self, "eta", eta)

    @staticmethod
    def parse(text: str) -> MaterialSpec:
        """Read the text form (see the class doc); anything else is refused with one sentence.

        Examples
        --------
        >>> from sss_core.medium.material import MaterialSpec
        >>> MaterialSpec.parse("veined:marble+ketchup")
        MaterialSpec(kind='veined', primary='marble', secondary='ketchup', scale_mm=6.0, seed=7, eta=1.5)
        >>> str(MaterialSpec.parse("Layered , scale=4"))
        'layered:skin1+marble,scale=4'
        """
        if not isinstance(text, str):
            raise SSSInputError(f"A material is text such as 'marble' or 'veined:marble+ketchup'; got {text!r}.")
        base, *options = [part.strip() for part in text.strip().lower().split(",")]
        if not base:
            raise SSSInputError(f"The material '{text}' names no material; {_KNOWN}")
        kind, colon, pair = (part.strip() for part in base.partition(":"))
        if not colon and kind in PRESETS:
            fields: dict[str, Any] = {"kind": "preset", "primary": kind}
        elif kind in HETEROGENEOUS_KINDS:
            if colon:
                names = [name.strip() for name in pair.split("+")]
                for name in names:
                    if name and name not in PRESETS:
                        raise SSSInputError(_unknown_preset(name, text))
                if len(names) != 2 or not all(names):
                    raise SSSInputError(
                        f"The material '{text}' needs two presets after '{kind}:', as in "
                        f"{kind}:{'+'.join(DEFAULT_MIXES[kind])}; {_KNOWN}"
                    )
            else:
                names = list(DEFAULT_MIXES[kind])
            fields = {"kind": kind, "primary": names[0], "secondary": names[1]}
        elif colon and kind in PRESETS:
            raise SSSInputError(
                f"The material '{text}' puts a pair after the preset '{kind}'; a preset stands alone, and only "
                f"{' and '.join(HETEROGENEOUS_KINDS)} take two presets, as in layered:A+B."
            )
        elif colon:
            raise SSSInputError(unknown_name(f"Unknown material kind '{kind}' in '{text}'", kind, HETEROGENEOUS_KINDS,
                                             f"use {' or '.join(HETEROGENEOUS_KINDS)}"))
        else:
            raise SSSInputError(_unknown_preset(base, text))
        allowed = {"preset": ("eta",), "layered": ("eta", "scale"), "veined": ("eta", "scale", "seed")}[fields["kind"]]
        for option in options:
            key, equals, value = (part.strip() for part in option.partition("="))
            if key in allowed and not value:
                raise SSSInputError(f"The material option '{option}' in '{text}' needs a value, as in {key}=2.")
            if not equals or key not in allowed:
                raise SSSInputError(
                    f"The material option '{option}' in '{text}' is not one a {fields['kind']} material takes; "
                    f"write ,{'=..., '.join(allowed)}=..."
                )
            field_name = {"eta": "eta", "scale": "scale_mm", "seed": "seed"}[key]
            if field_name in fields:
                raise SSSInputError(f"The material option '{key}' is given twice in '{text}'; give it once.")
            fields[field_name] = _number(key, value, text, whole=key == "seed")
        try:
            return MaterialSpec(**fields)
        except SSSInputError as error:  # a range check speaks of the field: say which text it came from
            raise SSSInputError(f"{str(error).removesuffix('.')} (in '{text}').") from None

    def with_presets(self, kind: str, primary: str, secondary: str | None = None) -> MaterialSpec:
        """Another kind or presets, keeping this spec's scale, seed and an η that was given rather than defaulted.

        Examples
        --------
        >>> from sss_core.medium.material import MaterialSpec
        >>> str(MaterialSpec.parse("veined,scale=4,eta=1.4").with_presets("layered", "skin1", "cream"))
        'layered:skin1+cream,scale=4,eta=1.4'
        >>> MaterialSpec.parse("marble").with_presets("preset", "skin1").eta  # marble's 1.5 was its default
        1.3
        """
        given_eta = None if self.eta == PRESETS[self.primary].eta else self.eta
        return MaterialSpec(kind, primary, self.secondary if secondary is None else secondary, self.scale_mm,
                            self.seed, given_eta)

    @staticmethod
    def coerce(value: MaterialSpec | str) -> MaterialSpec:
        """A spec as it is, or one parsed from its text form."""
        return value if isinstance(value, MaterialSpec) else MaterialSpec.parse(value)

    def __str__(self) -> str:
        text = self.primary if self.kind == "preset" else f"{self.kind}:{self.primary}+{self.secondary}"
        if self.kind != "preset" and self.scale_mm != _DEFAULT_SCALE_MM:
            text += f",scale={_shortest(self.scale_mm)}"
        if self.kind == "veined" and self.seed != _DEFAULT_SEED:
            text += f",seed={self.seed}"
        if self.eta is not None and self.eta != PRESETS[self.primary].eta:
            text += f",eta={_shortest(self.eta)}"
        return text


def _shortest(value: float) -> str:
    """The short form of a number when it reads back the same (4, not 4.0), else its exact repr."""
    short = f"{value:g}"
    return short if float(short) == value else repr(value)


_KNOWN = f"the presets are {', '.join(sorted(PRESETS))}, and layered:A+B / veined:A+B mix two of them."
#: What a misspelt material may have meant: a preset, or a kind of mix.
_NAMES = (*sorted(PRESETS), *HETEROGENEOUS_KINDS)


def _unknown_preset(name: str, text: str | None = None) -> str:
    where = f" in '{text}'" if text is not None and text.strip().lower() != name else ""
    return unknown_name(f"Unknown material preset '{name}'{where}", name, _NAMES if not where else sorted(PRESETS),
                        _KNOWN.removesuffix("."))


def _number(key: str, value: str, text: str, *, whole: bool) -> float | int:
    try:
        number: float | int = int(value) if whole else float(value)
    except ValueError:
        kind = "a whole number" if whole else "a number"
        raise SSSInputError(f"The material option {key}={value} in '{text}' must be {kind}.") from None
    if not whole and not math.isfinite(number):
        raise SSSInputError(f"The material option {key}={value} in '{text}' must be a finite number.")
    return number


@dataclass(frozen=True, eq=False)
class MaterialField:
    """Per-voxel coefficients σs' and σa, ``(nx, ny, nz, 3)`` in mm⁻¹ (0 outside the object).

    :meth:`uniform` makes one with one value per channel everywhere inside;
    a heterogeneous one holds its per-voxel ``arrays``. A uniform field keeps only its occupancy and its
    three values; the per-voxel arrays are made on first use, so moving the
    light or reshaping a homogeneous object never pays for them (at
    resolution 256 they are 0.4 GB each).
    """

    occupancy: NDArray[np.bool_]
    description: str = "material"
    values: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
    arrays: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None

    @staticmethod
    def uniform(occupancy: NDArray[np.bool_], sigma_s_prime: NDArray[np.floating], sigma_a: NDArray[np.floating],
                description: str) -> MaterialField:
        """The same coefficients, ``(3,)`` each, in every occupied voxel."""
        return MaterialField(np.asarray(occupancy, dtype=bool), description,
                             values=(np.asarray(sigma_s_prime, dtype=np.float64), np.asarray(sigma_a, dtype=np.float64)))

    @property
    def homogeneous(self) -> bool:
        """True when every occupied voxel has the same coefficients."""
        return self.values is not None

    def _expanded(self, which: int) -> NDArray[np.float64]:
        if self.arrays is not None:
            return self.arrays[which]
        assert self.values is not None
        return self.occupancy[..., None] * self.values[which]

    @functools.cached_property
    def sigma_s_prime(self) -> NDArray[np.float64]:
        """σs' per voxel and channel, ``(nx, ny, nz, 3)``."""
        return self._expanded(0)

    @functools.cached_property
    def sigma_a(self) -> NDArray[np.float64]:
        """σa per voxel and channel, ``(nx, ny, nz, 3)``."""
        return self._expanded(1)


def validate_coefficients(sigma_s_prime: NDArray[np.floating], sigma_a: NDArray[np.floating]) -> None:
    """Refuse negative or non-finite coefficients with one sentence."""
    for label, values in (("reduced scattering", sigma_s_prime), ("absorption", sigma_a)):
        values = np.asarray(values)
        if not np.all(np.isfinite(values)):
            raise SSSInputError(f"The {label} coefficient has non-finite values; give finite numbers in mm^-1.")
        if np.any(values < 0):
            raise SSSInputError(
                f"The {label} coefficient must not be negative; got {float(values.min())} mm^-1."
            )


def attenuation(
    sigma_s_prime: NDArray[np.floating], sigma_a: NDArray[np.floating], *, mode: CoefficientMode = "transport"
) -> NDArray[np.float64]:
    """The edge attenuation κ in mm⁻¹ from σs' and σa.

    Examples
    --------
    >>> import numpy as np
    >>> from sss_core.medium.material import PRESETS, attenuation
    >>> marble = PRESETS["marble"]
    >>> np.round(attenuation(np.array(marble.sigma_s_prime), np.array(marble.sigma_a)), 4)
    array([0.1175, 0.1797, 0.2531])
    >>> np.round(attenuation(np.array(marble.sigma_s_prime), np.array(marble.sigma_a), mode="extinction"), 4)
    array([2.1921, 2.6241, 3.0071])
    """
    sigma_s_prime = np.asarray(sigma_s_prime, dtype=np.float64)
    sigma_a = np.asarray(sigma_a, dtype=np.float64)
    validate_coefficients(sigma_s_prime, sigma_a)
    if mode == "transport":
        return transport_coefficient(sigma_s_prime, sigma_a)
    if mode == "extinction":
        return sigma_a + sigma_s_prime
    raise SSSInputError(f"Unknown coefficient mode '{mode}'; use 'transport' or 'extinction'.")


def _preset_arrays(name: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    if name not in PRESETS:
        raise SSSInputError(_unknown_preset(name))
    preset = PRESETS[name]
    return np.array(preset.sigma_s_prime), np.array(preset.sigma_a)


def _value_noise(points: NDArray[np.float64], *, scale_mm: float, seed: int) -> NDArray[np.float64]:
    """Smooth pseudo-random noise in [-1, 1] (trilinear value noise, three octaves).

    The lattice is drawn with numpy's generator from ``seed``; the noise at each
    point is summed by one compiled pass (:func:`_value_noise_kernel`), with no
    per-corner temporaries over all points.
    """
    rng = np.random.default_rng(seed)
    lattice = rng.uniform(-1.0, 1.0, size=(64, 64, 64))
    points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    out = np.empty(len(points))
    _value_noise_kernel(points, lattice, float(scale_mm), out)
    return out


@numba.njit(cache=True, nogil=True, parallel=True)
def _value_noise_kernel(points: NDArray[np.float64], lattice: NDArray[np.float64], scale_mm: float,
                        out: NDArray[np.float64]) -> None:
    """Three octaves of trilinear value noise at each point, into ``out``.

    Every arithmetic step is the one of the former numpy formulation, in the
    same order (the octave's cell ``p = x / (scale / 2^o) + 17 o``, the smoothstep
    ``f² (3 - 2f)``, the corners in ``np.ndindex(2, 2, 2)`` order, each weight the
    product over x, y, z), so the values are the same to rounding.
    """
    size = lattice.shape[0]
    for i in numba.prange(points.shape[0]):
        total = 0.0
        amplitude = 1.0
        norm = 0.0
        for octave in range(3):
            cell = scale_mm / 2.0**octave
            shift = 17.0 * octave
            bx = np.floor(points[i, 0] / cell + shift)
            by = np.floor(points[i, 1] / cell + shift)
            bz = np.floor(points[i, 2] / cell + shift)
            fx = points[i, 0] / cell + shift - bx
            fy = points[i, 1] / cell + shift - by
            fz = points[i, 2] / cell + shift - bz
            fx = fx * fx * (3 - 2 * fx)
            fy = fy * fy * (3 - 2 * fy)
            fz = fz * fz * (3 - 2 * fz)
            ix = np.int64(bx)
            iy = np.int64(by)
            iz = np.int64(bz)
            value = 0.0
            for cx in range(2):
                wx = fx if cx else 1 - fx
                jx = (ix + cx) % size
                for cy in range(2):
                    wy = fy if cy else 1 - fy
                    jy = (iy + cy) % size
                    for cz in range(2):
                        wz = fz if cz else 1 - fz
                        jz = (iz + cz) % size
                        value += wx * wy * wz * lattice[jx, jy, jz]
            total += amplitude * value
            norm += amplitude
            amplitude *= 0.5
        out[i] = total / norm


def build_material(
    grid: VoxelGrid,
    spec: MaterialSpec,
    *,
    rest_position: Callable[[NDArray[np.float64]], NDArray[np.float64]] | None = None,
) -> MaterialField:
    """Per-voxel σs' and σa for a grid.

    ``layered`` puts ``primary`` in a skin of ``scale_mm / 3`` mm around the top
    (+z) of the object and ``secondary`` below it; ``veined`` threads veins of
    ``secondary`` through ``primary`` where smooth noise of feature size
    ``scale_mm`` crosses zero.

    Parameters
    ----------
    grid : VoxelGrid
        The occupied voxels to fill.
    spec : MaterialSpec
        What to fill them with.
    rest_position : callable, optional
        For an object that moves: maps ``(k, 3)`` points in mm (voxel centres
        of this grid, the deformed pose) to where they are in the rest pose.
        A heterogeneous material is evaluated there, so its layers and veins
        move with the object; presets do not depend on position. Without it
        the material is evaluated where the voxels are.

    Examples
    --------
    >>> from sss_core.geometry.models import load_sphere
    >>> from sss_core.medium.material import MaterialSpec, build_material
    >>> from sss_core.geometry.mesh import scale_to_mm
    >>> from sss_core.geometry.voxelize import solid_voxelize
    >>> grid = solid_voxelize(scale_to_mm(load_sphere(), size_mm=20), resolution=16)
    >>> field = build_material(grid, MaterialSpec.parse("marble"))
    >>> field.sigma_a.shape
    (18, 18, 18, 3)

    A material moved 5 mm along x is the rest material 5 mm back:

    >>> veined = MaterialSpec.parse("veined")
    >>> moved = build_material(grid, veined, rest_position=lambda points: points - [5.0, 0.0, 0.0])
    >>> bool((moved.sigma_a != build_material(grid, veined).sigma_a).any())
    True
    """
    occupied = grid.occupancy
    s1, a1 = _preset_arrays(spec.primary)
    if spec.kind == "preset":
        return MaterialField.uniform(occupied, s1, a1, spec.primary)
    s2, a2 = _preset_arrays(spec.secondary)
    index = np.flatnonzero(occupied)
    centres = grid.centres(index)
    if rest_position is not None:
        rest = np.asarray(rest_position(centres), dtype=np.float64)
        if rest.shape != centres.shape or not np.all(np.isfinite(rest)):
            raise SSSInputError(
                f"The rest-position map must give finite (k, 3) points for the {len(centres)} voxel centres; "
                f"got an array of shape {rest.shape}."
            )
        centres = rest
    if spec.kind == "layered":
        top = centres[:, 2].max()
        weight = np.clip((top - centres[:, 2]) / (spec.scale_mm / 3.0) - 1.0, 0.0, 1.0)
    elif spec.kind == "veined":
        noise = _value_noise(centres, scale_mm=spec.scale_mm, seed=spec.seed)
        weight = np.clip((0.09 - np.abs(noise)) / 0.06, 0.0, 1.0)  # solid veins with soft edges
    else:
        raise SSSInputError(f"Unknown material kind '{spec.kind}'; use preset, layered or veined.")
    shape = (*grid.shape, 3)
    sigma_s = np.empty(shape)
    sigma_a = np.empty(shape)
    _fill_mix(np.ascontiguousarray(occupied).reshape(-1), np.ascontiguousarray(weight, dtype=np.float64),
              np.stack([s1, s2]), np.stack([a1, a2]), sigma_s.reshape(-1, 3), sigma_a.reshape(-1, 3))
    return MaterialField(occupied, str(spec), arrays=(sigma_s, sigma_a))


@numba.njit(cache=True, nogil=True)
def _fill_mix(occupancy: NDArray[np.bool_], weight: NDArray[np.float64], sigma_s_pair: NDArray[np.float64],
              sigma_a_pair: NDArray[np.float64], sigma_s: NDArray[np.float64], sigma_a: NDArray[np.float64]) -> None:
    """Write ``(1 - w) first + w second`` per channel into the occupied voxels (in C order), 0 elsewhere.

    ``weight`` holds one value per occupied voxel, in the order of
    ``np.flatnonzero(occupancy)``; the two arrays are written in one pass.
    """
    k = 0
    for i in range(occupancy.shape[0]):
        if occupancy[i]:
            w = weight[k]
            k += 1
            for c in range(3):
                sigma_s[i, c] = (1 - w) * sigma_s_pair[0, c] + w * sigma_s_pair[1, c]
                sigma_a[i, c] = (1 - w) * sigma_a_pair[0, c] + w * sigma_a_pair[1, c]
        else:
            for c in range(3):
                sigma_s[i, c] = 0.0
                sigma_a[i, c] = 0.0


def attenuation_of(material: MaterialField, mode: CoefficientMode) -> NDArray[np.float64]:
    """The pipeline's kappa stage: κ per channel ``(3,)`` for a uniform material, else its field.

    Three values are all the solver needs for a uniform material; the field
    (:func:`attenuation_field`) is made only when someone asks for it.
    """
    if material.values is not None:
        return attenuation(*material.values, mode=mode)
    return attenuation_field(material, mode=mode)


def attenuation_field(material: MaterialField, *, mode: CoefficientMode = "transport") -> NDArray[np.float64]:
    """κ per voxel and channel, ``(nx, ny, nz, 3)``, 0 outside the object.

    The values are stored channel-first (the returned array is a view of a
    C-contiguous ``(3, nx, ny, nz)`` one), the layout the solver reads, so
    preparing the solver's medium needs no second copy of the field. A
    uniform material is written in one pass from its three values.
    """
    if material.values is not None:
        per_channel = attenuation_of(material, mode)
        occupancy = np.ascontiguousarray(material.occupancy)
        channel_first = np.empty((len(per_channel), *occupancy.shape))
        _fill_channels(occupancy.reshape(-1), per_channel, channel_first.reshape(len(per_channel), -1))
        return np.moveaxis(channel_first, 0, -1)
    if mode not in COEFFICIENT_MODES:
        raise SSSInputError(f"Unknown coefficient mode '{mode}'; use 'transport' or 'extinction'.")
    sigma_s = np.ascontiguousarray(material.sigma_s_prime, dtype=np.float64)
    sigma_a = np.ascontiguousarray(material.sigma_a, dtype=np.float64)
    channel_first = np.empty((sigma_s.shape[-1], *sigma_s.shape[:-1]))
    valid = _attenuation_channels(sigma_s.reshape(-1, sigma_s.shape[-1]), sigma_a.reshape(-1, sigma_a.shape[-1]),
                                  mode == "transport", channel_first.reshape(sigma_s.shape[-1], -1))
    if not valid:  # say which coefficient is wrong, in attenuation's words
        validate_coefficients(sigma_s, sigma_a)
    return np.moveaxis(channel_first, 0, -1)


@numba.njit(cache=True, nogil=True)
def _attenuation_channels(sigma_s: NDArray[np.float64], sigma_a: NDArray[np.float64], transport: bool,
                          out: NDArray[np.float64]) -> bool:
    """κ of :func:`attenuation`, voxel-major ``(n, 3)`` in, channel-first ``(3, n)`` out, in one pass.

    The arithmetic is :func:`~sss_core.medium.optics.transport_coefficient`'s
    (``sqrt(3 σa (σa + σs'))``) or the extinction ``σa + σs'``. Returns False
    when any coefficient is negative or not finite (the caller then refuses it).
    """
    valid = True
    for i in range(sigma_s.shape[0]):
        for c in range(sigma_s.shape[1]):
            s = sigma_s[i, c]
            a = sigma_a[i, c]
            if not (np.isfinite(s) and np.isfinite(a) and s >= 0.0 and a >= 0.0):
                valid = False
            out[c, i] = np.sqrt(3.0 * a * (a + s)) if transport else a + s
    return valid


@numba.njit(cache=True, nogil=True)
def _fill_channels(occupancy: NDArray[np.bool_], values: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    for c in range(values.shape[0]):
        value = values[c]
        for i in range(occupancy.shape[0]):
            out[c, i] = value if occupancy[i] else 0.0
