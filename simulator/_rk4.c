/* The plant's RK4 step in C: the same arithmetic as simulator/plant.py and dynamics.py, in the
 * same order, so the result is the same to the bit (tests/test_plant_c.py checks it on a flight).
 *
 * Why it exists: in the lockstep SITL the simulator's step is on the critical path of every
 * 1 ms exchange, and CPython spends about 8 us on RK4's four derivative calls (docs/performance.md).
 * The Python code stays the reference (and the fallback where no compiler is at hand); this is a
 * transcription of it, not a second model. Built with -ffp-contract=off (no fused multiply-add)
 * and without -ffast-math, so every operation rounds as CPython's float operations do.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

#define NS 16   /* x y z vx vy vz phi theta psi p q r Omega1..4 (simulator/dynamics.py) */
#define NC 15   /* the constants tuple: Derivative._constants, then Omega_min, Omega_max */

typedef struct {
    double kf, arm, kappa, m, weight, ix, iy, iz, j, iyz, izx, ixy, k, lo, hi;
} Consts;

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

static int read_doubles(PyObject *seq, double *out, Py_ssize_t n, const char *what)
{
    PyObject *fast = PySequence_Fast(seq, what);
    if (fast == NULL)
        return -1;
    if (PySequence_Fast_GET_SIZE(fast) != n) {
        PyErr_Format(PyExc_ValueError, "%s: expected %zd numbers, got %zd", what, n,
                     PySequence_Fast_GET_SIZE(fast));
        Py_DECREF(fast);
        return -1;
    }
    PyObject **items = PySequence_Fast_ITEMS(fast);
    for (Py_ssize_t i = 0; i < n; i++) {
        out[i] = PyFloat_AsDouble(items[i]);
        if (out[i] == -1.0 && PyErr_Occurred()) {
            Py_DECREF(fast);
            return -1;
        }
    }
    Py_DECREF(fast);
    return 0;
}

static double clamp(double x, double lo, double hi)
{
    return x < lo ? lo : x > hi ? hi : x;
}

/* step(state, omega_cmd, dist, constants, h) -> new state list: plant.Plant.step's RK4. */
static PyObject *rk4_step(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    double s[NS], raw[4], cmd[4], dist[4], cv[NC];
    double k1[NS], k2[NS], k3[NS], k4[NS], y[NS];
    if (nargs != 5) {
        PyErr_SetString(PyExc_TypeError, "step(state, omega_cmd, dist, constants, h)");
        return NULL;
    }
    if (read_doubles(args[0], s, NS, "state") < 0 || read_doubles(args[1], raw, 4, "omega_cmd") < 0
        || read_doubles(args[2], dist, 4, "dist") < 0
        || read_doubles(args[3], cv, NC, "constants") < 0)
        return NULL;
    const double h = PyFloat_AsDouble(args[4]);
    if (h == -1.0 && PyErr_Occurred())
        return NULL;
    const Consts c = {cv[0], cv[1], cv[2], cv[3], cv[4], cv[5], cv[6], cv[7], cv[8], cv[9],
                      cv[10], cv[11], cv[12], cv[13], cv[14]};
    for (int i = 0; i < 4; i++)
        cmd[i] = clamp(raw[i], c.lo, c.hi);
    const double hh = 0.5 * h;
    derivative(s, cmd, dist, &c, k1);
    for (int i = 0; i < NS; i++)
        y[i] = s[i] + hh * k1[i];
    derivative(y, cmd, dist, &c, k2);
    for (int i = 0; i < NS; i++)
        y[i] = s[i] + hh * k2[i];
    derivative(y, cmd, dist, &c, k3);
    for (int i = 0; i < NS; i++)
        y[i] = s[i] + h * k3[i];
    derivative(y, cmd, dist, &c, k4);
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

static PyMethodDef methods[] = {
    {"step", (PyCFunction)(void (*)(void))rk4_step, METH_FASTCALL,
     "step(state, omega_cmd, dist, constants, h) -> list: one RK4 step of eqs (1) to (7).\n\n"
     "constants: dynamics.Derivative's constants tuple, then Omega_min and Omega_max (the\n"
     "command clamp). Ground contact is left to the caller, as in plant.Plant.step."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module_def = {
    PyModuleDef_HEAD_INIT, "simulator._rk4",
    "The plant's RK4 step in C, bit for bit the Python reference (simulator/plant.py).", -1,
    methods,
};

PyMODINIT_FUNC PyInit__rk4(void)
{
    return PyModule_Create(&module_def);
}
