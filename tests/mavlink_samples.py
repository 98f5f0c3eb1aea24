"""Real pymavlink messages for the gcs_tools tests: packed, then parsed from their bytes."""

import math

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


INT_RANGES = {"uint8_t": (0, 255), "int8_t": (-128, 127), "uint16_t": (0, 65535),
              "int16_t": (-32768, 32767), "uint32_t": (0, 2**32 - 1),
              "int32_t": (-2**31, 2**31 - 1), "uint64_t": (0, 2**64 - 1),
              "int64_t": (-2**63, 2**63 - 1)}
ODD_FLOATS = [math.nan, math.inf, -math.inf, -0.0, 1e-50, -1e-50, 5e-324, 3.4e38,
              1.1754943508222875e-38]


def random_value(rng, ftype, length, odd=False):
    """A random constructor argument of a MAVLink field: type ``ftype``, array ``length`` (0: a
    scalar). Zeros often and zero array tails of any length, as telemetry has; with ``odd``,
    non-finite, negative-zero, tiny and huge floats too. Strings are bytes (the attribute is
    their str)."""
    def one():
        if rng.random() < 0.4:
            return 0.0 if ftype in ("float", "double") else 0
        if ftype in ("float", "double"):
            if odd and rng.random() < 0.2:
                return rng.choice(ODD_FLOATS)
            return rng.choice([rng.uniform(-1e3, 1e3), rng.uniform(-1e-6, 1e-6), 1.0])
        return rng.randint(*INT_RANGES[ftype])
    if ftype == "char":
        n = rng.randint(0, max(1, length))
        return bytes(rng.randint(32, 126) for _ in range(n))
    if length:
        tail = rng.randint(0, length)
        return [one() for _ in range(length - tail)] + [0 if "int" in ftype else 0.0] * tail
    return one()
