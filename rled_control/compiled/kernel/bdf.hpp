/* The continuous mode's stiff integrator in the kernel: scipy.integrate.BDF (SciPy's
 * _ivp/bdf.py, the variable-order NDF/BDF of orders 1-5 with quasi-constant step size of
 * Shampine & Reichelt, "The MATLAB ODE suite", 1997) ported step for step, with its
 * finite-difference Jacobian (num_jac of _ivp/common.py, with its per-column step factors) and
 * its initial step (select_initial_step, Hairer-Nørsett-Wanner II.4), on the closed loop's
 * right-hand side (Loop::rhs). Dense LU by Eigen (PartialPivLU, what lu_factor computes).
 *
 * Why this and not Odeint's rosenbrock4 (in the pin wheel's Boost): a Rosenbrock method
 * needs the exact Jacobian and a new LU at every step; on the Panda's 77-state loop that is 78
 * right-hand sides per step, while SciPy's BDF reuses one Jacobian over many steps (measured:
 * 23 Jacobians and 146 LUs in a whole 10 s run, 1,491 right-hand sides in all). Porting the
 * method the runs already use also keeps their step sequence, and so their outcomes, close to
 * the SciPy path's (agreement at the tolerance: tests/test_compiled_integrator.py).
 *
 * Differences from SciPy, none of which change the method: t runs forward only; the
 * right-hand side's non-finite value stops the run at once (NonFiniteDerivative, as the
 * Python path's rhs raises Diverged), so solve_bdf_system's own finiteness break never acts.
 */
#pragma once

#include "loop.hpp"

#include <Eigen/LU>

#include <algorithm>
#include <limits>

namespace rled {

/* thrown by Bdf::fun when the closed loop's derivative is not finite (bad_t, bad_x say where) */
struct NonFiniteDerivative {};

struct Bdf {
  static constexpr int MAX_ORDER = 5, NEWTON_MAXITER = 4;
  static constexpr double MIN_FACTOR = 0.2, MAX_FACTOR = 10.0;
  static constexpr double EPS = std::numeric_limits<double>::epsilon();

  Loop &loop;
  int N;
  double rtol, atol, max_step, t_bound, newton_tol;
  double t = 0.0, t_old = 0.0, h_abs = 0.0;
  bool stepped = false;  // a step since the last start (step_size defined)
  int order = 1, n_equal_steps = 0;
  long long evaluations = 0, jacobians = 0, factorizations = 0, steps = 0;
  double gamma[MAX_ORDER + 1], alpha[MAX_ORDER + 1], error_const[MAX_ORDER + 1];
  Eigen::VectorXd y, f, f_new, trial, y_predict, psi, d, dy, scale, y_new;
  Eigen::VectorXd jac_factor, y_scale, h_jac, max_diff, diff_scale, diff_new;
  Eigen::MatrixXd D;  // (N, MAX_ORDER + 3): column j is SciPy's D[j]
  Eigen::MatrixXd D_scratch;  // (N, MAX_ORDER + 1): change_D's product
  Eigen::MatrixXd J, M;
  Eigen::PartialPivLU<Eigen::MatrixXd> lu;
  Eigen::VectorXi row_of;  // lu's row permutation: row i of P b is b[row_of[i]]
  Eigen::VectorXd inverse_diagonal;  // 1 / U's diagonal
  bool lu_valid = false, has_factor = false;
  double bad_t = 0.0;
  Eigen::VectorXd bad_x;  // the state whose derivative was not finite

  Bdf(Loop &closed_loop, double horizon, double relative, double absolute, double largest)
      : loop(closed_loop), N(closed_loop.size), rtol(relative), atol(absolute),
        max_step(largest), t_bound(horizon) {
    const double kappa[MAX_ORDER + 1] = {0.0, -0.1850, -1.0 / 9.0, -0.0823, -0.0415, 0.0};
    gamma[0] = 0.0;
    for (int j = 1; j <= MAX_ORDER; ++j) gamma[j] = gamma[j - 1] + 1.0 / j;
    for (int j = 0; j <= MAX_ORDER; ++j) {
      alpha[j] = (1.0 - kappa[j]) * gamma[j];
      error_const[j] = kappa[j] * gamma[j] + 1.0 / (j + 1);
    }
    newton_tol = std::max(10.0 * EPS / rtol, std::min(0.03, std::sqrt(rtol)));
    for (auto *v : {&y, &f, &f_new, &trial, &y_predict, &psi, &d, &dy, &scale, &y_new,
                    &jac_factor, &y_scale, &h_jac, &max_diff, &diff_scale, &diff_new, &bad_x})
      v->resize(N);
    row_of.resize(N);
    inverse_diagonal.resize(N);
    D.resize(N, MAX_ORDER + 3);
    D_scratch.resize(N, MAX_ORDER + 1);
    J.resize(N, N);
    M.resize(N, N);
  }

  static double rms(const Eigen::VectorXd &x) { return x.norm() / std::sqrt((double)x.size()); }

  /* rms(factor * x / scale) without a temporary (the same sums as rms of that vector) */
  template <class Vector>
  static double scaled_rms(double factor, const Vector &x, const Eigen::VectorXd &scale) {
    const Eigen::Index size = scale.size();
    double sum = 0.0;
    for (Eigen::Index i = 0; i < size; ++i) {
      double value = factor * x[i] / scale[i];
      sum += value * value;
    }
    return std::sqrt(sum) / std::sqrt((double)size);
  }

  /* the closed loop's derivative, counted; NonFiniteDerivative when it is not finite */
  void fun(double time, const Eigen::VectorXd &x, Eigen::VectorXd &out) {
    ++evaluations;
    if (!loop.rhs(x.data(), out.data())) {
      bad_t = time;
      bad_x = x;
      throw NonFiniteDerivative();
    }
  }

  /* BDF.__init__ from (t0, x0): the first derivative, the initial step, the Jacobian; the
   * Jacobian's step factors are kept across restarts (SciPy starts them afresh: immaterial) */
  void start(double t0, const double *x0) {
    t = t0;
    t_old = t0;
    stepped = false;
    y = Eigen::Map<const Eigen::VectorXd>(x0, N);
    fun(t, y, f);
    h_abs = initial_step();
    jacobian(t, y);
    D.col(0) = y;
    D.col(1) = f * h_abs;
    order = 1;
    n_equal_steps = 0;
    lu_valid = false;
  }

  /* select_initial_step(order = 1); f holds f(t, y) */
  double initial_step() {
    double interval = t_bound - t;
    if (interval == 0.0) return 0.0;
    scale = (atol + y.array().abs() * rtol).matrix();
    double d0 = rms((y.array() / scale.array()).matrix());
    double d1 = rms((f.array() / scale.array()).matrix());
    double h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
    h0 = std::min(h0, interval);
    trial = y + h0 * f;
    fun(t + h0, trial, f_new);
    double d2 = rms(((f_new - f).array() / scale.array()).matrix()) / h0;
    double h1 = (d1 <= 1e-15 && d2 <= 1e-15) ? std::max(1e-6, h0 * 1e-3)
                                             : std::pow(0.01 / std::max(d1, d2), 0.5);
    return std::min(std::min(100.0 * h0, h1), std::min(interval, max_step));
  }

  /* num_jac (dense) at (time, x) into J, with SciPy's adaptive step factors */
  void jacobian(double time, const Eigen::VectorXd &x) {
    ++jacobians;
    const double reject = std::pow(EPS, 0.875), small = std::pow(EPS, 0.75);
    const double big = std::pow(EPS, 0.25), min_factor = 1e3 * EPS;
    Eigen::VectorXd &f0 = y_new;  // scratch: f(time, x)
    fun(time, x, f0);
    if (!has_factor) {
      jac_factor.setConstant(std::sqrt(EPS));
      has_factor = true;
    }
    for (int i = 0; i < N; ++i) {
      double sign = f0[i] >= 0.0 ? 1.0 : -1.0;
      y_scale[i] = sign * std::max(atol, std::fabs(x[i]));
      h_jac[i] = (x[i] + jac_factor[i] * y_scale[i]) - x[i];
      while (h_jac[i] == 0.0) {
        jac_factor[i] *= 10.0;
        h_jac[i] = (x[i] + jac_factor[i] * y_scale[i]) - x[i];
      }
    }
    trial = x;
    for (int i = 0; i < N; ++i) {
      trial[i] = x[i] + h_jac[i];
      fun(time, trial, f_new);
      J.col(i) = f_new - f0;
      Eigen::Index at;
      max_diff[i] = J.col(i).cwiseAbs().maxCoeff(&at);
      diff_scale[i] = std::max(std::fabs(f0[at]), std::fabs(f_new[at]));
      if (max_diff[i] < reject * diff_scale[i]) {  // the difference is round-off: a larger step
        double factor = 10.0 * jac_factor[i];
        double h_new = (x[i] + factor * y_scale[i]) - x[i];
        trial[i] = x[i] + h_new;
        fun(time, trial, f_new);
        diff_new = f_new - f0;
        Eigen::Index at_new;
        double max_new = diff_new.cwiseAbs().maxCoeff(&at_new);
        double scale_new = std::max(std::fabs(f0[at_new]), std::fabs(f_new[at_new]));
        if (max_diff[i] * scale_new < max_new * diff_scale[i]) {
          jac_factor[i] = factor;
          h_jac[i] = h_new;
          J.col(i) = diff_new;
          diff_scale[i] = scale_new;
          max_diff[i] = max_new;
        }
      }
      trial[i] = x[i];
      J.col(i) /= h_jac[i];
      if (max_diff[i] < small * diff_scale[i])
        jac_factor[i] *= 10.0;
      else if (max_diff[i] > big * diff_scale[i])
        jac_factor[i] *= 0.1;
      jac_factor[i] = std::max(jac_factor[i], min_factor);
    }
  }

  typedef Eigen::Matrix<double, MAX_ORDER + 1, MAX_ORDER + 1> Small;

  /* compute_R(order, factor), in the leading (k + 1) block of R */
  static void compute_R(int k, double factor, Small &R) {
    R.setZero();
    R.row(0).setOnes();
    for (int i = 1; i <= k; ++i)
      for (int j = 1; j <= k; ++j) R(i, j) = (i - 1 - factor * j) / (double)i;
    for (int i = 1; i <= k; ++i) R.row(i) = R.row(i).cwiseProduct(R.row(i - 1));
  }

  /* change_D: the differences rescaled to a step ``factor`` times the old one (no heap) */
  void change_D(int k, double factor) {
    Small R, U, RU;
    compute_R(k, factor, R);
    compute_R(k, 1.0, U);
    RU.noalias() = R * U;
    for (int j = 0; j <= k; ++j) {
      D_scratch.col(j).setZero();
      for (int i = 0; i <= k; ++i) D_scratch.col(j) += D.col(i) * RU(i, j);
    }
    D.leftCols(k + 1) = D_scratch.leftCols(k + 1);
  }

  void factorize(double c) {
    M = -c * J;
    M.diagonal().array() += 1.0;
    lu.compute(M);
    const Eigen::VectorXi &moved_to = lu.permutationP().indices();  // (P b)[moved_to[i]] = b[i]
    for (int i = 0; i < N; ++i) row_of[moved_to[i]] = i;
    inverse_diagonal = lu.matrixLU().diagonal().cwiseInverse();
    ++factorizations;
    lu_valid = true;
  }

  /* solve_bdf_system; d and y_new hold the result; returns converged, n_iter in iterations */
  bool newton(double t_new, double c, int &iterations) {
    d.setZero();
    y_new = y_predict;
    double dy_norm_old = -1.0;
    for (int k = 0; k < NEWTON_MAXITER; ++k) {
      iterations = k + 1;
      fun(t_new, y_new, f_new);
      for (int i = 0; i < N; ++i) trial[i] = c * f_new[i] - psi[i] - d[i];
      solve(trial, dy);
      double dy_norm = scaled_rms(1.0, dy, scale);
      bool has_rate = dy_norm_old >= 0.0;
      double rate = has_rate ? dy_norm / dy_norm_old : 0.0;
      if (has_rate &&
          (rate >= 1.0 || std::pow(rate, NEWTON_MAXITER - k) / (1.0 - rate) * dy_norm > newton_tol))
        return false;
      y_new += dy;
      d += dy;
      if (dy_norm == 0.0 || (has_rate && rate / (1.0 - rate) * dy_norm < newton_tol)) return true;
      dy_norm_old = dy_norm;
    }
    return false;
  }

  /* x = M⁻¹ b by lu's factors P M = L U: forward, then back substitution, by columns, with
   * the reciprocals of U's diagonal (a division's latency per row is most of a small solve) */
  void solve(const Eigen::VectorXd &b, Eigen::VectorXd &x) const {
    typedef Eigen::Map<Eigen::VectorXd> Part;
    typedef Eigen::Map<const Eigen::VectorXd> ConstPart;
    const int size = N;
    const double *factors = lu.matrixLU().data();  // column-major
    double *out = x.data();
    for (int i = 0; i < size; ++i) out[i] = b[row_of[i]];
    for (int j = 0; j + 1 < size; ++j) {
      const double *column = factors + (std::ptrdiff_t)j * size;
      Part(out + j + 1, size - j - 1) -= out[j] * ConstPart(column + j + 1, size - j - 1);
    }
    for (int j = size - 1; j > 0; --j) {
      const double *column = factors + (std::ptrdiff_t)j * size;
      out[j] *= inverse_diagonal[j];
      Part(out, j) -= out[j] * ConstPart(column, j);
    }
    out[0] *= inverse_diagonal[0];
  }

  bool finished() const { return t >= t_bound; }
  double step_size() const { return stepped ? t - t_old : std::nan(""); }

  /* OdeSolver.step with BDF._step_impl; false when the step size fell below the spacing of
   * the numbers at t (SciPy's TOO_SMALL_STEP) */
  bool step() {
    double t0 = t;
    double min_step = 10.0 * std::fabs(std::nextafter(t, INFINITY) - t);
    double h = h_abs;
    if (h_abs > max_step) {
      h = max_step;
      change_D(order, max_step / h_abs);
      n_equal_steps = 0;
    } else if (h_abs < min_step) {
      h = min_step;
      change_D(order, min_step / h_abs);
      n_equal_steps = 0;
    }
    bool current_jac = false;
    double t_new = t, safety = 0.0, error_norm = 0.0;
    while (true) {
      if (h < min_step) return false;
      t_new = t + h;
      if (t_new - t_bound > 0.0) {
        t_new = t_bound;
        change_D(order, std::fabs(t_new - t) / h);
        n_equal_steps = 0;
        lu_valid = false;
      }
      h = t_new - t;
      y_predict = D.leftCols(order + 1).rowwise().sum();
      scale = (atol + rtol * y_predict.array().abs()).matrix();
      psi.setZero();
      for (int j = 1; j <= order; ++j) psi += D.col(j) * gamma[j];
      psi /= alpha[order];
      bool converged = false;
      int iterations = 0;
      double c = h / alpha[order];
      while (!converged) {
        if (!lu_valid) factorize(c);
        converged = newton(t_new, c, iterations);
        if (!converged) {
          if (current_jac) break;
          jacobian(t_new, y_predict);
          lu_valid = false;
          current_jac = true;
        }
      }
      if (!converged) {
        h *= 0.5;
        change_D(order, 0.5);
        n_equal_steps = 0;
        lu_valid = false;
        continue;
      }
      safety = 0.9 * (2 * NEWTON_MAXITER + 1) / (2 * NEWTON_MAXITER + iterations);
      scale = (atol + rtol * y_new.array().abs()).matrix();
      error_norm = scaled_rms(error_const[order], d, scale);
      if (error_norm > 1.0) {
        double factor = std::max(MIN_FACTOR, safety * std::pow(error_norm, -1.0 / (order + 1)));
        h *= factor;
        change_D(order, factor);
        n_equal_steps = 0;
      } else {
        break;
      }
    }
    ++steps;
    ++n_equal_steps;
    t_old = t0;
    stepped = true;
    t = t_new;
    y = y_new;
    h_abs = h;
    D.col(order + 2) = d - D.col(order + 1);
    D.col(order + 1) = d;
    for (int i = order; i >= 0; --i) D.col(i) += D.col(i + 1);
    if (n_equal_steps < order + 1) return true;
    double inf = std::numeric_limits<double>::infinity();
    double norms[3] = {inf, error_norm, inf};
    if (order > 1) norms[0] = scaled_rms(error_const[order - 1], D.col(order), scale);
    if (order < MAX_ORDER) norms[2] = scaled_rms(error_const[order + 1], D.col(order + 2), scale);
    double best = -inf;
    int delta = 0;
    for (int j = 0; j < 3; ++j) {
      double factor = std::pow(norms[j], -1.0 / (order + j));  // inf ** -x = 0; 0 ** -x = inf
      if (factor > best) {  // np.argmax: the first of equal values
        best = factor;
        delta = j - 1;
      }
    }
    order += delta;
    double factor = std::min(MAX_FACTOR, safety * best);
    h_abs *= factor;
    change_D(order, factor);
    n_equal_steps = 0;
    lu_valid = false;
    return true;
  }

  /* BdfDenseOutput at time s in [t_old, t], into out (N) */
  void dense(double s, double *out) const {
    double p = 1.0;
    Eigen::Map<Eigen::VectorXd> result(out, N);
    result = D.col(0);
    for (int j = 0; j < order; ++j) {
      p *= (s - (t - h_abs * j)) / (h_abs * (1 + j));
      result += D.col(j + 1) * p;
    }
  }
};

}  // namespace rled
