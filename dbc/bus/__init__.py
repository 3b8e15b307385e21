"""How a node gets its python-can bus: configuration from flags, and a bus that reconnects.
"""
