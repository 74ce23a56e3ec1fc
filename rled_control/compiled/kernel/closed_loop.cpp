/* The RLED closed loop in compiled code, as the CPython extension module `rled_closed_loop`:
 * the plant (4)-(5), the SP-ID law (9)-(15), (36)-(40), the continuous-time right-hand side
 * and the sampled-data loop of rled_control.simulation.run.
 *
 * Written by hand, compiled once per machine by rled_control.compiled.build (g++, against the
 * Pinocchio headers and library of the `pin` wheel). Every formula follows the Python code it
 * stands for, operation by operation, so that the two paths give the same trajectories to
 * round-off. The parts, one file each beside this one:
 *
 *   arm.hpp          the true arm, X = h(q), ABA      rled_control/arm/model.py  ArmModel
 *   plant.hpp        plant derivative, voltage limit  rled_control/plant/rled_plant.py
 *   stops.hpp        hard stops                       rled_control/plant/joint_stops.py
 *   spid.hpp         SP-ID step / advance             rled_control/controllers/spid/law.py
 *   reference_path.hpp  the moving set-point         rled_control/controllers/parts/reference_path.py
 *   saturation.hpp   Tanh, LinearSaturation           rled_control/controllers/parts/saturation.py
 *   barrier.hpp      the joint-limit barrier          rled_control/controllers/parts/limit_avoidance.py
 *   projection.hpp   the estimates' projections       rled_control/controllers/parts/projection.py
 *   loop.hpp         right-hand side, outputs, RK4    rled_control/simulation/run.py
 *   bdf.hpp          the stiff integrator             scipy.integrate.BDF
 *   continuous.hpp   the continuous loop's stretches  rled_control/simulation/continuous.py
 *   continuous_module.hpp  the integrator's module functions (included below)
 *   this file        the module; the sampled loop     rled_control/simulation/run.py
 *
 * and layout.hpp, generated at build time from the float layouts declared once in
 * rled_control/compiled/packing.py: each description array is read by its fields' names.
 *
 * Pinocchio stays the source of the rigid-body dynamics (pinocchio::aba and
 * pinocchio::forwardKinematics of libpinocchio_default, on a Model rebuilt joint by joint
 * from the arm's own pin.Model) and the generated regressor the source of the kinematics
 * (its compiled C functions, called through the addresses its extension module reports).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include "continuous.hpp"

#include <chrono>
#include <cstring>

/* ------------------------------------------------------------------------ Python module */
namespace {

using rled::Loop;

const char *CAPSULE = "rled_closed_loop.Loop";

struct Buffer {
  Py_buffer view;
  bool held = false;
  std::vector<double> copy;  // a strided input, made contiguous
  double *data = nullptr;
  Py_ssize_t count = 0;
  ~Buffer() {
    if (held) PyBuffer_Release(&view);
  }
};

/* a float64 buffer; ``expected`` < 0 accepts any length; a strided input is copied */
int get_buffer(PyObject *object, Buffer &buffer, Py_ssize_t expected, bool writable,
               const char *what) {
  int flags = PyBUF_FORMAT | PyBUF_STRIDES | (writable ? PyBUF_WRITABLE : 0);
  if (PyObject_GetBuffer(object, &buffer.view, flags) != 0) return -1;
  buffer.held = true;
  const char *format = buffer.view.format;
  size_t length = format ? std::strlen(format) : 0;
  if (buffer.view.itemsize != (Py_ssize_t)sizeof(double) || length == 0 ||
      format[length - 1] != 'd') {
    PyErr_Format(PyExc_TypeError, "%s: expected float64 values", what);
    return -1;
  }
  buffer.count = buffer.view.len / (Py_ssize_t)sizeof(double);
  if (expected >= 0 && buffer.count != expected) {
    PyErr_Format(PyExc_ValueError, "%s: expected %zd values, got %zd", what, expected,
                 buffer.count);
    return -1;
  }
  if (PyBuffer_IsContiguous(&buffer.view, 'C')) {
    buffer.data = (double *)buffer.view.buf;
    return 0;
  }
  if (writable || buffer.view.ndim != 1) {
    PyErr_Format(PyExc_ValueError, "%s: expected a contiguous array", what);
    return -1;
  }
  buffer.copy.resize(buffer.count);
  const char *base = (const char *)buffer.view.buf;
  for (Py_ssize_t i = 0; i < buffer.count; ++i)
    buffer.copy[i] = *(const double *)(base + i * buffer.view.strides[0]);
  buffer.data = buffer.copy.data();
  return 0;
}

int get_integers(PyObject *object, Py_buffer &view, const char *what) {
  if (PyObject_GetBuffer(object, &view, PyBUF_FORMAT | PyBUF_C_CONTIGUOUS) != 0) return -1;
  const char *format = view.format;
  size_t length = format ? std::strlen(format) : 0;
  if (view.itemsize != 8 || length == 0 ||
      (format[length - 1] != 'q' && format[length - 1] != 'l')) {
    PyBuffer_Release(&view);
    PyErr_Format(PyExc_TypeError, "%s: expected int64 values", what);
    return -1;
  }
  return 0;
}

Loop *get_loop(PyObject *capsule) {
  return (Loop *)PyCapsule_GetPointer(capsule, CAPSULE);
}

void delete_loop(PyObject *capsule) {
  delete (Loop *)PyCapsule_GetPointer(capsule, CAPSULE);
}

bool arguments(Py_ssize_t given, Py_ssize_t expected, const char *name) {
  if (given == expected) return true;
  PyErr_Format(PyExc_TypeError, "%s takes %zd arguments, got %zd", name, expected, given);
  return false;
}

/* new_loop(arm_ints, arm_floats, plant_floats, controller_code, controller_ints,
 *          pointers, controller_floats) -> capsule */
PyObject *new_loop(PyObject *, PyObject *const *args, Py_ssize_t nargs) {
  if (!arguments(nargs, 7, "new_loop")) return NULL;
  Py_buffer arm_ints, controller_ints, pointers;
  Buffer arm_floats, plant_floats, controller_floats;
  if (get_integers(args[0], arm_ints, "arm_ints") != 0) return NULL;
  if (get_integers(args[4], controller_ints, "controller_ints") != 0) {
    PyBuffer_Release(&arm_ints);
    return NULL;
  }
  if (get_integers(args[5], pointers, "pointers") != 0) {
    PyBuffer_Release(&arm_ints);
    PyBuffer_Release(&controller_ints);
    return NULL;
  }
  long code = PyLong_AsLong(args[3]);
  PyObject *result = NULL;
  if (!(code == -1 && PyErr_Occurred()) && pointers.len == 5 * 8 &&
      get_buffer(args[1], arm_floats, -1, false, "arm_floats") == 0 &&
      get_buffer(args[2], plant_floats, -1, false, "plant_floats") == 0 &&
      get_buffer(args[6], controller_floats, -1, false, "controller_floats") == 0) {
    try {
      Loop *loop = new Loop((const long long *)arm_ints.buf, arm_ints.len / 8, arm_floats.data,
                            arm_floats.count, plant_floats.data, plant_floats.count, (int)code,
                            (const long long *)controller_ints.buf, controller_ints.len / 8,
                            (const long long *)pointers.buf, controller_floats.data,
                            controller_floats.count);
      result = PyCapsule_New(loop, CAPSULE, delete_loop);
      if (result == NULL) delete loop;
    } catch (const std::exception &error) {
      PyErr_SetString(PyExc_ValueError, error.what());
    }
  } else if (!PyErr_Occurred()) {
    PyErr_SetString(PyExc_ValueError, "pointers: expected 5 function addresses");
  }
  PyBuffer_Release(&arm_ints);
  PyBuffer_Release(&controller_ints);
  PyBuffer_Release(&pointers);
  return result;
}

/* sizes(loop) -> (n, m, plant state size, controller state size) */
PyObject *sizes(PyObject *, PyObject *const *args, Py_ssize_t nargs) {
  if (!arguments(nargs, 1, "sizes")) return NULL;
  Loop *loop = get_loop(args[0]);
  if (!loop) return NULL;
  return Py_BuildValue("(iiii)", loop->n, loop->m, loop->plant_size, loop->controller->size);
}

/* measure(loop, q, X_out) */
PyObject *measure(PyObject *, PyObject *const *args, Py_ssize_t nargs) {
  if (!arguments(nargs, 3, "measure")) return NULL;
  Loop *loop = get_loop(args[0]);
  if (!loop) return NULL;
  Buffer q, X;
  if (get_buffer(args[1], q, loop->n, false, "q") || get_buffer(args[2], X, loop->m, true, "X"))
    return NULL;
  loop->arm.position(q.data, X.data);
  Py_RETURN_NONE;
}

/* plant_derivative(loop, xp, u, out) */
PyObject *plant_derivative(PyObject *, PyObject *const *args, Py_ssize_t nargs) {
  if (!arguments(nargs, 4, "plant_derivative")) return NULL;
  Loop *loop = get_loop(args[0]);
  if (!loop) return NULL;
  Buffer x, u, out;
  if (get_buffer(args[1], x, loop->plant_size, false, "state") ||
      get_buffer(args[2], u, loop->n, false, "u") ||
      get_buffer(args[3], out, loop->plant_size, true, "out"))
    return NULL;
  loop->plant.derivative(loop->arm, x.data, u.data, out.data);
  Py_RETURN_NONE;
}

/* controller_step(loop, X, q, qd, I, xc, u_out, xc_dot_out, I_d_out, I_d_dot_out) */
PyObject *controller_step(PyObject *, PyObject *const *args, Py_ssize_t nargs) {
  if (!arguments(nargs, 10, "controller_step")) return NULL;
  Loop *loop = get_loop(args[0]);
  if (!loop) return NULL;
  int n = loop->n, c = loop->controller->size;
  Buffer X, q, qd, I, xc, u, xc_dot, I_d, I_d_dot;
  if (get_buffer(args[1], X, loop->m, false, "X") || get_buffer(args[2], q, n, false, "q") ||
      get_buffer(args[3], qd, n, false, "qd") || get_buffer(args[4], I, n, false, "I") ||
      get_buffer(args[5], xc, c, false, "state") || get_buffer(args[6], u, n, true, "u") ||
      get_buffer(args[7], xc_dot, c, true, "state_derivative") ||
      get_buffer(args[8], I_d, n, true, "I_d") || get_buffer(args[9], I_d_dot, n, true, "I_d_dot"))
    return NULL;
  loop->controller->step(X.data, q.data, qd.data, I.data, xc.data, u.data, xc_dot.data,
                         I_d.data, I_d_dot.data);
  Py_RETURN_NONE;
}

/* controller_advance(loop, state, state_derivative, dt): the digital controller's update
 * ξ ← Π(ξ + Δt ξ̇) (Controller.advance), in place on state */
PyObject *controller_advance(PyObject *, PyObject *const *args, Py_ssize_t nargs) {
  if (!arguments(nargs, 4, "controller_advance")) return NULL;
  Loop *loop = get_loop(args[0]);
  if (!loop) return NULL;
  int c = loop->controller->size;
  Buffer xc, xc_dot;
  if (get_buffer(args[1], xc, c, true, "state") ||
      get_buffer(args[2], xc_dot, c, false, "state_derivative"))
    return NULL;
  double dt = PyFloat_AsDouble(args[3]);
  if (dt == -1.0 && PyErr_Occurred()) return NULL;
  loop->controller->advance(xc.data, xc_dot.data, dt);
  Py_RETURN_NONE;
}

/* time_step(loop, X, q, qd, I, xc, count) -> seconds per controller step, timed in here */
PyObject *time_step(PyObject *, PyObject *const *args, Py_ssize_t nargs) {
  if (!arguments(nargs, 7, "time_step")) return NULL;
  Loop *loop = get_loop(args[0]);
  if (!loop) return NULL;
  int n = loop->n, c = loop->controller->size;
  Buffer X, q, qd, I, xc;
  if (get_buffer(args[1], X, loop->m, false, "X") || get_buffer(args[2], q, n, false, "q") ||
      get_buffer(args[3], qd, n, false, "qd") || get_buffer(args[4], I, n, false, "I") ||
      get_buffer(args[5], xc, c, false, "state"))
    return NULL;
  long count = PyLong_AsLong(args[6]);
  if (count < 1) {
    if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "count must be >= 1");
    return NULL;
  }
  std::vector<double> u(n), derivative(c), I_d(n);
  auto start = std::chrono::steady_clock::now();
  Py_BEGIN_ALLOW_THREADS;
  for (long i = 0; i < count; ++i)
    loop->controller->step(X.data, q.data, qd.data, I.data, xc.data, u.data(), derivative.data(),
                           I_d.data(), nullptr);
  Py_END_ALLOW_THREADS;
  std::chrono::duration<double> elapsed = std::chrono::steady_clock::now() - start;
  return PyFloat_FromDouble(elapsed.count() / (double)count);
}

/* rhs(loop, t, x, dx_out) -> True when the derivative is finite */
PyObject *rhs(PyObject *, PyObject *const *args, Py_ssize_t nargs) {
  if (!arguments(nargs, 4, "rhs")) return NULL;
  Loop *loop = get_loop(args[0]);
  if (!loop) return NULL;
  Buffer x, dx;
  if (get_buffer(args[2], x, loop->size, false, "x") ||
      get_buffer(args[3], dx, loop->size, true, "dx"))
    return NULL;
  if (loop->rhs(x.data, dx.data)) Py_RETURN_TRUE;
  Py_RETURN_FALSE;
}

/* outputs(loop, states (N, size), X_out (N, m), I_d_out (N, n), u_out (N, n)) */
PyObject *outputs(PyObject *, PyObject *const *args, Py_ssize_t nargs) {
  if (!arguments(nargs, 5, "outputs")) return NULL;
  Loop *loop = get_loop(args[0]);
  if (!loop) return NULL;
  Buffer states, X, I_d, u;
  if (get_buffer(args[1], states, -1, false, "states")) return NULL;
  Py_ssize_t rows = states.count / loop->size;
  if (rows * loop->size != states.count || states.view.ndim != 2) {
    PyErr_SetString(PyExc_ValueError, "states: expected (N, size) rows");
    return NULL;
  }
  if (get_buffer(args[2], X, rows * loop->m, true, "X") ||
      get_buffer(args[3], I_d, rows * loop->n, true, "I_d") ||
      get_buffer(args[4], u, rows * loop->n, true, "u"))
    return NULL;
  Py_BEGIN_ALLOW_THREADS;
  for (Py_ssize_t k = 0; k < rows; ++k)
    loop->outputs(states.data + k * loop->size, X.data + k * loop->m, I_d.data + k * loop->n,
                  u.data + k * loop->n);
  Py_END_ALLOW_THREADS;
  Py_RETURN_NONE;
}

/* sampled(loop, xp, xc, first, last, count, period, horizon, substeps, stride, noise,
 *         position_std, velocity_std, max_state, max_joint_velocity,
 *         record_t, record_x, record_X, record_I_d, record_u, recorded)
 *   -> (next sample, recorded, status)
 * Samples first..last of simulation._run_sampled, xp and xc updated in place; noise is None
 * or (last - first + 1, m + n) standard normal draws (X's, then q̇'s, per sample). */
PyObject *sampled(PyObject *, PyObject *const *args, Py_ssize_t nargs) {
  if (!arguments(nargs, 21, "sampled")) return NULL;
  Loop *loop = get_loop(args[0]);
  if (!loop) return NULL;
  int n = loop->n, m = loop->m, plant_size = loop->plant_size;
  int c = loop->controller->size, size = loop->size;
  Buffer xp, xc, noise, record_t, record_x, record_X, record_I_d, record_u;
  if (get_buffer(args[1], xp, plant_size, true, "xp") ||
      get_buffer(args[2], xc, c, true, "xc"))
    return NULL;
  long long first = PyLong_AsLongLong(args[3]), last = PyLong_AsLongLong(args[4]);
  long long count = PyLong_AsLongLong(args[5]);
  double period = PyFloat_AsDouble(args[6]), horizon = PyFloat_AsDouble(args[7]);
  long long substeps = PyLong_AsLongLong(args[8]), stride = PyLong_AsLongLong(args[9]);
  bool noisy = args[10] != Py_None;
  double position_std = PyFloat_AsDouble(args[11]), velocity_std = PyFloat_AsDouble(args[12]);
  double max_state = PyFloat_AsDouble(args[13]);
  double max_joint_velocity = PyFloat_AsDouble(args[14]);
  long long recorded = PyLong_AsLongLong(args[20]);
  if (PyErr_Occurred()) return NULL;
  if (first < 0 || last < first || last > count || substeps < 1 || stride < 1) {
    PyErr_SetString(PyExc_ValueError, "sampled: bad sample range, substeps or stride");
    return NULL;
  }
  if (noisy && get_buffer(args[10], noise, (last - first + 1) * (m + n), false, "noise"))
    return NULL;
  if (get_buffer(args[15], record_t, -1, true, "record_t")) return NULL;
  Py_ssize_t rows = record_t.count;
  if (get_buffer(args[16], record_x, rows * size, true, "record_x") ||
      get_buffer(args[17], record_X, rows * m, true, "record_X") ||
      get_buffer(args[18], record_I_d, rows * n, true, "record_I_d") ||
      get_buffer(args[19], record_u, rows * n, true, "record_u"))
    return NULL;
  long long k = first;
  int status = rled::CONTINUE;
  bool overflow = false;
  Py_BEGIN_ALLOW_THREADS;
  double *p = xp.data, *x = xc.data;
  double *X = loop->X.data(), *u = loop->u.data(), *I_d = loop->I_d.data();
  double *derivative = loop->controller_derivative.data();
  for (; k <= last; ++k) {
    double t = (double)k * period;
    if (t > horizon) t = horizon;  // min(k * period, horizon)
    loop->arm.position(p, X);
    const double *seen_X = X, *seen_qd = p + n;
    if (noisy) {
      const double *draws = noise.data + (k - first) * (m + n);
      for (int i = 0; i < m; ++i) loop->seen_X[i] = X[i] + position_std * draws[i];
      for (int i = 0; i < n; ++i) loop->seen_qd[i] = p[n + i] + velocity_std * draws[m + i];
      seen_X = loop->seen_X.data();
      seen_qd = loop->seen_qd.data();
    }
    loop->controller->step(seen_X, p, seen_qd, p + 2 * n, x, u, derivative, I_d, nullptr);
    loop->plant.clip(u);
    if (k % stride == 0 || k == count) {
      if (recorded >= rows) {
        overflow = true;
        break;
      }
      record_t.data[recorded] = t;
      std::memcpy(record_x.data + recorded * size, p, sizeof(double) * plant_size);
      std::memcpy(record_x.data + recorded * size + plant_size, x, sizeof(double) * c);
      std::memcpy(record_X.data + recorded * m, X, sizeof(double) * m);
      std::memcpy(record_I_d.data + recorded * n, I_d, sizeof(double) * n);
      std::memcpy(record_u.data + recorded * n, u, sizeof(double) * n);
      ++recorded;
    }
    if (k == count) {
      status = rled::FINISHED;
      break;
    }
    double dt = horizon - t;
    if (period < dt) dt = period;  // min(period, horizon - t)
    double h = dt / (double)substeps;
    for (long long j = 0; j < substeps; ++j) loop->rk4(p, u, h);
    loop->controller->advance(x, derivative, dt);
    if (!loop->within_bounds(p, x, max_state, max_joint_velocity)) {
      status = rled::DIVERGED;
      break;
    }
  }
  Py_END_ALLOW_THREADS;
  if (overflow) {
    PyErr_SetString(PyExc_ValueError, "sampled: the record arrays are full");
    return NULL;
  }
  return Py_BuildValue("(LLi)", k, recorded, status);
}

/* layout(name, n, m, l, k) -> (size, ((field, offset, count), ...)): the spans the compiled
 * layout.hpp gives the float layout `name` at (n, m, l, k) */
PyObject *layout(PyObject *, PyObject *const *args, Py_ssize_t nargs) {
  if (!arguments(nargs, 5, "layout")) return NULL;
  const char *name = PyUnicode_AsUTF8(args[0]);
  if (!name) return NULL;
  long long n = PyLong_AsLongLong(args[1]), m = PyLong_AsLongLong(args[2]);
  long long l = PyLong_AsLongLong(args[3]), k = PyLong_AsLongLong(args[4]);
  if (PyErr_Occurred()) return NULL;
  std::vector<std::pair<const char *, rled::Span>> spans;
  std::ptrdiff_t size = rled::layout::named_spans(name, n, m, l, k, spans);
  if (size < 0) {
    PyErr_Format(PyExc_KeyError, "no float layout %R in the kernel", args[0]);
    return NULL;
  }
  PyObject *fields = PyTuple_New((Py_ssize_t)spans.size());
  if (!fields) return NULL;
  for (size_t i = 0; i < spans.size(); ++i) {
    PyObject *item = Py_BuildValue("(snn)", spans[i].first, (Py_ssize_t)spans[i].second.offset,
                                   (Py_ssize_t)spans[i].second.count);
    if (!item) {
      Py_DECREF(fields);
      return NULL;
    }
    PyTuple_SET_ITEM(fields, (Py_ssize_t)i, item);
  }
  return Py_BuildValue("(nN)", (Py_ssize_t)size, fields);
}

#include "continuous_module.hpp"

PyMethodDef methods[] = {
    {"new_loop", (PyCFunction)(void (*)(void))new_loop, METH_FASTCALL, NULL},
    {"sizes", (PyCFunction)(void (*)(void))sizes, METH_FASTCALL, NULL},
    {"measure", (PyCFunction)(void (*)(void))measure, METH_FASTCALL, NULL},
    {"plant_derivative", (PyCFunction)(void (*)(void))plant_derivative, METH_FASTCALL, NULL},
    {"controller_step", (PyCFunction)(void (*)(void))controller_step, METH_FASTCALL, NULL},
    {"controller_advance", (PyCFunction)(void (*)(void))controller_advance, METH_FASTCALL,
     NULL},
    {"time_step", (PyCFunction)(void (*)(void))time_step, METH_FASTCALL, NULL},
    {"rhs", (PyCFunction)(void (*)(void))rhs, METH_FASTCALL, NULL},
    {"outputs", (PyCFunction)(void (*)(void))outputs, METH_FASTCALL, NULL},
    {"sampled", (PyCFunction)(void (*)(void))sampled, METH_FASTCALL, NULL},
    {"layout", (PyCFunction)(void (*)(void))layout, METH_FASTCALL, NULL},
    RLED_INTEGRATOR_METHODS
    {NULL, NULL, 0, NULL}};

struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "rled_closed_loop", NULL, -1, methods};

}  // namespace

PyMODINIT_FUNC PyInit_rled_closed_loop(void) { return PyModule_Create(&module); }
