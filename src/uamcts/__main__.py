"""``python -m uamcts``: the ``uamcts`` command."""

from uamcts.cli import main

raise SystemExit(main())
