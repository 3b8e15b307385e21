"""The vehicle: a 14-DOF ride-and-handling model on height-map roads, with CAN-ready sensors.

Public entry points: :class:`plant.simulator.Simulator` (offline ``run`` and
closed-loop ``step``), :func:`plant.roads.registry.make_road`, and
:class:`plant.vehicle_params.VehicleParams`. The plant never imports the ECU.
"""

import common.deferred_mf4  # noqa: F401  (before python-can: see that module)

__version__ = "0.1.0"
