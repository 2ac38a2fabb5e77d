"""Deprecated: the peg-in-hole baselines moved to diagrams.peg_in_hole_baselines."""

from diagrams.peg_in_hole_baselines import ActorPolicy, NominalPolicy, SpiralSearchPolicy  # noqa: F401
