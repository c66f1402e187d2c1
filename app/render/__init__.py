"""The render tier: from app state and core results to PyVista actors (no Qt widgets here)."""
