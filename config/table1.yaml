# The simulated bearing of Table 1 of Kogan, Bortman and Klein (2017), in SI units.
# This file is the single source of the default bearing for the library, the command
# line and both nodes. Values the paper leaves open are marked "not in Table 1".
/**:
  ros__parameters:
    bearing:
      pitch_diameter: 0.06               # D_p [m]
      ball_diameter: 0.012               # 2 R_RE [m]
      inner_curvature: 0.52              # inner raceway normalised curvature [1]
      outer_curvature: 0.53              # outer raceway normalised curvature [1]
      contact_exponent: 1.5              # Hertz exponent n [1]
      friction_coefficient: 0.16         # [1] (the radial-plane model does not use it)
      clearance: 1.5e-5                  # diametral clearance C_d [m]
      n_balls: 9                         # N_RE [1]
      elastic_modulus: 2.08e+11          # E, balls and rings [Pa]
      ball_mass: 0.0065                  # m_RE [kg]
      inner_mass: 14.37                  # mass attached to the inner ring m_i [kg]
      outer_mass: 9.5                    # mass attached to the outer ring m_o [kg]
      pedestal_stiffness: 1.0e+6         # k_o [N/m]
      pedestal_damping: 1.0e+5           # c_o [N s/m]
      gravity: 9.81                      # radial gravity g [m/s^2]
      inner_contact_stiffness: 3.25e+10  # k_RE-i [N/m^1.5]
      outer_contact_stiffness: 2.84e+10  # k_RE-o [N/m^1.5]
      density: 7850.0                    # steel density [kg/m^3] (not in Table 1)
      restitution: 0.9                   # coefficient of restitution e [1] (not in Table 1)
      damping_factor: 1.0e-5             # Eq. 49 factor, c_B = factor * K [s] (not in Table 1)
      poisson_ratio: 0.3                 # nu [1] (not in Table 1; used only where the
                                         # contact stiffnesses are left to the geometry)
    spall:
      depth: 0.0005                      # spall depth d [m] (not in Table 1)
      edge_radius: 6.0e-6                # radius of the edges of the fault [m]
    shaft_speed: 20.0                    # inner ring rotation speed [Hz]
    radial_load: 140.9697                # m_i g, the inner ring's weight [N]
