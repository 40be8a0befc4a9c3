"""Periodic orbits: shooting and Floquet multipliers (``shooting``), continuation of their
branches (``continuation``), and bifurcation points located at one setting (``locate``).
"""
