"""Where a reproduction's models come from: the built-in data, the user's pours
(:func:`~uamcts.pouring.model_fit.load_user_datasets`), a saved model file
(:mod:`uamcts.study.model_files`) or no data at all; :func:`check_sources` checks the
sizes against it.
"""

from __future__ import annotations

from typing import Any

from uamcts._validation import check_int

__all__ = ["BUILTIN_POURS", "DATASET_SIZES", "NO_DATA_SIZE", "check_sources"]

#: The data-set sizes of a run without ``--sizes``: the built-in tasks' data sets, the
#: paper's (``uamcts.pouring.paper``; a test keeps them the same).
DATASET_SIZES = (40, 20, 10, 5)

#: The pours of the built-in data's largest training set: every size from 2 up to it is
#: a nested random subset of it (:func:`~uamcts.pouring.data.make_paper_datasets`).
BUILTIN_POURS = max(DATASET_SIZES)

#: The ``dataset_size`` of the one run of a model that needs no data (the oracle) unless
#: the run names another.
NO_DATA_SIZE = 0


def check_sources(settings: Any, spec: Any) -> None:
    """Check a reproduction's ``sizes`` against where the models come from: the built-in data (any
    size from 2 to :data:`BUILTIN_POURS`), the user's data (``data_sha256``), a
    model file (``model_sha256``, one size) or no data at all (the oracle: one size,
    by default :data:`NO_DATA_SIZE`, or the paper's sizes of a folder from before)."""
    for name in ("data_sha256", "model_sha256"):
        value = getattr(settings, name)
        if value is not None and not _is_sha256(value):
            raise ValueError(f"{name} must be 64 lowercase hex digits, got {value!r}")
    for where, digest in (("data_dir", "data_sha256"), ("model_file", "model_sha256")):
        if getattr(settings, where) is not None and getattr(settings, digest) is None:
            raise ValueError(f"{where} needs {digest}, the digest of its content")
    if settings.data_sha256 is not None and settings.model_sha256 is not None:
        raise ValueError(
            "data_sha256 and model_sha256 exclude each other: a model file is fitted "
            "already, on its own data"
        )
    if not settings.sizes:
        raise ValueError("sizes must name at least one data-set size")
    for s in settings.sizes:
        check_int("sizes", s, low=0)
    if len(set(settings.sizes)) != len(settings.sizes):
        raise ValueError(f"sizes must not repeat a size, got {list(settings.sizes)}")
    if settings.model_sha256 is not None:
        if spec is not None and spec.from_dict is None:
            raise ValueError(f"model {settings.model!r} has no file format to read")
        if len(settings.sizes) != 1:
            raise ValueError(
                f"sizes must be one size with a model file (its label), got {list(settings.sizes)}"
            )
        return
    if spec is not None and spec.make is not None and spec.fit is None:
        if settings.data_sha256 is not None:
            raise ValueError(f"data_sha256: model {settings.model!r} needs no data")
        # one size, the label of its one run; or the paper's sizes, one run each, of
        # a folder written before
        if len(settings.sizes) > 1 and not set(settings.sizes) <= set(DATASET_SIZES):
            raise ValueError(
                f"sizes must be one size with model {settings.model!r} (it needs no data and "
                f"runs once, labelled with it; {NO_DATA_SIZE} by default); "
                f"got {list(settings.sizes)}"
            )
        return
    if settings.data_sha256 is not None:
        for s in settings.sizes:
            check_int("sizes", s, low=1)
        return
    for s in settings.sizes:
        if not 2 <= s <= BUILTIN_POURS:
            raise ValueError(
                f"sizes must be in [2, {BUILTIN_POURS}] (nested subsets of the built-in "
                f"data's {BUILTIN_POURS} training pours), got {s}"
            )


def _is_sha256(value: Any) -> bool:
    return (
        isinstance(value, str) and len(value) == 64 and all(c in "0123456789abcdef" for c in value)
    )
