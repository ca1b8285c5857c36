"""The README's example runs as written and prints what it says."""

import re
from pathlib import Path

import numpy as np


def test_readme_example_runs(capsys):
    text = (Path(__file__).parents[1] / "README.md").read_text()
    code = re.findall(r"```python\n(.*?)```", text, re.S)[0]
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)
    np.testing.assert_array_equal(namespace["action"], [5.0])
    out = capsys.readouterr().out
    assert out.startswith("[5.] 400")
    assert "root N=400" in out
