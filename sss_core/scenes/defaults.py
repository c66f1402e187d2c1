"""The scene a person sees first, in the window and from ``sss render`` alike.

The marble bunny, lit from behind and a little above, seen from the front
and slightly left: its thin ears glow and its thick body stays darker, the
look of translucency (the picture on the README and the docs' front page). The explorer and the ``sss``
command both read these values, so the two never drift apart.

Angles are degrees. The light's azimuth is measured in the xy plane from +x
towards +y and its elevation towards +z (:func:`light_direction`); the
camera's azimuth follows :func:`sss_core.geometry.camera.framing` (from -y towards +x).
The camera looks along +y, so a light at azimuth 75° sits behind the object.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from sss_core.lighting.light import Light
from sss_core.settings import DEFAULT_RESOLUTION

if TYPE_CHECKING:
    from sss_core.geometry.camera import Camera
    from sss_core.geometry.mesh import Mesh
    from sss_core.settings import SceneSettings

#: Half a stop down from 1:1: the back-lit ears glow near white while the thick body stays visibly darker
#: (at 0 EV the brightest ears clip and the contrast reads flatter).
EXPOSURE_STOPS = -0.5
#: The camera: from the front-left, slightly above, looking along +y; the view (30°) holds the bounding sphere with
#: a little room (``zoom`` 1/0.95).
CAMERA_AZIMUTH_DEG = math.degrees(math.atan2(-0.25, 1.0))
CAMERA_ELEVATION_DEG = math.degrees(math.asin(0.22 / math.sqrt(0.25**2 + 1.0 + 0.22**2)))
CAMERA_VIEW_ANGLE_DEG = 30.0
CAMERA_ZOOM = 1.0 / 0.95


def default_light() -> Light:
    """The default light: directional, from behind and a little above.

    Examples
    --------
    >>> from sss_core.scenes.defaults import default_light
    >>> [round(c, 3) for c in default_light().direction]
    [0.235, 0.875, 0.423]
    """
    return Light()


def default_scene(resolution: int = DEFAULT_RESOLUTION) -> SceneSettings:
    """The default scene, :class:`~sss_core.settings.SceneSettings`'s defaults, at ``resolution``: the marble bunny under
    :func:`default_light`.

    Examples
    --------
    >>> from sss_core.scenes.defaults import default_scene
    >>> scene = default_scene(resolution=64)
    >>> scene.model, str(scene.material), scene.resolution
    ('bunny', 'marble', 64)
    """
    from sss_core.settings import SceneSettings

    return SceneSettings(resolution=resolution)


def default_view(mesh: Mesh) -> Camera:
    """The default camera on a mesh: :func:`sss_core.geometry.camera.framing` of its bounds with the window's angles.

    Examples
    --------
    >>> from sss_core.geometry.models import load_box
    >>> from sss_core.scenes.defaults import default_view
    >>> camera = default_view(load_box())
    >>> camera.focal_point, camera.position[1] < 0 < camera.position[2]  # in front (-y), a little above
    ((0.0, 0.0, 0.0), True)
    """
    from sss_core.geometry.camera import framing

    lower, upper = mesh.bounds
    return framing(lower, upper, azimuth=CAMERA_AZIMUTH_DEG, elevation=CAMERA_ELEVATION_DEG,
                   view_angle=CAMERA_VIEW_ANGLE_DEG, zoom=CAMERA_ZOOM)
