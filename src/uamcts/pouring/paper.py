"""The paper's published numbers, for side-by-side reports (Tables I and II)."""

from __future__ import annotations

__all__ = ["DATASET_SIZES", "TABLE1_MSE", "TABLE2"]

DATASET_SIZES = (40, 20, 10, 5)

#: Table I: GP test MSE on 20 test pours, (% level)^2.
TABLE1_MSE = {40: 18.6, 20: 24.5, 10: 25.3, 5: 33.4}

#: Table II: (success rate as a fraction, actions mean, actions std) per planner and size.
TABLE2: dict[str, dict[int, tuple[float, float, float]]] = {
    "mcts": {40: (0.80, 1.45, 0.59), 20: (0.66, 1.80, 0.87), 10: (0.60, 1.65, 1.01),
             5: (0.64, 1.20, 0.40)},
    "ua-mcts-0": {40: (0.77, 1.45, 0.59), 20: (0.66, 1.80, 0.87), 10: (0.60, 1.65, 1.01),
                  5: (0.64, 1.20, 0.40)},
    "mcts-inflated": {40: (1.00, 1.70, 0.95), 20: (0.93, 2.55, 1.20), 10: (0.97, 2.60, 1.07),
                      5: (0.97, 2.85, 0.85)},
    "ua-mcts-1": {40: (1.00, 2.05, 1.02), 20: (0.97, 2.50, 1.56), 10: (1.00, 2.75, 1.48),
                  5: (0.97, 2.40, 1.16)},
}  # fmt: skip
