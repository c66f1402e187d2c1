"""The scene's settings: everything that determines a result, each field declared once.

Every field of :class:`SceneSettings` is made with :func:`sss_core.options.option`:
its default, valid range or choices, help text and ``sss`` flag live here and
nowhere else. The ``sss`` command builds its scene options from these
declarations (:func:`sss_core.commands.cli.add_scene_arguments`), a session file
is read through :meth:`SceneSettings.from_dict`, and the window's widgets take
their ranges and choices from :func:`sss_core.options.declared`; the light's
fields are declared the same way on :class:`~sss_core.lighting.light.Light`.

``SceneSettings()`` is the default scene a person sees first, in the window and
from ``sss render`` alike: the marble bunny at resolution 128, lit from behind
and a little above (:func:`sss_core.scenes.defaults.default_scene` is the same
scene at another resolution).
"""

from __future__ import annotations

import dataclasses
import typing
from dataclasses import asdict, dataclass, replace
from typing import Any

from sss_core.backends.gpu.device import BACKENDS, Backend
from sss_core.errors import SSSInputError
from sss_core.geometry.mesh import MAX_SIZE_MM, MIN_SIZE_MM
from sss_core.geometry.models import BUILTIN_MODELS, LARGE_MODELS
from sss_core.geometry.voxelize import MAX_RESOLUTION, MIN_RESOLUTION, VoxelizeMethod
from sss_core.lighting.light import Light, shadow_map_resolution_for
from sss_core.medium.material import CoefficientMode, MaterialSpec
from sss_core.options import check_value, option
from sss_core.shading.spreading import RadianceModel
from sss_core.solver.graph import NEIGHBOURHOODS, metrication_bounds_sentence
from sss_core.solver.soft import MAX_TEMPERATURE

#: Voxels along the longest side: ``sss render``'s default (the window opens at a lower one, for speed).
DEFAULT_RESOLUTION = 128
#: Shadow-map pixels per side, when given.
SHADOW_MAP_RANGE = (4, 8192)

_BACKEND_HELP = {"cpu": "numba (default)", "gpu": "numba-cuda kernels on an NVIDIA GPU (the gpu extra)",
                 "auto": "the GPU where one is usable, else the CPU"}


@dataclass(frozen=True)
class SceneSettings:
    """Everything that determines a result. All lengths in mm.

    Parameters
    ----------
    model : str, default: "bunny"
        A built-in model name or a mesh file path.
    size_mm : float, default: 50.0
        The longest bounding-box side, mm (ignored when ``mm_per_unit`` is given).
    mm_per_unit : float, optional
        Millimetres per mesh unit, instead of ``size_mm``.
    resolution : int, default: 128
        Voxels along the longest side, 8 to 512.
    voxelize_method : {"scan", "parity", "occupancy"}, default: "scan"
    material : MaterialSpec, default: MaterialSpec() (marble)
        What the object is made of. Its text form (``"marble"``,
        ``"veined:marble+ketchup"``, see :class:`~sss_core.medium.material.MaterialSpec`)
        is accepted too and parsed once, here; :meth:`to_dict` writes it back.
    coefficient_mode : {"transport", "extinction"}, default: "transport"
    light : Light, default: Light() (directional, from behind and a little above)
    shadow_map_resolution : int, optional
        Shadow-map pixels per side; by default sized to the grid, with
        ``shadow_map_pixels_per_voxel`` pixels across a voxel
        (:func:`~sss_core.lighting.light.shadow_map_resolution_for`).
    shadow_map_pixels_per_voxel : float, default: 3.0
        Used when ``shadow_map_resolution`` is not given.
    neighbourhood : {6, 18, 26, 98, 290}, default: 26
        The solver's stencil (:mod:`sss_core.solver.graph`); 98 and 290 overestimate
        straight optical lengths by at most 4.9 % and 2.5 % instead of 12.8 %.
    radiance_model : {"paper", "spreading", "soft"}, default: "paper"
        What is made of the shortest paths: the paper's L = I·exp(−D),
        diffusion's level, depth law and lateral spreading on the same
        paths (:mod:`sss_core.shading.spreading`), or I·exp(−D_T), the sum over every
        path of the same graph at ``temperature`` (:mod:`sss_core.solver.soft`).
    backend : {"cpu", "gpu", "auto"}, default: "cpu"
        What computes the stages: numba on the CPU, a GPU (the ``gpu`` extra),
        or the GPU when one is usable and the CPU otherwise
        (:mod:`sss_core.backends.gpu.device`).
    temperature : float, default: 0.0
        T of the ``soft`` model, 0 to 100: 0 is the paper's D exactly, 1 the
        absorbing random walk on the voxels; the other models ignore it.

    Examples
    --------
    >>> from sss_core.settings import SceneSettings
    >>> SceneSettings(resolution=48).resolution
    48
    >>> SceneSettings(resolution=4)
    Traceback (most recent call last):
    ...
    sss_core.errors.SSSInputError: The setting resolution must be a whole number from 8 to 512; got 4.
    """

    model: str = option("bunny", flag="--model",
                        help=", ".join(BUILTIN_MODELS + LARGE_MODELS) + ", or a mesh file")
    size_mm: float = option(50.0, minimum=MIN_SIZE_MM, maximum=MAX_SIZE_MM, flag="--size-mm",
                            help="longest bounding-box side in mm (default 50)")
    mm_per_unit: float | None = option(None, above=0.0, maximum=1e9, flag="--mm-per-unit",
                                       help="millimetres per mesh unit, instead of --size-mm")
    resolution: int = option(DEFAULT_RESOLUTION, minimum=MIN_RESOLUTION, maximum=MAX_RESOLUTION, flag="--resolution",
                             help=f"voxels along the longest side ({MIN_RESOLUTION}-{MAX_RESOLUTION}, "
                                  f"default {DEFAULT_RESOLUTION})")
    voxelize_method: VoxelizeMethod = option("scan", flag="--voxelize",
                                             help="scan: exact parity by scan conversion (default); parity, occupancy: "
                                                  "Open3D ray casting")
    material: MaterialSpec = option(default_factory=MaterialSpec, flag="--material",
                                    help="a preset (marble, skin1, ...) or layered:A+B / veined:A+B, then options such "
                                         "as ,eta=1.4 ,scale=4 (mm) ,seed=3")
    coefficient_mode: CoefficientMode = option("transport", flag="--coefficients",
                                               help="edge attenuation: sigma_tr or sigma_t'")
    light: Light = option(default_factory=Light)
    shadow_map_resolution: int | None = option(None, minimum=SHADOW_MAP_RANGE[0], maximum=SHADOW_MAP_RANGE[1],
                                               flag="--shadow-map",
                                               help="shadow-map pixels per side (default: 3 pixels per voxel across "
                                                    "the object)")
    shadow_map_pixels_per_voxel: float = option(3.0, minimum=0.25, maximum=64.0,
                                                help="shadow-map pixels across a voxel, when the map is sized to the grid")
    neighbourhood: int = option(26, choices=NEIGHBOURHOODS, flag="--neighbourhood",
                                help="the solver's stencil (default 26): " + metrication_bounds_sentence()
                                     + "; sss render --preset stencil-N measures it on a sphere")
    radiance_model: RadianceModel = option("paper", flag="--radiance-model",
                                           help="paper: I*exp(-D), the light of the one best path (default); "
                                                "spreading: on the same voxels and paths, every seed's light summed "
                                                "with diffusion's profile (the dipole's R_d) at diffusion's level; "
                                                "soft: I*exp(-D_T), every path of the same graph weighted by a random "
                                                "walk and exp(-length/T), at --temperature")
    backend: Backend = option("cpu", flag="--backend",
                              help="; ".join(f"{name}: {_BACKEND_HELP.get(name, name)}" for name in BACKENDS))
    temperature: float = option(0.0, minimum=0.0, maximum=MAX_TEMPERATURE, flag="--temperature",
                                help=f"T of --radiance-model soft, 0 to {MAX_TEMPERATURE:g} (default 0: the paper's D "
                                     "and radiance exactly; 1: the absorbing random walk on the voxels, diffusion-like)")

    def __post_init__(self) -> None:
        hints = typing.get_type_hints(SceneSettings)
        for item in dataclasses.fields(self):
            value = getattr(self, item.name)
            if item.name == "material":
                value = MaterialSpec.coerce(value)
            elif item.name == "light":
                if not isinstance(value, Light):
                    raise SSSInputError(f"The setting light must be a Light; got {type(value).__name__}.")
            else:
                value = check_value(f"The setting {item.name}", hints[item.name], item.metadata, value)
                if item.name == "model" and not value.strip():
                    raise SSSInputError("The setting model must be a built-in model name or a mesh file; got ''.")
            object.__setattr__(self, item.name, value)

    def shadow_map_side(self, voxel_size: float, radius: float) -> int:
        """The shadow map's pixels per side for a grid of ``voxel_size`` around a bounding sphere of ``radius`` mm."""
        if self.shadow_map_resolution is not None:
            return int(self.shadow_map_resolution)
        return shadow_map_resolution_for(voxel_size, radius, pixels_per_voxel=self.shadow_map_pixels_per_voxel)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready values; the material as its canonical text."""
        values = asdict(self)
        values["material"] = str(self.material)
        return values

    @staticmethod
    def from_dict(values: object) -> SceneSettings:
        """The inverse of :meth:`to_dict`, every value checked; unknown keys are refused, missing ones take defaults.

        This is how a session file's settings are read: one sentence names the
        first value that does not fit.

        Examples
        --------
        >>> from sss_core.settings import SceneSettings
        >>> settings = SceneSettings(model="torus", resolution=48, material="veined:marble+ketchup")
        >>> SceneSettings.from_dict(settings.to_dict()) == settings
        True
        >>> SceneSettings.from_dict({}) == SceneSettings()
        True
        >>> SceneSettings.from_dict({"light": {"intensity": -1}})
        Traceback (most recent call last):
        ...
        sss_core.errors.SSSInputError: The light's intensity must be a finite number above 0 and at most 1e+06; got -1.
        """
        if not isinstance(values, typing.Mapping):
            raise SSSInputError(f"The scene settings must be a table of names and values; got {type(values).__name__}.")
        values = dict(values)
        light = values.pop("light", None)
        known = set(SceneSettings.__dataclass_fields__)
        unknown = sorted(str(key) for key in set(values) - known)
        if unknown:
            raise SSSInputError(f"Unknown scene settings {unknown}; known ones are {sorted(known)}.")
        material = values.get("material")
        if material is not None and not isinstance(material, (str, MaterialSpec)):
            raise SSSInputError(f"The setting material must be text such as 'marble' or 'veined:marble+ketchup'; got "
                                f"{material!r}.")
        settings = SceneSettings(**values)
        if light is not None:
            settings = replace(settings, light=Light.from_dict(light))
        return settings
