"""The paper's whole study as one resumable job (``morphevo paper``): evolution of both population
configurations, the choice of diverse agents, the steering runs, the statistics, verdicts and report."""
