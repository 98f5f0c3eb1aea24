# Backstepping altitude and attitude laws, eqs (20) to (23): Table A2 of the paper.
# Gains in 1/s. Each channel's error dynamics is s^2 + (alpha1 + alpha2) s + 1 + alpha1 alpha2
# (see autopilot/control/backstepping.py): z -> -1.5 +/- 0.87j, attitude -> -6 +/- 1j.
z:     {alpha1: 2.0, alpha2: 1.0}   # Table A2, alpha_z1, alpha_z2 (eq. 20)
phi:   {alpha1: 6.0, alpha2: 6.0}   # Table A2, alpha_phi1, alpha_phi2 (eq. 21)
theta: {alpha1: 6.0, alpha2: 6.0}   # Table A2, alpha_theta1, alpha_theta2 (eq. 22)
psi:   {alpha1: 6.0, alpha2: 6.0}   # Table A2, alpha_psi1, alpha_psi2 (eq. 23)
