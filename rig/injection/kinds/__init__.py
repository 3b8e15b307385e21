"""Every injected fault kind, one module each; importing this package registers them all.

To add a kind: a module here with a :class:`~rig.injection.registry.ProxyKind` or
:class:`~rig.injection.registry.NodeKind` subclass decorated with ``@register``, its name in
:data:`KIND_MODULES` (the order ``rig inject --list`` and the error messages show), and its test.
"""

import importlib

KIND_MODULES = ("drop", "delay", "duplicate", "reorder", "bitflip", "freeze_counter", "stuck_signal",
                "flood_unknown", "spoof_command")

for _module in KIND_MODULES:
    importlib.import_module(f"{__name__}.{_module}")
