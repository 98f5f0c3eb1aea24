/* The MAVLink 2 framing of dobc_sitl_shared/hil_codec.py's FastFrame in C: frame (FastFrame.frame_py) and
 * check (FastFrame.decode_py's checks), byte for byte (tests/test_hil_codec.py compares them); and
 * json_text, the ground station's record of a received frame (dobc_sitl_shared/json_text.py's
 * wire text, tests/test_json_text.py compares them).
 *
 * Why it exists: both ends of the HIL link frame and check two messages a millisecond, on the
 * lockstep's critical path (docs/performance.md). The Python code stays the reference and the
 * fallback where no compiler is at hand (DOBC_PURE_PYTHON=1 selects it).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

/* The Python this file transcribes: each reference with the digest of its code (and of the
 * module-level code it reads) when this C was last brought in line with it (dobc_sitl_shared/twin_digest.py).
 * A build whose digests differ from today's Python is not used: the Python runs, and the program
 * says so at start-up. After changing the C to follow the Python, record the new digests with
 * `python -m dobc_sitl_shared.twin_digest --write dobc_sitl_shared/_framing.c` and rebuild (pip install -e .). */
#define TRANSCRIBES \
    "dobc_sitl_shared/hil_codec.py FastFrame.__init__ 9d71cba3019828b2\n" \
    "dobc_sitl_shared/hil_codec.py FastFrame.frame_py c9038f6911019a0c\n" \
    "dobc_sitl_shared/hil_codec.py FastFrame.decode_py 41179c25755e1f6b\n" \
    "dobc_sitl_shared/hil_codec.py wire_fields 288c42e6ccab109c\n" \
    "dobc_sitl_shared/json_text.py wire_text_builder 094ef9afd6d07751\n"

/* The hashes of the referenced files as they were built, set by setup.py when the digests above
 * held then: the start-up check need not parse a file that has not changed since. */
#ifndef BUILT_FROM
#define BUILT_FROM ""
#endif

/* CRC-16/MCRF4XX (MAVLink's X.25 checksum), as fastcrc.crc16.mcrf4xx computes it. */
static unsigned int crc_x25(const unsigned char *p, Py_ssize_t n, unsigned int crc)
{
    for (Py_ssize_t i = 0; i < n; i++) {
        unsigned int tmp = (p[i] ^ (crc & 0xFF)) & 0xFF;
        tmp = (tmp ^ (tmp << 4)) & 0xFF;
        crc = ((crc >> 8) ^ (tmp << 8) ^ (tmp << 3) ^ (tmp >> 4)) & 0xFFFF;
    }
    return crc;
}

static int read_byte(PyObject *obj, const char *what, unsigned char *out)
{
    long v = PyLong_AsLong(obj);
    if (v == -1 && PyErr_Occurred())
        return -1;
    if (v < 0 || v > 255) {
        PyErr_Format(PyExc_ValueError, "%s must be 0..255, got %ld", what, v);
        return -1;
    }
    *out = (unsigned char)v;
    return 0;
}

/* frame(payload, seq, sysid, compid, msgid, crc_extra) -> bytes: an unsigned MAVLink 2 frame of
 * a full-length payload, its trailing zero bytes cut (one kept if all are zero). */
static PyObject *frame(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    unsigned char seq, sysid, compid, extra;
    if (nargs != 6 || !PyBytes_Check(args[0])) {
        PyErr_SetString(PyExc_TypeError,
                        "frame(payload: bytes, seq, sysid, compid, msgid, crc_extra)");
        return NULL;
    }
    long msgid = PyLong_AsLong(args[4]);
    if (msgid == -1 && PyErr_Occurred())
        return NULL;
    if (msgid < 0 || msgid > 0xFFFFFF) {
        PyErr_Format(PyExc_ValueError, "msgid must be 0..16777215, got %ld", msgid);
        return NULL;
    }
    if (read_byte(args[1], "seq", &seq) < 0 || read_byte(args[2], "sysid", &sysid) < 0
        || read_byte(args[3], "compid", &compid) < 0 || read_byte(args[5], "crc_extra", &extra) < 0)
        return NULL;
    const unsigned char *payload = (const unsigned char *)PyBytes_AS_STRING(args[0]);
    Py_ssize_t plen = PyBytes_GET_SIZE(args[0]);
    while (plen > 0 && payload[plen - 1] == 0)
        plen--;
    const int empty = plen == 0;   /* all zeros: one zero byte goes */
    if (empty)
        plen = 1;
    if (plen > 255) {
        PyErr_Format(PyExc_ValueError, "payload of %zd bytes is longer than MAVLink's 255", plen);
        return NULL;
    }
    PyObject *out = PyBytes_FromStringAndSize(NULL, plen + 12);
    if (out == NULL)
        return NULL;
    unsigned char *f = (unsigned char *)PyBytes_AS_STRING(out);
    f[0] = 0xFD;
    f[1] = (unsigned char)plen;
    f[2] = 0;
    f[3] = 0;
    f[4] = seq;
    f[5] = sysid;
    f[6] = compid;
    f[7] = msgid & 0xFF;
    f[8] = (msgid >> 8) & 0xFF;
    f[9] = (msgid >> 16) & 0xFF;
    if (empty)
        f[10] = 0;
    else
        memcpy(f + 10, payload, plen);
    unsigned int crc = crc_x25(f + 1, 9 + plen, 0xFFFF);
    crc = crc_x25(&extra, 1, crc);
    f[10 + plen] = crc & 0xFF;
    f[11 + plen] = crc >> 8;
    return out;
}

/* check(data, msgid, size, crc_extra) -> the payload, zero-padded to size, if data is exactly one
 * valid unsigned frame of that message; else None. */
static PyObject *check(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    unsigned char extra;
    if (nargs != 4 || !PyBytes_Check(args[0])) {
        PyErr_SetString(PyExc_TypeError, "check(data: bytes, msgid, size, crc_extra)");
        return NULL;
    }
    const long msgid = PyLong_AsLong(args[1]);
    if (msgid == -1 && PyErr_Occurred())
        return NULL;
    const Py_ssize_t size = PyLong_AsSsize_t(args[2]);
    if ((size == -1 && PyErr_Occurred()) || read_byte(args[3], "crc_extra", &extra) < 0)
        return NULL;
    if (size < 0 || size > 255) {
        PyErr_Format(PyExc_ValueError, "size must be 0..255, got %zd", size);
        return NULL;
    }
    const unsigned char *d = (const unsigned char *)PyBytes_AS_STRING(args[0]);
    const Py_ssize_t n = PyBytes_GET_SIZE(args[0]);
    if (n < 12 || d[0] != 0xFD || d[2] != 0)
        Py_RETURN_NONE;
    const Py_ssize_t plen = d[1];
    if (n != plen + 12 || plen > size)
        Py_RETURN_NONE;
    if ((d[7] | (d[8] << 8) | (d[9] << 16)) != msgid)
        Py_RETURN_NONE;
    unsigned int crc = crc_x25(d + 1, 9 + plen, 0xFFFF);
    crc = crc_x25(&extra, 1, crc);
    if (crc != (unsigned int)(d[10 + plen] | (d[11 + plen] << 8)))
        Py_RETURN_NONE;
    PyObject *out = PyBytes_FromStringAndSize(NULL, size);
    if (out == NULL)
        return NULL;
    unsigned char *p = (unsigned char *)PyBytes_AS_STRING(out);
    memcpy(p, d + 10, plen);
    memset(p + plen, 0, size - plen);
    return out;
}

/* json_text(spec, data) -> bytes or None: the recorded JSON text of the checked frame data
 * (dobc_sitl_shared/json_text.py: wire_text_builder's text, `,"_raw":` and the frame's base64
 * included, as Recorder._record_wire writes it), for a message without strings. spec is
 * json_text._wire_spec's description of the message: u16 payload size, u16 field count, then per
 * field in the text's order u8 struct code, u8 key length, u16 wire offset, u16 item count (0: a
 * scalar), the key text ("name":). The payload is zero-extended to its size (wire_fields); each
 * float32 or double is float.__repr__ of its value (PyOS_double_to_string, 'r',
 * Py_DTSF_ADD_DOT_0), or null where it is not finite (the template's replace of nan and inf),
 * each integer its decimal. None for a frame shorter than its length byte says. */
static const char B64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

static char *put_float(char *o, double v)
{
    if (!isfinite(v)) {
        memcpy(o, "null", 4);
        return o + 4;
    }
    char *r = PyOS_double_to_string(v, 'r', 0, Py_DTSF_ADD_DOT_0, NULL);
    if (r == NULL)
        return NULL;
    size_t k = strlen(r);
    memcpy(o, r, k);
    PyMem_Free(r);
    return o + k;
}

static char *put_item(char *o, char code, const unsigned char *p)
{
    switch (code) {
    case 'f': { float x; memcpy(&x, p, 4); return put_float(o, (double)x); }
    case 'd': { double x; memcpy(&x, p, 8); return put_float(o, x); }
    case 'B': return o + sprintf(o, "%u", (unsigned)p[0]);
    case 'b': return o + sprintf(o, "%d", (int)(signed char)p[0]);
    case 'H': { uint16_t x; memcpy(&x, p, 2); return o + sprintf(o, "%u", (unsigned)x); }
    case 'h': { int16_t x; memcpy(&x, p, 2); return o + sprintf(o, "%d", (int)x); }
    case 'I': { uint32_t x; memcpy(&x, p, 4); return o + sprintf(o, "%lu", (unsigned long)x); }
    case 'i': { int32_t x; memcpy(&x, p, 4); return o + sprintf(o, "%ld", (long)x); }
    case 'Q': { uint64_t x; memcpy(&x, p, 8); return o + sprintf(o, "%llu", (unsigned long long)x); }
    case 'q': { int64_t x; memcpy(&x, p, 8); return o + sprintf(o, "%lld", (long long)x); }
    }
    PyErr_Format(PyExc_ValueError, "json_text: unknown struct code %c", code);
    return NULL;
}

static int item_size(char code)
{
    switch (code) {
    case 'B': case 'b': return 1;
    case 'H': case 'h': return 2;
    case 'I': case 'i': case 'f': return 4;
    case 'Q': case 'q': case 'd': return 8;
    }
    return 0;
}

static PyObject *json_text(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 2 || !PyBytes_Check(args[0]) || !PyBytes_Check(args[1])) {
        PyErr_SetString(PyExc_TypeError, "json_text(spec: bytes, data: bytes)");
        return NULL;
    }
    const unsigned char *s = (const unsigned char *)PyBytes_AS_STRING(args[0]);
    const Py_ssize_t slen = PyBytes_GET_SIZE(args[0]);
    const unsigned char *d = (const unsigned char *)PyBytes_AS_STRING(args[1]);
    const Py_ssize_t n = PyBytes_GET_SIZE(args[1]);
    if (slen < 4 || n < 10 || n < 10 + (Py_ssize_t)d[1])
        Py_RETURN_NONE;
    const unsigned size = s[0] | (s[1] << 8), nfields = s[2] | (s[3] << 8);
    if (size > 255)
        Py_RETURN_NONE;
    unsigned char payload[256];
    const unsigned plen = d[1] < size ? d[1] : size;
    memcpy(payload, d + 10, plen);
    memset(payload + plen, 0, size - plen);
    /* Bound: each item at most 25 characters (a float repr, "-9223372036854775808") and a comma,
     * a key and its brackets, the base64 of the frame and the frame around it. */
    char buf[16384];
    char *o = buf, *end = buf + sizeof buf;
    *o++ = '{';
    Py_ssize_t at = 4;
    for (unsigned f = 0; f < nfields; f++) {
        if (at + 6 > slen)
            goto bad;
        const char code = (char)s[at];
        const unsigned klen = s[at + 1], off = s[at + 2] | (s[at + 3] << 8),
                       count = s[at + 4] | (s[at + 5] << 8);
        at += 6;
        const int isz = item_size(code);
        const unsigned items = count ? count : 1;
        if (isz == 0 || at + klen > slen || off + items * isz > size
            || (end - o) < (Py_ssize_t)(klen + 4 + 26 * items))
            goto bad;
        if (f)
            *o++ = ',';
        memcpy(o, s + at, klen);
        o += klen;
        at += klen;
        if (count)
            *o++ = '[';
        for (unsigned i = 0; i < items; i++) {
            if (i)
                *o++ = ',';
            o = put_item(o, code, payload + off + i * isz);
            if (o == NULL)
                return NULL;
        }
        if (count)
            *o++ = ']';
    }
    static const char raw_key[] = ",\"_raw\":\"";
    if ((end - o) < (Py_ssize_t)(sizeof raw_key + 4 * (n / 3 + 1) + 2))
        goto bad;
    memcpy(o, raw_key, sizeof raw_key - 1);
    o += sizeof raw_key - 1;
    Py_ssize_t i = 0;
    for (; i + 2 < n; i += 3) {      /* base64.b64encode: the standard alphabet, padded */
        const unsigned v = (d[i] << 16) | (d[i + 1] << 8) | d[i + 2];
        *o++ = B64[v >> 18];
        *o++ = B64[(v >> 12) & 63];
        *o++ = B64[(v >> 6) & 63];
        *o++ = B64[v & 63];
    }
    if (n - i == 1) {
        const unsigned v = d[i] << 16;
        *o++ = B64[v >> 18];
        *o++ = B64[(v >> 12) & 63];
        *o++ = '=';
        *o++ = '=';
    } else if (n - i == 2) {
        const unsigned v = (d[i] << 16) | (d[i + 1] << 8);
        *o++ = B64[v >> 18];
        *o++ = B64[(v >> 12) & 63];
        *o++ = B64[(v >> 6) & 63];
        *o++ = '=';
    }
    *o++ = '"';
    *o++ = '}';
    return PyBytes_FromStringAndSize(buf, o - buf);
bad:
    PyErr_SetString(PyExc_ValueError, "json_text: a spec that does not fit its message");
    return NULL;
}

static PyMethodDef methods[] = {
    {"frame", (PyCFunction)(void (*)(void))frame, METH_FASTCALL,
     "frame(payload, seq, sysid, compid, msgid, crc_extra) -> bytes: hil_codec.FastFrame.frame's\n"
     "unsigned MAVLink 2 frame of a full-length payload."},
    {"check", (PyCFunction)(void (*)(void))check, METH_FASTCALL,
     "check(data, msgid, size, crc_extra) -> payload or None: hil_codec.FastFrame.decode's frame\n"
     "checks; the payload is zero-padded to the message's full size."},
    {"json_text", (PyCFunction)(void (*)(void))json_text, METH_FASTCALL,
     "json_text(spec, data) -> bytes or None: the recorded JSON text of a checked frame of a\n"
     "message without strings (json_text.wire_bytes_builder)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module_def = {
    PyModuleDef_HEAD_INIT, "dobc_sitl_shared._framing",
    "MAVLink 2 framing of the HIL hot path in C, byte for byte its Python reference.", -1, methods,
};

PyMODINIT_FUNC PyInit__framing(void)
{
    PyObject *module = PyModule_Create(&module_def);
    if (module != NULL && (PyModule_AddStringConstant(module, "TRANSCRIBES", TRANSCRIBES) < 0
                           || PyModule_AddStringConstant(module, "BUILT_FROM", BUILT_FROM) < 0))
        Py_CLEAR(module);
    return module;
}
