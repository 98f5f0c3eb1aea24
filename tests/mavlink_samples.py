"""Real pymavlink messages for the gcs_tools tests: packed, then parsed from their bytes."""

from pymavlink.dialects.v20 import common as mavlink


def parsed(msg, mav=None):
    """Pack ``msg`` and parse the frame back, as a receiver would see it."""
    mav = mav or mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    frame = bytes(msg.pack(mav))
    return mavlink.MAVLink(None).parse_char(frame)


def sample_messages(n_steps):
    """A mix of message types at the contract's rates, ``n_steps`` 1 ms steps.

    Returns a list of parsed messages: HIL_STATE_QUATERNION every step,
    ACTUATOR_OUTPUT_STATUS every 5th, DEBUG_FLOAT_ARRAY TRUTH and SIM_STATE every
    20th, HEARTBEAT every 1000th (no time field).
    """
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    out = []
    for k in range(n_steps):
        t_us = 1000 * (k + 1)
        out.append(
            parsed(
                mavlink.MAVLink_hil_state_quaternion_message(
                    t_us,
                    [1.0, 0.0, 0.0, 0.0],
                    0.01 * k,
                    -0.5,
                    0.25,
                    473977419 + k,
                    85455939,
                    500000 + k,
                    k % 100,
                    -3,
                    7,
                    0,
                    0,
                    1,
                    2,
                    -981,
                ),
                mav,
            )
        )
        if k % 5 == 0:
            omega = [1000.0 + k, 1001.0, 1002.5, 999.0] + [0.0] * 28
            out.append(parsed(mavlink.MAVLink_actuator_output_status_message(t_us, 4, omega), mav))
        if k % 20 == 0:
            truth = [
                1e-4,
                -2e-4,
                3e-5,
                0.0,
                1000.0,
                1001.0,
                1002.0,
                1003.0,
                0.5,
                1.5,
                2.5,
                0.0,
                0.0,
                0.0,
            ]
            out.append(
                parsed(
                    mavlink.MAVLink_debug_float_array_message(
                        t_us, b"TRUTH", 1, truth + [0.0] * 44
                    ),
                    mav,
                )
            )
            out.append(
                parsed(
                    mavlink.MAVLink_sim_state_message(
                        1.0,
                        0.0,
                        0.0,
                        0.0,
                        0.0,
                        0.0,
                        0.0,
                        0.0,
                        0.0,
                        -9.8,
                        0.0,
                        0.0,
                        0.0,
                        47.3977,
                        8.5456,
                        500.0,
                        0.0,
                        0.0,
                        0.0,
                        0.0,
                        0.0,
                        473977419,
                        85455939,
                    ),
                    mav,
                )
            )
        if k % 1000 == 0:
            out.append(parsed(mavlink.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3), mav))
    return out
