"""The numpy float64 back end: field.py (distance, colour), texture.py (solid textures)."""
