"""The voxel graph and the exact multi-source shortest optical paths on it (serial, bucket and
per-channel algorithms), with the seed each path starts from."""
