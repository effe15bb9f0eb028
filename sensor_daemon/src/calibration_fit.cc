#include "mocap/sensor/calibration_fit.h"

#include <cmath>

#include <Eigen/Dense>

namespace mocap::sensor {
namespace {

Mat3 FromEigen(const Eigen::Matrix3d& E) {
  Mat3 M;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) M.m[r][c] = E(r, c);
  return M;
}

}  // namespace

CaptureStats Stats(const std::vector<Vec3>& x) {
  CaptureStats s;
  s.n = x.size();
  if (x.empty()) return s;
  for (const Vec3& v : x) s.mean += v;
  s.mean = (1.0 / s.n) * s.mean;
  double d2 = 0;
  for (const Vec3& v : x) d2 += Dot(v - s.mean, v - s.mean);
  s.rms_dev = std::sqrt(d2 / s.n);
  return s;
}

AccelFit FitAccelSixPosition(const std::array<Vec3, 6>& m, double g, bool full, double lsb) {
  AccelFit f;
  f.cal.lsb = lsb;
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();  // sensitivity: reading = C f + o
  Vec3 o;
  for (int i = 0; i < 3; ++i) {
    const Vec3 up = m[2 * i], down = m[2 * i + 1];
    const Vec3 col = (0.5 / g) * (up - down);
    const Vec3 mid = 0.5 * (up + down);
    if (full) {
      C.col(i) << col.x, col.y, col.z;
      o += (1.0 / 3.0) * mid;
    } else {
      C(i, i) = col[i];
      o[i] = mid[i];
    }
  }
  f.cal.offset = o;
  f.cal.matrix = FromEigen(C.inverse());
  double r2 = 0;
  for (const Vec3& v : m) {
    const double e = Norm(f.cal.Apply(v)) - g;
    r2 += e * e;
  }
  f.residual = std::sqrt(r2 / 6.0);
  return f;
}

double DirectionCoverage(const std::vector<Vec3>& x, Vec3 centre) {
  // 26 bins: the directions of a cube's faces, edges and corners ({-1,0,1}^3 without 0).
  bool hit[27] = {};
  for (const Vec3& v : x) {
    const Vec3 d = Normalized(v - centre);
    int idx = 0;
    for (int i = 0; i < 3; ++i) {
      const int b = d[i] > 0.383 ? 2 : (d[i] < -0.383 ? 0 : 1);  // |component| > sin(22.5 deg)
      idx = idx * 3 + b;
    }
    hit[idx] = true;
  }
  int n = 0;
  for (int i = 0; i < 27; ++i) n += (i != 13) && hit[i];
  return n / 26.0;
}

MagFit FitMagMinMax(const std::vector<Vec3>& x, double lsb) {
  MagFit f;
  f.cal.lsb = lsb;
  if (x.size() < 10) {
    f.problem = "too few samples";
    return f;
  }
  Vec3 lo = x[0], hi = x[0];
  for (const Vec3& v : x)
    for (int i = 0; i < 3; ++i) {
      lo[i] = std::min(lo[i], v[i]);
      hi[i] = std::max(hi[i], v[i]);
    }
  const Vec3 half = 0.5 * (hi - lo);
  const double mean_half = (half.x + half.y + half.z) / 3.0;
  f.cal.offset = 0.5 * (hi + lo);
  for (int i = 0; i < 3; ++i) f.cal.matrix.m[i][i] = mean_half / half[i];
  f.strength = mean_half;
  double r2 = 0;
  for (const Vec3& v : x) {
    const double e = Norm(f.cal.Apply(v)) / mean_half - 1.0;
    r2 += e * e;
  }
  f.residual = std::sqrt(r2 / x.size());
  f.coverage = DirectionCoverage(x, f.cal.offset);
  return f;
}

MagFit FitMagEllipsoid(const std::vector<Vec3>& x, double strength, double lsb) {
  MagFit f;
  f.cal.lsb = lsb;
  if (x.size() < 50) {
    f.problem = "too few samples for an ellipsoid fit (" + std::to_string(x.size()) + ", need 50)";
    return f;
  }
  // Quadric a x^2 + b y^2 + c z^2 + 2d xy + 2e xz + 2f yz + 2g x + 2h y + 2i z = 1, least squares.
  // Centre the data first (conditioning).
  Vec3 mu;
  for (const Vec3& v : x) mu += v;
  mu = (1.0 / x.size()) * mu;
  double scale = 0;
  for (const Vec3& v : x) scale += Norm(v - mu);
  scale /= x.size();
  if (!(scale > 0)) {
    f.problem = "the field did not change: rotate the sensor";
    return f;
  }
  Eigen::MatrixXd D(x.size(), 9);
  for (size_t k = 0; k < x.size(); ++k) {
    const Vec3 p = (1.0 / scale) * (x[k] - mu);
    D.row(static_cast<Eigen::Index>(k)) << p.x * p.x, p.y * p.y, p.z * p.z, 2 * p.x * p.y, 2 * p.x * p.z,
        2 * p.y * p.z, 2 * p.x, 2 * p.y, 2 * p.z;
  }
  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(static_cast<Eigen::Index>(x.size()));
  const Eigen::VectorXd v = D.colPivHouseholderQr().solve(ones);
  Eigen::Matrix3d Q;
  Q << v(0), v(3), v(4), v(3), v(1), v(5), v(4), v(5), v(2);
  const Eigen::Vector3d u(v(6), v(7), v(8));
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(Q);
  if (es.eigenvalues().minCoeff() <= 0) {
    f.problem = "the samples do not form an ellipsoid: too little rotation coverage, rotate in all directions";
    return f;
  }
  const Eigen::Vector3d c = -Q.ldlt().solve(u);       // centre, normalised coordinates
  const double k = 1.0 + c.dot(Q * c);               // (p-c)^T Q (p-c) = k
  // sqrt(Q / k) maps the ellipsoid onto the unit sphere.
  const Eigen::Matrix3d sqrtA = es.eigenvectors() * (es.eigenvalues() / k).cwiseSqrt().asDiagonal() *
                                es.eigenvectors().transpose();
  const Vec3 centre = mu + scale * Vec3{c(0), c(1), c(2)};
  // corrected = R * sqrtA * (x - centre) / scale, with R the target radius.
  double radius = strength;
  if (!std::isfinite(radius)) {
    // Keep the volume: the geometric mean of the ellipsoid's semi-axes.
    const Eigen::Vector3d ax = (es.eigenvalues() / k).cwiseSqrt().cwiseInverse();
    radius = scale * std::cbrt(ax(0) * ax(1) * ax(2));
  }
  f.cal.offset = centre;
  f.cal.matrix = FromEigen((radius / scale) * sqrtA);
  f.strength = radius;
  double r2 = 0;
  for (const Vec3& p : x) {
    const double e = Norm(f.cal.Apply(p)) / radius - 1.0;
    r2 += e * e;
  }
  f.residual = std::sqrt(r2 / x.size());
  f.coverage = DirectionCoverage(x, centre);
  return f;
}

TriadCalibration FitGyroRotations(const std::array<Vec3, 3>& integrated, double angle, Vec3 offset, double lsb) {
  Eigen::Matrix3d C;
  for (int i = 0; i < 3; ++i) C.col(i) << integrated[i].x / angle, integrated[i].y / angle, integrated[i].z / angle;
  TriadCalibration t;
  t.lsb = lsb;
  t.offset = offset;
  t.matrix = FromEigen(C.inverse());
  return t;
}

FieldReference MeasureField(Vec3 accel, Vec3 mag) {
  FieldReference r;
  r.strength_uT = Norm(mag);
  // Down is -accel (specific force points up); the dip is the field's angle below the horizon.
  const double s = -Dot(Normalized(accel), Normalized(mag));
  r.dip_deg = std::asin(std::max(-1.0, std::min(1.0, s))) * 180.0 / M_PI;
  return r;
}

}  // namespace mocap::sensor
