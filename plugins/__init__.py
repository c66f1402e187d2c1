"""The project's built-in plugins.

Each one registers in ``pyproject.toml`` under the same entry-point group a
third party would use, ``[project.entry-points."sss_explorer.methods"]``, and
is imported only when first asked for (:func:`sss_core.plugins.get_method`).
Each declares its options as a frozen dataclass (``options_type``), checked
by :func:`sss_core.plugins.validate_options`, and keeps slow results in
:mod:`sss_core.cache`. Nothing in the core imports this package; plugins never
import the GUI.
"""
