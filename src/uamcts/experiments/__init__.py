"""Experiments and reports: Table I, closed-loop episodes, the reproduction."""
