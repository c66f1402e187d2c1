"""The object and its grid: meshes and their files, the built-in models, solid voxelization,
deformation and sequences, and the camera that frames them and rasterizes through them."""
