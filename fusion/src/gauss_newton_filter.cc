#include "mocap/fusion/gauss_newton_filter.h"

#include <stdexcept>
#include <string>

#include <Eigen/Dense>

namespace mocap::fusion {
namespace {

constexpr Vec3 kDownN{0, 0, 1};

// Vector part of a quaternion product p (x) e_j for the basis quaternions e_0..e_3 = 1, i, j, k.
Vec3 VecTimesBasis(const Quat& p, int j) {
  switch (j) {
    case 0: return p.vec();
    case 1: return (p * Quat{0, 1, 0, 0}).vec();
    case 2: return (p * Quat{0, 0, 1, 0}).vec();
    default: return (p * Quat{0, 0, 0, 1}).vec();
  }
}

}  // namespace

Quat InitialOrientation(Vec3 acc, Vec3 mag) {
  const Vec3 d_B = Normalized(-acc);  // earth down, in body coordinates
  Vec3 e_B = Cross(d_B, mag);          // earth east
  if (!IsFinite(e_B) || Norm(e_B) < 1e-9 * Norm(mag) || Norm(mag) == 0) {
    // 6D: heading free; put the body x axis (or y if x is vertical) in the north-down plane.
    Vec3 x = Vec3{1, 0, 0} - d_B.x * d_B;
    if (Norm(x) < 1e-6) x = Vec3{0, 1, 0} - d_B.y * d_B;
    const Vec3 n_B = Normalized(x);
    e_B = Cross(d_B, n_B);
  }
  e_B = Normalized(e_B);
  const Vec3 n_B = Cross(e_B, d_B);
  Mat3 R;  // R_NB: rows are the earth axes in body coordinates
  for (int c = 0; c < 3; ++c) {
    R.m[0][c] = n_B[c];
    R.m[1][c] = e_B[c];
    R.m[2][c] = d_B[c];
  }
  return FromRotationMatrix(R);
}

GaussNewtonFilter::GaussNewtonFilter(const GaussNewtonParams& p) : params_(p) {
  if (!(p.gain > 0) || !std::isfinite(p.gain))
    throw std::invalid_argument("gauss_newton.gain must be > 0 (1/s), got " + std::to_string(p.gain));
  if (!(p.rho > 0) || !std::isfinite(p.rho))
    throw std::invalid_argument("gauss_newton.rho must be > 0, got " + std::to_string(p.rho));
  if (p.iterations < 1 || p.iterations > 100)
    throw std::invalid_argument("gauss_newton.iterations must be in [1, 100], got " +
                                std::to_string(p.iterations));
}

Quat GaussNewtonFilter::CorrectionStep(const Quat& q, Vec3 h_B, Vec3 b_B, bool use_mag) const {
  const double rho = params_.rho;
  const int rows = use_mag ? 6 : 3;
  if (params_.form == GaussNewtonParams::Form::kReduced) {
    // q' = q (x) exp(delta/2): y(q') ~= y(q) + [y]x delta for each predicted body vector y, so the
    // Jacobian rows are the skew matrices of the predictions (rho-weighted for the field, Eq. 20).
    const Vec3 hp = RotateInverse(q, kDownN);
    const Vec3 bp = RotateInverse(q, n_N_);
    Eigen::Matrix<double, 6, 3> J;
    Eigen::Matrix<double, 6, 1> e;
    auto skew = [](Vec3 u) {
      Eigen::Matrix3d S;
      S << 0, -u.z, u.y, u.z, 0, -u.x, -u.y, u.x, 0;
      return S;
    };
    J.topRows<3>() = skew(hp);
    J.bottomRows<3>() = rho * skew(bp);
    const Vec3 eh = h_B - hp, eb = b_B - bp;
    e << eh.x, eh.y, eh.z, rho * eb.x, rho * eb.y, rho * eb.z;
    Eigen::Matrix3d S = J.topRows(rows).transpose() * J.topRows(rows);
    if (!use_mag) {
      // 6D: the rotation about the vertical (hp) is unobservable, S is singular along hp. J^T e has
      // no component there, so adding hp hp^T fixes that component of the step at zero and leaves
      // the others exactly as they were (a ridge would amplify rounding noise along hp instead).
      const Eigen::Vector3d n(hp.x, hp.y, hp.z);
      S += n * n.transpose();
    }
    const Eigen::Vector3d delta = S.ldlt().solve(J.topRows(rows).transpose() * e.head(rows));
    // Eq. 19: the tangent step is q (x) v with v = (0, delta/2).
    return q * Quat{0, 0.5 * delta.x(), 0.5 * delta.y(), 0.5 * delta.z()};
  }
  // Full form (Eq. 11): y(q) = vec(q* (x) u (x) q); dy/dq_j = 2 vec(q* (x) u (x) e_j).
  Eigen::Matrix<double, 6, 4> X;
  Eigen::Matrix<double, 6, 1> e;
  const Quat qc = Conj(q);
  const Quat pm = qc * Quat{0, kDownN.x, kDownN.y, kDownN.z};
  const Quat pn = qc * Quat{0, n_N_.x, n_N_.y, n_N_.z};
  const Vec3 hp = (pm * q).vec();
  const Vec3 bp = (pn * q).vec();
  for (int j = 0; j < 4; ++j) {
    const Vec3 cm = 2.0 * VecTimesBasis(pm, j);
    const Vec3 cn = 2.0 * rho * VecTimesBasis(pn, j);
    X.col(j) << cm.x, cm.y, cm.z, cn.x, cn.y, cn.z;
  }
  const Vec3 eh = h_B - hp, eb = b_B - bp;
  e << eh.x, eh.y, eh.z, rho * eb.x, rho * eb.y, rho * eb.z;
  Eigen::Matrix4d S = X.topRows(rows).transpose() * X.topRows(rows);
  if (!use_mag) {
    // 6D: the null direction is the tangent q (x) (0, hp), the rotation about the vertical.
    const Quat nq = q * Quat{0, hp.x, hp.y, hp.z};
    const Eigen::Vector4d n(nq.w, nq.x, nq.y, nq.z);
    S += n * n.transpose();
  }
  const Eigen::Vector4d dq = S.ldlt().solve(X.topRows(rows).transpose() * e.head(rows));
  return {dq(0), dq(1), dq(2), dq(3)};
}

void GaussNewtonFilter::Update(Vec3 gyr, Vec3 acc, Vec3 mag, double dt) {
  const double an = Norm(acc);
  if (!IsFinite(gyr) || !IsFinite(acc) || an <= 0) {
    ++skipped_;
    return;
  }
  const double mn = Norm(mag);
  const bool use_mag = IsFinite(mag) && mn > 0;
  if (!initialised_) {
    q_NB_ = InitialOrientation(acc, use_mag ? mag : Vec3{NAN, NAN, NAN});
    if (use_mag) n_N_ = Normalized(Rotate(q_NB_, mag));
    initialised_ = true;
    return;
  }
  if (!(dt > 0) || !std::isfinite(dt)) {
    ++skipped_;
    return;
  }
  const Vec3 h_B = (-1.0 / an) * acc;
  const Vec3 b_B = use_mag ? (1.0 / mn) * mag : Vec3{};
  const double alpha = params_.gain * dt;  // Eq. 14
  // Eq. 15 with both terms at the time of the sample: the rate term first (forward Euler, Eq. 1),
  // then the Gauss-Newton step (Eq. 11-13) about that prediction. Literally, with the step taken
  // about q_n against the newer measurement, the estimate leads by |w| dt.
  const Quat qdot = 0.5 * (q_NB_ * Quat{0, gyr.x, gyr.y, gyr.z});
  Quat q = Normalized(q_NB_ + dt * qdot);
  for (int it = 0; it < params_.iterations; ++it) {
    const Quat dq = CorrectionStep(q, h_B, b_B, use_mag);
    q = q + alpha * dq;
    if (it + 1 < params_.iterations) q = Normalized(q);
  }
  q_NB_ = Normalized(q);
}

}  // namespace mocap::fusion
