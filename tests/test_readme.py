"""The README's examples run as written and print what they say."""

import re
from pathlib import Path

import numpy as np

README = (Path(__file__).parents[1] / "README.md").read_text()
BLOCKS = re.findall(r"```python\n(.*?)```", README, re.S)


def test_readme_engine_example_runs(capsys):
    namespace: dict = {}
    exec(compile(BLOCKS[0], "README.md", "exec"), namespace)
    np.testing.assert_array_equal(namespace["action"], [5.0])
    out = capsys.readouterr().out
    assert out.startswith("[5.] 400")
    assert "root N=400" in out


def test_readme_pouring_example_runs(capsys):
    namespace: dict = {}
    exec(compile(BLOCKS[1], "README.md", "exec"), namespace)
    measured, true = (float(x) for x in capsys.readouterr().out.split())
    # The loop stopped on the measurement; the hidden true level is near it (1 % noise)
    # and the bottle poured something on its way to the 60 % target.
    assert abs(measured - true) < 5.0
    assert true > 30.0
