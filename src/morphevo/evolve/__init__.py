"""The evolutionary algorithm (ask / tell), settings and presets, repetitions and resume."""
