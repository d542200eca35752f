"""csph: corrected SPH for viscoelastic free-surface flows."""

__version__ = "0.1.0"
