# Crazyflie 2.0 nano-quadrotor: the paper's Table A1 (Förster 2015 identification).
# Units are SI. Rotors are numbered as in the paper: 1 front-right, 2 rear-right,
# 3 rear-left, 4 front-left (X configuration, Figure 1).
#
# Note on `l`: the paper's l = 0.065 m enters the mixer (eqs 5 and 6) as l/sqrt(2) = 0.046 m.
# That is the real Crazyflie's centre-to-motor distance, not its moment arm (about 0.0325 m),
# so the paper's vehicle has sqrt(2) more roll/pitch authority than the real one.
# We follow the paper by default; set l: 0.046 to model the real moment arm of 0.0325 m.
m: 0.028          # kg, mass (Table A1)
l: 0.065          # m, arm length as used in eqs 5 and 6 (Table A1)
k_f: 1.61e-8      # N s^2, thrust factor f_i = K_F Omega_i^2 (Table A1)
kappa: 0.006      # m, torque-to-thrust ratio tau_i = kappa f_i (Table A1)
ix: 16.571710e-6  # kg m^2 (Table A1)
iy: 16.655602e-6  # kg m^2 (Table A1)
iz: 29.261652e-6  # kg m^2 (Table A1)
g: 9.8            # m/s^2 (Table A1)
j: 0.0            # kg m^2, propeller inertia (Table A1: gyroscopic terms vanish)
t_rot: 0.05       # s, rotor time constant of eq. 7 (Table A1)
omega_min: 0.0    # rad/s (Table A1)
omega_max: 3050.0 # rad/s (Table A1)
u1_min: 0.07      # N, total thrust lower limit (Table A1)
u1_max: 0.71      # N, total thrust upper limit (Table A1)
tau_min: -1.0e-3  # N m, torque lower limit (Table A1)
tau_max: 1.0e-3   # N m, torque upper limit (Table A1)
