"""``python -m aeroservo.cli``: the same as the ``aeroservo`` console script."""

import sys

from aeroservo.cli import main

__all__: list[str] = []

sys.exit(main())
