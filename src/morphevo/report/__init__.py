"""The study's report: one self-contained HTML page from the store alone (docs/steering-study.md, report).
``page`` writes the page: the summary (``summary``, opening with the figure of ``glance``) at the top,
then per experiment the analysis of each steering setup (``steering``: Figs. 6, 10-13, Table I,
verdicts), of its replicates (``replicates``: the statistical verdict, dose-response), its calibrations
(``calibration``) and goto evaluations (``goto``), then the settings and the glossary. ``figures`` draws
the paper's figures, ``terms`` holds the words the page defines (once), and ``html`` makes the page
(sections, tables, embedded figures, the glossary). It reads every package below it and none reads it.
"""
