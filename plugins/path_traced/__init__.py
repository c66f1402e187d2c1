"""Path-traced reference: the scene rendered by Mitsuba 3's volumetric path tracer.

Registered as the ``path-traced`` method of the ``sss_explorer.methods`` entry-point group; its options are
:class:`~plugins.path_traced.method.PathTracedOptions`.
"""

from plugins.path_traced.method import PathTracedMethod, PathTracedOptions

__all__ = ["PathTracedMethod", "PathTracedOptions"]
