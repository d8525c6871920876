// Argument checks shared by so3.cc, se3.cc and sim3.cc (internal, not installed).
//
// They guard the factories that take external data (from_matrix, the matrix constructors, exp,
// interpolate); compositions, inverses and the trusted constructors the engine calls per point
// are not checked, so the hot paths pay nothing.
#pragma once

#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/Core>

namespace motslam::lie_checks {

/// Throws std::invalid_argument "<where>: <name> must be <form>" unless every entry is finite.
template <class Derived>
void require_finite(const Eigen::MatrixBase<Derived>& x, const char* where, const char* name,
                    const char* form) {
  if (!x.allFinite()) {
    throw std::invalid_argument(std::string(where) + ": " + name + " must be a finite " + form +
                                ", got a non-finite entry");
  }
}

/// A comparison tolerance: finite and >= 0 (a NaN tolerance would accept anything).
inline void require_tol(const char* where, double tol) {
  if (!std::isfinite(tol) || tol < 0.0) {
    throw std::invalid_argument(std::string(where) + ": tol must be finite and >= 0, got " +
                                std::to_string(tol));
  }
}

/// The checks of a 4x4 factory (from_matrix): tol as require_tol, finite entries and a last row
/// [0, 0, 0, 1] within tol.
inline void require_homogeneous(const char* where, const Eigen::Matrix4d& T, double tol) {
  require_tol(where, tol);
  if (!T.allFinite()) {
    throw std::invalid_argument(std::string(where) + ": T has non-finite entries");
  }
  const double row = (T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff();
  if (row > tol) {
    throw std::invalid_argument(std::string(where) + ": last row must be [0, 0, 0, 1]");
  }
}

/// The interpolation parameter: any finite value (0 gives a, 1 gives b).
inline void require_interpolation_s(const char* where, double s) {
  if (!std::isfinite(s)) {
    throw std::invalid_argument(std::string(where) + ": s must be finite, got " +
                                std::to_string(s));
  }
}

}  // namespace motslam::lie_checks
