"""Judging steering runs: pure functions from trajectories to numbers and verdicts
(docs/steering-analysis.md); no store and no simulator. ``trajectories`` is the folder layout of the
runs (the published one, with replicates) that the steering export writes and everything here reads;
``statistics`` the per-robot correlations and Table I; ``verdicts`` the single-run verdict of the
paper's visual judgement and its chance test; ``significance`` the statistical verdict on replicates
(course turning rate, Welch, Holm, a minimum effect); ``dose`` dose-response; ``groups`` two groups of
agents compared (Fisher, Mann-Whitney).
"""
