"""SSS Explorer's desktop application (PySide6 through qtpy, PyVista through pyvistaqt).

Three tiers, as in napari: :mod:`app.state` (observable state, no Qt),
:mod:`app.render` (state to PyVista actors) and :mod:`app.qt` (thin widgets),
wired together by :mod:`app.main_window`. Nothing here is imported by
``sss_core``.
"""
