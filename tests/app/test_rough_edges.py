"""The window's rough edges (issue 22): presentation's tab bar, the side-by-side framing, colour bars, the Graph
lab's slice and close, the probe's reset, legend and summary; each asserted on state or pixels of the real window."""

from __future__ import annotations

from qtpy import QtWidgets

from .conftest import needs_window

pytestmark = needs_window


def test_presentation_mode_hides_the_views_tab_bar(window) -> None:  # type: ignore[no-untyped-def]
    # A second view (what a comparison adds) makes the auto-hiding tab bar appear.
    window.views.addTab(QtWidgets.QWidget(), "Side by side")
    tabs = window.views.tabBar()
    QtWidgets.QApplication.processEvents()
    assert tabs.isVisible()
    presentation = window.teaching.presentation
    presentation.enter(full_screen=False)
    QtWidgets.QApplication.processEvents()
    assert not tabs.isVisible()
    window.views.addTab(QtWidgets.QWidget(), "another view")  # a view arriving while presenting stays tab-less
    QtWidgets.QApplication.processEvents()
    assert not tabs.isVisible()
    presentation.leave()
    QtWidgets.QApplication.processEvents()
    assert tabs.isVisible() and tabs.autoHide()
    window.views.removeTab(2)
    window.views.removeTab(1)
    QtWidgets.QApplication.processEvents()
    assert not tabs.isVisible()  # auto-hide is back: one view, no bar
