"""Write the tables of declared parameters into the documents, or check that they are current.

The planner parameters of ``docs/defaults.md`` come from ``PlannerConfig``'s declarations
and the planner node's parameters of ``docs/ros.md`` from ``PlannerSettings``' (with the
launch arguments of ``sim_loop.launch`` that set them); each table stands between the
markers ``<!-- BEGIN generated NAME -->`` and ``<!-- END generated NAME -->``.

    python scripts/parameter_tables.py           # rewrite the tables
    python scripts/parameter_tables.py --check   # exit 1 if a document is out of date
"""

from __future__ import annotations

import argparse
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

from uamcts._params import declarations
from uamcts.engine.config import PlannerConfig
from uamcts.ros import runtime
from uamcts.ros.settings import PlannerSettings, parameter_type

DOCS = Path(__file__).resolve().parent.parent / "docs"


def _value(value: Any) -> str:
    if value is None:
        return "unset"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def planner_table() -> str:
    """``PlannerConfig``'s parameters: default, range, option, node parameter, meaning, why."""
    rows = [
        "| parameter | default | allowed | option | ROS parameter | meaning | reason |",
        "|---|---|---|---|---|---|---|",
    ]
    for f, o in declarations(PlannerConfig):
        flag, ros = o.flag_of(f.name), o.ros_of(f.name)
        cells = [
            f"`{f.name}`",
            _value(getattr(PlannerConfig, f.name)),
            o.allowed() or ("True or False" if isinstance(f.default, bool) else "—"),
            f"`{flag}`" if flag else "",
            f"`~{ros}`" if ros else "",
            str(o.help),
            o.why,
        ]
        rows.append("| " + " | ".join(map(_cell, cells)) + " |")
    return "\n".join(rows)


def _launch_arguments() -> dict[str, str]:
    """Parameter of the planner node -> the ``sim_loop.launch`` argument that sets it."""
    root = ET.parse(runtime.launch_file()).getroot()
    node = next(n for n in root.iter("node") if n.get("name") == "planner")
    out = {}
    for p in node.findall("param"):
        m = re.fullmatch(r"\$\(arg (\w+)\)", p.get("value", ""))
        if m:
            out[str(p.get("name"))] = m.group(1)
    return out


def ros_table() -> str:
    """The planner node's parameters in the columns of ``docs/ros.md``'s table."""
    launch = _launch_arguments()
    rows = [
        "| name | kind | type | node | meaning | launch argument |",
        "|---|---|---|---|---|---|",
    ]
    for f, o in declarations(PlannerSettings):
        name = o.ros_of(f.name) or f.name
        value = getattr(PlannerSettings, f.name)
        default = "unset" if value is None else '`""`' if value == "" else f"`{_value(value)}`"
        allowed = o.allowed()
        meaning = f"{o.help}; {allowed}" if allowed else str(o.help)
        arg = f"`{launch[name]}`" if name in launch else ""
        kind = f"param, {parameter_type(f.name).__name__}"
        rows.append(
            "| "
            + " | ".join(map(_cell, [f"`~{name}`", kind, default, "planner", meaning, arg]))
            + " |"
        )
    return "\n".join(rows)


TABLES = {
    "defaults.md": ("planner-parameters", planner_table),
    "ros.md": ("planner-node", ros_table),
}


def updated(text: str, name: str, table: str) -> str:
    """``text`` with the table between the markers of ``name`` replaced by ``table``."""
    begin, end = f"<!-- BEGIN generated {name} -->", f"<!-- END generated {name} -->"
    head, sep, rest = text.partition(begin)
    _, sep2, tail = rest.partition(end)
    if not sep or not sep2:
        raise ValueError(f"the markers of {name} are missing")
    return f"{head}{begin}\n{table}\n{end}{tail}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="only check, write nothing")
    args = parser.parse_args(argv)
    stale = []
    for doc, (name, make) in TABLES.items():
        path = DOCS / doc
        text = path.read_text(encoding="utf-8")
        new = updated(text, name, make())
        if new != text:
            stale.append(doc)
            if not args.check:
                path.write_text(new, encoding="utf-8")
    if args.check and stale:
        print(f"out of date: {', '.join(stale)} (run scripts/parameter_tables.py)")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
