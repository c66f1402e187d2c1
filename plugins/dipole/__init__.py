"""The classical dipole of Jensen et al. 2001 as a comparison method.

Registered as the ``dipole`` method of the ``sss_explorer.methods`` entry-point group; its options are
:class:`~plugins.dipole.options.DipoleOptions`.
"""

from plugins.dipole.method import DipoleMethod
from plugins.dipole.options import DipoleOptions

__all__ = ["DipoleMethod", "DipoleOptions"]
