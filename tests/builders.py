"""Builders the tests share, one meaning per name.

- ``scout`` (the conftest fixture) is the Problem of problems/scout_like.yaml; ``scout_vehicle()``
  the same stage built in Python; ``spherical_vehicle()`` that of problems/spherical_motor.yaml;
- ``MAGNITUDES``: R-110's figure magnitudes, a 0.5 mm offset and a 1 mm drift;
  ``MIXED_DISTURBANCES`` all of them at those magnitudes and unequal azimuths,
  ``R110_DISTURBANCES`` those R-110 takes; ``amplitudes_of`` their complex amplitudes;
- ``SCOUT_YAML``: the Scout-like stage as problem-file text (name, vehicle, spin; no
  disturbances), for the Monte Carlo and dispersion tests to add their sections to.
"""

import math

import numpy as np

from spinopt.disturbances import disturbance
from spinopt.problem import Problem
from spinopt.vehicle import DISTURBANCE_NAMES, Disturbance, Disturbances, Profile, Vehicle

RPM = 2 * math.pi / 60
DEG = math.pi / 180
# R-110's figure magnitudes (docs/provenance.md), a 0.5 mm offset and a 1 mm offset drift.
MAGNITUDES = {"thrust_misalignment": 0.1 * DEG, "thrust_offset": 0.5e-3,
              "principal_axis_misalignment": 0.1 * DEG, "initial_pitch_rate": 0.5 * DEG,
              "thrust_offset_drift": 1e-3}


SCOUT_YAML = """
name: Scout-like test stage
vehicle:
  burn_time: 30 s
  thrust: 17.3 kN
  mass: [304.3 kg, 97.5 kg]
  roll_inertia: [8.8 kg*m^2, 2.8 kg*m^2]
  transverse_inertia: [79 kg*m^2, 25 kg*m^2]
  nozzle_distance: 0.9 m
  initial_speed: 4850 m/s
spin_rate: 120 rpm
"""


def scout_vehicle(jet_damping="none"):
    """The Scout-like stage of problems/scout_like.yaml: 30 s, 17.3 kN, 304.3 -> 97.5 kg, I_x 8.8 -> 2.8,
    I 79 -> 25 kg m^2, l = 0.9 m, r_n = 0.15 m, V0 = 4850 m/s."""
    tb = 30.0
    return Vehicle(burn_time=tb, thrust=Profile.constant(17.3e3), mass=Profile.linear(304.3, 97.5, tb),
                   roll_inertia=Profile.linear(8.8, 2.8, tb),
                   transverse_inertia=Profile.linear(79.0, 25.0, tb),
                   nozzle_distance=Profile.constant(0.9), initial_speed=4850.0,
                   nozzle_exit_radius=0.15, jet_damping=jet_damping)


def spherical_vehicle():
    """problems/spherical_motor.yaml's numbers: I_x/I from 0.82 to 0.32 (tables)."""
    tb = 30.0
    return Vehicle(burn_time=tb, thrust=Profile.constant(18.7e3), mass=Profile.linear(248.2, 48.3, tb),
                   roll_inertia=Profile((0.0, 15.0, 30.0), (9.0, 5.2, 0.96)),
                   transverse_inertia=Profile((0.0, 15.0, 30.0), (11.0, 7.6, 3.0)),
                   nozzle_distance=Profile.linear(0.35, 0.42, tb), initial_speed=4000.0,
                   nozzle_exit_radius=0.1)


def amplitudes_of(disturbances):
    """Complex amplitudes x e^{i phi}, DISTURBANCE_NAMES order, computed here, not by spinopt."""
    return np.array([getattr(disturbances, n).value * np.exp(1j * getattr(disturbances, n).azimuth)
                     for n in DISTURBANCE_NAMES])


MIXED_DISTURBANCES = Disturbances(**{n: Disturbance(MAGNITUDES[n], az) for n, az in
                                     zip(DISTURBANCE_NAMES, (0.3, 1.9, -2.2, 4.0, 1.2), strict=True)})
# The same without the disturbances R-110's closed form refuses (the registry's r110_refusal)
R110_DISTURBANCES = Disturbances(**{n: getattr(MIXED_DISTURBANCES, n) for n in DISTURBANCE_NAMES
                                    if disturbance(n).r110_refusal is None})


def problem(vehicle, disturbances, spin_rpm, gravity=(0.0, 0.0, 0.0)) -> Problem:
    """A Problem around a Python-built vehicle (no file)."""
    return Problem(name="test stage", source="tests", vehicle=vehicle, disturbances=disturbances,
                   spin_rate=spin_rpm * RPM, gravity=gravity)
