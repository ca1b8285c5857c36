"""The pre-split name of the model interface, kept for callers not yet moved.

``uamcts.models.base.UncertainRegressor`` is
:class:`~uamcts.models.protocol.MeanVarianceRegressor` (``n_features`` and
``predict_mean_var`` only). New code uses :class:`uamcts.models.UncertainRegressor`,
which adds ``mde_kinds`` and ``predict_mean_mde``.
"""

from uamcts.models.protocol import MeanVarianceRegressor as UncertainRegressor

__all__ = ["UncertainRegressor"]
