"""Ready-made scenes: the default scene, the named presets and animated scenes."""
