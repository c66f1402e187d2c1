"""What the object is made of: materials (homogeneous, layered, veined) and their optical coefficients."""
