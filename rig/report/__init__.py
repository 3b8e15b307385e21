"""``rig report``: the self-contained HTML page of the evaluation.
"""
