"""MuJoCo, and every piece of MuJoCo knowledge: its options (``options``), the MJCF model of a
system with its forces and default stepping (``mjcf``), and the batched engine (``engine``).
"""
