"""The studies derived from the reproduction, above the run framework
(:mod:`uamcts.experiments`) and the tasks; each module is a command's study
(``docs/architecture.md``).

- :mod:`~uamcts.studies.calibrate` (``uamcts calibrate``): how well each model's MDE
  tracks its error.
- :mod:`~uamcts.studies.knob` and :mod:`~uamcts.studies.knob_report` (``uamcts knob``):
  the MDE-quality study, one reproduction per plant and ``rho``.
- :mod:`~uamcts.studies.plant_comparison` (``uamcts plants``): the paper's evidence
  measured on a named plant.
- :mod:`~uamcts.studies.tune` and :mod:`~uamcts.studies.tune_report` (``uamcts tune``):
  the planners' hyperparameters, tuned with Optuna.
- :mod:`~uamcts.studies.sweep` (``uamcts sweep``): the reproduction over budgets.
- :mod:`~uamcts.studies.data_seeds` (``uamcts reproduce --data-seeds``): the
  reproduction over draws of the training data, pooled.
- :mod:`~uamcts.studies.cells`: a study's runs, one reproduction per labelled cell.
"""
