"""Particle kinds, as stored in the `kind` array and in snapshots."""

FLUID = 0
WALL = 1
RESERVE = 2  # inlet reserve: parked, inert until released into the domain
