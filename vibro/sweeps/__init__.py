"""Parameter sweeps: the configuration (``config``), running it (``run``), its results
(``result``), their labels (``classify``), and hysteresis sweeps that follow an attractor
(``hysteresis``).
"""
