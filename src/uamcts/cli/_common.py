"""What the command modules share: the help formatter, the planner-list option, the
execution-backend options (``--backend``, ``--address``) and the input and output
checks. How to add a command: ``docs/architecture.md``."""

from __future__ import annotations

import argparse
import re
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from uamcts.engine.registry import planner_names

if TYPE_CHECKING:
    from uamcts.experiments.backend import Backend

__all__ = [
    "Formatter",
    "UsageError",
    "add_backend_options",
    "add_command",
    "add_planners_option",
    "add_plant_option",
    "attach_negative_values",
    "backend_from_args",
    "check_input_file",
    "check_output_file",
    "check_output_folder",
    "error_line",
    "plain_numbers",
    "plugin_hint",
    "print_error",
]


class Formatter(argparse.HelpFormatter):
    """Shows an option's default after its help text (unless it has none, or its help
    already names it)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if (
            default is None
            or default is False
            or default == argparse.SUPPRESS
            or "%(default)" in text
            or not action.option_strings
        ):
            return text
        return text + " (default: %(default)s)"


def add_command(sub: Any, name: str, help_text: str, **kwargs: Any) -> argparse.ArgumentParser:
    """A subcommand with the package's help formatter and ``help_text`` as its one-line
    description."""
    return sub.add_parser(
        name, help=help_text, description=help_text, formatter_class=Formatter, **kwargs
    )


def add_planners_option(p: argparse.ArgumentParser, help_text: str = "planners to run") -> None:
    """``--planners``: choices and default from the planner registry (the paper's four by
    default; planners of ``--plugin`` modules can be named too)."""
    p.add_argument(
        "--planners",
        nargs="+",
        choices=planner_names(),
        default=list(planner_names(paper=True)),
        metavar="NAME",
        help=f"{help_text}: any of {', '.join(planner_names())}",
    )


def add_plant_option(p: argparse.ArgumentParser) -> None:
    """``--plant``: the named plant (:mod:`uamcts.pouring.plants`) whose pours make the data
    and run the episodes; choices from the plant registry."""
    from uamcts.pouring.plants import DEFAULT_PLANT, get_plant, plant_names

    p.add_argument(
        "--plant",
        choices=plant_names(),
        default=DEFAULT_PLANT,
        metavar="NAME",
        help="the simulated plant: "
        + "; ".join(f"{n}: {get_plant(n).help}" for n in plant_names()).replace("%", "%%"),
    )


class UsageError(ValueError):
    """A bad command-line value; the message names the option the user typed."""


_NUMPY_SCALAR = re.compile(r"\bnp\.(?:float|int|uint|bool|complex|str|bytes)\w*\(([^()]*)\)")


def plain_numbers(message: str) -> str:
    """``message`` with numpy's scalar reprs written as plain values (``np.float64(nan)``
    becomes ``nan``)."""
    return _NUMPY_SCALAR.sub(r"\1", message)


#: A value that starts like a negative number but is not one to argparse (``-5,0,10,10``,
#: ``-1e3``): argparse would take it for an option and say "expected one argument".
_NEGATIVE_LIKE = re.compile(r"^-\.?\d")
_PLAIN_NEGATIVE = re.compile(r"^-\d+$|^-\d*\.\d+$")


def attach_negative_values(argv: Sequence[str]) -> list[str]:
    """``argv`` with ``--flag -5,0,10,10`` written ``--flag=-5,0,10,10``, so that the value
    reaches the option's check (which names the allowed range) instead of being taken for
    an unknown option. Plain negative numbers (``-5``, ``-0.5``) argparse reads itself."""
    out: list[str] = []
    args = list(argv)
    i = 0
    while i < len(args):
        flag = args[i]
        value = args[i + 1] if i + 1 < len(args) else ""
        if (
            flag.startswith("--")
            and "=" not in flag
            and _NEGATIVE_LIKE.match(value)
            and not _PLAIN_NEGATIVE.match(value)
        ):
            out.append(f"{flag}={value}")
            i += 2
        else:
            out.append(flag)
            i += 1
    return out


def error_line(message: str) -> str:
    """The one line every refusal of the command line prints, whichever part refused
    (the option parser or a command): ``uamcts: error: MESSAGE``, the message on one
    line with plain numbers."""
    text = " ".join(plain_numbers(str(message)).split())
    return f"uamcts: error: {text}"


def print_error(message: str) -> None:
    """Print :func:`error_line` of ``message`` on stderr."""
    import sys

    print(error_line(message), file=sys.stderr, flush=True)


def plugin_hint(folder: str | None) -> str:
    """What resuming ``folder`` needs if its settings name planners or a model that no
    loaded module registers: the plugin modules its run recorded
    (:func:`uamcts.plugins.recorded_plugins`), or ``--plugin MODULE``; ``""`` if the
    folder names none such (or has no settings)."""
    import json
    import os

    from uamcts.models import model_names
    from uamcts.plugins import recorded_plugins

    if not folder or not os.path.isdir(folder):
        return ""
    missing: list[str] = []
    for name in ("settings.json", "tune.json"):
        try:
            with open(os.path.join(folder, name), encoding="utf-8") as fh:
                doc = json.load(fh)
        except (OSError, ValueError):
            continue
        if not isinstance(doc, dict):
            continue
        planners = doc.get("planners")
        for p in planners if isinstance(planners, list) else ():
            if isinstance(p, str) and p not in planner_names():
                missing.append(f"planner {p!r}")
        model = doc.get("model")
        is_name = isinstance(model, str) and not re.search(r"[/\\]|\.json$", model)
        if is_name and model not in model_names(task=None):
            missing.append(f"model {model!r}")
    if not missing:
        return ""
    missing = list(dict.fromkeys(missing))
    modules = recorded_plugins(folder)
    load = (
        "resume with " + " ".join(f"--plugin {m}" for m in modules)
        if modules
        else "load the plugin module that registers them with --plugin MODULE"
    )
    made = " and ".join(missing)
    return f"{folder!r} was made with {made}, which no loaded module registers: {load}"


#: ``--backend`` choices: this machine's processes, or Ray tasks.
BACKENDS = ("local", "ray")
RAY_MISSING = "--backend ray needs Ray: pip install uamcts[ray]"
_ADDRESS = re.compile(r"^(ray://)?(\[[0-9A-Fa-f:]+\]|[^\s:\[\]]+):\d{1,5}$")


def add_backend_options(p: argparse.ArgumentParser, jobs: int = 1) -> None:
    """``--jobs`` (default ``jobs``), ``--backend local|ray`` and ``--address HOST:PORT``;
    read the last two with :func:`backend_from_args`. On Ray, ``--jobs`` caps the tasks
    in flight."""
    p.add_argument(
        "--jobs",
        type=int,
        default=jobs,
        help="worker processes (-1: all cores); with --backend ray, tasks in flight (-1: "
        "all the cluster's CPUs)",
    )
    p.add_argument(
        "--backend",
        choices=BACKENDS,
        default="local",
        help="where the episodes run: processes on this machine, or Ray tasks (a local "
        "Ray on this machine's cores, or the cluster of --address; pip install uamcts[ray])",
    )
    p.add_argument(
        "--address",
        metavar="HOST:PORT",
        default=None,
        help="with --backend ray: join the running Ray cluster at this address (its head "
        "node's; default: start a local Ray for the run)",
    )


def backend_from_args(args: argparse.Namespace) -> Backend | None:
    """The backend of :func:`add_backend_options`' options: ``None`` (the local
    default) or a ``RayBackend``; a bad combination or a missing Ray is a
    :class:`UsageError`, before anything runs."""
    backend = getattr(args, "backend", "local")
    address = getattr(args, "address", None)
    if backend != "ray":
        if address is not None:
            raise UsageError("--address needs --backend ray")
        return None
    from uamcts.experiments import ray_backend

    if not ray_backend.ray_available():
        raise UsageError(RAY_MISSING)
    if address is not None and address != "auto" and not _ADDRESS.match(address):
        raise UsageError(f"--address {address!r} must be HOST:PORT (the Ray head node's)")
    return ray_backend.RayBackend(address=address)


def check_output_folder(path: str | None, flag: str, kind: str | None = None) -> None:
    """Refuse an output folder that is a file, cannot be created or is not writable,
    and, with ``kind``, one that is neither empty nor a folder of that kind
    (:func:`uamcts.experiments.folders.claim_folder`), before anything runs."""
    import os

    if path is None:
        return
    if os.path.exists(path) and not os.path.isdir(path):
        raise UsageError(f"{flag} {path!r} is a file, not a folder")
    probe = path
    while probe and not os.path.exists(probe):
        probe = os.path.dirname(probe.rstrip(os.sep)) or "."
    if os.path.exists(probe) and not os.path.isdir(probe):
        raise UsageError(f"{flag} {path!r} cannot be created: {probe!r} is a file")
    if not os.access(probe or ".", os.W_OK | os.X_OK):
        raise UsageError(f"{flag} {path!r} is not writable (no write permission on {probe!r})")
    if kind is not None:
        from uamcts.experiments.folders import FolderKindError, claim_folder

        try:
            claim_folder(path, kind, flag)
        except FolderKindError as exc:
            raise UsageError(str(exc)) from None


def check_output_file(path: str | None, flag: str) -> None:
    """Refuse an output file whose folder does not exist or that is a folder."""
    import os

    if path is None:
        return
    if os.path.isdir(path):
        raise UsageError(f"{flag} {path!r} is a folder; give a file name")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise UsageError(f"{flag} {path!r}: the folder {folder!r} does not exist")
    if not os.access(folder, os.W_OK):
        raise UsageError(f"{flag} {path!r}: the folder {folder!r} is not writable")


def check_input_file(path: str | None, flag: str) -> None:
    """Refuse an input file that does not exist or is a folder."""
    import os

    if path is None:
        return
    if os.path.isdir(path):
        raise UsageError(f"{flag} {path!r} is a folder, not a file")
    if not os.path.exists(path):
        raise UsageError(f"{flag} {path!r} does not exist")
