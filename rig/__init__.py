"""The test bench: process launcher, bus hub, logging, datasets, training, evaluation, reports.

The rig may import the plant, the ECU and the CAN contract; nothing imports the rig.
"""

import common.deferred_mf4  # noqa: F401  (before python-can: see that module)

__version__ = "0.1.0"
