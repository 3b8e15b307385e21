"""Roads as height maps z(x, y): the registry that builds one from a spec, the families, OpenCRG files.
"""
