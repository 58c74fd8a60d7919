"""The names of the orbit-aware burn from before the burns were one (kept for callers).

The 6-DOF in the field of a body is ``models.sixdof.SixDof`` built for that field
(``SixDof.build(vehicle, CentralField(body))``), started from an ignition given with each sample
(``batch(..., ignition=...)``, ``record(..., ignition=...)``); the fields and the ignition
inputs are ``models.sixdof_fields``, the undisturbed burn sigma is measured from
``models.sixdof_reference``.
"""

from __future__ import annotations

from ..backend import Backend
from .sixdof import Batch, OrbitBatch, SixDof, sixdof_model
from .sixdof_fields import (
    IGNITION_NAMES, N_IGNITION, N_ORBIT_INPUTS, ORBIT_INPUTS, CentralField, UniformField, field_of,
    ignition_row, orbit_initial_state, thrust_direction,
)
from .sixdof_reference import (
    REFERENCE_BLOCK_STEPS, REFERENCE_RESOLUTION, UndisturbedBurn, reference_block_function, undisturbed_burn,
)
from ..vehicle import Vehicle

OrbitSixDof = SixDof  # SixDof.build(vehicle, field) is the burn in any field

__all__ = ["IGNITION_NAMES", "N_IGNITION", "N_ORBIT_INPUTS", "ORBIT_INPUTS", "REFERENCE_BLOCK_STEPS",
           "REFERENCE_RESOLUTION", "Batch", "CentralField", "OrbitBatch", "OrbitSixDof", "UndisturbedBurn",
           "UniformField", "field_of", "ignition_row", "orbit_initial_state", "orbit_sixdof_model",
           "reference_block_function", "thrust_direction", "undisturbed_burn"]


def orbit_sixdof_model(vehicle: Vehicle, field, backend: Backend | None = None,
                       method: str = "dp5_nonrolling") -> SixDof:
    """``sixdof_model`` in ``field``, dp5_nonrolling by default."""
    return sixdof_model(vehicle, field, backend, method)
