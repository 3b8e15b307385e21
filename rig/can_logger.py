"""``python -m rig.can_logger``: the old name of the bus logger, kept so existing scripts keep working.

The logger lives in :mod:`rig.bench.logger` (``python -m rig.bench.logger``); this module only runs it.
"""

from rig.bench.logger import main

if __name__ == "__main__":
    raise SystemExit(main())
