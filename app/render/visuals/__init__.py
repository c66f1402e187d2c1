"""One visual per layer of the 3D view (as napari's ``_vispy/layers``): each owns its actors and their data.

:class:`~app.render.scene.SceneRenderer` coordinates them: it hands each new
result to every visual and decides when to render.
"""
