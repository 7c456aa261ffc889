"""Benchmarks behind `make bench`: the NCP planner's timing (planner), the take-off planner's grid (takeoff), and
the assembly of docs/BENCHMARKS.md from the sections they write (report)."""
