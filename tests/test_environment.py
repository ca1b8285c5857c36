"""What records and reports state about the environment they were made in."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from uamcts.cli import main
from uamcts.environment import (
    PACKAGES,
    arithmetic_fingerprint,
    environment,
    format_environment,
    report_lines,
)


def test_environment_names_every_package_the_blas_and_the_arithmetic() -> None:
    env = environment()
    for key in (*PACKAGES, "python", "blas", "simd", "machine", "arithmetic"):
        assert isinstance(env[key], str) and env[key], key
    assert re.fullmatch(r"[0-9a-f]{12}", env["arithmetic"])
    assert env["arithmetic"] == arithmetic_fingerprint()
    assert environment() == env and environment() is not environment()  # a fresh copy


def test_version_and_version_verbose(capsys: pytest.CaptureFixture[str]) -> None:
    import uamcts

    assert main(["--version"]) == 0
    assert capsys.readouterr().out == f"uamcts {uamcts.__version__}\n"
    assert main(["--version", "--verbose"]) == 0
    out = capsys.readouterr().out
    lines = dict(line.split(None, 1) for line in out.splitlines())
    assert lines == environment()
    assert main(["--version", "demo"]) == 0  # the version, not the demo
    assert capsys.readouterr().out == f"uamcts {uamcts.__version__}\n"


def _record(env: dict[str, str] | None) -> dict[str, object]:
    return {"planner": "mcts"} if env is None else {"planner": "mcts", "environment": env}


def test_report_lines_say_when_records_come_from_other_environments() -> None:
    here = environment()
    same = report_lines([_record(here), _record(here)])
    assert same[:3] == ["## Environment", "", f"This report: {format_environment(here)}."]
    assert "Every record was made in this environment." in same
    other = {**here, "numpy": "0.0.1", "arithmetic": "000000000000"}
    text = "\n".join(report_lines([_record(here), _record(other), _record(None)]))
    assert "1 record(s) made with: " + format_environment(other) in text
    assert "1 record(s) state no environment" in text
    assert "more than one environment" in text
    assert "Every record" not in text


def test_every_reproduction_record_and_report_states_its_environment(tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = ["reproduce", "--trials", "1", "--iterations", "20", "--planners", "mcts"]
    assert main([*args, "--sizes", "5", "--out", str(out), "--quiet"]) == 0
    records = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    assert records and all(r["environment"] == environment() for r in records)
    assert json.loads((out / "summary.json").read_text())["environment"] == environment()
    report = (out / "report.md").read_text()
    assert f"This report: {format_environment()}." in report
    assert "Every record was made in this environment." in report
