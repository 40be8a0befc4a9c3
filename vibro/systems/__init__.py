"""The modelled systems: system files (``vibro.systems.description``) built into an
``ImpactOscillator`` (``vibro.systems.oscillator``), the one ``System`` (``vibro.systems.base``);
the shipped ones by name in ``vibro.systems.registry``, their scales in ``vibro.systems.scales``.
"""
