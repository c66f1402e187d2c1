"""The classical dipole of Jensen et al. 2001 as a comparison method.

Registered as the ``dipole`` method of the ``sss_explorer.methods`` entry-point group.
"""

from plugins.dipole.method import DipoleMethod

__all__ = ["DipoleMethod"]
