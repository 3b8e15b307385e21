"""The live dashboard: a web page on 127.0.0.1 that shows a CAN bus as it runs (``rig dashboard``).

:mod:`rig.dashboard.live_state` turns frames into series and counters (pure); :mod:`rig.dashboard.server`
reads the bus and serves the page in ``static/`` (uPlot, vendored: the page needs no internet).
"""

READY_PREFIX = "dashboard on "
"""The server's ready line starts with this, then the page's URL (launchers wait for it)."""
