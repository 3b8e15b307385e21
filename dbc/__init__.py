"""The CAN contract shared by plant and ECU: ``suspension.dbc`` and its codec.

Both nodes import this package and nothing of each other; the DBC file is the
single source of truth for frame layout, scaling, ranges and cycle times.
"""
