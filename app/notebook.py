"""Explore a scene in a Jupyter notebook: compute it, then show the surface, slices and a light path inline.

In five lines::

    import app.notebook as sss
    result = sss.compute("bunny", resolution=48)            # the whole method, with a progress bar
    sss.show(result)                                         # the shaded surface
    sss.show(result, slices="optical_depth", path=(0, 0, 0))  # slices of D and the light path to a point (mm)
    sss.path_numbers(result, (0, 0, 0))                      # that path's D, radiance, seed and length

The picture is the desktop explorer's own render tier
(:class:`app.render.scene.SceneRenderer` on an offscreen :class:`pyvista.Plotter`),
so a notebook shows what the window shows, slices and paths included. It is interactive inline with PyVista's trame backend
(``pip install -e '.[notebook]'``) in JupyterLab or Jupyter Notebook, and a
static PNG where no widget frontend exists: a notebook run by nbclient or
nbconvert, a viewer, CI (:func:`notebook_backend` says which it chooses).
The progress bar follows the same choice: a widget beside a frontend that
draws widgets, else text that the saved notebook keeps, finished.
Nothing here imports Qt.
"""

from __future__ import annotations

import importlib.util
import math
import os
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from app.state import (
    CHANNEL_NAMES,
    SEE_THROUGH_OPACITY,
    SLICE_FIELDS,
    AppState,
    light_path,
    nearest_occupied_voxel,
    validate_view,
)
from sss_core.errors import SSSInputError
from sss_core.lighting.light import Light
from sss_core.outputs.render import prefer_headless_opengl
from sss_core.pipeline import STAGES, Pipeline
from sss_core.result import SceneResult
from sss_core.scenes.defaults import default_scene
from sss_core.settings import SceneSettings

if TYPE_CHECKING:
    import pyvista

#: The environment variable that chooses the backend: ``trame`` or ``static`` (unset: :func:`notebook_backend` picks).
BACKEND_VARIABLE = "SSS_NOTEBOOK_BACKEND"
BACKENDS = ("trame", "static")
#: The view's size in pixels: small enough for a notebook column, large enough to see a path.
WINDOW_SIZE = (640, 480)
#: Programs that serve notebooks to a browser, as a kernel's parent process is named (``jupyter lab`` runs
#: ``jupyter-lab``), and the modules that do it under ``python -m``. nbconvert sets ``JPY_SESSION_NAME`` too,
#: but runs the kernel itself: no browser draws its widgets.
JUPYTER_SERVER_PROGRAMS = ("jupyter-lab", "jupyter-notebook", "jupyter-server", "jupyterhub-singleuser",
                           "jupyter-labhub", "voila")
JUPYTER_SERVER_MODULES = ("jupyterlab", "notebook", "jupyter_server", "jupyterhub.singleuser", "voila")

#: One pipeline for the notebook's session, so that changing the light re-runs only the light's stages.
_PIPELINE = Pipeline()


def compute(model: str = "bunny", *, resolution: int = 48, **settings: Any) -> SceneResult:
    """Run the method on a scene: a model name or mesh file and any :class:`~sss_core.pipeline.SceneSettings`.

    What is not given is the explorer's first scene (:func:`sss_core.scenes.defaults.default_scene`: marble, lit from
    behind and a little above). ``material`` may be text (``"skin1"``, ``"veined:marble+ketchup"``) and ``light``
    a :class:`~sss_core.lighting.light.Light` or a table of its fields. The stages run under a progress bar; a later call
    with other settings re-runs only the stages that depend on what changed.

    Examples
    --------
    >>> import app.notebook as sss
    >>> result = sss.compute("sphere", resolution=12, shadow_map_resolution=48, light={"direction": (0, 0, 1)})
    >>> result.grid.shape, result.settings.light.direction, str(result.settings.material)
    ((14, 14, 14), (0.0, 0.0, 1.0), 'marble')
    >>> sss.compute("sphere", resolution=12, colour="red")
    Traceback (most recent call last):
    ...
    sss_core.errors.SSSInputError: Unknown scene settings ['colour']; known ones are [...].
    """
    if importlib.util.find_spec("ipywidgets") is not None and _widgets_are_drawn():
        from tqdm.auto import tqdm  # a widget in JupyterLab, which goes when it is done
        leave = False
    else:  # text: nbconvert saves it as it ends (9/9), where a widget would be saved as it began (0/9)
        from tqdm import tqdm

        leave = "ipykernel" in sys.modules  # a kernel keeps the finished bar in the cell; a script's goes

    values = {**default_scene(resolution).to_dict(), "model": model, **settings}
    if "light" in settings:
        values["light"] = _light_fields(settings["light"])
    scene = SceneSettings.from_dict(values)
    with tqdm(total=len(STAGES), desc="sss", leave=leave, file=sys.stderr) as bar:

        def report(stage: str) -> bool:
            # Asked before each stage that must run: the bar stands at the stages before it (cached ones count done).
            bar.set_description(stage, refresh=False)
            bar.update(STAGES.index(stage) - bar.n)
            return False  # never stop: a notebook cell is interrupted with the kernel's own Stop

        result = _PIPELINE.update(scene, should_stop=report)
        bar.update(len(STAGES) - bar.n)
    return result


def _light_fields(light: object) -> dict[str, Any]:
    if isinstance(light, Light):
        return {name: getattr(light, name) for name in Light.__dataclass_fields__}
    if isinstance(light, dict):
        return dict(light)
    raise SSSInputError(f"The light must be a Light or a table of its fields; got {type(light).__name__}.")


def _point_mm(point: object) -> tuple[float, float, float]:
    values = np.asarray(point, dtype=object).ravel() if isinstance(point, (Sequence, np.ndarray)) else None
    if (values is None or len(values) != 3
            or not all(isinstance(v, (int, float, np.number)) and not isinstance(v, bool) and math.isfinite(v)
                       for v in values)):
        raise SSSInputError(f"A point must be three finite numbers x, y, z in mm; got {point!r}.")
    x, y, z = (float(v) for v in values)
    return (x, y, z)


def _channel(channel: object) -> int:
    if isinstance(channel, bool) or not isinstance(channel, (int, np.integer)) or not 0 <= channel < 3:
        raise SSSInputError(f"The channel must be 0, 1 or 2 (red, green, blue); got {channel!r}.")
    return int(channel)


def scene_view(
    result: SceneResult,
    *,
    slices: str | None = None,
    channel: int = 0,
    slice_position: tuple[float, float, float] = (0.5, 0.5, 0.5),
    path: Sequence[float] | None = None,
    seeds: bool = False,
    exposure: float | None = None,
    surface_opacity: float | None = None,
    window_size: tuple[int, int] = WINDOW_SIZE,
) -> pyvista.Plotter:
    """A plotter showing the result as the explorer's 3D view does, ready for ``.show()`` or a screenshot.

    Parameters
    ----------
    result : SceneResult
    slices : str, optional
        Show three orthogonal slices of this field: ``optical_depth``,
        ``radiance``, ``seed_irradiance`` or ``kappa`` (the surface turns see-through).
    channel : int, default: 0
        The channel (0 red, 1 green, 2 blue) of the slices and the path.
    slice_position : tuple of float, default: (0.5, 0.5, 0.5)
        Where the slices cut, as fractions of the grid along x, y and z.
    path : sequence of float, optional
        A point in mm: the light path of the occupied voxel nearest to it is
        drawn, from that voxel (white) back to its seed (yellow).
    seeds : bool, default: False
        Show the seed voxels.
    exposure : float, optional
        Stops; by default the brightest lit vertices map to white (the window's *Auto*).
    surface_opacity : float, optional
        0 to 1; by default see-through (0.25) when slices or a path are shown, so that they show.
    window_size : tuple of int, default: (640, 480)

    Examples
    --------
    >>> import app.notebook as sss
    >>> result = sss.compute("sphere", resolution=12, shadow_map_resolution=48)
    >>> plotter = sss.scene_view(result, slices="optical_depth", path=(0.0, 0.0, 0.0), window_size=(64, 48))
    >>> sorted(name for name in plotter.actors if name.startswith("path"))
    ['path', 'path-seed', 'path-start']
    >>> plotter.screenshot(return_img=True).shape
    (48, 64, 3)
    >>> plotter.close()
    >>> sss.scene_view(result, slices="temperature")
    Traceback (most recent call last):
    ...
    sss_core.errors.SSSInputError: The view's slice_field must be one of optical_depth, radiance, \
seed_irradiance, kappa; got 'temperature'.
    """
    import pyvista as pv

    from app.render.scene import SceneRenderer
    from app.render.surface_mesh import auto_exposure

    view = {"slice_channel": channel, "path_channel": channel, "slice_position": slice_position, "show_seeds": seeds,
            "show_light_widget": False}
    if slices is not None:
        view.update(show_slices=True, slice_field=slices)
    if exposure is not None:
        view["exposure"] = exposure
    if surface_opacity is not None or path is not None:
        view["surface_opacity"] = SEE_THROUGH_OPACITY if surface_opacity is None else surface_opacity
    values = validate_view(view)
    point = None if path is None else _point_mm(path)
    if not (len(window_size) == 2 and all(isinstance(v, int) and 16 <= v <= 4096 for v in window_size)):
        raise SSSInputError(f"The window size must be two whole numbers of pixels from 16 to 4096; got {window_size!r}.")
    state = AppState(result.settings)
    for name, value in values.items():
        setattr(state.view, name, value)
    if exposure is None:
        state.view.exposure = auto_exposure(result)
    prefer_headless_opengl()  # a kernel on a server without a display: no failed try of X on the cell's output
    plotter = pv.Plotter(notebook=True, off_screen=True, window_size=list(window_size))
    renderer = SceneRenderer(plotter, state, interactive=False)
    state.result = result
    if point is not None:
        state.pick_point(point)
    # The renderer's visuals listen to the state through weak references: the plotter keeps both alive.
    plotter._sss_view = (state, renderer)
    return plotter


def notebook_backend() -> str:
    """The PyVista notebook backend :func:`show` uses: ``trame`` (interactive) or ``static`` (a PNG).

    ``SSS_NOTEBOOK_BACKEND`` chooses when set. Otherwise ``trame`` where it
    can work: PyVista has a trame backend (since PyVista 0.48 that is the
    ``trame-pyvista`` plugin, which the notebook extra installs as
    ``pyvista[jupyter]``) and the kernel was started by a Jupyter server
    (JupyterLab, Notebook 7), which names its session in ``JPY_SESSION_NAME``
    and is the kernel's parent process (:data:`JUPYTER_SERVER_PROGRAMS`);
    ``static`` everywhere else (nbclient; nbconvert, which sets
    ``JPY_SESSION_NAME`` as well but draws no widget; a kernel started by
    another frontend: set the variable there).

    Examples
    --------
    >>> import os
    >>> from app.notebook import notebook_backend
    >>> os.environ["SSS_NOTEBOOK_BACKEND"] = "static"
    >>> notebook_backend()
    'static'
    >>> os.environ["SSS_NOTEBOOK_BACKEND"] = "vr"
    >>> notebook_backend()
    Traceback (most recent call last):
    ...
    sss_core.errors.SSSInputError: SSS_NOTEBOOK_BACKEND is 'vr'; set it to trame or static, or unset it.
    >>> del os.environ["SSS_NOTEBOOK_BACKEND"]
    """
    chosen = os.environ.get(BACKEND_VARIABLE)
    if chosen:
        if chosen not in BACKENDS:
            raise SSSInputError(f"{BACKEND_VARIABLE} is {chosen!r}; set it to {' or '.join(BACKENDS)}, or unset it.")
        return chosen
    return "trame" if _widgets_are_drawn() and _has_trame_backend() else "static"


def _widgets_are_drawn() -> bool:
    """Whether this kernel's cells are shown live by a browser (a Jupyter server started it), not saved by nbconvert."""
    if not os.environ.get("JPY_SESSION_NAME"):
        return False
    try:
        import psutil  # ipykernel's own dependency, so any kernel has it

        launcher = psutil.Process(os.getppid()).cmdline()
    except Exception:  # the parent cannot be read (gone, not permitted): trust the session name, as Jupyter does
        return True
    return launched_by_a_jupyter_server(launcher)


def launched_by_a_jupyter_server(command: Sequence[str]) -> bool:
    """Whether a kernel's parent process, run as ``command``, is a Jupyter server (see :func:`notebook_backend`).

    Examples
    --------
    >>> from app.notebook import launched_by_a_jupyter_server
    >>> launched_by_a_jupyter_server(["/usr/bin/python3", "/home/me/.local/bin/jupyter-lab", "--no-browser"])
    True
    >>> launched_by_a_jupyter_server(["python", "-m", "jupyterlab"]), launched_by_a_jupyter_server(["jupyter-lab.exe"])
    (True, True)
    >>> launched_by_a_jupyter_server(["python", "-m", "nbconvert", "--execute", "explore.ipynb"])
    False
    >>> launched_by_a_jupyter_server(["/venv/bin/python", "/venv/bin/jupyter-nbconvert", "--execute", "lab.ipynb"])
    False
    """
    words = list(command)
    for index, word in enumerate(words[:3]):  # the interpreter, the script or -m, the module
        name = os.path.basename(word).lower().removesuffix(".exe").removesuffix("-script.py").removesuffix(".py")
        if name in JUPYTER_SERVER_PROGRAMS:
            return True
        if word == "-m" and index + 1 < len(words):
            return words[index + 1] in JUPYTER_SERVER_MODULES
    return False


def _has_trame_backend() -> bool:
    """Whether PyVista can show a plotter with its trame backend here (the widgets as well as the server)."""
    if importlib.util.find_spec("ipywidgets") is None:
        return False
    import pyvista.jupyter

    registered = getattr(pyvista.jupyter, "registered_jupyter_backends", None)
    if registered is not None:  # PyVista 0.48 on: the backends are plugins, found through entry points
        return any(backend.name == "trame" for backend in registered())
    return all(importlib.util.find_spec(name) is not None for name in ("trame", "trame_vtk", "trame_vuetify"))


def show(result: SceneResult, *, backend: str | None = None, **view: Any) -> None:
    """Show the result inline in a notebook (see :func:`scene_view` for what to show, :func:`notebook_backend`).

    ``backend`` (``trame`` or ``static``) overrides the choice. The static
    image is drawn offscreen, so it works on a machine without a display
    wherever VTK can render offscreen (EGL or OSMesa).
    """
    if backend is None:
        backend = notebook_backend()
    elif backend not in BACKENDS:
        raise SSSInputError(f"The notebook backend must be {' or '.join(BACKENDS)}; got {backend!r}.")
    plotter = scene_view(result, **view)
    plotter.show(jupyter_backend=backend)


def path_numbers(result: SceneResult, point: Sequence[float], *, channel: int = 0) -> dict[str, Any]:
    """The light path to the occupied voxel nearest a point (mm): where it starts and ends, its D and radiance.

    ``optical_depth`` and ``radiance`` (of the result's radiance model) are
    per channel at the picked voxel; ``seed`` and the path are those of
    ``channel``. A voxel that no light reaches in that channel is refused
    with a sentence.

    Examples
    --------
    >>> import app.notebook as sss
    >>> result = sss.compute("sphere", resolution=12, shadow_map_resolution=48)
    >>> numbers = sss.path_numbers(result, (0.0, 0.0, 0.0))
    >>> sorted(numbers)  # doctest: +NORMALIZE_WHITESPACE
    ['channel', 'optical_depth', 'path_length_mm', 'path_voxels', 'point_mm', 'radiance', 'seed',
     'seed_light_fraction', 'seed_mm', 'voxel']
    >>> numbers["path_voxels"] > 1 and numbers["optical_depth"][0] > 0
    True
    """
    where = _point_mm(point)
    channel = _channel(channel)
    grid = result.grid
    voxel = nearest_occupied_voxel(grid, where)
    path = light_path(result, voxel, channel)
    if path is None:
        raise SSSInputError(f"No light reaches the voxel nearest to {where} mm in the {CHANNEL_NAMES[channel]} "
                            "channel; pick a point in a lit part of the object.")
    seed_number = int(np.searchsorted(result.seeds.voxel_index, path.seed))
    return {
        "voxel": tuple(int(i) for i in np.unravel_index(voxel, grid.shape)),
        "point_mm": tuple(float(v) for v in path.points[0]),
        "channel": CHANNEL_NAMES[channel],
        "optical_depth": tuple(float(v) for v in result.paths.depth_by_channel.reshape(3, -1)[:, voxel]),
        "radiance": tuple(float(v) for v in result.radiance.reshape(-1, 3)[voxel]),
        "seed": tuple(int(i) for i in np.unravel_index(path.seed, grid.shape)),
        "seed_mm": tuple(float(v) for v in path.points[-1]),
        "seed_light_fraction": float(result.seeds.factor[seed_number]),
        "path_voxels": len(path.voxels),
        "path_length_mm": path.length_mm,
    }


__all__ = ["BACKEND_VARIABLE", "BACKENDS", "JUPYTER_SERVER_MODULES", "JUPYTER_SERVER_PROGRAMS", "SLICE_FIELDS",
           "WINDOW_SIZE", "compute", "launched_by_a_jupyter_server", "notebook_backend", "path_numbers", "scene_view",
           "show"]
