"""The study's report: one self-contained HTML page from the store alone (docs/steering-study.md, report).
``page`` writes the page: the summary (``summary``) at the top, then per experiment the analysis of each
steering setup (``steering``: Figs. 6, 10-13, Table I, verdicts), of its replicates (``replicates``: the
statistical verdict, dose-response), its calibrations (``calibration``); ``goto`` the goto evaluation's
table and figure. ``figures`` draws the paper's figures, ``terms`` holds the words the page defines, and
``html`` makes the page (sections, tables and embedded figures). It reads every package below it and
none reads it.
"""
