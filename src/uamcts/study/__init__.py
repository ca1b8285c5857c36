"""What a task of the reproduction builds on, below the tasks and the experiments.

- :mod:`uamcts.study.tasks`: the task protocol (``StudyTask``, ``TaskSpec``,
  ``TaskSettings``) and the task registry.
- :mod:`uamcts._params`: settings fields declared once with their option.
- :mod:`uamcts.study.seeds`: the seeds of an episode; :mod:`uamcts.study.model_files`:
  a model read from a saved model file.
- :mod:`uamcts.study.migrate`: older documents read as today's.
"""
