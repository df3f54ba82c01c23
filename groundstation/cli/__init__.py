"""Command-line entry points of the ground station (quadgs)."""
