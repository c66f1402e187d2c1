"""What the tool writes: .vti/.vtp/.json exports, PNG renders, movies and tables."""
