# Autopilot settings that are not control gains: navigation, timeouts, links.
# Gains and observer settings are in configs/controllers/ (Tables A2 to A7).
navigation:
  takeoff_alt_m: 2.5        # NAV_TAKEOFF without an altitude (PX4's MIS_TAKEOFF_ALT default)
  climb_m_s: 1.0            # vertical speed of take-off and RTL climb references
  cruise_m_s: 2.0           # horizontal speed of way-point legs until DO_CHANGE_SPEED
  land_m_s: 0.5             # descent speed of the landing reference
  acceptance_m: 0.5         # way-point acceptance radius when an item gives none
  rtl_alt_m: 5.0            # minimum altitude of the return leg
  land_detect_s: 0.5        # low and still this long (simulation time) = landed
  # Wall-clock timeouts: these guard against a person or a ground station (on the wall clock).
  hil_timeout_s: 1.0        # no HIL state this long: pre-arm check fails
  offboard_timeout_s: 1.0   # default of COM_OF_LOSS_T: no offboard setpoint this long: hold (docs/reliability.md)
  lockstep_timeout_s: 10.0  # COM_OF_LOCKSTEP: a state waits this long for a stalled stream at most
  preflight_disarm_s: 10.0  # armed on the ground without taking off this long: disarm
links:
  hil_port: 4560            # the simulator's port (+ instance)
  gcs_ports: [14550, 14540] # ground stations (QGroundControl, MAVSDK/offboard APIs) (+ instance)
  local_ports: [18570, 14580]  # our own ports for those two links (PX4 SITL's) (+ instance)
  # Telemetry budget of each link, bytes per second of wall time (parameters MAV_0_RATE,
  # MAV_1_RATE; 0: no limit). Streams run on the simulation clock, so a fast SITL thins them to
  # this; replies never are. A stock MAVProxy keeps up with about 40 kB/s beside a SITL on this
  # 2-core machine; real time needs about 25 kB/s (docs/protocol.md, "Link budgets").
  rate_bytes_s: [30000, 30000]
