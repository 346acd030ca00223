"""Shading: surface frames, Phong with shadow rays, the background."""
