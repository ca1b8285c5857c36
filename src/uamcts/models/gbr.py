"""A bootstrap ensemble of gradient-boosted trees, registered as ``"gbr-ensemble"``: the
MDE is the spread of the members' predictions.

scikit-learn fits the trees; the model keeps each tree's arrays (``feature``,
``threshold``, children, leaf values) and predicts from them in numpy, all trees of
all members at once, so a saved model is JSON (no pickle). See ``docs/model.md``,
"Other models and their MDEs".
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Final

import numpy as np

from uamcts.models._support import (
    MEMBERS,
    MIN_ROWS_BOOTSTRAP,
    DocumentModel,
    bootstrap_data,
    check_rows,
    json_int,
    json_positive,
    member_spread,
    target_variance,
)
from uamcts.models.fileformat import Fail, expect_keys, json_array, json_real

__all__ = ["GBREnsemble", "Tree"]

_TREE_KEYS: Final[tuple[str, ...]] = ("feature", "threshold", "left", "right", "value")
_MAX_NODES: Final[int] = 1_000_000


class Tree:
    """One regression tree as arrays: node ``i`` sends a row with ``z[feature[i]] <=
    threshold[i]`` (the row cast to float32, as scikit-learn does) to ``left[i]``, else
    to ``right[i]``; a leaf has ``left[i] == right[i] == -1`` and predicts ``value[i]``.
    Children have larger indices than their parent (so every path ends)."""

    __slots__ = _TREE_KEYS

    def __init__(
        self,
        feature: np.ndarray,
        threshold: np.ndarray,
        left: np.ndarray,
        right: np.ndarray,
        value: np.ndarray,
    ) -> None:
        self.feature = np.asarray(feature, dtype=np.intp)
        self.threshold = np.asarray(threshold, dtype=np.float64)
        self.left = np.asarray(left, dtype=np.intp)
        self.right = np.asarray(right, dtype=np.intp)
        self.value = np.asarray(value, dtype=np.float64)

    @classmethod
    def of_sklearn(cls, estimator: Any) -> Tree:
        """The arrays of a fitted scikit-learn regression tree."""
        t = estimator.tree_
        leaf = t.children_left < 0
        return cls(
            np.where(leaf, 0, t.feature),
            np.where(leaf, 0.0, t.threshold),
            t.children_left,
            t.children_right,
            t.value[:, 0, 0],
        )

    def to_json(self) -> dict[str, list[Any]]:
        return {
            "feature": [int(v) for v in self.feature],
            "threshold": [float(v) for v in self.threshold],
            "left": [int(v) for v in self.left],
            "right": [int(v) for v in self.right],
            "value": [float(v) for v in self.value],
        }

    @classmethod
    def from_json(cls, raw: Any, where: str, n_features: int, fail: Fail) -> Tree:
        """A tree of :meth:`to_json` data, with every index checked."""
        doc = expect_keys(raw, _TREE_KEYS, where, fail)
        ints = {}
        for key, low, high in (("feature", 0, n_features - 1), ("left", -1, _MAX_NODES),
                               ("right", -1, _MAX_NODES)):  # fmt: skip
            v = doc[key]
            if not isinstance(v, list):
                raise fail(f"{where}.{key} must be a list of integers")
            ints[key] = np.array(
                [json_int(x, f"{where}.{key}[{i}]", fail, low=low, high=high)
                 for i, x in enumerate(v)], dtype=np.intp
            )  # fmt: skip
        threshold = json_array(doc["threshold"], f"{where}.threshold", 1, fail)
        value = json_array(doc["value"], f"{where}.value", 1, fail)
        n = len(value)
        if n < 1 or any(len(a) != n for a in (*ints.values(), threshold)):
            raise fail(f"{where}: the five arrays must have the same length >= 1")
        left, right = ints["left"], ints["right"]
        leaf = left < 0
        node = np.arange(n)
        if np.any(leaf != (right < 0)) or np.any(~leaf & ((left <= node) | (right <= node))):
            raise fail(f"{where}: a node's children must both be -1 (a leaf) or later nodes")
        if np.any(~leaf & ((left >= n) | (right >= n))):
            raise fail(f"{where}: a child index is beyond the last node {n - 1}")
        return cls(ints["feature"], threshold, left, right, value)

    def depth(self) -> int:
        """The number of splits on the longest path from the root to a leaf."""
        depth = np.zeros(len(self.value), dtype=np.intp)
        for i in range(len(self.value)):  # children come after their parent
            if self.left[i] >= 0:
                depth[self.left[i]] = depth[self.right[i]] = depth[i] + 1
        return int(depth.max())


class _Forest:
    """All trees of all members flattened into one node table: one pass per tree level
    moves every (row, tree) pair one node down; a leaf's children are itself."""

    def __init__(self, trees: Sequence[Tree], members: int) -> None:
        sizes = [len(t.value) for t in trees]
        offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.intp)
        feature, threshold, child, value = [], [], [], []
        for off, t in zip(offsets, trees, strict=True):
            node = np.arange(len(t.value)) + off
            leaf = t.left < 0
            feature.append(t.feature)
            threshold.append(np.where(leaf, np.inf, t.threshold))
            child.append(np.column_stack([np.where(leaf, node, t.left + off),
                                          np.where(leaf, node, t.right + off)]))  # fmt: skip
            value.append(t.value)
        self._roots = offsets
        self._feature = np.concatenate(feature)
        self._threshold = np.concatenate(threshold)
        self._child = np.concatenate(child).ravel()  # node i: left at 2i, right at 2i + 1
        self._value = np.concatenate(value)
        self._levels = max(t.depth() for t in trees)
        self._members = members

    def __call__(self, Z: np.ndarray) -> np.ndarray:
        """The sum of each member's tree values, shape ``(members, rows)``."""
        rows, width = Z.shape
        zf = Z.astype(np.float32).astype(np.float64).ravel()  # compared as scikit-learn does
        row_start = np.arange(0, rows * width, width)[:, None]
        node = self._roots + np.zeros((rows, 1), dtype=np.intp)
        for _ in range(self._levels):
            right = zf.take(self._feature.take(node) + row_start) > self._threshold.take(node)
            node *= 2
            node += right
            node = self._child.take(node)
        leaves = self._value.take(node)
        out: np.ndarray = leaves.reshape(rows, self._members, -1).sum(axis=2).T
        return out


class GBREnsemble(DocumentModel):
    """scikit-learn's :class:`~sklearn.ensemble.GradientBoostingRegressor` with its
    default settings, fitted on :data:`MEMBERS` bootstrap resamples.

    The mean is the members' mean; the variance (the MDE) is the variance of the
    members' predictions (``ddof=1``); the prior variance of ``"normalized"`` is the
    training target's variance, or the members' variance where that is larger. There
    is no noise model (no negative log likelihood).
    """

    FORMAT = "uamcts.models.gbr.GBREnsemble"
    MIN_ROWS = MIN_ROWS_BOOTSTRAP
    CONTENT_KEYS = ("n_features", "learning_rate", "target_variance", "members")

    def __init__(
        self,
        n_features: int,
        learning_rate: float,
        target_variance: float,
        inits: Sequence[float],
        trees: Sequence[Sequence[Tree]],
    ) -> None:
        if len({len(ts) for ts in trees}) != 1 or len(trees) != len(inits):
            raise ValueError("every member needs an initial value and equally many trees")
        self._n_features = int(n_features)
        self.learning_rate_ = float(learning_rate)
        self.target_variance_ = float(target_variance)
        self.inits_ = np.asarray(inits, dtype=np.float64)
        self.trees_ = [list(ts) for ts in trees]
        self._forest = _Forest([t for ts in self.trees_ for t in ts], len(self.trees_))
        self._init_col = self.inits_[:, None]

    @classmethod
    def fit(cls, X: Any, y: Any, seed: int = 0) -> GBREnsemble:
        """Fit :data:`MEMBERS` boosted-tree regressors on bootstrap resamples of ``(X, y)``
        drawn from ``seed`` (member ``m``'s ``random_state`` is ``seed + m``, modulo 2**32)."""
        X_arr, y_arr, resamples, seed = bootstrap_data(
            "gbr-ensemble", X, y, seed,
            "five bootstrap resamples; fewer rows make them near copies of each other",
        )  # fmt: skip
        from sklearn.ensemble import GradientBoostingRegressor  # only fitting needs it

        inits, trees, lr = [], [], 0.1
        for m, idx in enumerate(resamples):
            gbr = GradientBoostingRegressor(random_state=(seed + m) % 2**32)
            gbr.fit(X_arr[idx], y_arr[idx])
            lr = float(gbr.learning_rate)
            inits.append(float(gbr.init_.predict(X_arr[:1])[0]))
            trees.append([Tree.of_sklearn(est) for est in gbr.estimators_[:, 0]])
        return cls(X_arr.shape[1], lr, target_variance(y_arr), inits, trees)

    def member_predictions(self, Z: Any) -> np.ndarray:
        """Each member's prediction, shape ``(members, n)``; equal to scikit-learn's
        ``predict`` up to the order of the sum over the trees."""
        out = self._forest(check_rows(Z, self._n_features))
        out *= self.learning_rate_
        out += self._init_col
        return out

    def predict_mean_var_prior(
        self, Z: Any, *, check_input: bool = True
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The members' mean, their variance and the prior variance, each ``(n,)``."""
        Z_arr = check_rows(Z, self._n_features) if check_input else Z
        sums = self._forest(Z_arr)
        sums *= self.learning_rate_
        sums += self._init_col
        return member_spread(sums, self.target_variance_)

    def _content(self) -> dict[str, Any]:
        return {
            "n_features": self._n_features,
            "learning_rate": self.learning_rate_,
            "target_variance": self.target_variance_,
            "members": [
                {"init": float(init), "trees": [t.to_json() for t in ts]}
                for init, ts in zip(self.inits_, self.trees_, strict=True)
            ],
        }

    @classmethod
    def _from_content(cls, content: dict[str, Any], source: str, fail: Fail) -> GBREnsemble:
        d = json_int(content["n_features"], "content.n_features", fail, low=1, high=10_000)
        lr = json_positive(content["learning_rate"], "content.learning_rate", fail)
        tv = json_positive(content["target_variance"], "content.target_variance", fail)
        raw = content["members"]
        if not isinstance(raw, list) or len(raw) < 2:
            raise fail("content.members must be a list of at least 2 members")
        inits, trees = [], []
        for i, member in enumerate(raw):
            where = f"content.members[{i}]"
            doc = expect_keys(member, ("init", "trees"), where, fail)
            inits.append(json_real(doc["init"], f"{where}.init", fail, positive=False))
            if not isinstance(doc["trees"], list) or not doc["trees"]:
                raise fail(f"{where}.trees must be a non-empty list of trees")
            trees.append([Tree.from_json(t, f"{where}.trees[{j}]", d, fail)
                          for j, t in enumerate(doc["trees"])])  # fmt: skip
        if len({len(ts) for ts in trees}) != 1:
            raise fail("content.members must all have the same number of trees")
        return cls(d, lr, tv, inits, trees)


#: The registry entry (declared in :data:`uamcts.models.registry.MODELS`).
MODEL_SPEC = GBREnsemble.model_spec(
    "gbr-ensemble",
    f"{MEMBERS} gradient-boosted tree regressors on bootstrap resamples; MDE: the "
    "variance of their predictions",
)
