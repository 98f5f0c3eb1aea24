/* The simulator's per-step arithmetic in C: the plant's RK4 step (simulator/plant.py and
 * dynamics.py, eqs 1 to 7; with aerodynamics, aerodynamics.py), the measured state's HIL fields (simulator/sensors.py with the
 * frame and geodetic conversions of dobc_sitl_shared/frames.py) and, on the imu sensing rung,
 * the attitude, specific force and MPU-9250 samples of each step (simulator/sensor_frames.py
 * ImuRung._inertial with simulator/imu.py InertialSensor.sample) and the whole batch of a plain
 * step, those samples with their noise rows drawn and HIL_SENSOR packed and framed
 * (ImuRung._plain_batch; tests/test_sensing_native.py). Each function is a transcription of its
 * Python reference, operation for operation in the same order, so the results are the same to
 * the bit (tests/test_simulator_native.py checks both on random and chained inputs).
 *
 * Why it exists: in the lockstep SITL the simulator's work is on the critical path of every 1 ms
 * exchange, and CPython spends about 8 us on RK4's four derivative calls and 5 us on the state
 * frame (docs/performance.md). The Python code stays the reference, and the fallback where no
 * compiler is at hand; this is not a second model. Built with -ffp-contract=off (no fused
 * multiply-add), -fno-builtin (libm's functions, as CPython calls them, not the compiler's
 * rewrites such as pow(x, 2) -> x * x or sin + cos -> sincos) and without -ffast-math, so every
 * operation rounds as CPython's float operations do.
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
 * `python -m dobc_sitl_shared.twin_digest --write simulator/_native.c` and rebuild (pip install -e .). */
#define TRANSCRIBES \
    "simulator/plant.py Plant.__init__ 59602b5a2f0348d1\n" \
    "simulator/plant.py Plant.prepare 8b707db853e7b23d\n" \
    "simulator/plant.py Plant.step e9a7d11d44f2e79e\n" \
    "simulator/dynamics.py Derivative c3e8d024120bc049\n" \
    "simulator/aerodynamics.py AeroDerivative cceaddf51a3761ff\n" \
    "simulator/sensors.py state_fields 1191876d81d1bba0\n" \
    "dobc_sitl_shared/frames.py euler_enu_flu_to_ned_frd 867b4a48777260c5\n" \
    "dobc_sitl_shared/frames.py euler_to_quat 70fa1500b0543155\n" \
    "dobc_sitl_shared/frames.py enu_to_ned ad4a18642de7efc7\n" \
    "dobc_sitl_shared/frames.py ned_to_geodetic ec4ae70708c9f20c\n" \
    "simulator/sensor_frames.py ImuRung._inertial fdce893839d376e7\n" \
    "simulator/imu.py InertialSensor.sample 2f1d17d43b53aa8f\n" \
    "simulator/imu.py InertialSensor.twin_terms b5a28db18f3d8247\n" \
    "simulator/imu.py InertialSensor.twin_inputs 9fafa5399ebb2533\n" \
    "dobc_sitl_shared/frames.py world_to_body 22add3946bffae5d\n" \
    "dobc_sitl_shared/frames.py flu_to_frd e3ab726d2973e0fa\n" \
    "simulator/sensor_frames.py ImuRung._plain_batch 37f2f930d3fafbde\n" \
    "simulator/sensor_noise.py Normals.next b7f77b9fdf95cd40\n" \
    "dobc_sitl_shared/hil_codec.py FastFrame.__init__ 9d71cba3019828b2\n" \
    "dobc_sitl_shared/hil_codec.py FastFrame.encode ab43fa2253d43c17\n" \
    "dobc_sitl_shared/hil_codec.py FastFrame.frame f375f0a1fd582901\n" \
    "dobc_sitl_shared/hil_codec.py FastFrame.frame_py c9038f6911019a0c\n"

/* The hashes of the referenced files as they were built, set by setup.py when the digests above
 * held then: the start-up check need not parse a file that has not changed since. */
#ifndef BUILT_FROM
#define BUILT_FROM ""
#endif

#define NS 16   /* x y z vx vy vz phi theta psi p q r Omega1..4 (simulator/dynamics.py) */
#define NC 15   /* the constants tuple: simulator/native.py:rk4_constants, the Consts below */
#define NA 9    /* then, with aerodynamics: AeroDerivative.aero_constants, the Aero below */

typedef struct {
    double kf, arm, kappa, m, weight, ix, iy, iz, j, iyz, izx, ixy, k, lo, hi;
} Consts;

typedef struct {
    double kd, kz, kflap, cdx, cdy, cdz, cge, zmin, hr;
} Aero;

/* d(state)/dt, written as dynamics.Derivative.__call__ writes it (same operand order). */
static void derivative(const double *s, const double *cmd, const double *dist, const Consts *c,
                       double *out)
{
    const double vx = s[3], vy = s[4], vz = s[5], phi = s[6], theta = s[7], psi = s[8];
    const double p = s[9], q = s[10], r = s[11];
    const double w1 = s[12], w2 = s[13], w3 = s[14], w4 = s[15];
    const double f1 = c->kf * w1 * w1, f2 = c->kf * w2 * w2;
    const double f3 = c->kf * w3 * w3, f4 = c->kf * w4 * w4;
    /* Eq. (5), with the pitch row's sign corrected (see simulator/rotors.py). */
    const double uz = f1 + f2 + f3 + f4;
    const double uphi = c->arm * (-f1 - f2 + f3 + f4);
    const double utheta = c->arm * (-f1 + f2 + f3 - f4);
    const double upsi = c->kappa * (-f1 + f2 - f3 + f4);
    const double omega_s = w2 + w4 - w1 - w3;
    const double cphi = cos(phi), sphi = sin(phi);
    const double cth = cos(theta), sth = sin(theta);
    const double cpsi = cos(psi), spsi = sin(psi);
    /* Eq. (1): translational dynamics. */
    const double ax = (cpsi * sth * cphi + spsi * sphi) * uz / c->m;
    const double ay = (spsi * sth * cphi - cpsi * sphi) * uz / c->m;
    const double az = (cth * cphi * uz - c->weight + dist[3]) / c->m;
    /* Eq. (2): rotational dynamics with the gyroscopic term J Omega_S. */
    const double pd = (uphi + c->iyz * q * r - c->j * q * omega_s + dist[0]) / c->ix;
    const double qd = (utheta + c->izx * p * r + c->j * p * omega_s + dist[1]) / c->iy;
    const double rd = (upsi + c->ixy * p * q + dist[2]) / c->iz;
    /* Eq. (3): body rates to Euler rates. */
    const double tth = sth / cth;
    out[0] = vx; out[1] = vy; out[2] = vz;
    out[3] = ax; out[4] = ay; out[5] = az;
    out[6] = p + sphi * tth * q + cphi * tth * r;
    out[7] = cphi * q - sphi * r;
    out[8] = (sphi * q + cphi * r) / cth;
    out[9] = pd; out[10] = qd; out[11] = rd;
    /* Eq. (7): first-order rotor lag. */
    out[12] = (cmd[0] - w1) * c->k;
    out[13] = (cmd[1] - w2) * c->k;
    out[14] = (cmd[2] - w3) * c->k;
    out[15] = (cmd[3] - w4) * c->k;
}

/* d(state)/dt with the aerodynamic terms, written as aerodynamics.AeroDerivative.__call__ writes
 * it (same operand order); in: the 4 disturbances, then the wind w_E, w_N, w_U. */
static void derivative_aero(const double *s, const double *cmd, const double *in, const Consts *c,
                            const Aero *a, double *out)
{
    const double arm = c->arm, kd = a->kd, kz = a->kz, zmin = a->zmin, cge = a->cge;
    const double z = s[2], vx = s[3], vy = s[4], vz = s[5], phi = s[6], theta = s[7], psi = s[8];
    const double p = s[9], q = s[10], r = s[11];
    const double w1 = s[12], w2 = s[13], w3 = s[14], w4 = s[15];
    const double cphi = cos(phi), sphi = sin(phi);
    const double cth = cos(theta), sth = sin(theta);
    const double cpsi = cos(psi), spsi = sin(psi);
    /* R, body FLU -> ENU (eq. 4), row by row. */
    const double r00 = cpsi * cth;
    const double r01 = cpsi * sth * sphi - spsi * cphi;
    const double r02 = cpsi * sth * cphi + spsi * sphi;
    const double r10 = spsi * cth;
    const double r11 = spsi * sth * sphi + cpsi * cphi;
    const double r12 = spsi * sth * cphi - cpsi * sphi;
    const double r21 = cth * sphi;
    const double r22 = cth * cphi;
    /* Each hub's height above the ground, clamped. */
    const double zc = z + a->hr;
    const double lx = sth * arm, ly = r21 * arm;
    double z1 = zc - lx - ly, z2 = zc + lx - ly, z3 = zc + lx + ly, z4 = zc - lx + ly;
    z1 = z1 > zmin ? z1 : zmin;
    z2 = z2 > zmin ? z2 : zmin;
    z3 = z3 > zmin ? z3 : zmin;
    z4 = z4 > zmin ? z4 : zmin;
    /* Thrust at each rotor's speed (eq. 5), raised by ground effect. */
    const double g1 = c->kf * w1 * w1, g2 = c->kf * w2 * w2;
    const double g3 = c->kf * w3 * w3, g4 = c->kf * w4 * w4;
    const double f1 = g1 / (1.0 - cge / (z1 * z1));
    const double f2 = g2 / (1.0 - cge / (z2 * z2));
    const double f3 = g3 / (1.0 - cge / (z3 * z3));
    const double f4 = g4 / (1.0 - cge / (z4 * z4));
    /* The body's airspeed in body axes, then at each hub. */
    const double ex = vx - in[4], ey = vy - in[5], ez = vz - in[6];
    const double bx = r00 * ex + r10 * ey - sth * ez;
    const double by = r01 * ex + r11 * ey + r21 * ez;
    const double bz = r02 * ex + r12 * ey + r22 * ez;
    const double ra = r * arm, pa = p * arm, qa = q * arm;
    const double a1x = bx + ra, a1y = by + ra, a1z = bz - pa - qa;
    const double a2x = bx + ra, a2y = by - ra, a2z = bz - pa + qa;
    const double a3x = bx - ra, a3y = by - ra, a3z = bz + pa + qa;
    const double a4x = bx - ra, a4y = by + ra, a4z = bz + pa - qa;
    /* Rotor drag at each hub. */
    const double h1x = -kd * w1 * a1x, h1y = -kd * w1 * a1y, h1z = -kz * w1 * a1z;
    const double h2x = -kd * w2 * a2x, h2y = -kd * w2 * a2y, h2z = -kz * w2 * a2z;
    const double h3x = -kd * w3 * a3x, h3y = -kd * w3 * a3y, h3z = -kz * w3 * a3z;
    const double h4x = -kd * w4 * a4x, h4y = -kd * w4 * a4y, h4z = -kz * w4 * a4z;
    /* Parasitic drag (sqrt is correctly rounded, as math.sqrt). */
    const double speed = sqrt(bx * bx + by * by + bz * bz);
    const double dx = -a->cdx * speed * bx, dy = -a->cdy * speed * by;
    const double dz = -a->cdz * speed * bz;
    /* Forces along body z through eq. (5)'s mixer; the yaw and flapping moments. */
    const double t1 = f1 + h1z, t2 = f2 + h2z, t3 = f3 + h3z, t4 = f4 + h4z;
    const double uz = t1 + t2 + t3 + t4;
    const double uphi = arm * (-t1 - t2 + t3 + t4);
    const double utheta = arm * (-t1 + t2 + t3 - t4);
    const double upsi = c->kappa * (-g1 + g2 - g3 + g4);
    const double mz = arm * (h1x + h1y + h2x - h2y - h3x - h3y - h4x + h4y);
    const double mx = -a->kflap * (w1 * a1y + w2 * a2y + w3 * a3y + w4 * a4y);
    const double my = a->kflap * (w1 * a1x + w2 * a2x + w3 * a3x + w4 * a4x);
    const double fx = h1x + h2x + h3x + h4x + dx;
    const double fy = h1y + h2y + h3y + h4y + dy;
    const double fz = uz + dz;
    const double omega_s = w2 + w4 - w1 - w3;
    /* Eq. (1) with the body force through R; eq. (2) with the aerodynamic moments. */
    const double ax = (r02 * fz + r00 * fx + r01 * fy) / c->m;
    const double ay = (r12 * fz + r10 * fx + r11 * fy) / c->m;
    const double az = (r22 * fz + r21 * fy - sth * fx - c->weight + in[3]) / c->m;
    const double pd = (uphi + mx + c->iyz * q * r - c->j * q * omega_s + in[0]) / c->ix;
    const double qd = (utheta + my + c->izx * p * r + c->j * p * omega_s + in[1]) / c->iy;
    const double rd = (upsi + mz + c->ixy * p * q + in[2]) / c->iz;
    /* Eq. (3): body rates to Euler rates. */
    const double tth = sth / cth;
    out[0] = vx; out[1] = vy; out[2] = vz;
    out[3] = ax; out[4] = ay; out[5] = az;
    out[6] = p + sphi * tth * q + cphi * tth * r;
    out[7] = cphi * q - sphi * r;
    out[8] = (sphi * q + cphi * r) / cth;
    out[9] = pd; out[10] = qd; out[11] = rd;
    /* Eq. (7): first-order rotor lag. */
    out[12] = (cmd[0] - w1) * c->k;
    out[13] = (cmd[1] - w2) * c->k;
    out[14] = (cmd[2] - w3) * c->k;
    out[15] = (cmd[3] - w4) * c->k;
}

static double clamp(double x, double lo, double hi)
{
    return x < lo ? lo : x > hi ? hi : x;
}

/* plant.Plant.step's RK4 with Derivative (aero == 0) or AeroDerivative (aero == 1). */
static PyObject *rk4(PyObject *const *args, Py_ssize_t nargs, int aero)
{
    double s[NS], raw[4], cmd[4], dist[7], cv[NC + NA];
    double k1[NS], k2[NS], k3[NS], k4[NS], y[NS];
    const Py_ssize_t n_in = aero ? 7 : 4, n_const = aero ? NC + NA : NC;
    if (nargs != 5) {
        PyErr_SetString(PyExc_TypeError, aero ? "rk4_aero_step(state, omega_cmd, dist, constants, h)"
                                              : "rk4_step(state, omega_cmd, dist, constants, h)");
        return NULL;
    }
    if (read_doubles(args[0], s, NS, "state") < 0 || read_doubles(args[1], raw, 4, "omega_cmd") < 0
        || read_doubles(args[2], dist, n_in, "dist") < 0
        || read_doubles(args[3], cv, n_const, "constants") < 0)
        return NULL;
    const double h = PyFloat_AsDouble(args[4]);
    if (h == -1.0 && PyErr_Occurred())
        return NULL;
    const Consts c = {cv[0], cv[1], cv[2], cv[3], cv[4], cv[5], cv[6], cv[7], cv[8], cv[9],
                      cv[10], cv[11], cv[12], cv[13], cv[14]};
    const double *av = cv + NC;
    const Aero a = {av[0], av[1], av[2], av[3], av[4], av[5], av[6], av[7], av[8]};
    for (int i = 0; i < 4; i++)
        cmd[i] = clamp(raw[i], c.lo, c.hi);
    /* Stage j + 1 is the derivative at s + c_j k_j (c = h/2, h/2, h). Each stage's angles go
     * through sin and cos: an infinite one raises there in Python. */
    const double c_stage[3] = {0.5 * h, 0.5 * h, h};
    double *k[4] = {k1, k2, k3, k4};
    const double *at = s;
    for (int j = 0; j < 4; j++) {
        if (isinf(at[6]) || isinf(at[7]) || isinf(at[8]))
            return math_domain_error();
        if (aero)
            derivative_aero(at, cmd, dist, &c, &a, k[j]);
        else
            derivative(at, cmd, dist, &c, k[j]);
        if (j == 3)
            break;
        for (int i = 0; i < NS; i++)
            y[i] = s[i] + c_stage[j] * k[j][i];
        at = y;
    }
    const double h6 = h / 6.0;
    PyObject *result = PyList_New(NS);
    if (result == NULL)
        return NULL;
    for (int i = 0; i < NS; i++) {
        PyObject *v = PyFloat_FromDouble(s[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]));
        if (v == NULL) {
            Py_DECREF(result);
            return NULL;
        }
        PyList_SET_ITEM(result, i, v);
    }
    return result;
}

/* rk4_step(state, omega_cmd, dist, constants, h) -> new state list: plant.Plant.step's RK4. */
static PyObject *rk4_step(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    return rk4(args, nargs, 0);
}

/* rk4_aero_step(state, omega_cmd, dist, constants, h): the same with aerodynamics. */
static PyObject *rk4_aero_step(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    return rk4(args, nargs, 1);
}

/* -- the state frame's fields (simulator/sensors.py:state_fields) ------------------------------ */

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

/* sensors._i16(value): rounded, clamped to +-32767; NaN and infinities raise, as round() does. */
static PyObject *py_i16(double value)
{
    const double r = py_round_double(value);
    if (!isfinite(r))
        return PyLong_FromDouble(r);   /* NaN: ValueError, infinity: OverflowError */
    return PyLong_FromLong(r < -32767.0 ? -32767 : r > 32767.0 ? 32767 : (long)r);
}

#define NG 20   /* the geo tuple: simulator/native.py:ned_to_geodetic_terms */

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

/* state_fields(time_usec, state, noise, thrust_n, mass_kg, g, geo) -> the 19 HIL_STATE_QUATERNION
 * fields of sensors.state_fields, in wire order. geo: native.ned_to_geodetic_terms(*home). */
static PyObject *state_fields(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    double s[NS], n[6], geo[NG];
    if (nargs != 7) {
        PyErr_SetString(PyExc_TypeError,
                        "state_fields(time_usec, state, noise, thrust_n, mass_kg, g, geo)");
        return NULL;
    }
    if (read_doubles(args[1], s, NS, "state") < 0 || read_doubles(args[2], n, 6, "noise") < 0
        || read_doubles(args[6], geo, NG, "geo") < 0)
        return NULL;
    const double thrust = PyFloat_AsDouble(args[3]), mass = PyFloat_AsDouble(args[4]);
    const double g = PyFloat_AsDouble(args[5]);
    if (PyErr_Occurred())
        return NULL;
    const double half_pi = geo[16], two_pi = geo[17], pi = geo[19];

    /* frames.euler_enu_flu_to_ned_frd, then frames.euler_to_quat */
    const double roll = s[6], pitch = -s[7], yaw = py_mod(half_pi - s[8] + pi, two_pi) - pi;
    if (isinf(roll) || isinf(pitch) || isinf(yaw))
        return math_domain_error();   /* math.cos(inf) */
    const double cr = cos(0.5 * roll), sr = sin(0.5 * roll);
    const double cp = cos(0.5 * pitch), sp = sin(0.5 * pitch);
    const double cy = cos(0.5 * yaw), sy = sin(0.5 * yaw);
    const double qw = cr * cp * cy + sr * sp * sy, qx = sr * cp * cy - cr * sp * sy;
    const double qy = cr * sp * cy + sr * cp * sy, qz = cr * cp * sy - sr * sp * cy;
    /* frames.enu_to_ned of the noisy position, then frames.ned_to_geodetic */
    const double north = s[1] + n[1], east = s[0] + n[0], down = -(s[2] + n[2]);
    double lat, lon, alt;
    if (ned_to_geodetic(north, east, down, geo, &lat, &lon, &alt) < 0)
        return NULL;
    /* frames.enu_to_ned of the noisy velocity; the accelerometer; the ground speed */
    const double vn = s[4] + n[4], ve = s[3] + n[3], vd = -(s[5] + n[5]);
    const double weight = mass * g;
    const int on_ground = s[2] <= 0.0 && thrust < weight;
    if (!on_ground && weight == 0.0) {
        PyErr_SetString(PyExc_ZeroDivisionError, "float division by zero");
        return NULL;
    }
    const double zacc = on_ground ? -1000.0 : -1000.0 * thrust / weight;
    /* The items in the order Python evaluates them (the ground speed first), stopping at the
     * first failure as Python does, so the exception is the reference's. */
    double speed_r = py_round_double(100.0 * sqrt(vn * vn + ve * ve + vd * vd));
    if (isfinite(speed_r) && speed_r > 65535.0)
        speed_r = 65535.0;                                  /* min(65535, round(...)) */
    PyObject *fields = PyTuple_New(19);
    if (fields == NULL)
        return NULL;
    PyObject *speed = PyLong_FromDouble(speed_r);   /* NaN: ValueError, inf: OverflowError */
    if (speed == NULL)
        goto fail;
    Py_INCREF(speed);
    PyTuple_SET_ITEM(fields, 14, speed);
    PyTuple_SET_ITEM(fields, 15, speed);
    Py_INCREF(args[0]);
    PyTuple_SET_ITEM(fields, 0, args[0]);
    const double floats[7] = {qw, qx, qy, qz, s[9], -s[10], -s[11]};
    for (int i = 0; i < 7; i++) {
        PyObject *f = PyFloat_FromDouble(floats[i]);
        if (f == NULL)
            goto fail;
        PyTuple_SET_ITEM(fields, 1 + i, f);
    }
    const double ints[3] = {lat * 1e7, lon * 1e7, alt * 1000.0};
    for (int i = 0; i < 3; i++) {
        PyObject *v = PyLong_FromDouble(py_round_double(ints[i]));
        if (v == NULL)
            goto fail;
        PyTuple_SET_ITEM(fields, 8 + i, v);
    }
    const double shorts[4] = {vn * 100.0, ve * 100.0, vd * 100.0, zacc};
    const int at[4] = {11, 12, 13, 18};
    for (int i = 0; i < 4; i++) {
        PyObject *v = py_i16(shorts[i]);
        if (v == NULL)
            goto fail;
        PyTuple_SET_ITEM(fields, at[i], v);
    }
    for (int i = 16; i < 18; i++) {
        PyObject *zero = PyLong_FromLong(0);
        if (zero == NULL)
            goto fail;
        PyTuple_SET_ITEM(fields, i, zero);
    }
    return fields;
fail:
    Py_DECREF(fields);   /* a tuple's unset items are NULL: dealloc skips them */
    return NULL;
}

/* ned_to_geodetic(north, east, down, geo) -> (lat_deg, lon_deg, alt_m), for the tests. */
static PyObject *py_ned_to_geodetic(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    double ned[3], geo[NG], lat, lon, alt;
    if (nargs != 4) {
        PyErr_SetString(PyExc_TypeError, "ned_to_geodetic(north, east, down, geo)");
        return NULL;
    }
    for (int i = 0; i < 3; i++) {
        ned[i] = PyFloat_AsDouble(args[i]);
        if (ned[i] == -1.0 && PyErr_Occurred())
            return NULL;
    }
    if (read_doubles(args[3], geo, NG, "geo") < 0
        || ned_to_geodetic(ned[0], ned[1], ned[2], geo, &lat, &lon, &alt) < 0)
        return NULL;
    return Py_BuildValue("(ddd)", lat, lon, alt);
}

/* -- the imu rung's attitude and inertial samples (simulator/sensor_frames.py ImuRung._inertial
 * with simulator/imu.py InertialSensor.sample) ------------------------------------------------ */

#define NT 4    /* terms: g, pi / 2, 2 pi, pi (sensor_frames.ImuRung's, from frames' constants) */
#define NI 10   /* an inertial sensor's terms: imu.InertialSensor.twin_terms, the Inertial below */

typedef struct {
    double white, walk, b0, b1, b2, a1, a2, lsb, lo, hi;
} Inertial;

/* A float item of a list (the sensor's own bias and low-pass lists: lists by construction). */
static int list_double(PyObject *list, Py_ssize_t i, double *out)
{
    if (!PyList_Check(list) || PyList_GET_SIZE(list) <= i) {
        PyErr_SetString(PyExc_TypeError, "an inertial sensor's bias and low-pass states are lists");
        return -1;
    }
    *out = PyFloat_AsDouble(PyList_GET_ITEM(list, i));
    return (*out == -1.0 && PyErr_Occurred()) ? -1 : 0;
}

static int list_set(PyObject *list, Py_ssize_t i, double v)
{
    PyObject *f = PyFloat_FromDouble(v);
    return f == NULL ? -1 : PyList_SetItem(list, i, f);   /* steals f, releases the old item */
}

/* InertialSensor.sample(x, y, z) after its first sample: w is the step's row of six normals;
 * bias (3 floats) and states (3 lists [z1, z2]) are updated in place, in Python's order. */
static int inertial_sample(const double *in, const double *w, PyObject *bias, PyObject *states,
                           const Inertial *t, double *out)
{
    double b[3], u[3];
    for (int i = 0; i < 3; i++)
        if (list_double(bias, i, &b[i]) < 0)
            return -1;
    for (int i = 0; i < 3; i++)
        u[i] = in[i] + b[i] + t->white * w[i];
    if (!PyList_Check(states) || PyList_GET_SIZE(states) != 3) {
        PyErr_SetString(PyExc_TypeError, "an inertial sensor's low-pass states: 3 lists");
        return -1;
    }
    for (int i = 0; i < 3; i++) {
        PyObject *state = PyList_GET_ITEM(states, i);
        double z1, z2;
        if (list_double(state, 0, &z1) < 0 || list_double(state, 1, &z2) < 0)
            return -1;
        const double y = t->b0 * u[i] + z1;
        if (list_set(state, 0, t->b1 * u[i] - t->a1 * y + z2) < 0
            || list_set(state, 1, t->b2 * u[i] - t->a2 * y) < 0)
            return -1;
        /* round() gives an int, which has no -0: the + 0.0 makes a -0.0 code +0.0 */
        const double code = py_round_double(y / t->lsb) + 0.0;
        if (!isfinite(code)) {   /* round(): NaN is a ValueError, an infinity an OverflowError */
            Py_XDECREF(PyLong_FromDouble(code));
            return -1;
        }
        out[i] = (code < t->lo ? t->lo : code > t->hi ? t->hi : code) * t->lsb;
    }
    for (int i = 0; i < 3; i++)
        if (list_set(bias, i, b[i] + t->walk * w[3 + i]) < 0)
            return -1;
    return 0;
}

/* ImuRung._inertial without an impulse, from its unpacked floats: the attitude and the two
 * samples into all[13]. The rows of normals come from next_row (the accelerometer's drawn, its
 * sample taken, then the gyroscope's, as in Python), or, given, from w. */
typedef struct {
    const double *s, *dist, *cv, *terms;
    int aero;
    const Inertial *t;            /* accelerometer, gyroscope */
    PyObject *bias[2], *states[2];
    PyObject *sensor[2];          /* the InertialSensors, to draw each row from; or NULL: w */
    double w[2][6];
} InertialCall;

static int next_row(PyObject *sensor, double *w);

static int inertial_core(InertialCall *a, double *all)
{
    const double *s = a->s, *cv = a->cv;
    double d[NS], f[3], out[6];
    const double g = a->terms[0], half_pi = a->terms[1], two_pi = a->terms[2], pi = a->terms[3];
    const Consts c = {cv[0], cv[1], cv[2], cv[3], cv[4], cv[5], cv[6], cv[7], cv[8], cv[9],
                      cv[10], cv[11], cv[12], cv[13], cv[14]};
    const double *av = cv + NC;
    const Aero ae = {av[0], av[1], av[2], av[3], av[4], av[5], av[6], av[7], av[8]};

    /* frames.euler_enu_flu_to_ned_frd, then frames.euler_to_quat */
    const double roll = s[6], pitch = -s[7], yaw = py_mod(half_pi - s[8] + pi, two_pi) - pi;
    if (isinf(roll) || isinf(pitch) || isinf(yaw)) {
        math_domain_error();   /* math.cos(inf) */
        return -1;
    }
    const double cr = cos(0.5 * roll), sr = sin(0.5 * roll);
    const double cp = cos(0.5 * pitch), sp = sin(0.5 * pitch);
    const double cy = cos(0.5 * yaw), sy = sin(0.5 * yaw);
    const double qw = cr * cp * cy + sr * sp * sy, qx = sr * cp * cy - cr * sp * sy;
    const double qy = cr * sp * cy + sr * cp * sy, qz = cr * cp * sy - sr * sp * cy;
    /* The plant's derivative at the state, the rotor command equal to the speeds. */
    if (isinf(s[6]) || isinf(s[7]) || isinf(s[8])) {
        math_domain_error();
        return -1;
    }
    if (a->aero)
        derivative_aero(s, s + 12, a->dist, &c, &ae, d);
    else
        derivative(s, s + 12, a->dist, &c, d);
    if (s[2] <= 0.0 && d[5] <= 0.0) {
        f[0] = 0.0; f[1] = 0.0; f[2] = -g;
    }
    else {
        /* frames.enu_to_ned(d[3], d[4], d[5] + g), then frames.world_to_body */
        const double vx = d[4], vy = d[3], vz = -(d[5] + g);
        const double xx = qx * qx, yy = qy * qy, zz = qz * qz;
        const double xy = qx * qy, xz = qx * qz, yz = qy * qz;
        const double wx = qw * qx, wy = qw * qy, wz = qw * qz;
        f[0] = (1.0 - 2.0 * (yy + zz)) * vx + 2.0 * (xy + wz) * vy + 2.0 * (xz - wy) * vz;
        f[1] = 2.0 * (xy - wz) * vx + (1.0 - 2.0 * (xx + zz)) * vy + 2.0 * (yz + wx) * vz;
        f[2] = 2.0 * (xz + wy) * vx + 2.0 * (yz - wx) * vy + (1.0 - 2.0 * (xx + yy)) * vz;
    }
    /* frames.flu_to_frd of the body rates */
    const double rates[3] = {s[9], -s[10], -s[11]};
    const double *in[2] = {f, rates};
    for (int j = 0; j < 2; j++) {
        if (a->sensor[j] != NULL && next_row(a->sensor[j], a->w[j]) < 0)
            return -1;
        if (inertial_sample(in[j], a->w[j], a->bias[j], a->states[j], &a->t[j], out + 3 * j) < 0)
            return -1;
    }
    const double v[13] = {roll, pitch, yaw, qw, qx, qy, qz,
                          out[0], out[1], out[2], out[3], out[4], out[5]};
    memcpy(all, v, sizeof v);
    return 0;
}

static PyObject *float_tuple(const double *v, Py_ssize_t n)
{
    PyObject *result = PyTuple_New(n);
    if (result == NULL)
        return NULL;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *f = PyFloat_FromDouble(v[i]);
        if (f == NULL) {
            Py_DECREF(result);
            return NULL;
        }
        PyTuple_SET_ITEM(result, i, f);
    }
    return result;
}

/* inertial_fields(state, inputs, constants, terms, accel_bias, accel_states, accel_w, accel_terms,
 * gyro_bias, gyro_states, gyro_w, gyro_terms) -> ImuRung._inertial's 13 floats. */
static PyObject *inertial_fields(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    double s[NS], dist[7], cv[NC + NA], terms[NT], ti[2][NI], all[13];
    if (nargs != 12) {
        PyErr_SetString(PyExc_TypeError,
                        "inertial_fields(state, inputs, constants, terms, accel_bias, "
                        "accel_states, accel_w, accel_terms, gyro_bias, gyro_states, gyro_w, "
                        "gyro_terms)");
        return NULL;
    }
    const Py_ssize_t n_const = PySequence_Size(args[2]);
    if (n_const < 0)
        return NULL;
    InertialCall a = {s, dist, cv, terms, n_const == NC + NA, NULL,
                      {args[4], args[8]}, {args[5], args[9]}, {NULL, NULL}, {{0.0}}};
    if (read_doubles(args[0], s, NS, "state") < 0
        || read_doubles(args[1], dist, a.aero ? 7 : 4, "inputs") < 0
        || read_doubles(args[2], cv, a.aero ? NC + NA : NC, "constants") < 0
        || read_doubles(args[3], terms, NT, "terms") < 0
        || read_doubles(args[6], a.w[0], 6, "accel_w") < 0
        || read_doubles(args[7], ti[0], NI, "accel_terms") < 0
        || read_doubles(args[10], a.w[1], 6, "gyro_w") < 0
        || read_doubles(args[11], ti[1], NI, "gyro_terms") < 0)
        return NULL;
    Inertial t[2];
    for (int j = 0; j < 2; j++)
        t[j] = (Inertial){ti[j][0], ti[j][1], ti[j][2], ti[j][3], ti[j][4], ti[j][5], ti[j][6],
                          ti[j][7], ti[j][8], ti[j][9]};
    a.t = t;
    if (inertial_core(&a, all) < 0)
        return NULL;
    return float_tuple(all, 13);
}

/* -- the imu rung's plain step in one call (simulator/sensor_frames.py ImuRung._plain_batch:
 * _inertial, the held magnetometer and barometer samples, HIL_SENSOR packed and framed as
 * dobc_sitl_shared/hil_codec.py FastFrame.encode and FastFrame.frame_py do it) -------------- */

static PyObject *str_normals, *str_flat, *str_width, *str_i, *str_next, *str_bias, *str_states;
static PyObject *str_field, *str_pressure, *str_alt, *str_temperature, *str_seq;

/* sensor_noise.Normals.next() of an InertialSensor's _normals: the six floats at _i of its
 * flat block and _i + 6, or at the block's end (or anything else) the method itself, which
 * draws the next block. */
static int next_row(PyObject *sensor, double *w)
{
    PyObject *normals = PyObject_GetAttr(sensor, str_normals);
    if (normals == NULL)
        return -1;
    PyObject *row = NULL, *index = NULL, *width = NULL, *flat = PyObject_GetAttr(normals, str_flat);
    if (flat == NULL || (index = PyObject_GetAttr(normals, str_i)) == NULL
        || (width = PyObject_GetAttr(normals, str_width)) == NULL)
        goto fail;
    const Py_ssize_t i = PyLong_CheckExact(index) ? PyLong_AsSsize_t(index) : -1;
    if (i == -1 && PyErr_Occurred())
        goto fail;
    const long n = PyLong_CheckExact(width) ? PyLong_AsLong(width) : -1;
    if (n == -1 && PyErr_Occurred())
        goto fail;
    if (n == 6 && PyList_CheckExact(flat) && i >= 0 && i <= PyList_GET_SIZE(flat) - 6) {
        for (int j = 0; j < 6; j++) {
            w[j] = PyFloat_AsDouble(PyList_GET_ITEM(flat, i + j));
            if (w[j] == -1.0 && PyErr_Occurred())
                goto fail;
        }
        PyObject *next = PyLong_FromSsize_t(i + 6);
        if (next == NULL || PyObject_SetAttr(normals, str_i, next) < 0) {
            Py_XDECREF(next);
            goto fail;
        }
        Py_DECREF(next);
        Py_DECREF(normals);
        Py_DECREF(flat);
        Py_DECREF(index);
        Py_DECREF(width);
        return 0;
    }
    row = PyObject_CallMethodNoArgs(normals, str_next);
fail:
    Py_DECREF(normals);
    Py_XDECREF(flat);
    Py_XDECREF(index);
    Py_XDECREF(width);
    if (row == NULL)
        return -1;
    const int r = read_doubles(row, w, 6, "a row of normals");
    Py_DECREF(row);
    return r;
}

/* A float attribute, as struct's 'f' takes it. */
static int attr_double(PyObject *obj, PyObject *name, double *out)
{
    PyObject *v = PyObject_GetAttr(obj, name);
    if (v == NULL)
        return -1;
    *out = PyFloat_AsDouble(v);
    Py_DECREF(v);
    return (*out == -1.0 && PyErr_Occurred()) ? -1 : 0;
}

static int int_arg(PyObject *obj, long lo, long hi, const char *what, long *out)
{
    *out = PyLong_AsLong(obj);
    if (*out == -1 && PyErr_Occurred())
        return -1;
    if (*out < lo || *out > hi) {
        PyErr_Format(PyExc_ValueError, "%s must be %ld..%ld, got %ld", what, lo, hi, *out);
        return -1;
    }
    return 0;
}

/* CRC-16/MCRF4XX (MAVLink's X.25 checksum), as fastcrc.crc16.mcrf4xx computes it. A byte's step
 * of dobc_sitl_shared/_framing.c's crc_x25, crc' = (crc >> 8) ^ g((byte ^ crc) & 0xFF), through a
 * table of g filled at import from that bitwise step (the same function, so the same sums). */
static unsigned int crc_table[256];

static unsigned int crc_byte(unsigned int byte, unsigned int crc)   /* _framing.c's step */
{
    unsigned int tmp = (byte ^ (crc & 0xFF)) & 0xFF;
    tmp = (tmp ^ (tmp << 4)) & 0xFF;
    return ((crc >> 8) ^ (tmp << 8) ^ (tmp << 3) ^ (tmp >> 4)) & 0xFFFF;
}

static unsigned int crc_x25(const unsigned char *p, Py_ssize_t n, unsigned int crc)
{
    for (Py_ssize_t i = 0; i < n; i++)
        crc = (crc >> 8) ^ crc_table[(p[i] ^ crc) & 0xFF];
    return crc;
}

/* crc_x25(data, crc) -> int: the checksum of the table above, for the tests. */
static PyObject *py_crc_x25(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 2 || !PyBytes_Check(args[0])) {
        PyErr_SetString(PyExc_TypeError, "crc_x25(data: bytes, crc)");
        return NULL;
    }
    long crc;
    if (int_arg(args[1], 0, 0xFFFF, "crc", &crc) < 0)
        return NULL;
    return PyLong_FromUnsignedLong(crc_x25((const unsigned char *)PyBytes_AS_STRING(args[0]),
                                           PyBytes_GET_SIZE(args[0]), (unsigned int)crc));
}

#define SENSOR_PAYLOAD 65   /* HIL_SENSOR's '<QfffffffffffffIB' */
#define NB (NT + 2 * NI)    /* the packed floats after the plant's constants */

/* imu_batch(packed, accel, gyro, magnetometer, barometer, codec, sysid, compid, msgid,
 * crc_extra, time_usec, state, inputs, state_frame) -> bytes or None: ImuRung._plain_batch.
 * packed: the doubles of ImuRung._twin_terms, flat (constants, terms, accel's, gyro's). None,
 * having read but changed nothing, before the sensors' first sample (a low-pass not primed)
 * or for arguments not of the bridge's types (the Python then runs, and raises its errors). */
static PyObject *imu_batch(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    double s[NS], dist[7], cv[NC + NA + NB], all[13], held[7];
    long ids[4];
    if (nargs != 14 || !PyBytes_Check(args[0])) {
        PyErr_SetString(PyExc_TypeError,
                        "imu_batch(packed: bytes, accel, gyro, magnetometer, barometer, codec, "
                        "sysid, compid, msgid, crc_extra, time_usec, state, inputs, state_frame)");
        return NULL;
    }
    const Py_ssize_t packed = PyBytes_GET_SIZE(args[0]);
    const int aero = packed == (Py_ssize_t)sizeof(double) * (NC + NA + NB);
    if (!aero && packed != (Py_ssize_t)sizeof(double) * (NC + NB)) {
        PyErr_SetString(PyExc_ValueError, "imu_batch: packed holds the constants and terms");
        return NULL;
    }
    memcpy(cv, PyBytes_AS_STRING(args[0]), packed);
    if (int_arg(args[6], 0, 255, "sysid", &ids[0]) < 0
        || int_arg(args[7], 0, 255, "compid", &ids[1]) < 0
        || int_arg(args[8], 0, 0xFFFFFF, "msgid", &ids[2]) < 0
        || int_arg(args[9], 0, 255, "crc_extra", &ids[3]) < 0)
        return NULL;
    PyObject *time_usec = args[10], *state_frame = args[13];
    if (!PyLong_CheckExact(time_usec) || !PyBytes_CheckExact(state_frame))
        Py_RETURN_NONE;
    const unsigned long long t_us = PyLong_AsUnsignedLongLong(time_usec);
    if (t_us == (unsigned long long)-1 && PyErr_Occurred()) {   /* negative or over 64 bits */
        PyErr_Clear();
        Py_RETURN_NONE;
    }
    if (!PyList_CheckExact(args[11]) || !PyTuple_CheckExact(args[12])
        || read_doubles(args[11], s, NS, "state") < 0
        || read_doubles(args[12], dist, aero ? 7 : 4, "inputs") < 0) {
        PyErr_Clear();
        Py_RETURN_NONE;
    }
    const double *terms = cv + (aero ? NC + NA : NC), *ti = terms + NT;
    const Inertial t[2] = {
        {ti[0], ti[1], ti[2], ti[3], ti[4], ti[5], ti[6], ti[7], ti[8], ti[9]},
        {ti[10], ti[11], ti[12], ti[13], ti[14], ti[15], ti[16], ti[17], ti[18], ti[19]}};
    InertialCall a = {s, dist, cv, terms, aero, t, {NULL, NULL}, {NULL, NULL},
                      {args[1], args[2]}, {{0.0}}};
    PyObject *result = NULL;
    for (int j = 0; j < 2; j++) {
        a.bias[j] = PyObject_GetAttr(a.sensor[j], str_bias);
        a.states[j] = a.bias[j] == NULL ? NULL : PyObject_GetAttr(a.sensor[j], str_states);
        if (a.states[j] == NULL)
            goto done;
    }
    if (a.states[0] == Py_None || a.states[1] == Py_None) {   /* primed in Python */
        result = Py_NewRef(Py_None);
        goto done;
    }
    if (inertial_core(&a, all) < 0)
        goto done;
    /* mx, my, mz = magnetometer.field_gauss; the barometer's latest sample */
    PyObject *field = PyObject_GetAttr(args[3], str_field);
    if (field == NULL)
        goto done;
    const int bad = read_doubles(field, held, 3, "field_gauss");
    Py_DECREF(field);
    if (bad < 0 || attr_double(args[4], str_pressure, &held[3]) < 0
        || attr_double(args[4], str_alt, &held[5]) < 0
        || attr_double(args[4], str_temperature, &held[6]) < 0)
        goto done;
    held[4] = 0.0;
    /* FastFrame.encode: the payload in wire order ... */
    unsigned char payload[SENSOR_PAYLOAD];
    for (int i = 0; i < 8; i++)
        payload[i] = (unsigned char)(t_us >> (8 * i));
    const double floats[13] = {all[7], all[8], all[9], all[10], all[11], all[12],
                               held[0], held[1], held[2], held[3], held[4], held[5], held[6]};
    for (int i = 0; i < 13; i++)
        if (PyFloat_Pack4(floats[i], (char *)payload + 8 + 4 * i, 1) < 0)
            goto done;   /* OverflowError, as struct's 'f' */
    const unsigned long updated = 0x3F;   /* FIELDS_ACCEL | FIELDS_GYRO */
    for (int i = 0; i < 4; i++)
        payload[60 + i] = (unsigned char)(updated >> (8 * i));
    payload[64] = 0;   /* id */
    /* ... and FastFrame.frame: the codec's sequence number, then frame_py's bytes */
    PyObject *seq_obj = PyObject_GetAttr(args[5], str_seq);
    if (seq_obj == NULL)
        goto done;
    long seq = PyLong_AsLong(seq_obj);
    Py_DECREF(seq_obj);
    if (seq == -1 && PyErr_Occurred())
        goto done;
    PyObject *next_seq = PyLong_FromLong((seq + 1) & 0xFF);
    if (next_seq == NULL)
        goto done;
    const int set = PyObject_SetAttr(args[5], str_seq, next_seq);
    Py_DECREF(next_seq);
    if (set < 0)
        goto done;
    if (seq < 0 || seq > 255) {
        PyErr_Format(PyExc_ValueError, "seq must be 0..255, got %ld", seq);
        goto done;
    }
    Py_ssize_t plen = SENSOR_PAYLOAD;
    while (plen > 0 && payload[plen - 1] == 0)
        plen--;
    const int empty = plen == 0;
    if (empty)
        plen = 1;
    const Py_ssize_t head = PyBytes_GET_SIZE(state_frame);
    result = PyBytes_FromStringAndSize(NULL, head + plen + 12);
    if (result == NULL)
        goto done;
    unsigned char *out = (unsigned char *)PyBytes_AS_STRING(result);
    memcpy(out, PyBytes_AS_STRING(state_frame), head);
    unsigned char *f = out + head;
    f[0] = 0xFD;
    f[1] = (unsigned char)plen;
    f[2] = 0;
    f[3] = 0;
    f[4] = (unsigned char)seq;
    f[5] = (unsigned char)ids[0];
    f[6] = (unsigned char)ids[1];
    f[7] = ids[2] & 0xFF;
    f[8] = (ids[2] >> 8) & 0xFF;
    f[9] = (ids[2] >> 16) & 0xFF;
    if (empty)
        f[10] = 0;
    else
        memcpy(f + 10, payload, plen);
    const unsigned char extra = (unsigned char)ids[3];
    unsigned int crc = crc_x25(f + 1, 9 + plen, 0xFFFF);
    crc = crc_x25(&extra, 1, crc);
    f[10 + plen] = crc & 0xFF;
    f[11 + plen] = crc >> 8;
done:
    for (int j = 0; j < 2; j++) {
        Py_XDECREF(a.bias[j]);
        Py_XDECREF(a.states[j]);
    }
    return result;
}

static PyMethodDef methods[] = {
    {"rk4_step", (PyCFunction)(void (*)(void))rk4_step, METH_FASTCALL,
     "rk4_step(state, omega_cmd, dist, constants, h) -> list: one RK4 step of eqs (1) to (7).\n\n"
     "constants: simulator.native.rk4_constants(vehicle), Derivative's constants and the\n"
     "command clamp. Ground contact is left to the caller, as in plant.Plant.step."},
    {"rk4_aero_step", (PyCFunction)(void (*)(void))rk4_aero_step, METH_FASTCALL,
     "rk4_aero_step(state, omega_cmd, dist, constants, h) -> list: rk4_step with the\n"
     "aerodynamic terms (aerodynamics.AeroDerivative); dist: 4 disturbances and the wind\n"
     "(w_E, w_N, w_U); constants: rk4_constants(vehicle) + AeroDerivative.aero_constants."},
    {"state_fields", (PyCFunction)(void (*)(void))state_fields, METH_FASTCALL,
     "state_fields(time_usec, state, noise, thrust_n, mass_kg, g, geo) -> tuple: the\n"
     "HIL_STATE_QUATERNION fields of sensors.state_fields; geo is\n"
     "simulator.native.ned_to_geodetic_terms(*home)."},
    {"ned_to_geodetic", (PyCFunction)(void (*)(void))py_ned_to_geodetic, METH_FASTCALL,
     "ned_to_geodetic(north, east, down, geo) -> (lat_deg, lon_deg, alt_m): the conversion\n"
     "state_fields uses (frames.ned_to_geodetic's twin), exposed for the tests."},
    {"inertial_fields", (PyCFunction)(void (*)(void))inertial_fields, METH_FASTCALL,
     "inertial_fields(state, inputs, constants, terms, accel_bias, accel_states, accel_w,\n"
     "accel_terms, gyro_bias, gyro_states, gyro_w, gyro_terms) -> tuple: the imu rung's\n"
     "attitude and inertial samples (sensor_frames.ImuRung._inertial); the bias and low-pass\n"
     "lists are updated in place as InertialSensor.sample updates them."},
    {"imu_batch", (PyCFunction)(void (*)(void))imu_batch, METH_FASTCALL,
     "imu_batch(packed, accel, gyro, magnetometer, barometer, codec, sysid, compid, msgid,\n"
     "crc_extra, time_usec, state, inputs, state_frame) -> bytes or None: the imu rung's plain\n"
     "step (sensor_frames.ImuRung._plain_batch); None, having changed nothing, where the\n"
     "Python is to run."},
    {"crc_x25", (PyCFunction)(void (*)(void))py_crc_x25, METH_FASTCALL,
     "crc_x25(data, crc) -> int: MAVLink's X.25 checksum as imu_batch sums it, for the tests."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module_def = {
    PyModuleDef_HEAD_INIT, "simulator._native",
    "The simulator's per-step arithmetic in C, bit for bit its Python reference.", -1, methods,
};

PyMODINIT_FUNC PyInit__native(void)
{
    PyObject *math = PyImport_ImportModule("math");
    if (math == NULL)
        return NULL;
    py_hypot = PyObject_GetAttrString(math, "hypot");
    Py_DECREF(math);
    if (py_hypot == NULL)
        return NULL;
    struct { PyObject **name; const char *text; } names[] = {
        {&str_normals, "_normals"}, {&str_flat, "_flat"}, {&str_width, "_width"}, {&str_i, "_i"},
        {&str_next, "next"},
        {&str_bias, "bias"}, {&str_states, "_states"}, {&str_field, "field_gauss"},
        {&str_pressure, "pressure_hpa"}, {&str_alt, "pressure_alt_m"},
        {&str_temperature, "temperature_c"}, {&str_seq, "seq"}};
    for (unsigned int b = 0; b < 256; b++)
        crc_table[b] = crc_byte(b, 0);
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
        if ((*names[i].name = PyUnicode_InternFromString(names[i].text)) == NULL)
            return NULL;
    PyObject *module = PyModule_Create(&module_def);
    if (module != NULL && (PyModule_AddStringConstant(module, "TRANSCRIBES", TRANSCRIBES) < 0
                           || PyModule_AddStringConstant(module, "BUILT_FROM", BUILT_FROM) < 0))
        Py_CLEAR(module);
    return module;
}
