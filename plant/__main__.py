"""``python -m plant`` is the ``plant`` command."""

import sys

from plant.cli import main

sys.exit(main())
