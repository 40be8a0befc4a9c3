"""Attractors: identified from settled runs (``identify``), and their basins over a grid of
initial states (``basins``).
"""
