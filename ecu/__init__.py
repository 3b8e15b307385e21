"""The suspension ECU: feature assembly, ONNX virtual sensor, control laws, supervision.

The ECU never imports the plant: it sees the vehicle only through CAN frames
(package ``dbc``) and runs models with onnxruntime, never torch.
"""

import common.deferred_mf4  # noqa: F401  (before python-can: see that module)

__version__ = "0.1.0"
