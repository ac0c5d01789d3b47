"""Targeted locomotion by feedback (docs/goto.md): the control law (``control``), the agent and its
steering choice (``agent``), runs and their paths (``path``), the evaluation (``evaluate``) and its
figure and table (``report``)."""
