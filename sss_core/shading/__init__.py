"""Radiance from the solved paths: the paper's exp(-D) model, the spreading model and its seed sum."""
