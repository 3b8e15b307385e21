"""Fault injection: fault specs, the frame stage, the proxy between two buses, the flood node, and
the fault campaign with its analysis.
"""
