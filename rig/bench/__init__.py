"""The bench's processes: the hub, the launcher, the bus logger, runs over the bus, log decoding,
and the in-process closed loop that a lock-step run reproduces.
"""
