name: Scout-like stage injected from 700 km, dispersed
source: estimates built from public ABL X-248 Altair / Scout fourth-stage figures as scout_like.yaml (docs/provenance.md), NOT R-110 Table I; the ignition state is assumed (see description), NOT a flown Scout trajectory
description: >-
  The Scout-like fourth stage of scout_like.yaml fired at 700 km, horizontally, due east at
  latitude 28.5 deg (a Cape Canaveral-like inclination), at 4850 m/s inertial: a sub-orbital
  ignition state (the circular speed at 700 km is 7504 m/s), as at the top of a ballistic coast
  after the lower stages. The 30 s burn adds about 2.86 km/s and ends on an elliptical orbit of
  about 697 x 1514 km, 28.5 deg. The ignition speed is an estimate chosen for a sensible orbit,
  and so is the altitude; the vehicle and the 0.1 deg thrust misalignment are scout_like.yaml's.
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
dispersions:                            # note: an input not named here keeps its nominal value
  thrust_misalignment: {distribution: rayleigh, scale: 0.05 deg}   # note: two normal components of 0.05 deg; azimuth uniform by construction
  thrust_offset: {distribution: uniform, low: 0 mm, high: 1 mm}    # note: azimuth uniform on [0, 360 deg)
  principal_axis_misalignment: {distribution: normal, mean: 0.03 deg, std: 0.01 deg, truncate: [0 deg, 0.1 deg]}
  initial_pitch_rate: {distribution: rayleigh, scale: 0.3 deg/s}   # note: tip-off rate at separation
  spin_rate: {distribution: normal, std: 2 %}                      # note: spin-up motor or turntable scatter
  thrust: {distribution: normal, std: 1 %}                         # note: a factor on the whole thrust profile
  burn_time: {distribution: normal, std: 0.5 %}                    # note: stretches every profile in time
  mass: {distribution: normal, std: 0.3 %}
  transverse_inertia: {distribution: normal, std: 1 %}
monte_carlo:
  samples: 10000
  seed: 1
  model: sixdof                         # note: the 6-DOF flies every sample in its orbit (the screen is off with a trajectory)
  percentile: 99.73 %                   # note: the 3-sigma level; the orbit's interval is 0.135 % to 99.865 %
  confidence: 90 %
  orbit_tolerance:                      # note: the orbit the payload must reach; the run reports the probability of missing it
    perigee_altitude: {min: 680 km}
    apogee_altitude: {max: 1900 km}
    inclination: {max_deviation: 0.02 deg}   # note: |i - the undisturbed 28.5 deg|
