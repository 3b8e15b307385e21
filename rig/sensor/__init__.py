"""The virtual sensor's off-line side: datasets, training (torch), ONNX export, models, the Kalman
baseline, metrics, evaluation and the ablation studies.
"""
