"""The ``rig`` command: :mod:`rig.cli.main` builds the parser, one module per command group adds to it.
"""
