"""The dynamics of one system at its frequencies: one run (``simulate``), Poincaré sections and
periods (``poincare``), the largest Lyapunov exponent (``lyapunov``), and settling an orbit
until its label is decided (``settle``).
"""
