"""morphevo: evolve modular creatures in MuJoCo and steer them with sensory input into a Hopf CPG."""

__version__ = "0.1.0"
