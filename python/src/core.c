/* sixpole._core: the C library and the plant-file reader for the Python package sixpole.
 *
 * A thin layer: numbers in and out through the buffer protocol (the package passes numpy
 * arrays it has allocated and shaped), every check of shapes and every message in the
 * Python part (python/sixpole), every computation here in the C library. Failures of the
 * C calls come back as ReadError (the reader's "file:line: key: problem" text) and
 * InitError (status, mass, param of sp_diag_t); the package turns both into its own
 * exceptions. Long loops run with the GIL released (PyEval_SaveThread, the functions
 * behind Py_BEGIN_ALLOW_THREADS, whose unbalanced braces static analysers cannot
 * follow). */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "kernel.h"
#include "pf_drive.h"
#include "plantfile.h"
#include "sixpole/sixpole.h"

static PyObject *read_error;
static PyObject *init_error;

/* A buffer of `count` or more C-contiguous elements of format `fmt` ('d' or 'f'). */
static int get_buffer(PyObject *obj, Py_buffer *view, char fmt, Py_ssize_t count, int writable,
                      const char *what)
{
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT;
    if (writable) {
        flags |= PyBUF_WRITABLE;
    }
    if (PyObject_GetBuffer(obj, view, flags) != 0) {
        return -1;
    }
    const char *f = view->format != NULL ? view->format : "B";
    if (f[0] == '=' || f[0] == '<' || f[0] == '@') {
        ++f;
    }
    const Py_ssize_t size = fmt == 'd' ? (Py_ssize_t)sizeof(double) : (Py_ssize_t)sizeof(float);
    if (f[0] != fmt || f[1] != '\0' || view->itemsize != size) {
        PyErr_Format(PyExc_TypeError, "%s: expected a buffer of %s, got format '%s'", what,
                     fmt == 'd' ? "float64" : "float32", view->format != NULL ? view->format : "B");
        PyBuffer_Release(view);
        return -1;
    }
    if (view->len / view->itemsize < count) {
        PyErr_Format(PyExc_ValueError, "%s: %zd elements needed, the buffer has %zd", what,
                     count, view->len / view->itemsize);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

static PyObject *raise_init(int status, const sp_diag_t *diag)
{
    PyObject *args = Py_BuildValue("(iii)", status, diag->mass, (int)diag->param);
    if (args != NULL) {
        PyErr_SetObject(init_error, args);
        Py_DECREF(args);
    }
    return NULL;
}

/* component: a tuple (inertia, stiffness, damping, friction, gear_ratio, parent). */
static int get_one_component(PyObject *obj, sp_component_t *c)
{
    /* Members the tuple does not carry (backlash, friction torques) stay off. */
    memset(c, 0, sizeof *c);
    return PyArg_ParseTuple(obj, "dddddi;a component tuple", &c->inertia_kg_m2,
                            &c->stiffness_nm_rad, &c->damping_nms_rad, &c->friction_nms_rad,
                            &c->gear_ratio, &c->parent)
               ? 0
               : -1;
}

/* components: a sequence of component tuples, 1 to SP_MAX_MASSES of them, into out[*n].
 * Returns 0, or -1 with the exception set: the sequence's or a tuple's TypeError, or
 * InitError (SP_ERR_COUNT, mass 0, sp_param_count) for a count out of range. */
static int get_components(PyObject *seq, sp_component_t *out, int *n)
{
    PyObject *fast = PySequence_Fast(seq, "components must be a sequence of tuples");
    if (fast == NULL) {
        return -1;
    }
    const Py_ssize_t len = PySequence_Fast_GET_SIZE(fast);
    if (len < 1 || len > SP_MAX_MASSES) {
        Py_DECREF(fast);
        const sp_diag_t diag = {0, sp_param_count};
        (void)raise_init(SP_ERR_COUNT, &diag);
        return -1;
    }
    for (Py_ssize_t i = 0; i < len; ++i) {
        if (get_one_component(PySequence_Fast_GET_ITEM(fast, i), &out[i]) != 0) {
            Py_DECREF(fast);
            return -1;
        }
    }
    Py_DECREF(fast);
    *n = (int)len;
    return 0;
}

/* ---- Kernel: one discretised plant ---- */

typedef struct {
    PyObject_HEAD
    void *k;
    int real_float;
    int n;
    int angles;
    int n_states;
    int status;
    int method;
    double step_s;
    const char *isa;
    const char *kernel;
} kernel_object;

static void kernel_dealloc(PyObject *self)
{
    kernel_object *ko = (kernel_object *)self;
    if (ko->k != NULL) {
        if (ko->real_float) {
            pyk_free_float(ko->k);
        } else {
            pyk_free_double(ko->k);
        }
    }
    Py_TYPE(self)->tp_free(self);
}

static char state_format(const kernel_object *ko)
{
    return ko->real_float ? 'f' : 'd';
}

static Py_ssize_t output_count(const kernel_object *ko)
{
    return (Py_ssize_t)(ko->angles ? 4 : 3) * ko->n;
}

static PyObject *kernel_zero(PyObject *self, PyObject *arg)
{
    kernel_object *ko = (kernel_object *)self;
    Py_buffer x;
    if (get_buffer(arg, &x, state_format(ko), SP_STATE_LEN(ko->n), 1, "state") != 0) {
        return NULL;
    }
    if (ko->real_float) {
        pyk_zero_float(ko->k, x.buf);
    } else {
        pyk_zero_double(ko->k, x.buf);
    }
    PyBuffer_Release(&x);
    return Py_NewRef(Py_None);
}

static PyObject *kernel_step(PyObject *self, PyObject *args)
{
    kernel_object *ko = (kernel_object *)self;
    PyObject *xo;
    PyObject *uo;
    PyObject *yo;
    if (!PyArg_ParseTuple(args, "OOO:step", &xo, &uo, &yo)) {
        return NULL;
    }
    Py_buffer x;
    Py_buffer u;
    Py_buffer y;
    if (get_buffer(xo, &x, state_format(ko), SP_STATE_LEN(ko->n), 1, "state") != 0) {
        return NULL;
    }
    if (get_buffer(uo, &u, 'd', SP_NU(ko->n), 0, "input") != 0) {
        PyBuffer_Release(&x);
        return NULL;
    }
    if (get_buffer(yo, &y, 'd', output_count(ko), 1, "output") != 0) {
        PyBuffer_Release(&x);
        PyBuffer_Release(&u);
        return NULL;
    }
    if (ko->real_float) {
        pyk_step_float(ko->k, x.buf, u.buf, y.buf, (int)output_count(ko));
    } else {
        pyk_step_double(ko->k, x.buf, u.buf, y.buf, (int)output_count(ko));
    }
    PyBuffer_Release(&x);
    PyBuffer_Release(&u);
    PyBuffer_Release(&y);
    return Py_NewRef(Py_None);
}

static PyObject *kernel_run(PyObject *self, PyObject *args)
{
    kernel_object *ko = (kernel_object *)self;
    PyObject *xo;
    PyObject *to;
    Py_ssize_t rows;
    PyObject *wo;
    Py_ssize_t w0_rows;
    Py_ssize_t steps;
    PyObject *oo;
    PyObject *tso;
    long long k0;
    if (!PyArg_ParseTuple(args, "OOnOnnOOL:run", &xo, &to, &rows, &wo, &w0_rows, &steps, &oo,
                          &tso, &k0)) {
        return NULL;
    }
    if (rows < 0 || w0_rows < 0 || steps < 0) {
        PyErr_SetString(PyExc_ValueError, "rows and steps must not be negative");
        return NULL;
    }
    const Py_ssize_t count = output_count(ko);
    Py_buffer x;
    Py_buffer tau;
    Py_buffer w0;
    Py_buffer out;
    if (get_buffer(xo, &x, state_format(ko), SP_STATE_LEN(ko->n), 1, "state") != 0) {
        return NULL;
    }
    if (get_buffer(to, &tau, 'd', rows * ko->n, 0, "torques") != 0) {
        PyBuffer_Release(&x);
        return NULL;
    }
    if (get_buffer(wo, &w0, 'd', w0_rows, 0, "w0") != 0) {
        PyBuffer_Release(&x);
        PyBuffer_Release(&tau);
        return NULL;
    }
    if (get_buffer(oo, &out, 'd', (steps + 1) * count, 1, "outputs") != 0) {
        PyBuffer_Release(&x);
        PyBuffer_Release(&tau);
        PyBuffer_Release(&w0);
        return NULL;
    }
    Py_buffer ts;
    if (get_buffer(tso, &ts, 'd', steps + 1, 1, "times") != 0) {
        PyBuffer_Release(&x);
        PyBuffer_Release(&tau);
        PyBuffer_Release(&w0);
        PyBuffer_Release(&out);
        return NULL;
    }
    PyThreadState *unlocked = PyEval_SaveThread();
    if (ko->real_float) {
        pyk_run_float(ko->k, x.buf, tau.buf, (long)rows, w0.buf, (long)w0_rows, (long)steps,
                      out.buf, (int)count, ts.buf, k0);
    } else {
        pyk_run_double(ko->k, x.buf, tau.buf, (long)rows, w0.buf, (long)w0_rows, (long)steps,
                       out.buf, (int)count, ts.buf, k0);
    }
    PyEval_RestoreThread(unlocked);
    PyBuffer_Release(&x);
    PyBuffer_Release(&tau);
    PyBuffer_Release(&w0);
    PyBuffer_Release(&out);
    PyBuffer_Release(&ts);
    return Py_NewRef(Py_None);
}

static PyObject *kernel_discrete(PyObject *self, PyObject *args)
{
    kernel_object *ko = (kernel_object *)self;
    PyObject *ao;
    PyObject *bo;
    if (!PyArg_ParseTuple(args, "OO:discrete", &ao, &bo)) {
        return NULL;
    }
    const Py_ssize_t nx = ko->n_states;
    Py_buffer a;
    Py_buffer b;
    if (get_buffer(ao, &a, 'd', nx * nx, 1, "ad") != 0) {
        return NULL;
    }
    if (get_buffer(bo, &b, 'd', nx * SP_NU(ko->n), 1, "bd") != 0) {
        PyBuffer_Release(&a);
        return NULL;
    }
    const int status = ko->real_float ? pyk_discrete_float(ko->k, a.buf, b.buf)
                                      : pyk_discrete_double(ko->k, a.buf, b.buf);
    PyBuffer_Release(&a);
    PyBuffer_Release(&b);
    if (status != SP_OK) {
        sp_diag_t diag = {0, sp_param_none};
        return raise_init(status, &diag);
    }
    return Py_NewRef(Py_None);
}

static PyObject *kernel_output_map(PyObject *self, PyObject *args)
{
    kernel_object *ko = (kernel_object *)self;
    PyObject *co;
    PyObject *dobj;
    if (!PyArg_ParseTuple(args, "OO:output_map", &co, &dobj)) {
        return NULL;
    }
    const Py_ssize_t ny = 3 * (Py_ssize_t)ko->n;
    Py_buffer c;
    Py_buffer d;
    if (get_buffer(co, &c, 'd', ny * ko->n_states, 1, "c") != 0) {
        return NULL;
    }
    if (get_buffer(dobj, &d, 'd', ny * SP_NU(ko->n), 1, "d") != 0) {
        PyBuffer_Release(&c);
        return NULL;
    }
    if (ko->real_float) {
        pyk_output_map_float(ko->k, c.buf, d.buf);
    } else {
        pyk_output_map_double(ko->k, c.buf, d.buf);
    }
    PyBuffer_Release(&c);
    PyBuffer_Release(&d);
    return Py_NewRef(Py_None);
}

static PyObject *kernel_angle(PyObject *self, PyObject *args)
{
    kernel_object *ko = (kernel_object *)self;
    PyObject *xo;
    int mass;
    if (!PyArg_ParseTuple(args, "Oi:angle", &xo, &mass)) {
        return NULL;
    }
    Py_buffer x;
    if (get_buffer(xo, &x, state_format(ko), SP_STATE_LEN(ko->n), 0, "state") != 0) {
        return NULL;
    }
    long turns = 0;
    double fraction = 0.0;
    const int status = ko->real_float ? pyk_angle_float(ko->k, x.buf, mass, &turns, &fraction)
                                      : pyk_angle_double(ko->k, x.buf, mass, &turns, &fraction);
    PyBuffer_Release(&x);
    if (status != SP_OK) {
        sp_diag_t diag = {mass, sp_param_none};
        return raise_init(status, &diag);
    }
    return Py_BuildValue("(ld)", turns, fraction);
}

static PyMethodDef kernel_methods[] = {
    {"zero", kernel_zero, METH_O, "zero(state): writes the zero state"},
    {"step", kernel_step, METH_VARARGS, "step(state, u, y): one step"},
    {"run", kernel_run, METH_VARARGS,
     "run(state, tau, rows, w0, w0_rows, steps, out, t, k0): a run and its times"},
    {"discrete", kernel_discrete, METH_VARARGS, "discrete(ad, bd): Ad and Bd"},
    {"output_map", kernel_output_map, METH_VARARGS, "output_map(c, d): C and D"},
    {"angle", kernel_angle, METH_VARARGS, "angle(state, mass): (turns, fraction)"},
    {NULL, NULL, 0, NULL},
};

static PyObject *kernel_get_int(PyObject *self, void *closure)
{
    const kernel_object *ko = (const kernel_object *)self;
    const char *name = closure;
    if (strcmp(name, "n_masses") == 0) {
        return PyLong_FromLong(ko->n);
    }
    if (strcmp(name, "n_states") == 0) {
        return PyLong_FromLong(ko->n_states);
    }
    if (strcmp(name, "state_len") == 0) {
        return PyLong_FromLong(SP_STATE_LEN(ko->n));
    }
    if (strcmp(name, "angles") == 0) {
        return PyBool_FromLong(ko->angles);
    }
    if (strcmp(name, "status") == 0) {
        return PyLong_FromLong(ko->status);
    }
    if (strcmp(name, "method") == 0) {
        return PyLong_FromLong(ko->method);
    }
    if (strcmp(name, "real_float") == 0) {
        return PyBool_FromLong(ko->real_float);
    }
    if (strcmp(name, "isa") == 0) {
        return PyUnicode_FromString(ko->isa);
    }
    if (strcmp(name, "kernel") == 0) {
        return PyUnicode_FromString(ko->kernel);
    }
    return PyFloat_FromDouble(ko->step_s);
}

static PyGetSetDef kernel_getset[] = {
    {"n_masses", kernel_get_int, NULL, NULL, "n_masses"},
    {"n_states", kernel_get_int, NULL, NULL, "n_states"},
    {"state_len", kernel_get_int, NULL, NULL, "state_len"},
    {"angles", kernel_get_int, NULL, NULL, "angles"},
    {"status", kernel_get_int, NULL, NULL, "status"},
    {"method", kernel_get_int, NULL, NULL, "method"},
    {"real_float", kernel_get_int, NULL, NULL, "real_float"},
    {"step_s", kernel_get_int, NULL, NULL, "step_s"},
    {"isa", kernel_get_int, NULL, NULL, "isa"},
    {"kernel", kernel_get_int, NULL, NULL, "kernel"},
    {NULL, NULL, NULL, NULL, NULL},
};

static PyTypeObject kernel_type = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "sixpole._core.Kernel",
    .tp_basicsize = sizeof(kernel_object),
    .tp_dealloc = kernel_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "A plant discretised by the C library (made by discretise()).",
    .tp_methods = kernel_methods,
    .tp_getset = kernel_getset,
};

/* ---- module functions ---- */

static PyObject *core_discretise(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *seq;
    double step_s;
    int method;
    int angles;
    int real_float;
    int isa;
    if (!PyArg_ParseTuple(args, "Odippi:discretise", &seq, &step_s, &method, &angles,
                          &real_float, &isa)) {
        return NULL;
    }
    sp_component_t comps[SP_MAX_MASSES];
    int n = 0;
    if (get_components(seq, comps, &n) != 0) {
        return NULL;
    }
    sp_diag_t diag = {0, sp_param_none};
    int status = SP_OK;
    void *k;
    PyThreadState *unlocked = PyEval_SaveThread();
    k = real_float
            ? (void *)pyk_new_float(comps, n, angles, step_s, method, isa, &status, &diag)
            : (void *)pyk_new_double(comps, n, angles, step_s, method, isa, &status, &diag);
    PyEval_RestoreThread(unlocked);
    if (k == NULL) {
        if (status == SP_ERR_STORAGE) {
            return PyErr_NoMemory();
        }
        return raise_init(status, &diag);
    }
    kernel_object *ko = PyObject_New(kernel_object, &kernel_type);
    if (ko == NULL) {
        if (real_float) {
            pyk_free_float(k);
        } else {
            pyk_free_double(k);
        }
        return NULL;
    }
    ko->k = k;
    ko->real_float = real_float;
    ko->n = n;
    ko->angles = angles;
    ko->n_states = real_float ? pyk_states_float(k) : pyk_states_double(k);
    ko->status = status;
    ko->method = method;
    ko->step_s = step_s;
    ko->isa = real_float ? pyk_isa_float(k) : pyk_isa_double(k);
    ko->kernel = real_float ? pyk_kernel_float(k) : pyk_kernel_double(k);
    return (PyObject *)ko;
}

static PyObject *core_validate(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *seq;
    int angles;
    if (!PyArg_ParseTuple(args, "Op:validate", &seq, &angles)) {
        return NULL;
    }
    sp_component_t comps[SP_MAX_MASSES];
    int n = 0;
    if (get_components(seq, comps, &n) != 0) {
        return NULL;
    }
    sp_diag_t diag = {0, sp_param_none};
    const sp_chain_t chain = {comps, n, angles};
    const int status = sp_chain_validate(&chain, &diag);
    if (status != SP_OK) {
        return raise_init(status, &diag);
    }
    return Py_NewRef(Py_None);
}

static PyObject *core_chain_model(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *seq;
    PyObject *ao;
    PyObject *bo;
    if (!PyArg_ParseTuple(args, "OOO:chain_model", &seq, &ao, &bo)) {
        return NULL;
    }
    sp_component_t comps[SP_MAX_MASSES];
    int n = 0;
    if (get_components(seq, comps, &n) != 0) {
        return NULL;
    }
    sp_diag_t diag = {0, sp_param_none};
    const Py_ssize_t nx = SP_NX_MAX(n);
    Py_buffer a;
    Py_buffer b;
    if (get_buffer(ao, &a, 'd', nx * nx, 1, "a") != 0) {
        return NULL;
    }
    if (get_buffer(bo, &b, 'd', nx * SP_NU(n), 1, "b") != 0) {
        PyBuffer_Release(&a);
        return NULL;
    }
    const sp_chain_t chain = {comps, n, 0};
    const int states = sp_chain_model(&chain, a.buf, b.buf, &diag);
    PyBuffer_Release(&a);
    PyBuffer_Release(&b);
    if (states < 0) {
        return raise_init(states, &diag);
    }
    return PyLong_FromLong(states);
}

static PyObject *core_transient(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *co;
    int kind;
    PyObject *to;
    PyObject *oo;
    if (!PyArg_ParseTuple(args, "OiOO:transient", &co, &kind, &to, &oo)) {
        return NULL;
    }
    sp_component_t c;
    if (get_one_component(co, &c) != 0) {
        return NULL;
    }
    Py_buffer t;
    Py_buffer out;
    if (get_buffer(to, &t, 'd', 0, 0, "t") != 0) {
        return NULL;
    }
    const Py_ssize_t points = t.len / t.itemsize;
    if (get_buffer(oo, &out, 'd', points * SP_COMPONENT_TF_LEN, 1, "out") != 0) {
        PyBuffer_Release(&t);
        return NULL;
    }
    int status = SP_OK;
    Py_ssize_t point = 0;
    PyThreadState *unlocked = PyEval_SaveThread();
    const double *tv = t.buf;
    double *ov = out.buf;
    for (point = 0; point < points && status == SP_OK; ++point) {
        status = sp_component_transient(&c, (sp_transient_kind_t)kind, tv[point],
                                        ov + point * SP_COMPONENT_TF_LEN);
    }
    PyEval_RestoreThread(unlocked);
    PyBuffer_Release(&t);
    PyBuffer_Release(&out);
    if (status != SP_OK) {
        sp_diag_t diag = {0, sp_param_none};
        return raise_init(status, &diag);
    }
    return Py_NewRef(Py_None);
}

static PyObject *core_component_tf(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *co;
    PyObject *so;
    PyObject *oo;
    if (!PyArg_ParseTuple(args, "OOO:component_tf", &co, &so, &oo)) {
        return NULL;
    }
    sp_component_t c;
    if (get_one_component(co, &c) != 0) {
        return NULL;
    }
    Py_buffer s;
    Py_buffer out;
    if (get_buffer(so, &s, 'd', 0, 0, "s") != 0) {
        return NULL;
    }
    const Py_ssize_t points = s.len / s.itemsize / 2;
    if (get_buffer(oo, &out, 'd', points * 2 * SP_COMPONENT_TF_LEN, 1, "out") != 0) {
        PyBuffer_Release(&s);
        return NULL;
    }
    PyThreadState *unlocked = PyEval_SaveThread();
    const double *sv = s.buf;
    double *ov = out.buf;
    for (Py_ssize_t k = 0; k < points; ++k) {
        const sp_complex_t s_k = {sv[2 * k], sv[2 * k + 1]};
        sp_complex_t w[SP_COMPONENT_TF_LEN];
        sp_component_tf(&c, s_k, w);
        for (int j = 0; j < SP_COMPONENT_TF_LEN; ++j) {
            ov[(k * SP_COMPONENT_TF_LEN + j) * 2] = w[j].re;
            ov[(k * SP_COMPONENT_TF_LEN + j) * 2 + 1] = w[j].im;
        }
    }
    PyEval_RestoreThread(unlocked);
    PyBuffer_Release(&s);
    PyBuffer_Release(&out);
    return Py_NewRef(Py_None);
}

static PyObject *core_component_direct(PyObject *self, PyObject *arg)
{
    (void)self;
    sp_component_t c;
    if (get_one_component(arg, &c) != 0) {
        return NULL;
    }
    double d[SP_COMPONENT_TF_LEN];
    sp_component_direct(&c, d);
    PyObject *out = PyTuple_New(SP_COMPONENT_TF_LEN);
    if (out == NULL) {
        return NULL;
    }
    for (int j = 0; j < SP_COMPONENT_TF_LEN; ++j) {
        PyObject *v = PyFloat_FromDouble(d[j]);
        if (v == NULL) {
            Py_DECREF(out);
            return NULL;
        }
        PyTuple_SET_ITEM(out, j, v);
    }
    return out;
}

/* The top-level keys other than step and masses that a plant file may carry. */
static int get_sections(PyObject *seq, const char **names, size_t max, PyObject **keep)
{
    PyObject *fast = PySequence_Fast(seq, "sections must be a sequence of str");
    if (fast == NULL) {
        return -1;
    }
    const Py_ssize_t len = PySequence_Fast_GET_SIZE(fast);
    if ((size_t)len >= max) {
        Py_DECREF(fast);
        PyErr_SetString(PyExc_ValueError, "too many sections");
        return -1;
    }
    for (Py_ssize_t i = 0; i < len; ++i) {
        names[i] = PyUnicode_AsUTF8(PySequence_Fast_GET_ITEM(fast, i));
        if (names[i] == NULL) {
            Py_DECREF(fast);
            return -1;
        }
    }
    names[len] = NULL;
    *keep = fast;
    return 0;
}

#define CORE_MAX_SECTIONS 32

/* 1 when the bytes [from, to) of the object at base are not all zero. */
static int tail_set(const void *base, size_t from, size_t to)
{
    const unsigned char *bytes = (const unsigned char *)base;
    for (size_t k = from; k < to; ++k) {
        if (bytes[k] != 0u) {
            return 1;
        }
    }
    return 0;
}

/* The package carries inertia, stiffness, damping, friction, gear and parent per mass,
 * and the step. A plant-file key that sets a member added since (to sp_component_t or
 * pf_plant_t, zero meaning off; the reader clears both before it fills them) makes the
 * file a plant this package would simulate without it: refused, not dropped unsaid. */
static int check_known_members(const char *path, const pf_plant_t *plant, pf_error_t *err)
{
    const size_t component_end = offsetof(sp_component_t, parent) + sizeof(int);
    for (int i = 0; i < plant->n_masses; ++i) {
        if (tail_set(&plant->components[i], component_end, sizeof(sp_component_t))) {
            snprintf(err->text, sizeof err->text,
                     "%s: mass %d ('%s') uses a model feature the Python package sixpole "
                     "does not carry yet (a key beyond inertia, stiffness, damping, friction, "
                     "gear and parent): it simulates the linear plant only",
                     path, i + 1, plant->names[i]);
            return -1;
        }
    }
    if (tail_set(plant, offsetof(pf_plant_t, names) + sizeof plant->names, sizeof *plant)) {
        snprintf(err->text, sizeof err->text,
                 "%s: the plant uses a model feature the Python package sixpole does not "
                 "carry yet (beyond step and the masses): it simulates the linear plant only",
                 path);
        return -1;
    }
    return 0;
}

static PyObject *core_read_plant(PyObject *self, PyObject *args)
{
    (void)self;
    const char *path;
    PyObject *seq;
    if (!PyArg_ParseTuple(args, "sO:read_plant", &path, &seq)) {
        return NULL;
    }
    /* The drive's sections and the scenario are known after the caller's, as sixpole-sim
     * lists them, so an unknown key gets the same message; a file that has one is refused
     * below. */
    static const char *const drive_sections[] = {PF_DRIVE_SECTIONS, "scenario", NULL};
    const size_t n_drive = sizeof drive_sections / sizeof drive_sections[0] - 1;
    const char *sections[CORE_MAX_SECTIONS];
    PyObject *keep = NULL;
    if (get_sections(seq, sections, CORE_MAX_SECTIONS - n_drive, &keep) != 0) {
        return NULL;
    }
    size_t used = 0;
    while (sections[used] != NULL) {
        ++used;
    }
    for (size_t j = 0; j <= n_drive; ++j) {
        sections[used + j] = drive_sections[j];
    }
    pf_doc_t doc;
    pf_plant_t plant;
    pf_error_t err;
    int status = pf_open(&doc, path, &err);
    if (status == 0) {
        status = pf_read_plant(&doc, sections, &plant, &err);
        for (size_t j = 0; j < n_drive && status == 0; ++j) {
            const yaml_node_t *node = pf_section(&doc, drive_sections[j]);
            if (node != NULL) {
                pf_error_at(&err, &doc, node, drive_sections[j],
                            "the drive's sections (actuator, sensors, seed, load_profile) and "
                            "the scenario are "
                            "run by sixpole-sim and sixpole-emu; the Python package sixpole "
                            "does not carry them yet and would simulate the plant without "
                            "them: leave them out of the file given to it");
                status = -1;
            }
        }
        pf_close(&doc);
    }
    if (status == 0) {
        status = check_known_members(path, &plant, &err);
    }
    Py_DECREF(keep);
    if (status != 0) {
        PyErr_SetString(read_error, err.text);
        return NULL;
    }
    PyObject *masses = PyList_New(plant.n_masses);
    if (masses == NULL) {
        return NULL;
    }
    for (int i = 0; i < plant.n_masses; ++i) {
        const sp_component_t *c = &plant.components[i];
        PyObject *m = Py_BuildValue("(sdddddi)", plant.names[i], c->inertia_kg_m2,
                                    c->stiffness_nm_rad, c->damping_nms_rad, c->friction_nms_rad,
                                    c->gear_ratio, c->parent);
        if (m == NULL) {
            Py_DECREF(masses);
            return NULL;
        }
        PyList_SET_ITEM(masses, i, m);
    }
    return Py_BuildValue("(dN)", plant.step_s, masses);
}

static PyObject *core_read_section(PyObject *self, PyObject *args)
{
    (void)self;
    const char *path;
    const char *key;
    if (!PyArg_ParseTuple(args, "ss:read_section", &path, &key)) {
        return NULL;
    }
    pf_doc_t doc;
    pf_error_t err;
    if (pf_open(&doc, path, &err) != 0) {
        PyErr_SetString(read_error, err.text);
        return NULL;
    }
    PyObject *out = PyDict_New();
    yaml_node_t *map = out != NULL ? pf_section(&doc, key) : NULL;
    if (map != NULL && map->type == YAML_MAPPING_NODE) {
        for (yaml_node_pair_t *p = map->data.mapping.pairs.start;
             p < map->data.mapping.pairs.top; ++p) {
            yaml_node_t *k = yaml_document_get_node(&doc.doc, p->key);
            yaml_node_t *v = yaml_document_get_node(&doc.doc, p->value);
            if (k == NULL || v == NULL || k->type != YAML_SCALAR_NODE ||
                v->type != YAML_SCALAR_NODE) {
                continue;
            }
            PyObject *value = PyUnicode_FromStringAndSize((const char *)v->data.scalar.value,
                                                          (Py_ssize_t)v->data.scalar.length);
            if (value == NULL ||
                PyDict_SetItemString(out, (const char *)k->data.scalar.value, value) != 0) {
                Py_XDECREF(value);
                Py_CLEAR(out);
                break;
            }
            Py_DECREF(value);
        }
    }
    pf_close(&doc);
    return out;
}

static PyObject *core_param_name(PyObject *self, PyObject *arg)
{
    (void)self;
    const long p = PyLong_AsLong(arg);
    if (p == -1 && PyErr_Occurred()) {
        return NULL;
    }
    return PyUnicode_FromString(sp_param_name((sp_param_t)p));
}

static PyObject *core_status_str(PyObject *self, PyObject *arg)
{
    (void)self;
    const long s = PyLong_AsLong(arg);
    if (s == -1 && PyErr_Occurred()) {
        return NULL;
    }
    return PyUnicode_FromString(sp_status_str((int)s));
}

static PyMethodDef core_methods[] = {
    {"discretise", core_discretise, METH_VARARGS,
     "discretise(components, step_s, method, angles, real_float, isa) -> Kernel"},
    {"validate", core_validate, METH_VARARGS, "validate(components, angles)"},
    {"chain_model", core_chain_model, METH_VARARGS, "chain_model(components, a, b) -> nx"},
    {"transient", core_transient, METH_VARARGS, "transient(component, kind, t, out)"},
    {"component_tf", core_component_tf, METH_VARARGS, "component_tf(component, s, out)"},
    {"component_direct", core_component_direct, METH_O, "component_direct(component)"},
    {"read_plant", core_read_plant, METH_VARARGS,
     "read_plant(path, sections) -> (step_s, masses)"},
    {"read_section", core_read_section, METH_VARARGS,
     "read_section(path, key) -> scalars of a top-level mapping"},
    {"param_name", core_param_name, METH_O, "param_name(param) -> str"},
    {"status_str", core_status_str, METH_O, "status_str(status) -> str"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef core_module = {
    PyModuleDef_HEAD_INIT,
    .m_name = "sixpole._core",
    .m_doc = "The sixpole C library and plant-file reader (use the package sixpole).",
    .m_size = -1,
    .m_methods = core_methods,
};

PyMODINIT_FUNC PyInit__core(void);

PyMODINIT_FUNC PyInit__core(void)
{
    if (PyType_Ready(&kernel_type) < 0) {
        return NULL;
    }
    PyObject *m = PyModule_Create(&core_module);
    if (m == NULL) {
        return NULL;
    }
    read_error = PyErr_NewException("sixpole._core.ReadError", NULL, NULL);
    init_error = PyErr_NewException("sixpole._core.InitError", NULL, NULL);
    Py_INCREF(&kernel_type);
    if (read_error == NULL || init_error == NULL ||
        PyModule_AddObject(m, "Kernel", (PyObject *)&kernel_type) != 0 ||
        PyModule_AddObjectRef(m, "ReadError", read_error) != 0 ||
        PyModule_AddObjectRef(m, "InitError", init_error) != 0 ||
        PyModule_AddIntConstant(m, "MAX_MASSES", SP_MAX_MASSES) != 0 ||
        PyModule_AddIntConstant(m, "WARN_POLES", SP_WARN_POLES) != 0 ||
        PyModule_AddIntConstant(m, "WARN_UNSTABLE", SP_WARN_UNSTABLE) != 0 ||
        PyModule_AddIntConstant(m, "ERR_PARAMETER", SP_ERR_PARAMETER) != 0 ||
        PyModule_AddIntConstant(m, "ERR_COUNT", SP_ERR_COUNT) != 0 ||
        PyModule_AddIntConstant(m, "ERR_STEP", SP_ERR_STEP) != 0 ||
        PyModule_AddIntConstant(m, "ERR_NUMERIC", SP_ERR_NUMERIC) != 0 ||
        PyModule_AddIntConstant(m, "ERR_ARGUMENT", SP_ERR_ARGUMENT) != 0 ||
        PyModule_AddIntConstant(m, "PARAM_GEAR", sp_param_gear) != 0 ||
        PyModule_AddIntConstant(m, "PARAM_PARENT", sp_param_parent) != 0 ||
        PyModule_AddIntConstant(m, "PARAM_ISA", sp_param_isa) != 0 ||
        PyModule_AddIntConstant(m, "ISA_AUTO", (int)SP_ISA_AUTO) != 0 ||
        PyModule_AddIntConstant(m, "ISA_BASELINE", sp_isa_baseline) != 0 ||
        PyModule_AddIntConstant(m, "ISA_X86_64_V3", sp_isa_x86_64_v3) != 0 ||
        PyModule_AddIntConstant(m, "ISA_X86_64_V4", sp_isa_x86_64_v4) != 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
