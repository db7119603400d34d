"""Geometry from a scene's field: the lattice and its octree descent (lattice.py), and what is
made on it."""
