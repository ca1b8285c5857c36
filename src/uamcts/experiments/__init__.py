"""The run framework: the reproduction of any registered task (closed-loop episodes,
Table I and Table II, reports); the tasks live in their packages, the studies built on it
in :mod:`uamcts.studies`, the benchmark in :mod:`uamcts.bench`.

The reproduction (:mod:`~uamcts.experiments.reproduce`) is split by concern: settings
and seeds (``settings``), one episode in a worker (``worker``), parallel execution
(``backend``; on Ray: ``ray_backend``), the output folder (``store``), statistics and
summary files (``stats``), the progress line (``progress``), the returned outcome
(``outcome``) and the report (``report``). Results: ``docs/results.md``; speed and the sweep:
``docs/performance.md``; defaults: ``docs/defaults.md``.
"""
