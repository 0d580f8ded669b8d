"""Terrain: the ground under a 3D path (flat, the analytic peaks, DEM rasters) with exact
clearance kernels, and the WGS84 ↔ local frames every geographic input and output goes through."""
