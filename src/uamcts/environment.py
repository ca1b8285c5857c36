"""What a number was computed with: package versions, the BLAS, and the arithmetic.

A result of this package is a function of its inputs, its seeds and the arithmetic of
the libraries underneath. The same versions (``requirements/lock.txt``) give the same
library code, but not always the same last bits: OpenBLAS picks its kernels by CPU
model, and NumPy dispatches its SIMD loops (``exp``, ``log``, ``power``, ...) by the
CPU's instruction sets. :func:`environment` records both; :func:`arithmetic_fingerprint`
condenses the arithmetic into a short hash of the results of operations that are known
to differ between such builds, so that two records can be compared by what actually
decides their last bits (``docs/reproducibility.md``).
"""

from __future__ import annotations

import functools
import hashlib
import platform
from importlib import metadata
from typing import Any

__all__ = ["arithmetic_fingerprint", "environment", "format_environment", "versions"]

#: The distributions whose versions a record states (those that shape its numbers).
PACKAGES = ("uamcts", "numpy", "scipy", "scikit-learn", "numba", "gymnasium")


def versions() -> dict[str, str]:
    """``{distribution: version}`` for :data:`PACKAGES`; ``"absent"`` if not installed."""
    out = {}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "absent"
    return out


def _blas() -> str:
    """The BLAS NumPy calls, and the kernel set it chose (``openblas 0.3.31 Haswell``)."""
    import numpy as np

    try:
        cfg = np.show_config(mode="dicts")
        blas = cfg.get("Build Dependencies", {}).get("blas", {})
        name = f"{blas.get('name', '?')} {blas.get('version', '?')}".strip()
    except Exception:  # the layout of show_config is NumPy's, not ours
        name = "unknown"
    try:
        from threadpoolctl import threadpool_info

        for pool in threadpool_info():
            if pool.get("user_api") == "blas":
                return f"{name} {pool.get('architecture') or ''}".strip()
    except Exception:  # threadpoolctl is scikit-learn's dependency; its output may vary
        pass
    return name


def _simd() -> str:
    """NumPy's SIMD extensions found on this CPU (``X86_V3``), as NumPy reports them."""
    import importlib

    features: dict[str, bool] | None = None
    for module in ("numpy._core._multiarray_umath", "numpy.core._multiarray_umath"):
        try:
            features = importlib.import_module(module).__cpu_features__
            break
        except (ImportError, AttributeError):
            continue
    if features is None:
        return "unknown"
    on = [k for k, v in features.items() if v]
    groups = [k for k in on if k.startswith(("X86_V", "ASIMD", "NEON", "VSX", "VX"))]
    return " ".join(sorted(groups or on)) or "none"


@functools.cache
def arithmetic_fingerprint() -> str:
    """A 12-hex-digit hash of the bits of a few computations whose last bits depend on
    the BLAS kernels and NumPy's SIMD loops: elementwise ``exp``, ``log``, ``power`` and
    ``tanh``, a matrix product, a Cholesky factor and a solve (the operations of the GP
    and the planners' scores). Equal fingerprints and equal :func:`versions` mean these
    operations give the same bits; different ones mean results that depend on last bits
    (the uncertainty-aware planners' trees) may differ."""
    import numpy as np

    rng = np.random.default_rng(20261218)
    x = rng.uniform(-30.0, 30.0, 257)
    a = rng.standard_normal((37, 37))
    spd = a @ a.T + 37.0 * np.eye(37)
    b = rng.standard_normal((37, 5))
    h = hashlib.sha256()
    for arr in (
        np.exp(x),
        np.log(np.abs(x) + 1e-3),
        np.power(1.0 + x * x / 7.0, -1.7),
        np.tanh(0.37 * x),
        a @ b,
        np.linalg.cholesky(spd),
        np.linalg.solve(spd, b),
    ):
        h.update(np.ascontiguousarray(arr, dtype=np.float64).tobytes())
    return h.hexdigest()[:12]


@functools.cache
def _environment() -> tuple[tuple[str, Any], ...]:
    env: dict[str, Any] = {
        "python": platform.python_version(),
        **versions(),
        "blas": _blas(),
        "simd": _simd(),
        "machine": platform.machine(),
        "arithmetic": arithmetic_fingerprint(),
    }
    return tuple(env.items())


def environment() -> dict[str, Any]:
    """The environment of this process, as records and reports state it: Python, the
    versions of :data:`PACKAGES`, the BLAS and its kernels, NumPy's SIMD level, the
    machine type and the :func:`arithmetic_fingerprint`."""
    return dict(_environment())


def format_environment(env: dict[str, Any] | None = None) -> str:
    """One line: ``uamcts 0.1.0, numpy 2.4.6, ..., arithmetic 1a2b3c4d5e6f``."""
    env = environment() if env is None else env
    return ", ".join(f"{k} {v}" for k, v in env.items())


def report_lines(records: Any = ()) -> list[str]:
    """Markdown lines for a report: the environment of this process, and of its records
    (each record's ``"environment"``) when they differ from it or from one another, with
    what follows from a difference."""
    here = environment()
    seen: dict[tuple[tuple[str, Any], ...], int] = {}
    unknown = 0
    for r in records:
        env = r.get("environment") if isinstance(r, dict) else None
        if not isinstance(env, dict):
            unknown += 1
            continue
        key = tuple(env.items())
        seen[key] = seen.get(key, 0) + 1
    lines = ["## Environment", "", f"This report: {format_environment(here)}.", ""]
    if len(seen) == 1 and not unknown and dict(next(iter(seen))) == here:
        lines += ["Every record was made in this environment.", ""]
        return lines
    for key, count in seen.items():
        lines.append(f"- {count} record(s) made with: {format_environment(dict(key))}")
    if unknown:
        lines.append(f"- {unknown} record(s) state no environment (made before records did)")
    lines.append("")
    arith = {dict(k).get("arithmetic") for k in seen} | {here["arithmetic"]}
    vers = {tuple((p, dict(k).get(p)) for p in PACKAGES) for k in seen}
    vers.add(tuple((p, here[p]) for p in PACKAGES))
    if len(arith) > 1 or len(vers) > 1 or unknown:
        lines += [
            "The records come from more than one environment (or from one this report cannot "
            "tell): other versions or another arithmetic can change episodes, the "
            "uncertainty-aware planners' first (`docs/reproducibility.md`).",
            "",
        ]
    return lines
