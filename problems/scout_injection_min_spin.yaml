name: Scout-like stage injected from 700 km, minimum spin for the orbit
source: estimates built from public ABL X-248 Altair / Scout fourth-stage figures as scout_like.yaml (docs/provenance.md), NOT R-110 Table I; the ignition state is assumed (see scout_injection.yaml), NOT a flown Scout trajectory
description: >-
  scout_injection.yaml with a design to an orbit tolerance: the smallest spin for which, with the
  0.1 deg thrust misalignment at its worst azimuth, the perigee stays above 680 km (the
  undisturbed orbit's is 696.7 km) and the inclination within 0.02 deg of the undisturbed
  28.5 deg. The bounds are illustrative, chosen to bind at about 100 rpm.
vehicle:
  burn_time: 30 s                       # note: as scout_like.yaml
  thrust: 17.3 kN                       # note: constant; X-248 propellant and Isp (~255 s) burnt in 30 s
  mass: [304.3 kg, 97.5 kg]             # note: [ignition, burnout], linear in time; stage 4 + 67.5 kg payload
  roll_inertia: [8.8 kg*m^2, 2.8 kg*m^2]
  transverse_inertia: [79 kg*m^2, 25 kg*m^2]
  nozzle_distance: 0.9 m                # note: cg to nozzle exit; not published, fits the 1.8 m stage length
  nozzle_exit_radius: 0.15 m            # note: estimate; used only by jet_damping: mass_flow
  jet_damping: none                     # note: R-110's "undamped body" (c' = 0)
disturbances:
  thrust_misalignment: 0.1 deg          # note: R-110's figure magnitude, azimuth 0: to the right of the flight direction
spin_rate: 120 rpm
trajectory:
  body: earth
  j2: false                             # note: J2 moves a 30 s burn's burnout by metres; on for long coasts
  ignition:
    altitude: 700 km                    # note: assumed
    speed: 4850 m/s                     # note: assumed, inertial; sub-orbital (circular: 7504 m/s)
    flight_path_angle: 0 deg            # note: at the apogee of the coast
    heading: 90 deg                     # note: due east
    latitude: 28.5 deg
    longitude: 0 deg
  attitude: {pitch: 0 deg, yaw: 0 deg}  # note: body x along the velocity at ignition
design:
  find: min_spin_rate
  spin_rate_range: [40 rpm, 300 rpm]
  orbit_tolerance:                      # note: in place of a pointing_tolerance (both may be given)
    perigee_altitude: {min: 680 km}
    inclination: {max_deviation: 0.02 deg}
