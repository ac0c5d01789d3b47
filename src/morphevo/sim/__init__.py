"""Simulation: one closed-loop evaluation in MuJoCo, many evaluations fast, trajectories."""
