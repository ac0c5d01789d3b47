"""The steering study: agent selection, steering runs, statistics, verdicts, figures, report."""
