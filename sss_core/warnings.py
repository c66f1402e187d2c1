"""Warnings the project itself raises (tests turn them into errors)."""

from __future__ import annotations


class SSSWarning(UserWarning):
    """Something worked, but not as asked (a plugin failed to load, a mesh was repaired)."""
