"""The planning model: scenario types and files, terrain and DEMs, WGS84 frames, the path
encoding, geometry kernels, the vectorised cost, the potential field and the problem that joins
them. Nothing here knows about optimizers."""
