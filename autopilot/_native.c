/* The autopilot's HIL state decoding in C: services/hil.py:decode_state with the conversions of
 * frames.py it calls (quat_to_euler, geodetic_to_ned, the NED/ENU and FRD/FLU maps), operation for
 * operation in the same order, so the MeasuredState and the snapshot are the same to the bit
 * (tests/test_autopilot_native.py checks it on random states about several homes); and on the
 * imu rung the estimate's snapshot (services/hil.py:estimate_snapshot, with ned_to_geodetic;
 * tests/test_sensing_native.py), and the EKF's output (estimation/ekf.py:Ekf._output, with
 * rotations.rotate_small), IMU front end, measurement update and prediction's covariance
 * (ekf._gain, ekf._covariance_update, ekf._propagated; tests/test_sensing_native.py), and the imu
 * rung's step input in flight in one call, HIL_SENSOR's fields in and the estimate out
 * (services/hil.py:sensor_step, the front end and the output above; ekf_sensor), and the motion
 * capture's whole update in one call (ekf.py:Ekf._position with history.py's lookup and shift,
 * both corrections, the resets and consistency.py's divergence check; ekf_position). The MAVLink 2
 * framing it once held is dobc_sitl_shared/_framing.c.
 *
 * Why it exists: the decoding is on the lockstep's critical path once a millisecond, before the
 * controller can run, and CPython spends about 4 us on it (docs/performance.md). It is boundary
 * code, not control code: the controller, the observers and the navigation stay Python. The Python
 * code stays the reference and the fallback where no compiler is at hand (DOBC_PURE_PYTHON=1
 * selects it). Built as simulator/_native.c is (setup.py): no fused multiply-add, libm's functions
 * as CPython calls them, no -ffast-math.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

#include "../dobc_sitl_shared/_cpython_float.h"

/* The Python this file transcribes: each reference with the digest of its code (and of the
 * module-level code it reads) when this C was last brought in line with it (dobc_sitl_shared/twin_digest.py).
 * A build whose digests differ from today's Python is not used: the Python runs, and the program
 * says so at start-up. After changing the C to follow the Python, record the new digests with
 * `python -m dobc_sitl_shared.twin_digest --write autopilot/_native.c` and rebuild (pip install -e .). */
#define TRANSCRIBES \
    "autopilot/services/hil.py decode_state 936024f6111c5837\n" \
    "autopilot/core_types.py MeasuredState ec9aad88958644be\n" \
    "dobc_sitl_shared/frames.py quat_to_euler 455abe2a573844a9\n" \
    "dobc_sitl_shared/frames.py geodetic_to_ned 87cd7dcf8c92dd59\n" \
    "dobc_sitl_shared/frames.py ned_to_enu 349a20684de41d95\n" \
    "dobc_sitl_shared/frames.py euler_ned_frd_to_enu_flu dbe1b219ab5de952\n" \
    "dobc_sitl_shared/frames.py frd_to_flu 6238e0936a3bce54\n" \
    "autopilot/services/hil.py estimate_snapshot 6788d0ffb78edb46\n" \
    "dobc_sitl_shared/frames.py euler_enu_flu_to_ned_frd 867b4a48777260c5\n" \
    "dobc_sitl_shared/frames.py euler_to_quat 70fa1500b0543155\n" \
    "dobc_sitl_shared/frames.py flu_to_frd e3ab726d2973e0fa\n" \
    "dobc_sitl_shared/frames.py enu_to_ned ad4a18642de7efc7\n" \
    "dobc_sitl_shared/frames.py ned_to_geodetic ec4ae70708c9f20c\n" \
    "autopilot/estimation/ekf.py Ekf._output 18f7d3d1f89a18f5\n" \
    "autopilot/estimation/rotations.py rotate_small 48f8af391ec31e07\n" \
    "autopilot/estimation/base.py ImuEstimator.imu bf12c957e2b6d9bc\n" \
    "autopilot/estimation/gyro_bias.py GyroBiasCalibration.add 3307bdebe76691a4\n" \
    "autopilot/estimation/lpf2p.py LowPass2p.apply 8e40f75cc68a4935\n" \
    "autopilot/estimation/ekf.py Ekf._sample 7ea57ab7779b12e3\n" \
    "autopilot/estimation/ekf.py _propagated b18a5a2506916abf\n" \
    "autopilot/estimation/rotations.py rotation_matrix 3f09dafc48b347e0\n" \
    "autopilot/services/hil.py sensor_step 9050049ff3fd010e\n" \
    "autopilot/estimation/base.py Estimator.state_stamped e227a574c4f3dfde\n" \
    "autopilot/estimation/base.py ImuEstimator.state 80a51caa6ecdd0e2\n" \
    "autopilot/estimation/ekf.py Ekf._position 00596e8560ac6fa6\n" \
    "autopilot/estimation/ekf.py Ekf._correct b03537d7616d9026\n" \
    "autopilot/estimation/ekf.py Ekf._apply c77929b75a76c7ad\n" \
    "autopilot/estimation/ekf.py Ekf._refresh 32323f169dc5306d\n" \
    "autopilot/estimation/ekf.py Ekf.finish_step 84554837f1a86a93\n" \
    "autopilot/estimation/ekf.py Ekf._update_covariance 23cec932e553839e\n" \
    "autopilot/estimation/history.py History.at ced3d21584f09e73\n" \
    "autopilot/estimation/history.py History.shift 9b749e898fbba7ad\n" \
    "autopilot/estimation/consistency.py NisMonitor.add 052cbcf916f3b8fd\n" \
    "autopilot/estimation/rotations.py rotate_by 7e7ecee9af770cba\n" \
    "autopilot/estimation/rotations.py quat_error 76343698c5e98099\n" \
    "autopilot/estimation/base.py ImuEstimator.position 8c962ddc707b1570\n" \
    "dobc_sitl_shared/frames.py quat_ned_frd_to_enu_flu 762a5558c26e8037\n"

/* The hashes of the referenced files as they were built, set by setup.py when the digests above
 * held then: the start-up check need not parse a file that has not changed since. */
#ifndef BUILT_FROM
#define BUILT_FROM ""
#endif

#define NT 15   /* autopilot/native.py:geodetic_to_ned_terms: tangent origin (7), a, e^2, 1 - e^2,
                   radians(1), pi / 2, 2 pi, pi, the gimbal-lock sine */

/* A tuple of n new floats. */
static PyObject *floats(int n, const double *v)
{
    PyObject *t = PyTuple_New(n);
    if (t == NULL)
        return NULL;
    for (int i = 0; i < n; i++) {
        PyObject *f = PyFloat_FromDouble(v[i]);
        if (f == NULL) {
            Py_DECREF(t);
            return NULL;
        }
        PyTuple_SET_ITEM(t, i, f);
    }
    return t;
}

/* frames.quat_to_euler: ZYX Euler angles of a unit quaternion, into out[3]. */
static void quat_to_euler(double qw, double qx, double qy, double qz, double gimbal_lock_sin,
                          double two_pi, double pi, double *out)
{
    const double sp_raw = 2.0 * (qw * qy - qz * qx);
    const double sp_min = sp_raw < 1.0 ? sp_raw : 1.0;     /* min(1.0, v) */
    const double sin_pitch = sp_min > -1.0 ? sp_min : -1.0; /* max(-1.0, v) */
    out[1] = asin(sin_pitch);
    if (fabs(sin_pitch) > gimbal_lock_sin) {
        out[0] = 0.0;
        out[2] = py_mod(2.0 * py_atan2(qz, qw) + pi, two_pi) - pi;
    }
    else {
        out[0] = py_atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy));
        out[2] = py_atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz));
    }
}

/* A MeasuredState of t and four 3-tuples (new references taken over; NULLs allowed, then the
 * result is NULL): tuple.__new__(cls, items), as the NamedTuple's own __new__ makes it. */
static PyObject *measured_state(PyObject *cls, double t, PyObject *pos, PyObject *vel,
                                PyObject *euler, PyObject *rates)
{
    PyObject *items = PyTuple_New(5);
    if (items == NULL) {
        Py_XDECREF(pos);
        Py_XDECREF(vel);
        Py_XDECREF(euler);
        Py_XDECREF(rates);
        return NULL;
    }
    PyTuple_SET_ITEM(items, 0, PyFloat_FromDouble(t));
    PyTuple_SET_ITEM(items, 1, pos);
    PyTuple_SET_ITEM(items, 2, vel);
    PyTuple_SET_ITEM(items, 3, euler);
    PyTuple_SET_ITEM(items, 4, rates);
    for (int i = 0; i < 5; i++) {
        if (PyTuple_GET_ITEM(items, i) == NULL) {
            Py_DECREF(items);
            return NULL;
        }
    }
    PyObject *new_args = PyTuple_Pack(1, items);
    Py_DECREF(items);
    if (new_args == NULL)
        return NULL;
    PyObject *state = PyTuple_Type.tp_new((PyTypeObject *)cls, new_args, NULL);
    Py_DECREF(new_args);
    return state;
}

/* decode_state(fields, terms, MeasuredState) -> (MeasuredState, snapshot), as hil.decode_state. */
static PyObject *decode_state(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    double tm[NT];
    if (nargs != 3 || !PyTuple_Check(args[0]) || !PyType_Check(args[2])
        || !PyType_IsSubtype((PyTypeObject *)args[2], &PyTuple_Type)) {
        PyErr_SetString(PyExc_TypeError, "decode_state(fields: tuple, terms, MeasuredState)");
        return NULL;
    }
    PyObject *fields = args[0];
    if (PyTuple_GET_SIZE(fields) < 14) {
        PyErr_SetString(PyExc_ValueError, "fields: expected HIL_STATE_QUATERNION's wire tuple");
        return NULL;
    }
    if (read_doubles(args[1], tm, NT, "terms") < 0)
        return NULL;
    double f[14];
    for (int i = 0; i < 14; i++) {
        f[i] = PyFloat_AsDouble(PyTuple_GET_ITEM(fields, i));
        if (f[i] == -1.0 && PyErr_Occurred())
            return NULL;
    }
    const double qw = f[1], qx = f[2], qy = f[3], qz = f[4];
    const double x0 = tm[0], y0 = tm[1], z0 = tm[2], slat = tm[3], clat = tm[4];
    const double slon = tm[5], clon = tm[6], a_m = tm[7], e2 = tm[8], one_m_e2 = tm[9];
    const double deg_to_rad = tm[10], half_pi = tm[11], two_pi = tm[12], pi = tm[13];
    const double gimbal_lock_sin = tm[14];

    /* frames.quat_to_euler (NED / FRD) */
    double ned[3];
    quat_to_euler(qw, qx, qy, qz, gimbal_lock_sin, two_pi, pi, ned);
    const double roll = ned[0], pitch = ned[1], yaw = ned[2];
    /* frames.geodetic_to_ned of lat * 1e-7, lon * 1e-7, alt_mm * 1e-3 */
    const double lat = f[8] * 1e-7 * deg_to_rad, lon = f[9] * 1e-7 * deg_to_rad;
    const double alt_m = f[10] * 1e-3;
    const double sl = sin(lat), cl = cos(lat);
    const double n = a_m / sqrt(1.0 - e2 * sl * sl);
    const double r = n + alt_m;
    const double dx = r * cl * cos(lon) - x0;
    const double dy = r * cl * sin(lon) - y0;
    const double dz = (n * one_m_e2 + alt_m) * sl - z0;
    const double t = clon * dx + slon * dy;
    const double north = -slat * t + clat * dz;
    const double east = -slon * dx + clon * dy;
    const double down = -clat * t - slat * dz;
    const double vn = f[11] * 0.01, ve = f[12] * 0.01, vd = f[13] * 0.01;

    /* MeasuredState(t, ned_to_enu(pos), ned_to_enu(vel), euler_ned_frd_to_enu_flu, frd_to_flu) */
    const double pos[3] = {east, north, -down}, vel[3] = {ve, vn, -vd};
    const double euler[3] = {roll, -pitch, py_mod(half_pi - yaw + pi, two_pi) - pi};
    const double rates[3] = {f[5], -f[6], -f[7]};
    PyObject *state = measured_state(args[2], f[0] * 1e-6, floats(3, pos), floats(3, vel),
                                     floats(3, euler), floats(3, rates));
    if (state == NULL)
        return NULL;
    /* snapshot: (time_usec, q (4), rates FRD (3), lat, lon, alt (wire ints), vn, ve, vd, n, e, d) */
    PyObject *snapshot = PyTuple_New(17);
    if (snapshot == NULL) {
        Py_DECREF(state);
        return NULL;
    }
    for (int i = 0; i < 11; i++) {
        PyObject *item = PyTuple_GET_ITEM(fields, i);
        Py_INCREF(item);
        PyTuple_SET_ITEM(snapshot, i, item);
    }
    const double tail[6] = {vn, ve, vd, north, east, down};
    for (int i = 0; i < 6; i++)
        PyTuple_SET_ITEM(snapshot, 11 + i, PyFloat_FromDouble(tail[i]));
    for (int i = 11; i < 17; i++) {
        if (PyTuple_GET_ITEM(snapshot, i) == NULL) {
            Py_DECREF(state);
            Py_DECREF(snapshot);
            return NULL;
        }
    }
    PyObject *result = PyTuple_Pack(2, state, snapshot);
    Py_DECREF(state);
    Py_DECREF(snapshot);
    return result;
}

/* -- the imu rung's estimate snapshot (services/hil.py:estimate_snapshot) ----------------------
 * The estimate in the snapshot's MAVLink frames, on the critical path of every imu-rung step
 * (the daemon builds it before the controller runs). frames.ned_to_geodetic is transcribed here
 * as in simulator/_native.c (each copy under its own file's TRANSCRIBES digest). */

static PyObject *py_hypot;   /* math.hypot: CPython's own algorithm, not libm's hypot */

/* math.hypot(x, y) through CPython itself, so the result is its own to the bit. */
static int py_hypot2(double x, double y, double *out)
{
    PyObject *args[2] = {PyFloat_FromDouble(x), PyFloat_FromDouble(y)};
    PyObject *r = NULL;
    if (args[0] != NULL && args[1] != NULL)
        r = PyObject_Vectorcall(py_hypot, args, 2, NULL);
    Py_XDECREF(args[0]);
    Py_XDECREF(args[1]);
    if (r == NULL)
        return -1;
    *out = PyFloat_AsDouble(r);
    Py_DECREF(r);
    return 0;
}

/* CPython's round() of a float (float___round__ with no digits), before the int conversion. */
static double py_round_double(double x)
{
    double r = round(x);
    if (fabs(x - r) == 0.5)
        r = 2.0 * round(x / 2.0);   /* halfway: to even */
    return r;
}

#define NG 20   /* native.ned_to_geodetic_terms: the home's ECEF origin and rotation (7), the
                   WGS-84 terms (9), pi / 2, 2 pi, degrees(1), pi */

/* frames.ned_to_geodetic: the home's tangent plane to ECEF, then Heikkinen's closed form. */
static int ned_to_geodetic(double north, double east, double down, const double *geo,
                           double *lat_deg, double *lon_deg, double *alt_m)
{
    const double x0 = geo[0], y0 = geo[1], z0 = geo[2], slat = geo[3], clat = geo[4];
    const double slon = geo[5], clon = geo[6];
    const double a_m = geo[7], e2 = geo[8], ep2 = geo[9], one_m_e2 = geo[10], b2 = geo[11];
    const double e4 = geo[12], two_e4 = geo[13], e2_a2_m_b2 = geo[14], half_a2 = geo[15];
    const double rad_to_deg = geo[18];
    const double t = -slat * north - clat * down;
    const double x = x0 + clon * t - slon * east;
    const double y = y0 + slon * t + clon * east;
    const double z = z0 + clat * north - slat * down;
    double p, u;
    if (py_hypot2(x, y, &p) < 0)
        return -1;
    const double f = 54.0 * b2 * z * z;
    const double gg = p * p + one_m_e2 * z * z - e2_a2_m_b2;
    const double c = e4 * f * p * p / (gg * gg * gg);
    const double sc = cbrt(1.0 + c + sqrt(c * c + 2.0 * c));
    const double k = sc + 1.0 + 1.0 / sc;
    const double pp = f / (3.0 * k * k * gg * gg);
    const double q = sqrt(1.0 + two_e4 * pp);
    const double inner = half_a2 * (1.0 + 1.0 / q) - pp * one_m_e2 * z * z / (q * (1.0 + q))
                         - 0.5 * pp * p * p;
    const double r0 = -(pp * e2 * p) / (1.0 + q) + sqrt(inner > 0.0 ? inner : 0.0);
    if (py_hypot2(p - e2 * r0, z, &u) < 0)
        return -1;
    const double v = sqrt(pow(fabs(p - e2 * r0), 2.0) + one_m_e2 * z * z);   /* CPython's ** 2 */
    const double zv = b2 * z / (a_m * v);
    const double alt = u * (1.0 - b2 / (a_m * v));
    *lat_deg = py_atan2(z + ep2 * zv, p) * rad_to_deg;
    *lon_deg = py_atan2(y, x) * rad_to_deg;
    *alt_m = alt;
    return 0;
}

/* estimate_snapshot(t_us, state, geo) -> the 17-tuple of hil.estimate_snapshot; state: a
 * MeasuredState (t, pos_m, vel_m_s, euler_rad, rates_rad_s); geo: ned_to_geodetic_terms(*home). */
static PyObject *estimate_snapshot(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    double pos[3], vel[3], eul[3], rat[3], geo[NG];
    if (nargs != 3 || !PyTuple_Check(args[1]) || PyTuple_GET_SIZE(args[1]) != 5) {
        PyErr_SetString(PyExc_TypeError, "estimate_snapshot(t_us, state: MeasuredState, geo)");
        return NULL;
    }
    PyObject *st = args[1];
    if (read_doubles(PyTuple_GET_ITEM(st, 1), pos, 3, "pos_m") < 0
        || read_doubles(PyTuple_GET_ITEM(st, 2), vel, 3, "vel_m_s") < 0
        || read_doubles(PyTuple_GET_ITEM(st, 3), eul, 3, "euler_rad") < 0
        || read_doubles(PyTuple_GET_ITEM(st, 4), rat, 3, "rates_rad_s") < 0
        || read_doubles(args[2], geo, NG, "geo") < 0)
        return NULL;
    const double half_pi = geo[16], two_pi = geo[17], pi = geo[19];
    /* frames.euler_enu_flu_to_ned_frd, then frames.euler_to_quat */
    const double roll = eul[0], pitch = -eul[1], yaw = py_mod(half_pi - eul[2] + pi, two_pi) - pi;
    if (isinf(roll) || isinf(pitch) || isinf(yaw))
        return math_domain_error();   /* math.cos(inf) */
    const double cr = cos(0.5 * roll), sr = sin(0.5 * roll);
    const double cp = cos(0.5 * pitch), sp = sin(0.5 * pitch);
    const double cy = cos(0.5 * yaw), sy = sin(0.5 * yaw);
    /* frames.enu_to_ned of the position and the velocity, frames.ned_to_geodetic */
    const double north = pos[1], east = pos[0], down = -pos[2];
    const double vn = vel[1], ve = vel[0], vd = -vel[2];
    double lat, lon, alt;
    if (ned_to_geodetic(north, east, down, geo, &lat, &lon, &alt) < 0)
        return NULL;
    const double head[7] = {cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy,
                            rat[0], -rat[1], -rat[2]};   /* q, then frames.flu_to_frd */
    const double tail[6] = {vn, ve, vd, north, east, down};
    const double ints[3] = {lat * 1e7, lon * 1e7, alt * 1e3};
    PyObject *snapshot = PyTuple_New(17);
    if (snapshot == NULL)
        return NULL;
    Py_INCREF(args[0]);
    PyTuple_SET_ITEM(snapshot, 0, args[0]);
    for (int i = 0; i < 7; i++)
        PyTuple_SET_ITEM(snapshot, 1 + i, PyFloat_FromDouble(head[i]));
    for (int i = 0; i < 3; i++)   /* int(round(x)): NaN is a ValueError, inf an OverflowError */
        PyTuple_SET_ITEM(snapshot, 8 + i, PyLong_FromDouble(py_round_double(ints[i])));
    for (int i = 0; i < 6; i++)
        PyTuple_SET_ITEM(snapshot, 11 + i, PyFloat_FromDouble(tail[i]));
    for (int i = 1; i < 17; i++) {
        if (PyTuple_GET_ITEM(snapshot, i) == NULL) {
            Py_DECREF(snapshot);
            return NULL;
        }
    }
    return snapshot;
}

/* -- the EKF's output (autopilot/estimation/ekf.py:Ekf._output) ------------------------------
 * The estimate the step flies on, every imu-rung step before the controller runs: the attitude
 * turned on by the gyro samples since the last prediction (rotations.rotate_small), the position
 * extrapolated with the world velocity, the attitude as Euler angles (frames.quat_to_euler). */

#define NE 3    /* native.euler_terms(): the gimbal-lock sine of quat_to_euler, 2 pi, pi */

/* ekf_output(t_s, tau, q, n, sums, p, v_world, rates, terms, MeasuredState) -> MeasuredState;
 * output() is its body, which ekf_sensor shares (args as ekf_output's, already checked) */
static PyObject *output(PyObject *const *args)
{
    double q[4], p[3], vw[3], tm[NE];
    const double t_s = PyFloat_AsDouble(args[0]), tau = PyFloat_AsDouble(args[1]);
    if ((t_s == -1.0 || tau == -1.0) && PyErr_Occurred())
        return NULL;
    const long n = PyLong_AsLong(args[3]);
    if (n == -1 && PyErr_Occurred())
        return NULL;
    if (read_doubles(args[2], q, 4, "q") < 0 || read_doubles(args[5], p, 3, "p") < 0
        || read_doubles(args[6], vw, 3, "v_world") < 0 || read_doubles(args[8], tm, NE, "terms") < 0)
        return NULL;
    if (n) {
        double s[6];    /* the gyro's three, then the accelerometer's */
        if (read_doubles(args[4], s, 6, "sums") < 0)
            return NULL;
        /* rotations.rotate_small(q, s[0] * k, s[1] * k, s[2] * k), k = tau / n */
        const double k = tau / (double)n;
        const double hx = 0.5 * (s[0] * k), hy = 0.5 * (s[1] * k), hz = 0.5 * (s[2] * k);
        const double qw = q[0], qx = q[1], qy = q[2], qz = q[3];
        const double w = qw - qx * hx - qy * hy - qz * hz;
        const double x = qx + qw * hx + qy * hz - qz * hy;
        const double y = qy + qw * hy - qx * hz + qz * hx;
        const double z = qz + qw * hz + qx * hy - qy * hx;
        const double norm = sqrt(w * w + x * x + y * y + z * z);
        if (norm == 0.0) {
            PyErr_SetString(PyExc_ZeroDivisionError, "float division by zero");
            return NULL;
        }
        const double inv = 1.0 / norm;
        q[0] = w * inv;
        q[1] = x * inv;
        q[2] = y * inv;
        q[3] = z * inv;
    }
    const double pos[3] = {p[0] + vw[0] * tau, p[1] + vw[1] * tau, p[2] + vw[2] * tau};
    double euler[3];
    quat_to_euler(q[0], q[1], q[2], q[3], tm[0], tm[1], tm[2], euler);
    Py_INCREF(args[6]);
    Py_INCREF(args[7]);
    return measured_state(args[9], t_s, floats(3, pos), args[6], floats(3, euler), args[7]);
}

/* ekf_output's arguments: 0 if they are of the types it needs, -1 with TypeError if not */
static int output_args(PyObject *const *args)
{
    if (!PyLong_Check(args[3]) || !PyTuple_Check(args[6]) || !PyType_Check(args[9])
        || !PyType_IsSubtype((PyTypeObject *)args[9], &PyTuple_Type)) {
        PyErr_SetString(PyExc_TypeError, "ekf_output(t_s, tau, q, n: int, sums, p, "
                        "v_world: tuple, rates, terms, MeasuredState)");
        return -1;
    }
    return 0;
}

static PyObject *ekf_output(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 10) {
        PyErr_SetString(PyExc_TypeError, "ekf_output(t_s, tau, q, n: int, sums, p, "
                        "v_world: tuple, rates, terms, MeasuredState)");
        return NULL;
    }
    return output_args(args) < 0 ? NULL : output(args);
}

/* -- the EKF's IMU front end (estimation/base.py:ImuEstimator.imu, ekf.py:Ekf._sample) --------
 * Every imu-rung step, before the controller runs: the sample's checks, FRD -> FLU, the gyro bias
 * calibration's running sums (gyro_bias.py:GyroBiasCalibration.add), the two 2-pole low-passes
 * (lpf2p.py:LowPass2p.apply), the bias and scale, and the filter's sums of the samples since its
 * last prediction. Only the running filter's plain step is here: whatever else a sample can
 * lead to (a refusal, the start or the flight's restart, a calibration window closing, a
 * low-pass's first sample) is left to the Python, before anything is changed, and the
 * prediction to Ekf._predict after, as _sample calls it. The state stays in the Python objects'
 * attributes, read and written here as the Python reads and writes them. */

enum {
    A_T_NOW, A_T_IMU, A_GYRO_RANGE, A_ACCEL_RANGE, A_FLIGHT_START, A_STARTED, A_CALIBRATION,
    A_GYRO_LP, A_ACCEL_LP, A_ACCEL_BIAS, A_ACCEL_SCALE, A_RAW_GYRO, A_RATES, A_ACCEL, A_SUMS, A_N,
    A_T_PRED, A_PERIOD, A_T_FIRST, A_WINDOW, A_T_LAST, A_BIAS, A_COEFFICIENTS, A_S, A_Q, A_P,
    A_V_WORLD, A_PREDICT, A_STATE_STAMPED, N_ATTRS
};
static const char *attr_names[N_ATTRS] = {
    "_t_now", "_t_imu", "_gyro_range", "_accel_range", "_flight_start", "_started",
    "_calibration", "_gyro_lp", "_accel_lp", "accel_bias_m_s2", "accel_scale",
    "raw_gyro_in_filter", "_rates", "_accel", "_sums", "_n", "_t_pred", "period_s", "_t_first",
    "window_samples", "_t_last", "bias_rad_s", "coefficients", "_s", "_q", "_p", "_v_world",
    "_predict", "state_stamped"
};
static PyObject *attr[N_ATTRS];     /* interned at import */

static int get_double(PyObject *obj, int a, double *out)
{
    PyObject *v = PyObject_GetAttr(obj, attr[a]);
    if (v == NULL)
        return -1;
    *out = PyFloat_AsDouble(v);
    Py_DECREF(v);
    return (*out == -1.0 && PyErr_Occurred()) ? -1 : 0;
}

/* 1 / 0 for a true / false attribute, -1 on error */
static int get_truth(PyObject *obj, int a)
{
    PyObject *v = PyObject_GetAttr(obj, attr[a]);
    if (v == NULL)
        return -1;
    int r = PyObject_IsTrue(v);
    Py_DECREF(v);
    return r;
}

/* n floats of a sequence attribute: 0; 1 if it is None instead (nothing read); -1 on error */
static int get_doubles(PyObject *obj, int a, double *out, Py_ssize_t n)
{
    PyObject *v = PyObject_GetAttr(obj, attr[a]);
    if (v == NULL)
        return -1;
    int r = v == Py_None ? 1 : read_doubles(v, out, n, attr_names[a]);
    Py_DECREF(v);
    return r;
}

/* obj.<a> = v, taking over the new reference v (NULL: an error already set) */
static int set_object(PyObject *obj, int a, PyObject *v)
{
    if (v == NULL)
        return -1;
    int r = PyObject_SetAttr(obj, attr[a], v);
    Py_DECREF(v);
    return r;
}

/* LowPass2p.apply of (x, y, z) on the state s[6] with the coefficients c[5], into out[3] and s */
static void lowpass(const double *c, double *s, double x, double y, double z, double *out)
{
    const double b0 = c[0], b1 = c[1], b2 = c[2], a1 = c[3], a2 = c[4];
    const double ox = b0 * x + s[0], oy = b0 * y + s[2], oz = b0 * z + s[4];
    const double next[6] = {b1 * x - a1 * ox + s[1], b2 * x - a2 * ox,
                            b1 * y - a1 * oy + s[3], b2 * y - a2 * oy,
                            b1 * z - a1 * oz + s[5], b2 * z - a2 * oz};
    memcpy(s, next, sizeof next);
    out[0] = ox;
    out[1] = oy;
    out[2] = oz;
}

/* ekf_imu(est, t_s, gyro_frd, accel_frd) -> None (the Python's to do: nothing was changed),
 * False (done) or True (done but for the prediction, est._predict(t_s), which _sample would
 * call now). */
static PyObject *imu_step(PyObject *est, double t_s, const double *g, const double *f);

static PyObject *ekf_imu(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 4) {
        PyErr_SetString(PyExc_TypeError, "ekf_imu(est, t_s, gyro_frd, accel_frd)");
        return NULL;
    }
    double g[3], f[3];
    const double t_s = PyFloat_AsDouble(args[1]);
    if (t_s == -1.0 && PyErr_Occurred())
        return NULL;
    if (read_doubles(args[2], g, 3, "gyro_frd") < 0 || read_doubles(args[3], f, 3, "accel_frd") < 0)
        return NULL;
    return imu_step(args[0], t_s, g, f);
}

/* ekf_imu's body: the sample t_s, gyro g, accelerometer f (FRD) into the running filter est */
static PyObject *imu_step(PyObject *est, double t_s, const double *g, const double *f)
{
    double t_now, t_imu, lim_g, lim_a;
    if (get_double(est, A_T_NOW, &t_now) < 0 || get_double(est, A_T_IMU, &t_imu) < 0
        || get_double(est, A_GYRO_RANGE, &lim_g) < 0 || get_double(est, A_ACCEL_RANGE, &lim_a) < 0)
        return NULL;
    /* ImuEstimator.imu's refusals and starts: the Python's */
    for (int i = 0; i < 3; i++) {
        if (!isfinite(g[i]) || !isfinite(f[i]) || g[i] > lim_g || g[i] < -lim_g
            || f[i] > lim_a || f[i] < -lim_a)
            Py_RETURN_NONE;
    }
    if (!isfinite(t_s) || t_s <= t_imu)
        Py_RETURN_NONE;
    const int flight_start = get_truth(est, A_FLIGHT_START), started = get_truth(est, A_STARTED);
    if (flight_start < 0 || started < 0)
        return NULL;
    if (flight_start || !started)
        Py_RETURN_NONE;
    PyObject *cal = PyObject_GetAttr(est, attr[A_CALIBRATION]);
    PyObject *glp = cal ? PyObject_GetAttr(est, attr[A_GYRO_LP]) : NULL;
    PyObject *alp = glp ? PyObject_GetAttr(est, attr[A_ACCEL_LP]) : NULL;
    PyObject *result = NULL, *t = NULL;
    double cal_n, window, cal_sums[9], gc[5], gs[6], ac[5], as[6];
    double bias_a[3], k, bias_g[3], sums[6], n, t_pred, period;
    if (alp == NULL)
        goto done;
    /* GyroBiasCalibration.add's first sample and a window's end: the Python's */
    PyObject *t_first = PyObject_GetAttr(cal, attr[A_T_FIRST]);
    if (t_first == NULL)
        goto done;
    const int first = t_first == Py_None;
    Py_DECREF(t_first);
    if (first)
        goto python;
    if (get_double(cal, A_N, &cal_n) < 0 || get_double(cal, A_WINDOW, &window) < 0)
        goto done;
    if (!(cal_n + 1.0 < window))
        goto python;
    /* LowPass2p.apply's first sample: the Python's */
    const int g_none = get_doubles(glp, A_S, gs, 6), a_none = get_doubles(alp, A_S, as, 6);
    if (g_none < 0 || a_none < 0)
        goto done;
    if (g_none || a_none)
        goto python;
    const int raw = get_truth(est, A_RAW_GYRO);
    if (raw < 0)
        goto done;
    /* get_doubles: -1 an error (set), 1 the attribute is None (the Python handles that case) */
    int none = 0;
#define READ_DOUBLES(o, a, out, n) do { const int r_ = get_doubles(o, a, out, n); \
        if (r_ < 0) goto done; none |= r_; } while (0)
    READ_DOUBLES(cal, A_SUMS, cal_sums, 9);
    READ_DOUBLES(glp, A_COEFFICIENTS, gc, 5);
    READ_DOUBLES(alp, A_COEFFICIENTS, ac, 5);
    READ_DOUBLES(est, A_ACCEL_BIAS, bias_a, 3);
    READ_DOUBLES(cal, A_BIAS, bias_g, 3);
    READ_DOUBLES(est, A_SUMS, sums, 6);
#undef READ_DOUBLES
    if (get_double(est, A_ACCEL_SCALE, &k) < 0 || get_double(est, A_N, &n) < 0
        || get_double(est, A_T_PRED, &t_pred) < 0 || get_double(est, A_PERIOD, &period) < 0)
        goto done;
    if (none)
        goto python;

    /* the running filter's step */
    const double gx = g[0], gy = -g[1], gz = -g[2];     /* frames.frd_to_flu */
    const double ax = f[0], ay = -f[1], az = -f[2];
    const double cs[9] = {cal_sums[0] + gx, cal_sums[1] + gy, cal_sums[2] + gz,
                          cal_sums[3] + gx * gx, cal_sums[4] + gy * gy, cal_sums[5] + gz * gz,
                          cal_sums[6] + ax, cal_sums[7] + ay, cal_sums[8] + az};
    double fg[3], fa[3];
    lowpass(gc, gs, gx, gy, gz, fg);
    lowpass(ac, as, ax, ay, az, fa);
    const double accel[3] = {(fa[0] - bias_a[0]) * k, (fa[1] - bias_a[1]) * k,
                             (fa[2] - bias_a[2]) * k};
    const double rates[3] = {fg[0] - bias_g[0], fg[1] - bias_g[1], fg[2] - bias_g[2]};
    const double raw_rates[3] = {gx - bias_g[0], gy - bias_g[1], gz - bias_g[2]};
    const double *w = raw ? raw_rates : rates;
    /* Ekf._sample */
    const double ns[6] = {sums[0] + w[0], sums[1] + w[1], sums[2] + w[2],
                          sums[3] + accel[0], sums[4] + accel[1], sums[5] + accel[2]};
    const int predict = t_s - t_pred >= period - 1e-9;     /* ekf._EPS_S */
    t = PyFloat_FromDouble(t_s);
    if (t == NULL
        || (t_s > t_now && PyObject_SetAttr(est, attr[A_T_NOW], t) < 0)
        || PyObject_SetAttr(est, attr[A_T_IMU], t) < 0
        || set_object(cal, A_SUMS, floats(9, cs)) < 0
        || set_object(cal, A_N, PyLong_FromDouble(cal_n + 1.0)) < 0
        || PyObject_SetAttr(cal, attr[A_T_LAST], t) < 0
        || set_object(glp, A_S, floats(6, gs)) < 0 || set_object(alp, A_S, floats(6, as)) < 0
        || set_object(est, A_RATES, floats(3, rates)) < 0
        || set_object(est, A_ACCEL, floats(3, accel)) < 0
        || set_object(est, A_SUMS, floats(6, ns)) < 0
        || set_object(est, A_N, PyLong_FromDouble(n + 1.0)) < 0)
        goto done;
    result = Py_NewRef(predict ? Py_True : Py_False);
    goto done;
python:
    result = Py_NewRef(Py_None);
done:
    Py_XDECREF(t);
    Py_XDECREF(cal);
    Py_XDECREF(glp);
    Py_XDECREF(alp);
    return result;
}

/* -- the imu rung's step input in flight (services/hil.py:sensor_step) ----------------------
 * One call for a HIL_SENSOR's fields into the running EKF and its estimate out, every imu-rung
 * step before the controller runs: sensor_sample's time and inertial sample, the front end above
 * (ekf_imu), Ekf._predict where it is due (the Python's, called from here), and the output
 * (ekf_output) stamped with the step's time, as Ekf._state_stamped_c makes it. A sample with a
 * barometer reading, fields of other types than the wire's, and whatever ekf_imu leaves to the
 * Python are handed back before anything is changed: None, then sensor_step's Python runs. */

#define FIELDS_BARO (512 | 2048 | 4096)     /* services/hil.py:FIELDS_BARO */

/* ekf_sensor(est, terms, MeasuredState, fields, epoch_us, stamp_s) -> MeasuredState | None */
static PyObject *ekf_sensor(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 6 || !PyTuple_Check(args[3]) || PyTuple_GET_SIZE(args[3]) < 15
        || !PyFloat_Check(args[5])) {
        PyErr_SetString(PyExc_TypeError, "ekf_sensor(est, terms, MeasuredState, fields: tuple "
                        "(HIL_SENSOR's, wire order), epoch_us, stamp_s: float)");
        return NULL;
    }
    PyObject *est = args[0], *fields = args[3];
    /* sensor_sample: fields[14] & FIELDS_BARO == FIELDS_BARO is a barometer sample (the
     * Python's); t_s = (fields[0] - epoch_us) * 1e-6; gyro fields[4:7], accel fields[1:4] */
    PyObject *updated = PyTuple_GET_ITEM(fields, 14), *t0 = PyTuple_GET_ITEM(fields, 0);
    if (!PyLong_CheckExact(updated) || !PyLong_CheckExact(t0) || !PyLong_CheckExact(args[4]))
        Py_RETURN_NONE;
    const long flags = PyLong_AsLong(updated);
    if (flags == -1 && PyErr_Occurred()) {
        PyErr_Clear();
        Py_RETURN_NONE;
    }
    if ((flags & FIELDS_BARO) == FIELDS_BARO)
        Py_RETURN_NONE;
    double g[3], f[3];
    for (int i = 0; i < 3; i++) {
        PyObject *a = PyTuple_GET_ITEM(fields, 1 + i), *w = PyTuple_GET_ITEM(fields, 4 + i);
        if (!PyFloat_CheckExact(a) || !PyFloat_CheckExact(w))
            Py_RETURN_NONE;
        f[i] = PyFloat_AS_DOUBLE(a);
        g[i] = PyFloat_AS_DOUBLE(w);
    }
    PyObject *d = PyNumber_Subtract(t0, args[4]);
    if (d == NULL)
        return NULL;
    const double dus = PyLong_AsDouble(d);     /* int * float: the int as PyLong_AsDouble */
    Py_DECREF(d);
    if (dus == -1.0 && PyErr_Occurred()) {
        PyErr_Clear();      /* too large for a float: the Python's (OverflowError) */
        Py_RETURN_NONE;
    }
    const double t_s = dus * 1e-6;
    PyObject *due = imu_step(est, t_s, g, f);
    if (due == NULL || due == Py_None)
        return due;
    PyObject *t = PyFloat_FromDouble(t_s);
    if (t == NULL) {
        Py_DECREF(due);
        return NULL;
    }
    if (due == Py_True) {
        PyObject *r = PyObject_CallMethodOneArg(est, attr[A_PREDICT], t);
        if (r == NULL) {
            Py_DECREF(due);
            Py_DECREF(t);
            return NULL;
        }
        Py_DECREF(r);
    }
    Py_DECREF(due);
    /* Ekf._state_stamped_c(t_s, stamp_s) */
    const int started = get_truth(est, A_STARTED);
    if (started <= 0) {
        PyObject *r = started < 0 ? NULL : PyObject_CallMethodObjArgs(est, attr[A_STATE_STAMPED],
                                                                      t, args[5], NULL);
        Py_DECREF(t);
        return r;
    }
    Py_DECREF(t);
    double t_pred;
    if (get_double(est, A_T_PRED, &t_pred) < 0)
        return NULL;
    PyObject *o[10] = {args[5], PyFloat_FromDouble(t_s - t_pred),
                       PyObject_GetAttr(est, attr[A_Q]), PyObject_GetAttr(est, attr[A_N]),
                       PyObject_GetAttr(est, attr[A_SUMS]), PyObject_GetAttr(est, attr[A_P]),
                       PyObject_GetAttr(est, attr[A_V_WORLD]), PyObject_GetAttr(est, attr[A_RATES]),
                       args[1], args[2]};
    PyObject *result = NULL;
    int ok = 1;
    for (int i = 1; i < 8; i++)
        ok &= o[i] != NULL;
    if (ok && output_args(o) == 0)
        result = output(o);
    for (int i = 1; i < 8; i++)
        Py_XDECREF(o[i]);
    return result;
}

/* -- the EKF's measurement update and prediction covariance (estimation/ekf.py: _gain,
 * _covariance_update, _propagated) ---------------------------------------------------------
 * On the imu rung every motion-capture sample (100 Hz) makes two updates before the step's
 * answer, position then attitude, and the attitude's needs the covariance after the position's.
 * Their 3x3 innovation covariance inverse (ekf._inverse, by cofactors), the normalised innovation
 * (CPython's sum(): 0.0 plus each product in turn), the gain P H' S^-1, the correction K y, and
 * the covariance update P - K H P with the reset's J P J'. The products are numpy's, which hands
 * them to OpenBLAS (dgemm, dgemv); its kernels for these shapes on x86-64 sum each element as a
 * chain of fused multiply-adds from +0.0: a gemm's over k in order, the 12 x 3 gemv's over the
 * columns 1, 0, 2. They are transcribed as such with fma() (correctly rounded, whether the
 * hardware's or libm's), and native.blas_sums_match() compares them with numpy's on this machine
 * before the twin's update is used: where a BLAS sums otherwise, the Python runs. */

/* The fused multiply-add: fma() is correctly rounded by definition, so the processor's instruction
 * and libm's function give the same float. -fno-builtin (setup.py) makes every fma() a call into
 * libm (about 2 ns each, 3456 of them in a prediction's A P A'); where GCC can build a clone for
 * processors with FMA and pick it at load time (target_clones, an ifunc), the functions below
 * that multiply matrices carry it and use the instruction, the default clone libm's call. */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define FMA_CLONES __attribute__((target_clones("fma", "default")))
#define FMA __builtin_fma
#else
#define FMA_CLONES
#define FMA fma
#endif

/* A C-contiguous float64 buffer of rows x cols, writable if asked; -1 with TypeError if not. */
static int get_matrix(PyObject *obj, Py_buffer *view, Py_ssize_t rows, Py_ssize_t cols,
                      int writable, const char *name)
{
    if (PyObject_GetBuffer(obj, view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT
                           | (writable ? PyBUF_WRITABLE : 0)) < 0)
        return -1;
    const char *f = view->format;
    if (view->itemsize != 8 || f == NULL || !(strcmp(f, "d") == 0 || strcmp(f, "<d") == 0
                                              || strcmp(f, "=d") == 0)
        || view->len != rows * cols * 8) {
        PyBuffer_Release(view);
        PyErr_Format(PyExc_TypeError, "%s: a C-contiguous float64 array of %zd x %zd", name,
                     rows, cols);
        return -1;
    }
    return 0;
}

/* ekf_gain's body on a 12 x 12 P: the gain into g (12 x 3), the correction into dx (12), the NIS;
 * -1 with ZeroDivisionError for a singular S, as _inverse's 1.0 / det raises. */
FMA_CLONES
static int gain3(const double *P, int i0, const double *y, double r, double *g, double *dx,
                 double *nis_out)
{
    /* _inverse(rows[:, i0:i0 + 3].tolist(), r) */
    const double *s0 = P + 12 * i0 + i0, *s1 = s0 + 12, *s2 = s1 + 12;
    const double b = s0[1], c = s0[2], e = s1[2];
    const double a = s0[0] + r, d = s1[1] + r, f = s2[2] + r;
    const double ca = d * f - e * e, cb = c * e - b * f, cc = b * e - c * d;
    const double cd = a * f - c * c, ce = b * c - a * e, cf = a * d - b * b;
    const double den = a * ca + b * cb + c * cc;
    if (den == 0.0) {
        PyErr_SetString(PyExc_ZeroDivisionError, "float division by zero");
        return -1;
    }
    const double k = 1.0 / den;
    const double si[3][3] = {{ca * k, cb * k, cc * k}, {cb * k, cd * k, ce * k},
                             {cc * k, ce * k, cf * k}};
    /* s_inv_y and nis: sum() of the products, from 0 */
    double siy[3];
    for (int i = 0; i < 3; i++)
        siy[i] = ((0.0 + si[i][0] * y[0]) + si[i][1] * y[1]) + si[i][2] * y[2];
    *nis_out = ((0.0 + y[0] * siy[0]) + y[1] * siy[1]) + y[2] * siy[2];
    /* gain = P[:, i0:i0 + 3] @ s_inv (dgemm), dx = gain @ y (dgemv) */
    for (int i = 0; i < 12; i++) {
        const double *pr = P + 12 * i + i0;
        double *gr = g + 3 * i;
        for (int j = 0; j < 3; j++)
            gr[j] = FMA(pr[2], si[2][j], FMA(pr[1], si[1][j], FMA(pr[0], si[0][j], 0.0)));
        dx[i] = FMA(gr[2], y[2], FMA(gr[0], y[0], FMA(gr[1], y[1], 0.0)));
    }
    return 0;
}

/* ekf_update_covariance's body into o (12 x 12, apart from the inputs): P - g h (h = H P, 3 x 12)
 * and the reset's J P J'. */
FMA_CLONES
static void update_cov(const double *P, const double *g, const double *h, double ex, double ey,
                       double ez, double *o)
{
    for (int i = 0; i < 12; i++)
        for (int c = 0; c < 12; c++) {
            const double *gr = g + 3 * i;
            o[12 * i + c] = P[12 * i + c]
                - FMA(gr[2], h[24 + c], FMA(gr[1], h[12 + c], FMA(gr[0], h[c], 0.0)));
        }
    const double j[3][3] = {{1.0, 0.5 * ez, -0.5 * ey}, {-0.5 * ez, 1.0, 0.5 * ex},
                            {0.5 * ey, -0.5 * ex, 1.0}};
    double t[36];       /* J @ P[6:9, :] */
    for (int a = 0; a < 3; a++)
        for (int c = 0; c < 12; c++)
            t[12 * a + c] = FMA(j[a][2], o[96 + c], FMA(j[a][1], o[84 + c],
                                                        FMA(j[a][0], o[72 + c], 0.0)));
    memcpy(o + 72, t, sizeof t);
    for (int i = 0; i < 12; i++) {  /* P[:, 6:9] @ J' */
        double *row = o + 12 * i + 6;
        const double r0 = row[0], r1 = row[1], r2 = row[2];
        for (int a = 0; a < 3; a++)
            row[a] = FMA(r2, j[a][2], FMA(r1, j[a][1], FMA(r0, j[a][0], 0.0)));
    }
}

/* ekf_gain(P, i0, innovation, r, gain) -> (dx, nis): Ekf._correct's gain for a measurement of
 * the three states i0 .. i0 + 2 with noise variance r, written into gain (12 x 3); dx the
 * correction K y (a list of 12 floats), nis y' S^-1 y. */
static PyObject *ekf_gain(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 5 || !PyLong_Check(args[1])) {
        PyErr_SetString(PyExc_TypeError, "ekf_gain(P, i0: int, innovation, r, gain)");
        return NULL;
    }
    const long i0 = PyLong_AsLong(args[1]);
    if (i0 == -1 && PyErr_Occurred())
        return NULL;
    if (i0 < 0 || i0 > 9) {
        PyErr_SetString(PyExc_ValueError, "ekf_gain: i0 must be 0 to 9");
        return NULL;
    }
    double y[3];
    if (read_doubles(args[2], y, 3, "innovation") < 0)
        return NULL;
    const double r = PyFloat_AsDouble(args[3]);
    if (r == -1.0 && PyErr_Occurred())
        return NULL;
    Py_buffer pv, gv;
    if (get_matrix(args[0], &pv, 12, 12, 0, "P") < 0)
        return NULL;
    if (get_matrix(args[4], &gv, 12, 3, 1, "gain") < 0) {
        PyBuffer_Release(&pv);
        return NULL;
    }
    double dx[12], nis;
    const int err = gain3((const double *)pv.buf, (int)i0, y, r, (double *)gv.buf, dx, &nis);
    if (err < 0) {
        PyBuffer_Release(&pv);
        PyBuffer_Release(&gv);
        return NULL;
    }
    PyBuffer_Release(&pv);
    PyBuffer_Release(&gv);
    PyObject *list = PyList_New(12);
    if (list == NULL)
        return NULL;
    for (int i = 0; i < 12; i++) {
        PyObject *v = PyFloat_FromDouble(dx[i]);
        if (v == NULL) {
            Py_DECREF(list);
            return NULL;
        }
        PyList_SET_ITEM(list, i, v);
    }
    return Py_BuildValue("(Nd)", list, nis);
}

/* ekf_update_covariance(P, gain, rows, ex, ey, ez, out): Ekf._update_covariance into out
 * (12 x 12): P - gain @ rows (dgemm), then the reset's rows 6..8 <- J rows (dgemm) and
 * columns 6..8 <- columns J' (dgemm), J = I - [delta / 2]x. */
static PyObject *ekf_update_covariance(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 7) {
        PyErr_SetString(PyExc_TypeError, "ekf_update_covariance(P, gain, rows, ex, ey, ez, out)");
        return NULL;
    }
    const double ex = PyFloat_AsDouble(args[3]), ey = PyFloat_AsDouble(args[4]),
                 ez = PyFloat_AsDouble(args[5]);
    if ((ex == -1.0 || ey == -1.0 || ez == -1.0) && PyErr_Occurred())
        return NULL;
    Py_buffer pv, gv, rv, ov;
    if (get_matrix(args[0], &pv, 12, 12, 0, "P") < 0)
        return NULL;
    if (get_matrix(args[1], &gv, 12, 3, 0, "gain") < 0) {
        PyBuffer_Release(&pv);
        return NULL;
    }
    if (get_matrix(args[2], &rv, 3, 12, 0, "rows") < 0) {
        PyBuffer_Release(&pv);
        PyBuffer_Release(&gv);
        return NULL;
    }
    if (get_matrix(args[6], &ov, 12, 12, 1, "out") < 0) {
        PyBuffer_Release(&pv);
        PyBuffer_Release(&gv);
        PyBuffer_Release(&rv);
        return NULL;
    }
    const double *P = (const double *)pv.buf, *g = (const double *)gv.buf,
                 *h = (const double *)rv.buf;
    double o[144];      /* computed apart, so out may be any of the inputs */
    update_cov(P, g, h, ex, ey, ez, o);
    memcpy(ov.buf, o, sizeof o);
    PyBuffer_Release(&pv);
    PyBuffer_Release(&gv);
    PyBuffer_Release(&rv);
    PyBuffer_Release(&ov);
    Py_RETURN_NONE;
}

/* A P A' into y: two dgemms, k = 12, each element a chain of fused multiply-adds from +0.0 */
FMA_CLONES
static void a_p_at(double a[12][12], const double *P, double y[12][12])
{
    double x[12][12];
    for (int i = 0; i < 12; i++)        /* A @ P */
        for (int j = 0; j < 12; j++) {
            double acc = 0.0;
            for (int k = 0; k < 12; k++)
                acc = FMA(a[i][k], P[12 * k + j], acc);
            x[i][j] = acc;
        }
    for (int i = 0; i < 12; i++)        /* (A P) @ A' */
        for (int j = 0; j < 12; j++) {
            double acc = 0.0;
            for (int k = 0; k < 12; k++)
                acc = FMA(x[i][k], a[j][k], acc);
            y[i][j] = acc;
        }
}

/* ekf_propagate(P, dt, n, r, v, w, g_b, rh, q_sample, q_bias, out): ekf._propagated into out
 * (12 x 12): A (rotations.quat_exp and rotation_matrix for its attitude block), A P A' (two
 * dgemms, k = 12, the chains of fused multiply-adds above), symmetrised, the process noise
 * n q_sample on the diagonal and q_bias dt on the bias's. */
static PyObject *ekf_propagate(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 11 || !PyLong_Check(args[2])) {
        PyErr_SetString(PyExc_TypeError, "ekf_propagate(P, dt, n: int, r, v, w, g_b, rh, "
                        "q_sample, q_bias, out)");
        return NULL;
    }
    const double dt = PyFloat_AsDouble(args[1]), q_bias = PyFloat_AsDouble(args[9]);
    if ((dt == -1.0 || q_bias == -1.0) && PyErr_Occurred())
        return NULL;
    const long n = PyLong_AsLong(args[2]);
    if (n == -1 && PyErr_Occurred())
        return NULL;
    double r[9], v[3], w[3], g[3], rh[9];
    if (read_doubles(args[3], r, 9, "r") < 0 || read_doubles(args[4], v, 3, "v") < 0
        || read_doubles(args[5], w, 3, "w") < 0 || read_doubles(args[6], g, 3, "g_b") < 0
        || read_doubles(args[7], rh, 9, "rh") < 0)
        return NULL;
    Py_buffer pv, qv, ov;
    if (get_matrix(args[0], &pv, 12, 12, 0, "P") < 0)
        return NULL;
    if (get_matrix(args[8], &qv, 1, 12, 0, "q_sample") < 0) {
        PyBuffer_Release(&pv);
        return NULL;
    }
    if (get_matrix(args[10], &ov, 12, 12, 1, "out") < 0) {
        PyBuffer_Release(&pv);
        PyBuffer_Release(&qv);
        return NULL;
    }
    /* rotation_matrix(quat_exp(-wx * dt, -wy * dt, -wz * dt)) */
    const double ex = (-w[0]) * dt, ey = (-w[1]) * dt, ez = (-w[2]) * dt;
    const double angle = sqrt(ex * ex + ey * ey + ez * ez);
    double qw, qx, qy, qz;
    if (angle < 1e-9) {
        qw = 1.0 - angle * angle / 8.0;
        qx = 0.5 * ex;
        qy = 0.5 * ey;
        qz = 0.5 * ez;
    } else {
        const double s = sin(0.5 * angle) / angle;
        qw = cos(0.5 * angle);
        qx = s * ex;
        qy = s * ey;
        qz = s * ez;
    }
    const double d[9] = {1.0 - 2.0 * (qy * qy + qz * qz), 2.0 * (qx * qy - qw * qz),
                         2.0 * (qx * qz + qw * qy), 2.0 * (qx * qy + qw * qz),
                         1.0 - 2.0 * (qx * qx + qz * qz), 2.0 * (qy * qz - qw * qx),
                         2.0 * (qx * qz - qw * qy), 2.0 * (qy * qz + qw * qx),
                         1.0 - 2.0 * (qx * qx + qy * qy)};
    const double vx = v[0], vy = v[1], vz = v[2], wx = w[0], wy = w[1], wz = w[2];
    const double gx = g[0], gy = g[1], gz = g[2];
    double a[12][12] = {{0.0}};
    for (int i = 0; i < 12; i++)
        a[i][i] = 1.0;
    for (int i = 0; i < 3; i++) {   /* the position rows */
        const double r0 = r[3 * i], r1 = r[3 * i + 1], r2 = r[3 * i + 2];
        a[i][3] = r0 * dt;
        a[i][4] = r1 * dt;
        a[i][5] = r2 * dt;
        a[i][6] = (r2 * vy - r1 * vz) * dt;
        a[i][7] = (r0 * vz - r2 * vx) * dt;
        a[i][8] = (r1 * vx - r0 * vy) * dt;
        a[i][9] = rh[3 * i];
        a[i][10] = rh[3 * i + 1];
        a[i][11] = rh[3 * i + 2];
    }
    a[3][4] = wz * dt;
    a[3][5] = (-wy) * dt;
    a[3][7] = (-gz) * dt;
    a[3][8] = gy * dt;
    a[3][9] = -dt;
    a[4][3] = (-wz) * dt;
    a[4][5] = wx * dt;
    a[4][6] = gz * dt;
    a[4][8] = (-gx) * dt;
    a[4][10] = -dt;
    a[5][3] = wy * dt;
    a[5][4] = (-wx) * dt;
    a[5][6] = (-gy) * dt;
    a[5][7] = gx * dt;
    a[5][11] = -dt;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            a[6 + i][6 + j] = d[3 * i + j];
    const double *P = (const double *)pv.buf, *q = (const double *)qv.buf;
    double y[12][12];
    a_p_at(a, P, y);
    double *o = (double *)ov.buf;
    for (int i = 0; i < 12; i++)
        for (int j = 0; j < 12; j++)
            o[12 * i + j] = 0.5 * (y[i][j] + y[j][i]);
    const double nd = (double)n, bias = q_bias * dt;
    for (int i = 0; i < 12; i++)
        o[13 * i] = o[13 * i] + nd * q[i];
    for (int i = 9; i < 12; i++)
        o[13 * i] = o[13 * i] + bias;
    PyBuffer_Release(&pv);
    PyBuffer_Release(&qv);
    PyBuffer_Release(&ov);
    Py_RETURN_NONE;
}

/* -- the EKF's motion-capture update in one call (estimation/ekf.py:Ekf._position) ------------
 * On the imu rung every motion-capture sample (100 Hz) is two updates before the step's answer:
 * the history's lookup at the measured time (history.py:History.at), the position's correction
 * (Ekf._correct with the gain above, Ekf._apply: the state, the reset's q <- q exp(delta) by
 * rotations.rotate_by, Ekf._refresh, History.shift, the divergence check NisMonitor.add), the
 * lookup again for the attitude (the same entries, the corrections since: its interpolation is
 * kept), rotations.quat_error, the position's covariance (Ekf.finish_step, Ekf._update_covariance)
 * and the attitude's correction, whose covariance is left pending as the Python leaves it. What
 * the Python would refuse or cannot reach here (a lookup past the history, a NaN time, entries
 * not of the Python's shape) is handed back before anything is changed: None, and Ekf._position
 * runs. The window's sum is math.fsum's: the correctly rounded sum (Shewchuk's partials, as
 * CPython's msum); a check that trips, or a NIS not finite, is NisMonitor.add's own (called), so
 * its reason and the failsafe's flag are the Python's words, in the step. */

enum {
    B_HISTORY, B_PENDING, B_COV, B_R_POS, B_R_ATT, B_V_WORLD, B_P, B_V, B_B, B_Q, B_R, B_MONITORS,
    B_NAME, B_UPDATE_COV, B_FINISH, B_FLAG, B_ENTRIES, B_VELOCITY, B_RATE, B_DP, B_DQ, B_SPAN,
    B_LAST, B_COUNT, B_VALUES, B_THRESHOLDS, B_MAXLEN, B_APPEND, B_ADD, B_MOCAP_POS,
    B_POSITION_SEEN, B_MOCAP_QUAT, B_T_NOW, B_DT_IMU, B_STARTED, B_MAX_AGE, B_T_START, N_B
};
static const char *b_names[N_B] = {
    "_history", "_pending", "_P", "_r_pos", "_r_att", "_v_world", "_p", "_v", "_b", "_q", "_R",
    "monitors", "name", "_update_covariance", "finish_step", "_flag", "_entries", "_velocity",
    "_rate", "_dp", "_dq", "span_s", "last", "count", "_values", "thresholds", "maxlen", "append",
    "add", "_mocap_pos", "position_seen", "_mocap_quat", "_t_now", "dt_imu", "_started",
    "max_age_s", "_t_start"
};
static PyObject *b_attr[N_B];       /* interned at import */
static PyObject *kind_position, *kind_attitude, *rows_key[2], *shape_gain, *shape_cov, *one;

static int b_doubles(PyObject *obj, int a, double *out, Py_ssize_t n)
{
    PyObject *v = PyObject_GetAttr(obj, b_attr[a]);
    if (v == NULL)
        return -1;
    const int r = read_doubles(v, out, n, b_names[a]);
    Py_DECREF(v);
    return r;
}

static int b_double(PyObject *obj, int a, double *out)
{
    PyObject *v = PyObject_GetAttr(obj, b_attr[a]);
    if (v == NULL)
        return -1;
    *out = PyFloat_AsDouble(v);
    Py_DECREF(v);
    return (*out == -1.0 && PyErr_Occurred()) ? -1 : 0;
}

/* obj.<a> = a tuple of n new floats */
static int b_set_floats(PyObject *obj, int a, Py_ssize_t n, const double *v)
{
    PyObject *t = floats((int)n, v);
    if (t == NULL)
        return -1;
    const int r = PyObject_SetAttr(obj, b_attr[a], t);
    Py_DECREF(t);
    return r;
}

/* rotations.quat_mul: a * b */
static void qmul(const double *a, const double *b, double *o)
{
    const double aw = a[0], ax = a[1], ay = a[2], az = a[3];
    const double bw = b[0], bx = b[1], by = b[2], bz = b[3];
    o[0] = aw * bw - ax * bx - ay * by - az * bz;
    o[1] = aw * bx + ax * bw + ay * bz - az * by;
    o[2] = aw * by - ax * bz + ay * bw + az * bx;
    o[3] = aw * bz + ax * by - ay * bx + az * bw;
}

/* q times 1.0 / math.sqrt(|q|^2), in place; -1 with ZeroDivisionError for a zero q */
static int qnormalise(double *q)
{
    const double s = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (s == 0.0) {
        PyErr_SetString(PyExc_ZeroDivisionError, "float division by zero");
        return -1;
    }
    const double n = 1.0 / s;
    for (int i = 0; i < 4; i++)
        q[i] = q[i] * n;
    return 0;
}

/* rotations.rotate_by(q, rx, ry, rz) into o: q * quat_exp(r), renormalised; -1 with math.sin's
 * ValueError for an infinite angle or the normalisation's ZeroDivisionError */
static int rotate_by(const double *q, double rx, double ry, double rz, double *o)
{
    double e[4];
    const double angle = sqrt(rx * rx + ry * ry + rz * rz);
    if (angle < 1e-9) {
        e[0] = 1.0 - angle * angle / 8.0;
        e[1] = 0.5 * rx;
        e[2] = 0.5 * ry;
        e[3] = 0.5 * rz;
    }
    else {
        if (isinf(angle)) {
            math_domain_error();
            return -1;
        }
        const double s = sin(0.5 * angle) / angle;
        e[0] = cos(0.5 * angle);
        e[1] = s * rx;
        e[2] = s * ry;
        e[3] = s * rz;
    }
    qmul(q, e, o);
    return qnormalise(o);
}

/* rotations.quat_error(e, m) into o: delta with m = e * exp(delta), the shorter way round */
static void qerror(const double *e, const double *m, double *o)
{
    const double c[4] = {e[0], -e[1], -e[2], -e[3]};
    double r[4];
    qmul(c, m, r);
    if (r[0] < 0.0)
        for (int i = 0; i < 4; i++)
            r[i] = -r[i];
    const double s = sqrt(r[1] * r[1] + r[2] * r[2] + r[3] * r[3]);
    if (s < 1e-12) {
        o[0] = 2.0 * r[1];
        o[1] = 2.0 * r[2];
        o[2] = 2.0 * r[3];
        return;
    }
    const double k = 2.0 * py_atan2(s, r[0]) / s;
    o[0] = k * r[1];
    o[1] = k * r[2];
    o[2] = k * r[3];
}

/* One history entry (t, position, quaternion): 1 read (p, q may be NULL), 0 not a 3-tuple (the
 * Python's), -1 error */
static int history_entry(PyObject *entries, Py_ssize_t i, double *t, double *p, double *q)
{
    PyObject *e = PySequence_GetItem(entries, i);
    if (e == NULL)
        return -1;
    int r = 0;
    if (PyTuple_CheckExact(e) && PyTuple_GET_SIZE(e) == 3) {
        *t = PyFloat_AsDouble(PyTuple_GET_ITEM(e, 0));
        r = (*t == -1.0 && PyErr_Occurred()) ? -1 : 1;
        if (r == 1 && p != NULL && (read_doubles(PyTuple_GET_ITEM(e, 1), p, 3, "position") < 0
                                    || read_doubles(PyTuple_GET_ITEM(e, 2), q, 4, "quat") < 0))
            r = -1;
    }
    Py_DECREF(e);
    return r;
}

/* History.at(t_s) but for the corrections applied since the entries were stored (dp, dq), which
 * history_resolve adds: 1 found, 0 None or not of the Python's shapes (the Python's), -1 error */
typedef struct {
    double pos[3], quat[4], turn[3];
    int turned;
} past_t;

static int history_past(PyObject *entries, double t_s, double span, const double *vel,
                        const double *rate, past_t *out)
{
    const Py_ssize_t n = PyObject_Length(entries);
    if (n <= 0)
        return (int)n;
    double t_new, p_new[3], q_new[4];
    int r = history_entry(entries, n - 1, &t_new, p_new, q_new);
    if (r <= 0)
        return r;
    out->turned = 0;
    if (t_s >= t_new) {
        const double dt = t_s - t_new;
        if (rate != NULL && dt > 0.0) {
            out->turned = 1;
            for (int i = 0; i < 3; i++)
                out->turn[i] = rate[i] * dt;
        }
        for (int i = 0; i < 3; i++)
            out->pos[i] = p_new[i] + vel[i] * dt;
        memcpy(out->quat, q_new, sizeof q_new);
        return 1;
    }
    double t_old;
    if ((r = history_entry(entries, 0, &t_old, NULL, NULL)) <= 0)
        return r;
    if (t_s < t_old || t_new - t_s > span)
        return 0;
    Py_ssize_t i = n - 2;
    double t0, t1, p0[3], p1[3], q0[4], q1[4];
    for (;;) {
        if (i < 0)      /* not for a time at or after the oldest entry's */
            return 0;
        if ((r = history_entry(entries, i, &t0, NULL, NULL)) <= 0)
            return r;
        if (!(t0 > t_s))
            break;
        i--;
    }
    if ((r = history_entry(entries, i, &t0, p0, q0)) <= 0
        || (r = history_entry(entries, i + 1, &t1, p1, q1)) <= 0)
        return r;
    if (t1 - t0 == 0.0) {
        PyErr_SetString(PyExc_ZeroDivisionError, "float division by zero");
        return -1;
    }
    const double a = (t_s - t0) / (t1 - t0);
    const double b = 1.0 - a;
    for (int k = 0; k < 3; k++)
        out->pos[k] = b * p0[k] + a * p1[k];
    if (q0[0] * q1[0] + q0[1] * q1[1] + q0[2] * q1[2] + q0[3] * q1[3] < 0.0)
        for (int k = 0; k < 4; k++)
            q1[k] = -q1[k];
    for (int k = 0; k < 4; k++)
        out->quat[k] = b * q0[k] + a * q1[k];
    return 1;
}

/* The rest of History.at: the corrections' sum and product, the turn past the newest entry */
static int history_resolve(const past_t *past, const double *dp, const double *dq, double *pos,
                           double *quat)
{
    double q[4];
    qmul(past->quat, dq, q);
    if (qnormalise(q) < 0)
        return -1;
    if (past->turned) {
        if (rotate_by(q, past->turn[0], past->turn[1], past->turn[2], quat) < 0)
            return -1;
    }
    else
        memcpy(quat, q, sizeof q);
    for (int i = 0; i < 3; i++)
        pos[i] = past->pos[i] + dp[i];
    return 0;
}

/* |x| inline (fabs, which -fno-builtin makes a libm call, in the sum's inner loop) */
#if defined(__GNUC__)
#define ABS __builtin_fabs
#else
#define ABS fabs
#endif

/* math.fsum of n finite floats into *out, correctly rounded (Shewchuk's non-overlapping partials
 * and the final half-even correction, as CPython's msum): 1; 0 if a partial sum overflowed or
 * the partials outgrew their room (then the Python's, which raises or copes) */
static int fsum_finite(const double *x, Py_ssize_t n, double *out)
{
    double p[64];
    int m = 0;
    for (Py_ssize_t i = 0; i < n; i++) {
        double v = x[i];
        int k = 0;
        for (int j = 0; j < m; j++) {
            double y = p[j];
            if (ABS(v) < ABS(y)) {
                const double t = v;
                v = y;
                y = t;
            }
            const double hi = v + y;
            const double lo = y - (hi - v);
            if (lo != 0.0)
                p[k++] = lo;
            v = hi;
        }
        m = k;
        if (v != 0.0) {
            if (!isfinite(v) || m >= 64)
                return 0;
            p[m++] = v;
        }
    }
    double hi = 0.0, lo = 0.0;
    if (m > 0) {
        hi = p[--m];
        while (m > 0) {
            const double v = hi, y = p[--m];
            hi = v + y;
            lo = y - (hi - v);
            if (lo != 0.0)
                break;
        }
        if (m > 0 && ((lo < 0.0 && p[m - 1] < 0.0) || (lo > 0.0 && p[m - 1] > 0.0))) {
            const double y = lo * 2.0, v = hi + y;
            if (y == v - hi)
                hi = v;
        }
    }
    *out = hi;
    return 1;
}

/* reason = self.monitors[kind].add(nis); if reason: self._flag(f"{self.name}: {reason}") */
static int nis_check(PyObject *est, PyObject *kind, double nis)
{
    PyObject *monitors = PyObject_GetAttr(est, b_attr[B_MONITORS]);
    if (monitors == NULL)
        return -1;
    PyObject *mon = PyObject_GetItem(monitors, kind);
    Py_DECREF(monitors);
    if (mon == NULL)
        return -1;
    PyObject *value = PyFloat_FromDouble(nis), *values = NULL, *thresholds = NULL, *maxlen = NULL;
    int result = -1, fast = 0;
    if (value == NULL)
        goto done;
    if (isfinite(nis)) {    /* NisMonitor.add's window with nis appended, its sum, its limit */
        values = PyObject_GetAttr(mon, b_attr[B_VALUES]);
        thresholds = values ? PyObject_GetAttr(mon, b_attr[B_THRESHOLDS]) : NULL;
        maxlen = thresholds ? PyObject_GetAttr(values, b_attr[B_MAXLEN]) : NULL;
        if (maxlen == NULL)
            goto done;
        const Py_ssize_t len = PyObject_Length(values);
        if (len < 0)
            goto done;
        Py_ssize_t cap = PY_SSIZE_T_MAX;
        if (maxlen != Py_None && (cap = PyLong_AsSsize_t(maxlen)) == -1 && PyErr_Occurred())
            goto done;
        const Py_ssize_t drop = len >= cap ? len - cap + 1 : 0, count = len - drop + 1;
        double x[256], total, limit;
        if (cap >= 1 && count <= 256 && PyTuple_Check(thresholds)
            && count <= PyTuple_GET_SIZE(thresholds)) {
            PyObject *it = PyObject_GetIter(values), *item;
            if (it == NULL)
                goto done;
            Py_ssize_t i = 0;
            while ((item = PyIter_Next(it)) != NULL) {
                const double v = PyFloat_AsDouble(item);
                Py_DECREF(item);
                if (v == -1.0 && PyErr_Occurred())
                    break;
                if (i >= drop && i - drop < count - 1)
                    x[i - drop] = v;
                i++;
            }
            Py_DECREF(it);
            if (PyErr_Occurred())
                goto done;
            x[count - 1] = nis;
            limit = PyFloat_AsDouble(PyTuple_GET_ITEM(thresholds, count - 1));
            if (limit == -1.0 && PyErr_Occurred())
                goto done;
            fast = i == len && fsum_finite(x, count, &total) && total <= limit;
        }
    }
    if (fast) {     /* self.last = nis; self.count += 1; values.append(nis): no reason */
        PyObject *c = PyObject_GetAttr(mon, b_attr[B_COUNT]), *c1 = c ? PyNumber_Add(c, one) : NULL;
        Py_XDECREF(c);
        if (c1 == NULL)
            goto done;
        const int bad = PyObject_SetAttr(mon, b_attr[B_LAST], value) < 0
            || PyObject_SetAttr(mon, b_attr[B_COUNT], c1) < 0;
        Py_DECREF(c1);
        PyObject *r = bad ? NULL : PyObject_CallMethodOneArg(values, b_attr[B_APPEND], value);
        if (r == NULL)
            goto done;
        Py_DECREF(r);
        result = 0;
        goto done;
    }
    PyObject *reason = PyObject_CallMethodOneArg(mon, b_attr[B_ADD], value);
    if (reason == NULL)
        goto done;
    const int truth = PyObject_IsTrue(reason);
    if (truth <= 0) {
        Py_DECREF(reason);
        result = truth;
        goto done;
    }
    PyObject *name = PyObject_GetAttr(est, b_attr[B_NAME]);
    PyObject *text = name ? PyUnicode_FromFormat("%S: %S", name, reason) : NULL;
    Py_XDECREF(name);
    Py_DECREF(reason);
    PyObject *r = text ? PyObject_CallMethodOneArg(est, b_attr[B_FLAG], text) : NULL;
    Py_XDECREF(text);
    if (r != NULL) {
        Py_DECREF(r);
        result = 0;
    }
done:
    Py_XDECREF(value);
    Py_XDECREF(values);
    Py_XDECREF(thresholds);
    Py_XDECREF(maxlen);
    Py_DECREF(mon);
    return result;
}

/* self._pending.append((self._update_covariance, (gain, rows, ex, ey, ez))): gain a new array of
 * g, rows P_obj[i0:i0 + 3, :] (which 0: i0 = 0, 1: i0 = 6) */
static int append_pending(PyObject *est, PyObject *empty, PyObject *P_obj, int which,
                          const double *g, double ex, double ey, double ez)
{
    PyObject *gain = PyObject_CallOneArg(empty, shape_gain);
    if (gain == NULL)
        return -1;
    Py_buffer gv;
    if (get_matrix(gain, &gv, 12, 3, 1, "gain") < 0) {
        Py_DECREF(gain);
        return -1;
    }
    memcpy(gv.buf, g, 36 * sizeof(double));
    PyBuffer_Release(&gv);
    PyObject *rows = PyObject_GetItem(P_obj, rows_key[which]);
    PyObject *work = rows ? PyObject_GetAttr(est, b_attr[B_UPDATE_COV]) : NULL;
    PyObject *wargs = work ? Py_BuildValue("(OOddd)", gain, rows, ex, ey, ez) : NULL;
    PyObject *entry = wargs ? PyTuple_Pack(2, work, wargs) : NULL;
    PyObject *pending = entry ? PyObject_GetAttr(est, b_attr[B_PENDING]) : NULL;
    PyObject *r = pending ? PyObject_CallMethodOneArg(pending, b_attr[B_APPEND], entry) : NULL;
    Py_DECREF(gain);
    Py_XDECREF(rows);
    Py_XDECREF(work);
    Py_XDECREF(wargs);
    Py_XDECREF(entry);
    Py_XDECREF(pending);
    if (r == NULL)
        return -1;
    Py_DECREF(r);
    return 0;
}

/* The history's corrections as ekf_position holds them while it runs */
typedef struct {
    PyObject *obj;
    double dp[3], dq[4], vel[3];
} hist_t;

/* Ekf._apply(dx, gain, rows, nis, kind) after the gain g of the P in P_obj: the state's
 * correction, the reset, the covariance work's entry (deferred: left to the caller, whose next
 * correction runs it at once, but appended here on an error after the point where the Python
 * appends it), Ekf._refresh, History.shift, the divergence check */
static int apply(PyObject *est, PyObject *empty, hist_t *h, const double *dx, double nis,
                 PyObject *kind, PyObject *P_obj, int which, const double *g, int deferred)
{
    double vwb[3], p[3], v[3], b[3], q[4];
    if (b_doubles(est, B_V_WORLD, vwb, 3) < 0 || b_doubles(est, B_P, p, 3) < 0
        || b_doubles(est, B_V, v, 3) < 0)
        return -1;
    const double np_[3] = {p[0] + dx[0], p[1] + dx[1], p[2] + dx[2]};
    const double nv[3] = {v[0] + dx[3], v[1] + dx[4], v[2] + dx[5]};
    if (b_set_floats(est, B_P, 3, np_) < 0 || b_set_floats(est, B_V, 3, nv) < 0
        || b_doubles(est, B_B, b, 3) < 0)
        return -1;
    const double nb[3] = {b[0] + dx[9], b[1] + dx[10], b[2] + dx[11]};
    const double ex = dx[6], ey = dx[7], ez = dx[8];
    double nq[4];
    if (b_set_floats(est, B_B, 3, nb) < 0 || b_doubles(est, B_Q, q, 4) < 0
        || rotate_by(q, ex, ey, ez, nq) < 0 || b_set_floats(est, B_Q, 4, nq) < 0)
        return -1;
    if (!deferred && append_pending(est, empty, P_obj, which, g, ex, ey, ez) < 0)
        return -1;
    /* Ekf._refresh: rotations.rotation_matrix(q), the world velocity */
    const double w = nq[0], x = nq[1], y = nq[2], z = nq[3];
    const double r[9] = {1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y),
                         2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x),
                         2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)};
    const double vw[3] = {r[0] * nv[0] + r[1] * nv[1] + r[2] * nv[2],
                          r[3] * nv[0] + r[4] * nv[1] + r[5] * nv[2],
                          r[6] * nv[0] + r[7] * nv[1] + r[8] * nv[2]};
    /* History.shift(dx[0:3], vw - v_world_before, (ex, ey, ez)) */
    const double ndp[3] = {h->dp[0] + dx[0], h->dp[1] + dx[1], h->dp[2] + dx[2]};
    double ndq[4];
    if (b_set_floats(est, B_R, 9, r) < 0 || b_set_floats(est, B_V_WORLD, 3, vw) < 0
        || b_set_floats(h->obj, B_DP, 3, ndp) < 0)
        goto late;
    memcpy(h->dp, ndp, sizeof ndp);
    if (rotate_by(h->dq, ex, ey, ez, ndq) < 0 || b_set_floats(h->obj, B_DQ, 4, ndq) < 0)
        goto late;
    memcpy(h->dq, ndq, sizeof ndq);
    const double nvel[3] = {h->vel[0] + (vw[0] - vwb[0]), h->vel[1] + (vw[1] - vwb[1]),
                            h->vel[2] + (vw[2] - vwb[2])};
    if (b_set_floats(h->obj, B_VELOCITY, 3, nvel) < 0)
        goto late;
    memcpy(h->vel, nvel, sizeof nvel);
    if (nis_check(est, kind, nis) < 0)
        goto late;
    return 0;
late:
    if (deferred) {
        PyObject *type, *value, *tb;
        PyErr_Fetch(&type, &value, &tb);
        if (append_pending(est, empty, P_obj, which, g, ex, ey, ez) < 0) {
            Py_XDECREF(type);
            Py_XDECREF(value);
            Py_XDECREF(tb);
            return -1;
        }
        PyErr_Restore(type, value, tb);
    }
    return -1;
}

/* Ekf._position(t_s, pos, quat or NULL) of a filter whose gain and covariance twins match numpy
 * here (empty is numpy.empty); front: ImuEstimator.position's writes (_mocap_pos = pos,
 * position_seen, _mocap_quat = quat) are made first, once the lookup has found the past */
static PyObject *position_update(PyObject *empty, PyObject *est, double t_s, const double *pos,
                                 const double *quat_or_null, int front)
{
    double quat[4];
    const int has_quat = quat_or_null != NULL;
    if (has_quat)
        memcpy(quat, quat_or_null, sizeof quat);
    if (isnan(t_s))
        Py_RETURN_NONE;
    hist_t h = {PyObject_GetAttr(est, b_attr[B_HISTORY])};
    PyObject *entries = NULL, *rate_obj = NULL, *P_obj = NULL, *P2_obj = NULL, *result = NULL;
    Py_buffer pv = {0}, p2v = {0};
    double span, rate[3], hp[3], hq[4];
    past_t past;
    if (h.obj == NULL || (entries = PyObject_GetAttr(h.obj, b_attr[B_ENTRIES])) == NULL
        || (rate_obj = PyObject_GetAttr(h.obj, b_attr[B_RATE])) == NULL
        || b_double(h.obj, B_SPAN, &span) < 0 || b_doubles(h.obj, B_VELOCITY, h.vel, 3) < 0
        || b_doubles(h.obj, B_DP, h.dp, 3) < 0 || b_doubles(h.obj, B_DQ, h.dq, 4) < 0
        || (rate_obj != Py_None && read_doubles(rate_obj, rate, 3, "rate") < 0))
        goto done;
    /* past = self._history.at(t_measured_s); None: the Python's (its refusal) */
    const int found = history_past(entries, t_s, span, h.vel, rate_obj == Py_None ? NULL : rate,
                                   &past);
    if (found <= 0) {
        if (found == 0)
            result = Py_NewRef(Py_None);
        goto done;
    }
    if (history_resolve(&past, h.dp, h.dq, hp, hq) < 0)
        goto done;
    if (front) {
        PyObject *seen = Py_NewRef(Py_True);
        if (b_set_floats(est, B_MOCAP_POS, 3, pos) < 0
            || PyObject_SetAttr(est, b_attr[B_POSITION_SEEN], seen) < 0
            || (has_quat && b_set_floats(est, B_MOCAP_QUAT, 4, quat) < 0)) {
            Py_DECREF(seen);
            goto done;
        }
        Py_DECREF(seen);
    }
    /* self._correct(0, pos - past, self._r_pos, "position"): finish_step first */
    PyObject *pending = PyObject_GetAttr(est, b_attr[B_PENDING]);
    const int due = pending ? PyObject_IsTrue(pending) : -1;
    Py_XDECREF(pending);
    if (due < 0)
        goto done;
    if (due) {
        PyObject *r = PyObject_CallMethodNoArgs(est, b_attr[B_FINISH]);
        if (r == NULL)
            goto done;
        Py_DECREF(r);
    }
    double r_pos, y1[3] = {pos[0] - hp[0], pos[1] - hp[1], pos[2] - hp[2]};
    double g1[36], dx1[12], nis1;
    if ((P_obj = PyObject_GetAttr(est, b_attr[B_COV])) == NULL
        || get_matrix(P_obj, &pv, 12, 12, 0, "P") < 0)
        goto done;
    if (b_double(est, B_R_POS, &r_pos) < 0 || gain3((const double *)pv.buf, 0, y1, r_pos, g1, dx1,
                                                     &nis1) < 0
        || apply(est, empty, &h, dx1, nis1, kind_position, P_obj, 0, g1, has_quat) < 0)
        goto done;
    if (!has_quat) {
        result = Py_NewRef(Py_True);
        goto done;
    }
    /* _, q_then = self._history.at(t_measured_s): the same interpolation, today's corrections */
    double q_then[4], y2[3], r_att, g2[36], dx2[12], nis2;
    if (history_resolve(&past, h.dp, h.dq, hp, q_then) < 0)
        goto late;
    qerror(q_then, quat, y2);
    /* self._correct(6, ...): finish_step runs the position's _update_covariance */
    PyObject *fresh = PyList_New(0);
    if (fresh == NULL)
        goto late;
    const int set = PyObject_SetAttr(est, b_attr[B_PENDING], fresh);
    Py_DECREF(fresh);
    if (set < 0)
        goto late;
    if ((P2_obj = PyObject_CallOneArg(empty, shape_cov)) == NULL
        || get_matrix(P2_obj, &p2v, 12, 12, 1, "P") < 0)
        goto done;
    const double *P1 = (const double *)pv.buf;
    update_cov(P1, g1, P1, dx1[6], dx1[7], dx1[8], (double *)p2v.buf);
    if (PyObject_SetAttr(est, b_attr[B_COV], P2_obj) < 0 || b_double(est, B_R_ATT, &r_att) < 0
        || gain3((const double *)p2v.buf, 6, y2, r_att, g2, dx2, &nis2) < 0
        || apply(est, empty, &h, dx2, nis2, kind_attitude, P2_obj, 1, g2, 0) < 0)
        goto done;
    result = Py_NewRef(Py_True);
    goto done;
late:   /* an error before the attitude's finish_step: the position's work is pending */
    {
        PyObject *type, *value, *tb;
        PyErr_Fetch(&type, &value, &tb);
        if (append_pending(est, empty, P_obj, 0, g1, dx1[6], dx1[7], dx1[8]) < 0) {
            Py_XDECREF(type);
            Py_XDECREF(value);
            Py_XDECREF(tb);
        }
        else
            PyErr_Restore(type, value, tb);
    }
done:
    if (pv.obj != NULL)
        PyBuffer_Release(&pv);
    if (p2v.obj != NULL)
        PyBuffer_Release(&p2v);
    Py_XDECREF(P_obj);
    Py_XDECREF(P2_obj);
    Py_XDECREF(entries);
    Py_XDECREF(rate_obj);
    Py_XDECREF(h.obj);
    return result;
}

/* ekf_position(empty, est, t_measured_s, pos, quat) -> True | None: Ekf._position */
static PyObject *ekf_position(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 5) {
        PyErr_SetString(PyExc_TypeError, "ekf_position(empty, est, t_measured_s, pos, quat)");
        return NULL;
    }
    const double t_s = PyFloat_AsDouble(args[2]);
    if (t_s == -1.0 && PyErr_Occurred())
        return NULL;
    double pos[3], quat[4];
    const int has_quat = args[4] != Py_None;
    if (read_doubles(args[3], pos, 3, "pos") < 0
        || (has_quat && read_doubles(args[4], quat, 4, "quat") < 0))
        return NULL;
    return position_update(args[0], args[1], t_s, pos, has_quat ? quat : NULL, 0);
}

/* ekf_mocap(empty, est, t_measured_s, pos_ned_m, q_ned_frd) -> True | None: ImuEstimator.position
 * of a running Ekf (its checks, frames.ned_to_enu and quat_ned_frd_to_enu_flu) and Ekf._position
 * as ekf_position; a sample it refuses, one before the start and whatever ekf_position hands back
 * are handed back before anything is changed: None, and ImuEstimator.position runs. */
static PyObject *ekf_mocap(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 5) {
        PyErr_SetString(PyExc_TypeError, "ekf_mocap(empty, est, t_measured_s, pos_ned_m, q_ned_frd)");
        return NULL;
    }
    PyObject *est = args[1];
    const double t_s = PyFloat_AsDouble(args[2]);
    if (t_s == -1.0 && PyErr_Occurred())
        return NULL;
    double ned[3], q[4];
    const int has_quat = args[4] != Py_None;
    if (read_doubles(args[3], ned, 3, "pos_ned_m") < 0
        || (has_quat && read_doubles(args[4], q, 4, "q_ned_frd") < 0))
        return NULL;
    if (!(isfinite(ned[0]) && isfinite(ned[1]) && isfinite(ned[2]) && isfinite(t_s)))
        Py_RETURN_NONE;     /* "position not finite": the Python's */
    double quat[4];
    if (has_quat) {
        const double norm2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
        if (!isfinite(norm2) || fabs(norm2 - 1.0) > 1e-3)
            Py_RETURN_NONE;     /* "mocap attitude not a unit quaternion" */
        const double s = sqrt(0.5);     /* frames._HALF_SQRT2 = math.sqrt(0.5) */
        quat[0] = s * (q[0] + q[3]);
        quat[1] = s * (q[1] + q[2]);
        quat[2] = s * (q[1] - q[2]);
        quat[3] = s * (q[0] - q[3]);
    }
    double t_now, dt_imu, max_age, t_start;
    if (b_double(est, B_T_NOW, &t_now) < 0 || b_double(est, B_DT_IMU, &dt_imu) < 0)
        return NULL;
    if (t_s > t_now + dt_imu)
        Py_RETURN_NONE;     /* "position measured after the newest imu sample" */
    PyObject *flag = PyObject_GetAttr(est, b_attr[B_STARTED]);
    const int running = flag ? PyObject_IsTrue(flag) : -1;
    Py_XDECREF(flag);
    if (running <= 0) {     /* before the start: the Python's */
        if (running < 0)
            return NULL;
        Py_RETURN_NONE;
    }
    if (b_double(est, B_MAX_AGE, &max_age) < 0 || b_double(est, B_T_START, &t_start) < 0)
        return NULL;
    if (t_now - t_s > max_age || t_s < t_start)
        Py_RETURN_NONE;     /* "position too old", "... before the estimator started" */
    const double pos[3] = {ned[1], ned[0], -ned[2]};    /* frames.ned_to_enu */
    return position_update(args[0], est, t_s, pos, has_quat ? quat : NULL, 1);
}

static PyMethodDef methods[] = {
    {"decode_state", (PyCFunction)(void (*)(void))decode_state, METH_FASTCALL,
     "decode_state(fields, terms, MeasuredState) -> (MeasuredState, snapshot): hil.decode_state\n"
     "for HIL_STATE_QUATERNION's wire tuple; terms is native.geodetic_to_ned_terms(*home)."},
    {"estimate_snapshot", (PyCFunction)(void (*)(void))estimate_snapshot, METH_FASTCALL,
     "estimate_snapshot(t_us, state, geo) -> tuple: hil.estimate_snapshot of a MeasuredState;\n"
     "geo is native.ned_to_geodetic_terms(*home)."},
    {"ekf_output", (PyCFunction)(void (*)(void))ekf_output, METH_FASTCALL,
     "ekf_output(t_s, tau, q, n, sums, p, v_world, rates, terms, MeasuredState) -> MeasuredState:\n"
     "Ekf._output of the filter's state; terms is native.euler_terms()."},
    {"ekf_imu", (PyCFunction)(void (*)(void))ekf_imu, METH_FASTCALL,
     "ekf_imu(est, t_s, gyro_frd, accel_frd) -> None | bool: ImuEstimator.imu's plain step of a\n"
     "running Ekf (None: nothing done, the Python's; True: Ekf._predict(t_s) is due)."},
    {"ekf_sensor", (PyCFunction)(void (*)(void))ekf_sensor, METH_FASTCALL,
     "ekf_sensor(est, terms, MeasuredState, fields, epoch_us, stamp_s) -> MeasuredState | None:\n"
     "hil.sensor_step of a running Ekf (None: nothing done, the Python's)."},
    {"ekf_gain", (PyCFunction)(void (*)(void))ekf_gain, METH_FASTCALL,
     "ekf_gain(P, i0, innovation, r, gain) -> (dx, nis): Ekf._correct's gain of a 3-state\n"
     "measurement into gain (12 x 3), its correction and normalised innovation."},
    {"ekf_update_covariance", (PyCFunction)(void (*)(void))ekf_update_covariance, METH_FASTCALL,
     "ekf_update_covariance(P, gain, rows, ex, ey, ez, out): Ekf._update_covariance into out."},
    {"ekf_propagate", (PyCFunction)(void (*)(void))ekf_propagate, METH_FASTCALL,
     "ekf_propagate(P, dt, n, r, v, w, g_b, rh, q_sample, q_bias, out): ekf._propagated into out."},
    {"ekf_position", (PyCFunction)(void (*)(void))ekf_position, METH_FASTCALL,
     "ekf_position(empty, est, t_measured_s, pos, quat) -> True | None: Ekf._position of a running\n"
     "Ekf whose update twins match (None: nothing done, the Python's); empty is numpy.empty."},
    {"ekf_mocap", (PyCFunction)(void (*)(void))ekf_mocap, METH_FASTCALL,
     "ekf_mocap(empty, est, t_measured_s, pos_ned_m, q_ned_frd) -> True | None:\n"
     "ImuEstimator.position of a running Ekf with ekf_position's update (None: the Python's)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module_def = {
    PyModuleDef_HEAD_INIT, "autopilot._native",
    "The autopilot's HIL state decoding in C, bit for bit its Python reference.", -1, methods,
};

PyMODINIT_FUNC PyInit__native(void)
{
    PyObject *math = PyImport_ImportModule("math");
    if (math == NULL)
        return NULL;
    for (int i = 0; i < N_ATTRS; i++) {
        attr[i] = PyUnicode_InternFromString(attr_names[i]);
        if (attr[i] == NULL) {
            Py_DECREF(math);
            return NULL;
        }
    }
    for (int i = 0; i < N_B; i++) {
        b_attr[i] = PyUnicode_InternFromString(b_names[i]);
        if (b_attr[i] == NULL) {
            Py_DECREF(math);
            return NULL;
        }
    }
    kind_position = PyUnicode_InternFromString("position");
    kind_attitude = PyUnicode_InternFromString("attitude");
    one = PyLong_FromLong(1);
    shape_gain = Py_BuildValue("(ii)", 12, 3);
    shape_cov = Py_BuildValue("(ii)", 12, 12);
    rows_key[0] = Py_BuildValue("(NN)", PySlice_New(PyLong_FromLong(0), PyLong_FromLong(3), NULL),
                                PySlice_New(NULL, NULL, NULL));
    rows_key[1] = Py_BuildValue("(NN)", PySlice_New(PyLong_FromLong(6), PyLong_FromLong(9), NULL),
                                PySlice_New(NULL, NULL, NULL));
    if (kind_position == NULL || kind_attitude == NULL || one == NULL || shape_gain == NULL
        || shape_cov == NULL || rows_key[0] == NULL || rows_key[1] == NULL) {
        Py_DECREF(math);
        return NULL;
    }
    py_hypot = PyObject_GetAttrString(math, "hypot");
    Py_DECREF(math);
    if (py_hypot == NULL)
        return NULL;
    PyObject *module = PyModule_Create(&module_def);
    if (module != NULL && (PyModule_AddStringConstant(module, "TRANSCRIBES", TRANSCRIBES) < 0
                           || PyModule_AddStringConstant(module, "BUILT_FROM", BUILT_FROM) < 0))
        Py_CLEAR(module);
    return module;
}
