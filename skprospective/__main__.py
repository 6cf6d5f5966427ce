"""``python -m skprospective``: the ``skprospective`` command (see :mod:`skprospective.cli`)."""

import sys

from .cli import main

sys.exit(main())
