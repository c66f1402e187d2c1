"""The light, its reflective shadow map, and the lit voxels (seeds) and lit surface samples it gives."""
