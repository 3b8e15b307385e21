"""The test bench: process launcher, bus hub, logging, datasets, training, evaluation, reports.

The rig may import the plant, the ECU and the CAN contract; nothing imports the rig.
"""

__version__ = "0.1.0"
