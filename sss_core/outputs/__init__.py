"""What the tool writes: .vti/.vtp/.json exports, PNG renders, rasterized images, movies and tables."""
