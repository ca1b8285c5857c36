"""``python -m uamcts.cli``: the ``uamcts`` command."""

from uamcts.cli import main

raise SystemExit(main())
