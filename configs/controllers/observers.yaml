# Disturbance observers of section 2.2 (one module each in autopilot/observers/).
# Values are the paper's Tables A3 to A7; the altitude channel of every observer is zero.
default: cdobc        # design: observer at start-up (none, cdobc, oebdobc, eidbc, tddobc, udebc)
bumpless_tau_s: 0.2   # design: time constant over which a switching step is faded out, s

cdobc:                # Table A3: PD design of Q(s) (eq. 11), shared by the three axes
  kp: 0.2             # Table A3, K_p
  kd: 0.005           # Table A3, K_d

oebdobc:              # Table A4: K_obs of eq. A1 (z column is 0)
  phi:   {kp: 0.2, kd: 0.005}   # Table A4, K_p_phi, K_d_phi
  theta: {kp: 0.2, kd: 0.005}   # Table A4, K_p_theta, K_d_theta
  psi:   {kp: 0.2, kd: 0.005}   # Table A4, K_p_psi, K_d_psi

eidbc:                # Table A5: observer gains L = [l1, l2]^T of eq. 13; Appendix 5: T_e
  te_rad_s: 100.0     # Appendix 5, T_e of eq. 15, rad/s
  phi:   {l1: 0.4972, l2: 0.0058}   # Table A5, L_phi
  theta: {l1: 0.4997, l2: 0.0058}   # Table A5, L_theta
  psi:   {l1: 0.8778, l2: 0.0102}   # Table A5, L_psi

tddobc:               # Table A6: observer gains L = [l1, l2] of eq. 16, state [y_dot, y]
  phi:   {l1: 0.008, l2: 0.003}     # Table A6, L_phi
  theta: {l1: 0.008, l2: 0.003}     # Table A6, L_theta
  psi:   {l1: 0.008, l2: 0.003}     # Table A6, L_psi

udebc:                # Table A7: parameters of eq. 19
  phi:   {k: 4.0, t_s: 0.001, lambda: 2.0}   # Table A7, K_phi, T_phi, lambda_phi
  theta: {k: 4.0, t_s: 0.001, lambda: 2.0}   # Table A7, K_theta, T_theta, lambda_theta
  psi:   {k: 4.0, t_s: 0.001, lambda: 2.0}   # Table A7, K_psi, T_psi, lambda_psi

force_observer:       # issue 23, beyond the paper: CDOBC (eqs 10, 11) on eq. (1)'s x and y
  enable: 0           # design: 0 off (the paper's flights), 1 on; parameter FOBS_ENABLE
  # Q(s) = (K_d s + K_p) / (m s^2 + K_d s + K_p) with m s^2 + K_d s + K_p = m (s + wn)^2:
  # wn = 1 rad/s, zeta = 1, m = 0.028 kg (Table A1): the position loop keeps PM 43 deg and
  # M_s 1.8 (56 deg, 1.5 without); wn = 2 gives 37 deg and 2.1 (docs/design.md, "The force observer").
  kp: 0.028           # design: K_p = m wn^2, N/m
  kd: 0.056           # design: K_d = 2 zeta m wn, N s/m
