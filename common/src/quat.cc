#include "mocap/common/quat.h"

#include <algorithm>

namespace mocap {

Mat3 operator*(const Mat3& a, const Mat3& b) {
  Mat3 r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r.m[i][j] = a.m[i][0] * b.m[0][j] + a.m[i][1] * b.m[1][j] + a.m[i][2] * b.m[2][j];
  return r;
}

double Determinant(const Mat3& M) {
  const auto& a = M.m;
  return a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
         a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
}

Mat3 Inverse(const Mat3& M) {
  const auto& a = M.m;
  const double id = 1.0 / Determinant(M);
  Mat3 r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      // (adjugate)_ij = cofactor_ji
      const int r1 = (j + 1) % 3, r2 = (j + 2) % 3, c1 = (i + 1) % 3, c2 = (i + 2) % 3;
      r.m[i][j] = (a[r1][c1] * a[r2][c2] - a[r1][c2] * a[r2][c1]) * id;
    }
  return r;
}

Mat3 ToRotationMatrix(const Quat& q) {
  const double w = q.w, x = q.x, y = q.y, z = q.z;
  Mat3 R;
  R.m[0][0] = 1 - 2 * (y * y + z * z);
  R.m[0][1] = 2 * (x * y - w * z);
  R.m[0][2] = 2 * (x * z + w * y);
  R.m[1][0] = 2 * (x * y + w * z);
  R.m[1][1] = 1 - 2 * (x * x + z * z);
  R.m[1][2] = 2 * (y * z - w * x);
  R.m[2][0] = 2 * (x * z - w * y);
  R.m[2][1] = 2 * (y * z + w * x);
  R.m[2][2] = 1 - 2 * (x * x + y * y);
  return R;
}

Quat FromRotationMatrix(const Mat3& R) {
  const auto& m = R.m;
  const double tr = m[0][0] + m[1][1] + m[2][2];
  Quat q;
  if (tr >= m[0][0] && tr >= m[1][1] && tr >= m[2][2]) {
    const double s = 2.0 * std::sqrt(1.0 + tr);
    q = {0.25 * s, (m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s};
  } else if (m[0][0] >= m[1][1] && m[0][0] >= m[2][2]) {
    const double s = 2.0 * std::sqrt(1.0 + m[0][0] - m[1][1] - m[2][2]);
    q = {(m[2][1] - m[1][2]) / s, 0.25 * s, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s};
  } else if (m[1][1] >= m[2][2]) {
    const double s = 2.0 * std::sqrt(1.0 + m[1][1] - m[0][0] - m[2][2]);
    q = {(m[0][2] - m[2][0]) / s, (m[0][1] + m[1][0]) / s, 0.25 * s, (m[1][2] + m[2][1]) / s};
  } else {
    const double s = 2.0 * std::sqrt(1.0 + m[2][2] - m[0][0] - m[1][1]);
    q = {(m[1][0] - m[0][1]) / s, (m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, 0.25 * s};
  }
  return Canonical(Normalized(q));
}

EulerZYX ToEulerZYX(const Quat& q) {
  const double w = q.w, x = q.x, y = q.y, z = q.z;
  EulerZYX e;
  const double sp = std::clamp(2.0 * (w * y - z * x), -1.0, 1.0);
  e.pitch = std::asin(sp);
  if (std::fabs(sp) > 1.0 - 1e-12) {
    // Gimbal lock: yaw and roll share one axis; put all of it into yaw.
    e.roll = 0;
    e.yaw = -2.0 * std::copysign(1.0, sp) * std::atan2(x, w);
  } else {
    e.roll = std::atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y));
    e.yaw = std::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z));
  }
  return e;
}

Quat FromEulerZYX(const EulerZYX& e) {
  return FromAxisAngle({0, 0, 1}, e.yaw) * FromAxisAngle({0, 1, 0}, e.pitch) *
         FromAxisAngle({1, 0, 0}, e.roll);
}

Quat Slerp(const Quat& a, const Quat& b_in, double t) {
  Quat b = b_in;
  double d = Dot(a, b);
  if (d < 0) {
    b = -1.0 * b;
    d = -d;
  }
  if (d > 1.0 - 1e-9) return Normalized((1 - t) * a + t * b);
  const double th = std::acos(std::min(1.0, d));
  const double s = std::sin(th);
  return (std::sin((1 - t) * th) / s) * a + (std::sin(t * th) / s) * b;
}

}  // namespace mocap
