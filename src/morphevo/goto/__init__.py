"""Targeted locomotion by feedback (docs/goto.md): steering an agent to a target with the study's input.
``control`` is the feedback law and its Brain / Controller pair; ``agent`` the agent a run steers (its
body, CPG, input hinge and the gain that turns it left, from a store or a genome file); ``path`` its
runs, how close each comes to its target, and the paths as CSV and picture; ``evaluate`` the evaluation
of an experiment's agents against targets in 8 directions, stored. The report shows it
(``report.goto``).
"""
