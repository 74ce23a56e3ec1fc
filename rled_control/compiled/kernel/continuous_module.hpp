/* The module's functions of the compiled integrator (continuous.hpp, bdf.hpp): included by
 * closed_loop.cpp inside its anonymous namespace, after the buffer helpers it uses, so that it
 * holds no #include of its own. An integrator is a capsule whose context holds a reference to
 * its loop's capsule (the Bdf refers to the Loop). */

const char *INTEGRATOR = "rled_closed_loop.Integrator";

rled::Bdf *get_integrator(PyObject *capsule) {
  return (rled::Bdf *)PyCapsule_GetPointer(capsule, INTEGRATOR);
}

void delete_integrator(PyObject *capsule) {
  delete (rled::Bdf *)PyCapsule_GetPointer(capsule, INTEGRATOR);
  Py_XDECREF((PyObject *)PyCapsule_GetContext(capsule));
}

/* new_integrator(loop, horizon, rtol, atol, max_step) -> capsule */
PyObject *new_integrator(PyObject *, PyObject *const *args, Py_ssize_t nargs) {
  if (!arguments(nargs, 5, "new_integrator")) return NULL;
  Loop *loop = get_loop(args[0]);
  if (!loop) return NULL;
  double horizon = PyFloat_AsDouble(args[1]), rtol = PyFloat_AsDouble(args[2]);
  double atol = PyFloat_AsDouble(args[3]), max_step = PyFloat_AsDouble(args[4]);
  if (PyErr_Occurred()) return NULL;
  if (!(rtol > 0.0 && atol > 0.0 && max_step > 0.0 && std::isfinite(horizon))) {
    PyErr_SetString(PyExc_ValueError, "new_integrator: rtol, atol, max_step must be > 0");
    return NULL;
  }
  rled::Bdf *bdf = new rled::Bdf(*loop, horizon, rtol, atol, max_step);
  PyObject *result = PyCapsule_New(bdf, INTEGRATOR, delete_integrator);
  if (!result) {
    delete bdf;
    return NULL;
  }
  Py_INCREF(args[0]);
  PyCapsule_SetContext(result, args[0]);
  return result;
}

/* start_integrator(integrator, t0, x0) -> True, or False when a derivative is not finite
 * (integrator_failure says where): the solver from (t0, x0) without history */
PyObject *start_integrator(PyObject *, PyObject *const *args, Py_ssize_t nargs) {
  if (!arguments(nargs, 3, "start_integrator")) return NULL;
  rled::Bdf *bdf = get_integrator(args[0]);
  if (!bdf) return NULL;
  double t0 = PyFloat_AsDouble(args[1]);
  if (PyErr_Occurred()) return NULL;
  Buffer x0;
  if (get_buffer(args[2], x0, bdf->N, false, "x0")) return NULL;
  bool finite = true;
  Py_BEGIN_ALLOW_THREADS;
  try {
    bdf->start(t0, x0.data);
  } catch (const rled::NonFiniteDerivative &) {
    finite = false;
  }
  Py_END_ALLOW_THREADS;
  if (finite) Py_RETURN_TRUE;
  Py_RETURN_FALSE;
}

/* advance_integrator(integrator, times, states, index, t_stop, max_steps, max_state,
 *                    max_joint_velocity, budget_base, per_second, wall_seconds, crawl_step)
 *   -> (status, index): one stretch of continuous.hpp's advance; rows index.. of states
 *   (len(times), size) written as the steps pass their times */
PyObject *advance_integrator(PyObject *, PyObject *const *args, Py_ssize_t nargs) {
  if (!arguments(nargs, 12, "advance_integrator")) return NULL;
  rled::Bdf *bdf = get_integrator(args[0]);
  if (!bdf) return NULL;
  Buffer times, states;
  if (get_buffer(args[1], times, -1, false, "times")) return NULL;
  if (get_buffer(args[2], states, times.count * bdf->N, true, "states")) return NULL;
  rled::Stretch s;
  s.times = times.data;
  s.states = states.data;
  s.rows = times.count;
  s.index = PyLong_AsLongLong(args[3]);
  s.t_stop = PyFloat_AsDouble(args[4]);
  s.max_steps = PyLong_AsLongLong(args[5]);
  s.max_state = PyFloat_AsDouble(args[6]);
  s.max_joint_velocity = PyFloat_AsDouble(args[7]);
  s.budget_base = PyFloat_AsDouble(args[8]);
  s.per_second = PyFloat_AsDouble(args[9]);
  s.wall_seconds = PyFloat_AsDouble(args[10]);
  s.crawl_step = PyFloat_AsDouble(args[11]);
  if (PyErr_Occurred()) return NULL;
  if (s.index < 0 || s.index > s.rows || s.max_steps < 1) {
    PyErr_SetString(PyExc_ValueError, "advance_integrator: bad index or max_steps");
    return NULL;
  }
  int status;
  Py_BEGIN_ALLOW_THREADS;
  status = rled::advance(*bdf, s);
  Py_END_ALLOW_THREADS;
  return Py_BuildValue("(iL)", status, s.index);
}

/* integrator_state(integrator, y_out) -> (t, step size or nan, evaluations, steps,
 *   jacobians, factorizations); y_out receives the solver's state */
PyObject *integrator_state(PyObject *, PyObject *const *args, Py_ssize_t nargs) {
  if (!arguments(nargs, 2, "integrator_state")) return NULL;
  rled::Bdf *bdf = get_integrator(args[0]);
  if (!bdf) return NULL;
  Buffer y;
  if (get_buffer(args[1], y, bdf->N, true, "y")) return NULL;
  std::memcpy(y.data, bdf->y.data(), sizeof(double) * bdf->N);
  return Py_BuildValue("(ddLLLL)", bdf->t, bdf->step_size(), bdf->evaluations, bdf->steps,
                       bdf->jacobians, bdf->factorizations);
}

/* integrator_failure(integrator, x_out) -> t: where the derivative was not finite */
PyObject *integrator_failure(PyObject *, PyObject *const *args, Py_ssize_t nargs) {
  if (!arguments(nargs, 2, "integrator_failure")) return NULL;
  rled::Bdf *bdf = get_integrator(args[0]);
  if (!bdf) return NULL;
  Buffer x;
  if (get_buffer(args[1], x, bdf->N, true, "x")) return NULL;
  std::memcpy(x.data, bdf->bad_x.data(), sizeof(double) * bdf->N);
  return PyFloat_FromDouble(bdf->bad_t);
}

#define RLED_INTEGRATOR_METHODS                                                              \
  {"new_integrator", (PyCFunction)(void (*)(void))new_integrator, METH_FASTCALL, NULL},      \
      {"start_integrator", (PyCFunction)(void (*)(void))start_integrator, METH_FASTCALL,     \
       NULL},                                                                                \
      {"advance_integrator", (PyCFunction)(void (*)(void))advance_integrator, METH_FASTCALL, \
       NULL},                                                                                \
      {"integrator_state", (PyCFunction)(void (*)(void))integrator_state, METH_FASTCALL,     \
       NULL},                                                                                \
      {"integrator_failure", (PyCFunction)(void (*)(void))integrator_failure, METH_FASTCALL, \
       NULL},
