"""Experiments and reports: Table I, closed-loop episodes, the reproduction, the budget
sweep and the benchmark.

The reproduction (:mod:`~uamcts.experiments.reproduce`) is split by concern: settings
and seeds (``settings``), one episode in a worker (``worker``), parallel execution
(``backend``; on Ray: ``ray_backend``), the output folder (``store``), statistics and
summary files (``stats``), the progress line (``progress``), the returned outcome
(``outcome``) and the report (``report``). Results: ``docs/results.md``; speed and the sweep:
``docs/performance.md``; defaults: ``docs/defaults.md``.
"""
