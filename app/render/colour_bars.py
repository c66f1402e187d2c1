"""Colour bars whose title, tick labels and bar each get their own room, at any view size.

VTK's scalar bar lays its title, labels and bar out inside one frame given as
fractions of the viewport; with fixed font sizes (PyVista's
``title_font_size`` and ``label_font_size``) a frame too small for the text
makes the title and the labels overlap, which is what a 0.06-high bar did at
1280 x 720. Here the frame is sized in pixels from the measured text instead:
:func:`fit_colour_bars` runs before every render of a renderer (installed by
:func:`keep_colour_bars_fitted`), so a resized window, presentation mode and
the notebook's pictures all get bars that fit.

A horizontal bar sits at the bottom centre: the title on top, then the labels,
then the bar (the title gets an empty last line, which lifts it clear of the
labels where VTK would draw it over them). A vertical bar stands at the right edge: the title on top, the
bar and its labels below it; :func:`reserved_width` says how much of the
view's width it takes, so that a view can keep its object clear of it.
"""

from __future__ import annotations

from typing import Any

#: Font sizes (pixels) of a bar's title and tick labels.
TITLE_SIZE = 14
LABEL_SIZE = 12
#: The bar's thickness, the gaps between title, labels and bar, and the margin to the viewport's edge (pixels).
BAR_THICKNESS = 14
GAP = 4
MARGIN = 8
#: A horizontal bar spans this fraction of the viewport's width; a vertical one this fraction of its height.
HORIZONTAL_LENGTH = 0.5
VERTICAL_LENGTH = 0.7
#: Tick labels on a bar: enough to read a range, few enough never to touch each other.
N_LABELS = 5

_FITTED = "_sss_colour_bars_fitted"


def colour_bar_args(title: str, *, vertical: bool, fmt: str = "%.3g", color: str = "white") -> dict[str, Any]:
    """PyVista ``scalar_bar_args`` for a bar that :func:`fit_colour_bars` lays out (its frame is set there).

    Examples
    --------
    >>> from app.render.colour_bars import colour_bar_args
    >>> args = colour_bar_args("log2 ratio", vertical=True)
    >>> args["vertical"], args["title_font_size"], args["n_labels"]
    (True, 14, 5)
    """
    # A first frame for the render before the first fit; fit_colour_bars replaces it.
    frame = {"position_x": 0.85, "position_y": 0.15, "width": 0.1, "height": VERTICAL_LENGTH} if vertical else {
        "position_x": (1 - HORIZONTAL_LENGTH) / 2, "position_y": 0.02, "width": HORIZONTAL_LENGTH, "height": 0.1}
    return {"title": title, "vertical": vertical, "title_font_size": TITLE_SIZE, "label_font_size": LABEL_SIZE,
            "fmt": fmt, "color": color, "n_labels": N_LABELS, **frame}


def text_size(text: str, size: int) -> tuple[int, int]:
    """Width and height in pixels of ``text`` at ``size`` in VTK's default font (Arial), as VTK draws it."""
    from vtkmodules.vtkRenderingCore import vtkTextProperty, vtkTextRenderer

    prop = vtkTextProperty()
    prop.SetFontFamilyToArial()
    prop.SetFontSize(size)
    box = [0, 0, 0, 0]
    if not text or not vtkTextRenderer.GetInstance().GetBoundingBox(prop, text, box, 72):
        return 0, 0
    return box[1] - box[0] + 1, box[3] - box[2] + 1


def _label_width(bar: Any) -> int:
    """The widest tick label the bar can write (its range's ends and middle in its format)."""
    low, high = bar.GetLookupTable().GetRange()
    fmt = bar.GetLabelFormat() or "%-#6.3g"
    texts = []
    for value in (low, high, (low + high) / 2):
        try:
            texts.append(fmt % value)
        except (TypeError, ValueError):
            texts.append(f"{value:.3g}")
    return max(text_size(text.strip(), LABEL_SIZE)[0] for text in texts)


def vertical_frame_width(bar: Any) -> int:
    """The pixels a vertical bar's frame needs across: its bar and widest label, or its title if wider."""
    title_width = text_size((bar.GetTitle() or "").strip(), TITLE_SIZE)[0]
    return max(title_width, BAR_THICKNESS + 2 * GAP + _label_width(bar)) + 2 * GAP


def reserved_width(renderer: Any) -> int:
    """Pixels at the right edge of the renderer taken by its vertical colour bars (0 when it has none)."""
    widths = [vertical_frame_width(bar) + MARGIN for bar in _bars(renderer) if bar.GetOrientation() == 1]
    return max(widths, default=0)


def _bars(renderer: Any) -> list[Any]:
    from vtkmodules.vtkRenderingAnnotation import vtkScalarBarActor

    props = renderer.GetViewProps()
    found = [props.GetItemAsObject(i) for i in range(props.GetNumberOfItems())]
    return [prop for prop in found if isinstance(prop, vtkScalarBarActor) and prop.GetVisibility()]


def fit_colour_bars(renderer: Any) -> None:
    """Give every colour bar of the renderer a frame in which its title, labels and bar do not overlap."""
    width, height = renderer.GetSize()
    if width < 2 or height < 2:
        return
    for bar in _bars(renderer):
        # Text at its given size whatever the frame (the frame is made to fit it), and the title clear of the labels.
        bar.SetUnconstrainedFontSize(True)
        bar.SetAnnotationTextScaling(False)
        bar.SetTextPad(GAP)
        bar.GetTitleTextProperty().SetFontSize(TITLE_SIZE)
        bar.GetLabelTextProperty().SetFontSize(LABEL_SIZE)
        bar.SetTextPositionToSucceedScalarBar()  # labels to the right of a vertical bar, above a horizontal one
        title_height = text_size((bar.GetTitle() or "").strip(), TITLE_SIZE)[1]
        label_height = text_size("0.123", LABEL_SIZE)[1]
        if bar.GetOrientation() == 1:  # vertical
            frame_width = vertical_frame_width(bar)
            bar.SetVerticalTitleSeparation(label_height // 2 + GAP)  # the top label's upper half under the title
            bar.SetBarRatio(min(BAR_THICKNESS / frame_width, 0.9))
            bar.SetPosition(1.0 - (frame_width + MARGIN) / width, (1.0 - VERTICAL_LENGTH) / 2)
            bar.SetPosition2(frame_width / width, VERTICAL_LENGTH)
        else:
            title = bar.GetTitle() or ""
            if title and not title.endswith("\n"):
                # VTK puts a horizontal bar's title one label height above the bar, on the labels' line whatever
                # the frame (vtkScalarBarActor::LayoutForUnconstrainedFont); an empty last line lifts it clear.
                bar.SetTitle(title + "\n")
            frame_height = 2 * title_height + label_height + BAR_THICKNESS + 5 * GAP
            length = max(HORIZONTAL_LENGTH, min(1.0, 6 * (_label_width(bar) + 2 * GAP) / width))
            bar.SetBarRatio(min(BAR_THICKNESS / frame_height, 0.9))
            bar.SetPosition((1.0 - length) / 2, MARGIN / height)
            bar.SetPosition2(length, frame_height / height)


def keep_colour_bars_fitted(plotter: Any) -> None:
    """Fit the colour bars of each of the plotter's renderers before each render (once per plotter)."""
    for renderer in plotter.renderers:
        if getattr(renderer, _FITTED, False):
            continue
        renderer.AddObserver("StartEvent", lambda caller, _event: fit_colour_bars(caller))
        setattr(renderer, _FITTED, True)
