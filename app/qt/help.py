"""The Help menu's pages: the method in plain words, what each view shows, the shortcuts; and About."""

from __future__ import annotations

from qtpy import QtCore, QtWidgets

import sss_core
from sss_core.solver.graph import metrication_bounds_sentence

METHOD_HTML = f"""
<h2>How SSS Explorer renders a translucent object</h2>
<p>Light that enters marble, skin or milk scatters many times before it leaves. SSS Explorer follows only
the <b>one path of largest contribution</b> from the light to every point inside the object, and shades the
object with the light that path carries.</p>
<ol>
<li><b>Voxelize.</b> The mesh is filled with small cubes (voxels); a voxel belongs to the object when its
centre is inside. Each voxel is a node of a graph, joined to its neighbours (6, 18, 26, or the wider 98 and
290 stencils).</li>
<li><b>Shadow map.</b> The scene is seen from the light: every pixel records where the light first hits the
surface and how squarely (N·L). The voxels these hits fall in are the <b>seeds</b>; a seed starts with the
light it receives, E = I·max(0, N·L).</li>
<li><b>Shortest optical path.</b> Going from a voxel to its neighbour costs κ × the step's length, where κ is
the material's attenuation coefficient (by default σtr, the decay of diffused light; <i>extinction</i> uses
σt', the paper's wording, and marble then goes black within a centimetre). One multi-source Dijkstra search
from all seeds gives every voxel its optical depth D: the cost of its cheapest path from a lit point, plus
−ln(E/I) of the seed it starts from.</li>
<li><b>Radiance.</b> The light arriving is L = I·exp(−D): thin parts (ears, fingers) have short paths and
glow, thick parts stay dark. The surface shows L at each vertex.</li>
</ol>
<p>The graph can only step along its stencil's directions, so its paths are a little longer than straight
lines (metrication): {metrication_bounds_sentence((6, 26, 290))}. The Scenes menu has a sphere for each
stencil whose caption gives the value measured on it (the mean and the largest excess) beside the bound.</p>
<h3>What each view shows</h3>
<ul>
<li><b>3D view</b>: the surface shaded by L (exposure in stops), the light handle (drag it), slices, the
picked light path (cyan, from the white voxel to the yellow seed; where the surface hides it, it shows
through as a thinner line), the probe line (magenta) and the shortest-path front.</li>
<li><b>Slices</b>: D, the radiance, the seed irradiance or κ through the volume, per channel.</li>
<li><b>Light path</b>: the picked voxel's path back to its seed, with D and the radiance along it.</li>
<li><b>Line probe</b>: D, radiance and κ per channel along a line through two picked points; with a
comparison, the other methods' radiance beside them. Export the samples as CSV.</li>
<li><b>Reflective shadow map</b>: hit position and N·L as seen from the light.</li>
<li><b>Comparison</b>: the method against tetrahedral diffusion, the dipole or a path-traced reference;
the table can be copied or saved as CSV.</li>
</ul>
<h3>Mouse</h3>
<table cellpadding="3">
<tr><td>drag the yellow ball</td><td>move the light (a directional light turns around the object)</td></tr>
<tr><td><b>Right-click</b> or <b>P</b></td><td>pick a point: its light path, or an end of the probe line</td></tr>
<tr><td><b>Left-drag</b></td><td>turn the view</td></tr>
<tr><td><b>Shift</b> + left-drag, or middle-drag</td><td>move the view sideways</td></tr>
<tr><td><b>Scroll</b>, or right-drag on the background</td><td>zoom</td></tr>
<tr><td>drag a slice's frame</td><td>move that slice</td></tr>
<tr><td>hover</td><td>the status bar shows the voxel under the mouse: D, L, κ and E_s, red/green/blue</td></tr>
</table>
<h3>Keys</h3>
<table cellpadding="3">
<tr><td><b>P</b></td><td>pick the point under the mouse</td></tr>
<tr><td><b>R</b></td><td>frame the object again; the toolbar at the top right has the standard views</td></tr>
<tr><td><b>Ctrl+Z</b>, <b>Ctrl+Shift+Z</b></td><td>undo, redo a change of the scene (a light drag is one step)</td></tr>
<tr><td><b>Alt+1</b> … <b>Alt+7</b></td><td>open a section of the side panel: Scene, Light, View &amp; slices, Path,
Probe, Compare, Animate</td></tr>
<tr><td><b>Ctrl+B</b></td><td>fold the side panel to its tabs (the view takes the window)</td></tr>
<tr><td><b>F5</b> or <b>F11</b></td><td>presentation mode (full screen, large fonts, a caption)</td></tr>
<tr><td><b>Esc</b></td><td>cancel a recompute; leave presentation mode; close the Graph lab or a dialog</td></tr>
<tr><td><b>F1</b></td><td>this page</td></tr>
<tr><td><b>Ctrl+O</b>, <b>Ctrl+S</b>, <b>Ctrl+Q</b></td><td>open a mesh, save the session, quit</td></tr>
</table>
<p>Method: Ozawa, Kubo, Morishima et al., <i>Real-Time Rendering of Heterogeneous Translucent Materials with
Dynamic Programming</i> (EG 2016 poster).</p>
"""


class HelpDialog(QtWidgets.QDialog):
    """A non-modal page explaining the method."""

    def __init__(self, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.setWindowTitle("SSS Explorer: how it works")
        self.setModal(False)
        layout = QtWidgets.QVBoxLayout(self)
        self.browser = QtWidgets.QTextBrowser()
        self.browser.setOpenExternalLinks(True)
        self.browser.setHtml(METHOD_HTML)
        layout.addWidget(self.browser)
        close = QtWidgets.QDialogButtonBox(QtWidgets.QDialogButtonBox.StandardButton.Close)
        close.rejected.connect(self.close)
        layout.addWidget(close)
        self.resize(640, 600)

    def text(self) -> str:
        """The page as plain text (for tests)."""
        return str(self.browser.toPlainText())


def about_text() -> str:
    """The About box's text."""
    return (f"<b>SSS Explorer {sss_core.__version__}</b><br>Translucent objects rendered by the light path of "
            "largest contribution: a multi-source shortest-path search on a voxel graph of the object, compared "
            "with tetrahedral diffusion, the dipole and a path-traced reference.")


def show_about(parent: QtWidgets.QWidget) -> QtWidgets.QMessageBox:
    """The About box, non-modal."""
    box = QtWidgets.QMessageBox(QtWidgets.QMessageBox.Icon.Information, "About SSS Explorer", about_text(),
                                QtWidgets.QMessageBox.StandardButton.Ok, parent)
    box.setTextFormat(QtCore.Qt.TextFormat.RichText)
    box.setModal(False)
    box.open()
    return box
