"""``python -m elastic_pin``: the ``elastic-pin`` command (see :mod:`elastic_pin.cli`)."""

from .cli import main

raise SystemExit(main())
