"""The seed glyphs: one sphere per lit surface voxel, coloured by its light fraction E_s / I."""

from __future__ import annotations

from typing import Any

from app.render import layers
from app.state import AppState
from sss_core.result import SceneResult


class SeedVisual:
    """Seed points, shown while the view asks for them."""

    def __init__(self, plotter: Any, state: AppState) -> None:
        self.plotter = plotter
        self.state = state

    def update(self, result: SceneResult | None) -> bool:
        """Show the seeds of ``result`` (or hide them); True when what is drawn changed."""
        if result is None or not self.state.view.show_seeds or len(result.seeds) == 0:
            if "seeds" in self.plotter.actors:
                self.plotter.remove_actor("seeds", render=False)
                return True
            return False
        points = layers.seed_points(result)
        actor = self.plotter.actors.get("seeds")
        if actor is not None:
            # New seeds at every light move: the actor, its colour map and sphere sprites stay, the points change.
            actor.mapper.dataset = points  # through PyVista, which keeps "factor" the active scalars
        else:
            self.plotter.add_mesh(
                points, scalars="factor", cmap="hot", clim=(0.0, 1.0), point_size=6,
                render_points_as_spheres=True, name="seeds", render=False, reset_camera=False, pickable=False,
                show_scalar_bar=False, lighting=False,
            )
        return True
