# SKF 6205-2RS JEM, the drive-end bearing of the Case Western Reserve University bearing
# data set (engineering.case.edu/bearingdatacenter), in SI units. Its geometry is the
# published one (inches: ball 0.3126, pitch 1.537, bore 0.9843, outside 2.0472, width 0.5906;
# 9 balls), so BPFO = 3.5848 x shaft speed as published
# (and BPFI 5.4152, FTF 0.39828 and BSF 4.7135 x shaft speed).
# The contact stiffnesses and the ball mass are left out: they are derived from the
# geometry (Hertz point contact; see `spall-estimator bearing --config this-file`).
# Values marked "assumed" are not published: replace them with your machine's.
/**:
  ros__parameters:
    bearing:
      pitch_diameter: 0.0390398        # D_p [m] (1.537 in)
      ball_diameter: 0.00794004        # 2 R_RE [m] (0.3126 in)
      inner_curvature: 0.52            # groove radius / ball diameter [1] (assumed, typical)
      outer_curvature: 0.53            # [1] (assumed, typical)
      contact_exponent: 1.5            # Hertz exponent n [1]
      friction_coefficient: 0.1        # [1] (assumed; the radial-plane model does not use it)
      clearance: 1.25e-5               # diametral clearance C_d [m] (assumed: the middle of CN)
      n_balls: 9                       # N_RE [1]
      elastic_modulus: 2.08e+11        # E, bearing steel [Pa]
      poisson_ratio: 0.3               # nu, bearing steel [1]
      density: 7850.0                  # bearing steel [kg/m^3]
      inner_mass: 5.0                  # half the rotor, on the inner ring [kg] (assumed)
      outer_mass: 4.0                  # motor end shield around the outer ring [kg] (assumed)
      pedestal_stiffness: 1.0e+8       # k_o [N/m] (assumed)
      pedestal_damping: 1.0e+4         # c_o [N s/m] (assumed)
      gravity: 9.81                    # radial gravity g [m/s^2] (horizontal shaft)
      restitution: 0.9                 # coefficient of restitution e [1] (assumed)
      damping_factor: 1.0e-5           # Eq. 49 factor, c_B = factor * K [s] (assumed)
    spall:
      depth: 0.0002794                 # fault depth [m] (0.011 in, the data set's EDM faults)
      edge_radius: 6.0e-6              # radius of the fault edges [m] (assumed: sharp EDM edges)
    shaft_speed: 29.95                 # 1797 rpm, motor load 0 hp [Hz]
    radial_load: 49.03                 # the inner ring's share of the rotor weight [N] (assumed)
