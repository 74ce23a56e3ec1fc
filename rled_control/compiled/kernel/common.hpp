/* What every part of the kernel shares: Pinocchio, the regressor's function types, and the
 * view of a packed description array that reads its fields by name (layout.hpp). */
#pragma once

#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/kinematics.hpp>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

/* generated at build time from rled_control.compiled.packing (beside this file) */
#include "layout.hpp"

namespace rled {

typedef Eigen::Ref<const Eigen::VectorXd> ConstRef;
/* the regressor's generated functions (rled_control/kinematics/codegen.py) */
typedef void (*OneArgument)(const double *, double *);
typedef void (*TwoArgument)(const double *, const double *, double *);
typedef void (*FourArgument)(const double *, const double *, const double *, const double *,
                             double *);

using layout::Span;

/* A packed float array of a known layout (its size checked once), read by field spans. */
struct Floats {
  const double *data;
  Floats(const double *values, std::ptrdiff_t count, std::ptrdiff_t expected, const char *what)
      : data(values) {
    if (count != expected)
      throw std::runtime_error(std::string(what) + ": expected " + std::to_string(expected) +
                               " floats, got " + std::to_string(count));
  }
  /* a field of one value */
  double scalar(Span field) const {
    if (field.count != 1) throw std::runtime_error("a field of several values read as one");
    return data[field.offset];
  }
  /* entry i of a field */
  double at(Span field, std::ptrdiff_t i) const {
    if (i < 0 || i >= field.count) throw std::runtime_error("a field read past its end");
    return data[field.offset + i];
  }
  /* a field as a vector */
  std::vector<double> vector(Span field) const {
    return std::vector<double>(data + field.offset, data + field.offset + field.count);
  }
  /* a flag field (1 or 0) */
  bool flag(Span field) const { return scalar(field) != 0.0; }
};

}  // namespace rled
