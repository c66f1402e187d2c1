"""Ready scenes that each make one point about the method, for a class or a talk.

A preset is data: a name, a title, a caption that says what the scene shows,
the :class:`~sss_core.pipeline.SceneSettings`, where the camera looks from and
which layers the explorer shows (view values such as ``show_slices`` and
``slice_field``, checked by the app's view validation when applied). The
window's Scenes menu and ``sss render --preset NAME`` read the same table;
``sss render --list-presets`` prints it.

The window computes a preset at :data:`PRESET_RESOLUTION`; ``sss render
--preset`` at its ``--resolution`` (:meth:`ScenePreset.settings_at`). The ``stencil-*``
presets measure the metrication error on their sphere
(:func:`sss_core.analysis.metrication.metrication_error`); :func:`scene_caption` adds
it to the caption.

Examples
--------
>>> from sss_core.scenes.presets import preset
>>> thin = preset("thin-thick")
>>> thin.settings.model, str(thin.settings.material), thin.settings.resolution
('bunny', 'marble', 64)
>>> preset("stencil-6").settings_at(16).neighbourhood
6
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sss_core.errors import SSSInputError, closest_name
from sss_core.lighting.light import Light, light_direction
from sss_core.scenes import defaults
from sss_core.settings import SceneSettings
from sss_core.solver.graph import metrication_bound_note, metrication_bound_text

if TYPE_CHECKING:
    from sss_core.geometry.camera import Camera
    from sss_core.geometry.mesh import Mesh
    from sss_core.result import SceneResult

#: Voxels along the longest side of a preset's scene: quick in the window, fine enough to read.
PRESET_RESOLUTION = 64
#: From the left and a little above (azimuth 160°, elevation 30°): the lit side and the shadowed one both show.
SIDE_LIGHT = Light(direction=light_direction(160.0, 30.0))
#: From behind and a little above: the default scene's light.
BACK_LIGHT = defaults.default_light()
#: D on the slices, the red channel, through the middle: what the neighbourhood presets show.
DEPTH_SLICES: dict[str, Any] = {"show_slices": True, "slice_field": "optical_depth", "slice_channel": 0,
                                "slice_position": (0.5, 0.5, 0.5)}


@dataclass(frozen=True)
class ScenePreset:
    """One ready scene.

    Parameters
    ----------
    name : str
        What the menu and ``--preset`` call it.
    title : str
        A few words for the menu.
    caption : str
        What the scene shows, in a sentence or two (the presentation's caption).
    settings : SceneSettings
    camera_azimuth, camera_elevation : float
        Degrees, as :func:`sss_core.geometry.camera.framing` takes them.
    view : dict
        View values the explorer sets (``show_slices``, ``slice_field``, ...); the rest go back to their defaults.
    measures_metrication : bool, default: False
        The caption also gives the metrication error measured on the result.
    """

    name: str
    title: str
    caption: str
    settings: SceneSettings
    camera_azimuth: float = defaults.CAMERA_AZIMUTH_DEG
    camera_elevation: float = defaults.CAMERA_ELEVATION_DEG
    view: dict[str, Any] = field(default_factory=dict)
    measures_metrication: bool = False

    def settings_at(self, resolution: int | None = None) -> SceneSettings:
        """The preset's settings, at ``resolution`` when given."""
        return self.settings if resolution is None else replace(self.settings, resolution=int(resolution))

    def camera(self, mesh: Mesh) -> Camera:
        """The preset's camera on its (scaled) mesh."""
        from sss_core.geometry.camera import default_camera

        return default_camera(mesh, azimuth=self.camera_azimuth, elevation=self.camera_elevation,
                              view_angle=defaults.CAMERA_VIEW_ANGLE_DEG, zoom=defaults.CAMERA_ZOOM)


def _scene(**values: Any) -> SceneSettings:
    values.setdefault("resolution", PRESET_RESOLUTION)
    values.setdefault("light", BACK_LIGHT)
    return SceneSettings(**values)


def _presets() -> dict[str, ScenePreset]:
    found = [
        ScenePreset(
            "thin-thick", "Thin against thick (bunny, back-lit)",
            "Thin against thick: a marble bunny lit from behind. Light crosses the thin ears in a few millimetres "
            "and they glow; through the centimetres of the body its optical path is long and the body stays dark.",
            _scene(model="bunny", material="marble")),
    ]
    for material, words in (
        ("marble", "marble scatters far in every channel: a soft, bright, nearly white glow"),
        ("skin1", "skin absorbs blue and green within millimetres: the light that comes through is red"),
        ("ketchup", "ketchup lets only red travel: green and blue die within a millimetre, so it glows deep red"),
    ):
        found.append(ScenePreset(
            f"material-{material.rstrip('1')}", f"Material: {material.rstrip('1')}",
            f"The same bunny, the same light from the left, in {material.rstrip('1')}: {words}. κ per channel sets "
            "how fast each colour fades along its path.",
            _scene(model="bunny", material=material, light=SIDE_LIGHT)))
    found += [
        ScenePreset(
            "coefficient-transport", "Coefficient: transport σtr",
            "Edge cost κ = σtr = √(3σa(σa+σs')), the decay of multiply scattered light in diffusion theory: marble "
            "carries light through centimetres, as real marble does.",
            _scene(model="bunny", material="marble", coefficient_mode="transport")),
        ScenePreset(
            "coefficient-extinction", "Coefficient: extinction σt'",
            "Edge cost κ = σt' = σa + σs', the paper's literal wording: light that has not scattered at all. "
            "Marble turns black within a centimetre (exp(−22) in red); only the lit skin stays bright.",
            _scene(model="bunny", material="marble", coefficient_mode="extinction")),
    ]
    stencil_words = {6: "faces only: paths zig-zag", 18: "faces and edges", 26: "faces, edges and corners",
                     98: "offsets up to 2", 290: "offsets up to 3"}
    for stencil, words in stencil_words.items():
        found.append(ScenePreset(
            f"stencil-{stencil}", f"Neighbourhood: {stencil}",
            f"Metrication on a marble sphere lit from the left, {stencil} neighbours ({words}; a straight path is at "
            f"most {metrication_bound_text(stencil)} too long in its worst direction, the bound"
            f"{metrication_bound_note(stencil)}): a graph path can "
            "only follow the stencil's directions, so D exceeds the straight-line optical length.",
            _scene(model="sphere", material="marble", light=SIDE_LIGHT, neighbourhood=stencil),
            camera_azimuth=0.0, camera_elevation=15.0, view=DEPTH_SLICES, measures_metrication=True))
    found.append(ScenePreset(
        "veined-backlit", "Veined marble, back-lit",
        "A heterogeneous object lit from behind: ketchup veins through marble. The shortest paths bend around the "
        "veins, which absorb, so the veins show dark inside the glow; the slices show κ.",
        _scene(model="bunny", material="veined:marble+ketchup"),
        view={"show_slices": True, "slice_field": "kappa", "slice_channel": 1, "slice_position": (0.5, 0.55, 0.5)}))
    found.append(ScenePreset(
        "point-inside", "A point light inside the object",
        "A lamp inside the marble bunny: a point light in the body is a source within the medium, its own seed "
        "(D = 0 there). The body glows where the light is near; along the long path into the ears it fades to dark.",
        _scene(model="bunny", material="marble", light=Light(kind="point", position=(0.0, 0.0, 0.0))),
        # The glow is inside: radiance slices through the lamp show it, bright near the lamp and dark in the ears.
        view={**DEPTH_SLICES, "slice_field": "radiance"}))
    return {p.name: p for p in found}


#: Every preset by name, in menu order.
PRESETS: dict[str, ScenePreset] = _presets()


def preset(name: str) -> ScenePreset:
    """The preset called ``name``; one sentence naming the known ones otherwise.

    Examples
    --------
    >>> from sss_core.scenes.presets import preset
    >>> preset("marble-bunny")
    Traceback (most recent call last):
    ...
    sss_core.errors.SSSInputError: There is no scene preset 'marble-bunny'; choose one of thin-thick, material-marble, ...
    """
    if name not in PRESETS:
        names = list(PRESETS)
        close = closest_name(name, names)
        choose = f"did you mean '{close}'?" if close else f"choose one of {', '.join(names[:2])}, ..."
        raise SSSInputError(f"There is no scene preset {name!r}; {choose} (sss render --list-presets lists them all).")
    return PRESETS[name]


def preset_with_options(name: str, given: list[str]) -> ScenePreset:
    """The preset ``name`` for ``sss render --preset``; one sentence when ``given`` names scene or camera options,
    which the preset sets itself.

    Examples
    --------
    >>> from sss_core.scenes.presets import preset_with_options
    >>> preset_with_options("thin-thick", ["--material"])
    Traceback (most recent call last):
    ...
    sss_core.errors.SSSInputError: --material cannot be given with --preset thin-thick, which sets its own scene and camera; only --resolution, the image size, --exposure and the outputs can.
    """
    chosen = preset(name)
    if given:
        raise SSSInputError(f"{given[0]} cannot be given with --preset {name}, which sets its own scene and camera; "
                            "only --resolution, the image size, --exposure and the outputs can.")
    return chosen


def describe_scene(settings: SceneSettings) -> str:
    """A caption for any scene: model, material, κ mode, stencil, light and grid, in one line.

    Examples
    --------
    >>> from sss_core.settings import SceneSettings
    >>> from sss_core.scenes.presets import describe_scene
    >>> describe_scene(SceneSettings(model="torus", resolution=32))
    'torus in marble, κ = σtr (transport), 26 neighbours, directional light, 32 voxels across.'
    """
    from sss_core.geometry.models import BUILTIN_MODELS

    model = settings.model if settings.model in BUILTIN_MODELS else Path(settings.model).name
    mode = "σtr (transport)" if settings.coefficient_mode == "transport" else "σt' (extinction)"
    return (f"{model} in {settings.material}, κ = {mode}, {settings.neighbourhood} neighbours, "
            f"{settings.light.kind} light, {settings.resolution} voxels across.")


def scene_caption(preset_or_none: ScenePreset | None, result: SceneResult | None) -> str:
    """The caption of what is shown: the preset's (with its metrication error), else :func:`describe_scene`.

    Examples
    --------
    >>> from sss_core.pipeline import run_scene
    >>> from sss_core.scenes.presets import preset, scene_caption
    >>> sphere = preset("stencil-26")
    >>> text = scene_caption(sphere, run_scene(sphere.settings_at(16)))
    >>> text.startswith("Metrication on a marble sphere"), "26-neighbour graph" in text
    (True, True)
    """
    if preset_or_none is None:
        return describe_scene(result.settings) if result is not None else ""
    text = preset_or_none.caption
    if preset_or_none.measures_metrication and result is not None:
        from sss_core.analysis.metrication import metrication_error

        try:
            text += " " + metrication_error(result).sentence()
        except SSSInputError as err:  # a heterogeneous material set since: say why there is no figure
            text += f" ({err})"
    return text


def list_presets() -> str:
    """Every preset's name and title, one a line (``sss render --list-presets``).

    Examples
    --------
    >>> from sss_core.scenes.presets import list_presets
    >>> list_presets().splitlines()[0]
    'thin-thick              Thin against thick (bunny, back-lit)'
    """
    return "\n".join(f"{p.name:<24}{p.title}" for p in PRESETS.values())
