"""Ride comfort: the one metrics module (RMS, ISO 2631-1), closed-loop runs, the evaluation, tuning,
figures, and the thesis scenario matrix.
"""
