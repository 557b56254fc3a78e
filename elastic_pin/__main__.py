"""``python -m elastic_pin``: the ``elastic-pin`` command (see :mod:`elastic_pin.cli`)."""

from .cli import main

if __name__ == "__main__":
    raise SystemExit(main())
