"""The steering study's runs: which agents are tested and how they are steered (docs/steering-study.md).
``select`` picks diverse agents from their measure vectors (a pure function) and ``choose`` applies it
to an experiment's final populations in the store; ``steer`` re-simulates every chosen agent with each
sensory gain (Eq. 2-3), K replicates each, stores the runs and exports them as trajectory folders;
``calibrate`` chooses per agent the input hinge and the gain on calibration replicates and judges the
choice on held-out ones. The judging itself is the ``analysis`` package's, below this one.
"""
