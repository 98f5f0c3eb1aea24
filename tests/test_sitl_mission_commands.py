"""End to end: NAV_LOITER_UNLIM, DO_SET_HOME and DO_LAND_START flown through a spawned SITL.

A real simulator and autopilot in lockstep over UDP at ``--speed max``; each mission is uploaded
over MAVLink by the product's own client (``gcs_tools``), as QGroundControl writes the items
(GLOBAL_RELATIVE_ALT about the scenario's home). Positions come from the simulator's TRUTH
arrays (ENU about home, m); every wait is in simulation time. Each mission spans a few metres.
"""
import math

from pymavlink.dialects.v20 import common as mavlink
from sitl import ARMED, AUTO, MISSION, spawned, truth_rows

from dobc_sitl_shared import frames
from dobc_sitl_shared.config import load_scenario
from gcs_tools.mission_files import MissionItem, item_to_message

REL = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
RTL = 5                        # PX4's AUTO sub mode RTL
ALT_M = 1.5
NOISE_M = 0.15                 # the measured position's noise (sigma 0.032 m) and the hold error
SETTLE_S = 3.0                 # after arriving at a point, before its hold is judged
HOLD_M = 0.1                   # a settled hold under the scenario's disturbances: 0.05 m measured
RECORD = ("DEBUG_FLOAT_ARRAY", "HOME_POSITION")
SCENARIO = load_scenario("waypoint")
HOME = (SCENARIO.home["lat_deg"], SCENARIO.home["lon_deg"], SCENARIO.home["alt_m"])


def _item(seq, command, north=math.nan, east=math.nan, alt=ALT_M, params=(0.0, 0.0, 0.0, math.nan),
          frame=REL):
    """A mission item at ``north``/``east`` m of home (NaN: no position), ``alt`` m above it."""
    if math.isnan(north):
        lat = lon = 0.0 if frame == mavlink.MAV_FRAME_MISSION else math.nan
    else:
        lat, lon, _ = frames.ned_to_geodetic(north, east, 0.0, *HOME)
    return MissionItem(seq=seq, frame=frame, command=command, param1=params[0], param2=params[1],
                       param3=params[2], param4=params[3], x=lat, y=lon, z=alt)


def _fly(gcs, items, until, what, sim_s):
    """Upload ``items``, arm, AUTO.MISSION; wait (simulation time) until ``until()``."""
    gcs.link.mission_upload([item_to_message(i) for i in items])
    gcs.link.arm()
    gcs.link.set_mode(AUTO, MISSION)
    gcs.wait(until, what, sim_s)


def _positions(gcs, since_s=0.0):
    """(simulation s, ENU position) of every TRUTH array of the armed flight after ``since_s``."""
    return [(m.time_usec * 1e-6, tuple(m.data[8:11])) for m in gcs.messages["TRUTH"]
            if m.data[20] >= 0.0 and m.time_usec * 1e-6 >= since_s]


def _landed_at(gcs, sitl, last_seq, sim_s):
    """Wait for the last item and a disarmed heartbeat; the touchdown point (ENU, from TRUTH)."""
    gcs.wait(lambda: gcs.link.reached and gcs.link.reached[-1] == last_seq,
             f"MISSION_ITEM_REACHED {last_seq}", sim_s)
    gcs.wait_heartbeat(lambda hb: not hb.base_mode & ARMED, "a disarmed heartbeat")
    truth = truth_rows(gcs.messages["TRUTH"])
    last = truth[max(truth)]
    assert last[10] < 0.02, f"not on the ground: z = {last[10]:.3f} m"
    sitl.check_alive()
    return last[8:11]


def test_loiter_unlim_holds_for_20_s_until_mission_set_current_moves_on(tmp_path):
    items = [_item(0, mavlink.MAV_CMD_NAV_TAKEOFF, 0.0, 0.0),
             _item(1, mavlink.MAV_CMD_NAV_LOITER_UNLIM, 1.5, 0.0),
             _item(2, mavlink.MAV_CMD_NAV_WAYPOINT, 1.5, 1.0, params=(0.0, 0.3, 0.0, math.nan)),
             _item(3, mavlink.MAV_CMD_NAV_LAND, 1.5, 1.0, alt=0.0)]
    loiter = (0.0, 1.5, ALT_M)                                       # ENU
    with spawned(tmp_path, RECORD, scenario="waypoint") as (sitl, gcs):
        def holding():
            pos = _positions(gcs)
            return (gcs.link.mission_current is not None and gcs.link.mission_current.seq == 1
                    and pos and math.dist(pos[-1][1], loiter) < NOISE_M)
        _fly(gcs, items, holding, "the vehicle at the loiter point, item 1 current", 30.0)
        # The arrival overshoots by up to 0.3 m and settles within 2 s (measured); then 20 s.
        t0 = gcs.sim_s + SETTLE_S
        gcs.wait(lambda: gcs.sim_s >= t0 + 20.0, "20 s of simulation time", 30.0)
        held = _positions(gcs, t0)
        worst = max(math.dist(p, loiter) for t, p in held)
        print(f"loiter: {len(held)} samples over {held[-1][0] - held[0][0]:.1f} s, "
              f"at most {worst:.3f} m off the point")
        assert held[-1][0] - held[0][0] > 19.5 and worst < HOLD_M
        # Never reached, still current: the mission did not go on by itself.
        assert gcs.link.reached == [0] and gcs.link.mission_current.seq == 1
        gcs.link.conn.mav.mission_set_current_send(*gcs.link.target, 2)
        touchdown = _landed_at(gcs, sitl, 3, 30.0)
        assert gcs.link.reached == [0, 2, 3]
        assert math.dist(touchdown[:2], (1.0, 1.5)) < 0.3, touchdown


def test_set_home_moves_home_position_and_the_mission_goes_on_to_land_there(tmp_path):
    # Home to the position at way-point A (p1 1), on to B (held 3 s: HOME_POSITION comes every
    # 2 s of simulation time), then home to C given by the item (p1 0), then RTL: it lands on C.
    c_north, c_east = -1.0, 2.0
    c_lat, c_lon, _ = frames.ned_to_geodetic(c_north, c_east, 0.0, *HOME)
    items = [_item(0, mavlink.MAV_CMD_NAV_TAKEOFF, 0.0, 0.0),
             _item(1, mavlink.MAV_CMD_NAV_WAYPOINT, 1.5, 0.0, params=(0.0, 0.3, 0.0, math.nan)),
             _item(2, mavlink.MAV_CMD_DO_SET_HOME, alt=0.0, params=(1.0, 0.0, 0.0, math.nan),
                   frame=mavlink.MAV_FRAME_MISSION),
             _item(3, mavlink.MAV_CMD_NAV_WAYPOINT, 1.5, 1.0, params=(3.0, 0.3, 0.0, math.nan)),
             _item(4, mavlink.MAV_CMD_DO_SET_HOME, c_north, c_east, alt=0.0),
             _item(5, mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, alt=0.0, frame=mavlink.MAV_FRAME_MISSION)]
    with spawned(tmp_path, RECORD, scenario="waypoint") as (sitl, gcs):
        _fly(gcs, items, lambda: 3 in gcs.link.reached, "MISSION_ITEM_REACHED 3", 30.0)
        touchdown = _landed_at(gcs, sitl, 5, 60.0)
        assert gcs.link.reached == [0, 1, 2, 3, 4, 5]               # the mission went on
        homes = [(m.latitude, m.longitude, m.altitude, m.x, m.y, m.z)
                 for m in gcs.messages["HOME_POSITION"]]
        first = homes[0]
        assert first[:3] == (round(HOME[0] * 1e7), round(HOME[1] * 1e7), round(HOME[2] * 1e3))
        assert first[3:] == (0.0, 0.0, 0.0)
        # Item 2: where the vehicle was when it reached A, 1.5 m up: inside A's 0.3 m acceptance
        # sphere (the navigator measures it in three dimensions: once 0.22 m short, 0.20 m high);
        # its latitude and longitude are that local position's.
        at_a = [h for h in homes if abs(h[3] - 1.5) < 0.3 + NOISE_M]
        assert at_a, homes
        north, east, down = at_a[0][3:]
        assert math.dist((north, east, -down), (1.5, 0.0, ALT_M)) < 0.3 + NOISE_M, at_a[0]
        lat, lon, alt = frames.ned_to_geodetic(north, east, down, *HOME)
        assert abs(at_a[0][0] - lat * 1e7) <= 1 and abs(at_a[0][1] - lon * 1e7) <= 1
        assert abs(at_a[0][2] - alt * 1e3) <= 1
        # Item 4: the item's coordinates (degE7 on the wire), home's altitude; C locally.
        last = homes[-1]
        assert abs(last[0] - round(c_lat * 1e7)) <= 1 and abs(last[1] - round(c_lon * 1e7)) <= 1
        assert abs(last[2] - round(HOME[2] * 1e3)) <= 1
        assert math.dist(last[3:5], (c_north, c_east)) < 0.01 and abs(last[5]) < 0.01
        # The return landed on the new home, 2.2 m from where the flight took off.
        print(f"set home: landed {math.dist(touchdown[:2], (c_east, c_north)):.3f} m from C")
        assert math.dist(touchdown[:2], (c_east, c_north)) < 0.3, touchdown


def test_rtl_during_the_mission_flies_its_landing_sequence_and_lands_at_its_land_item(tmp_path):
    # RTL_TYPE 1 (mission landing). The vehicle holds at a LOITER_UNLIM when the RTL comes, so
    # it cannot have flown on by itself; way-point 3 lies before the marker and is never flown.
    land_north, land_east = -1.0, 2.0
    items = [_item(0, mavlink.MAV_CMD_NAV_TAKEOFF, 0.0, 0.0),
             _item(1, mavlink.MAV_CMD_NAV_WAYPOINT, 1.5, 0.0, params=(0.0, 0.3, 0.0, math.nan)),
             _item(2, mavlink.MAV_CMD_NAV_LOITER_UNLIM, 1.5, 0.0),
             _item(3, mavlink.MAV_CMD_NAV_WAYPOINT, 1.5, 1.5, params=(0.0, 0.3, 0.0, math.nan)),
             _item(4, mavlink.MAV_CMD_DO_LAND_START, alt=0.0, params=(0.0, 0.0, 0.0, 0.0),
                   frame=mavlink.MAV_FRAME_MISSION),
             _item(5, mavlink.MAV_CMD_NAV_WAYPOINT, 0.0, land_east, params=(0.0, 0.3, 0.0, math.nan)),
             _item(6, mavlink.MAV_CMD_NAV_LAND, land_north, land_east, alt=0.0)]
    with spawned(tmp_path, RECORD, scenario="waypoint") as (sitl, gcs):
        assert gcs.link.param_set("RTL_TYPE", 1) == 1
        _fly(gcs, items, lambda: gcs.link.mission_current is not None
             and gcs.link.mission_current.seq == 2, "item 2 (the loiter) current", 30.0)
        t_rtl = gcs.sim_s
        gcs.command(mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH)
        gcs.wait_mode((AUTO, RTL), "AUTO.RTL in the heartbeat", t_rtl)
        touchdown = _landed_at(gcs, sitl, 6, 40.0)
        assert gcs.link.reached == [0, 1, 5, 6]
        top = max(p[2] for t, p in _positions(gcs, t_rtl))
        assert abs(top - 5.0) < NOISE_M + 0.1, top               # climbed to rtl_alt_m first
        off = math.dist(touchdown[:2], (land_east, land_north))
        print(f"mission landing: landed {off:.3f} m from the land item, "
              f"{math.hypot(*touchdown[:2]):.2f} m from home")
        assert off < 0.3 and math.hypot(*touchdown[:2]) > 2.0, touchdown
