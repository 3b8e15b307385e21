"""``python -m ecu`` is the ``ecu`` command."""

import sys

from ecu.cli import main

sys.exit(main())
