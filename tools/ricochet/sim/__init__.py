"""Simulation: the SIL driver (sil: runs build/bin/ricochet-sil, reads its summary, log and course files)."""
