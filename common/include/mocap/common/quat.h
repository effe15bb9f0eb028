#pragma once
// Small, allocation-free 3-vector and Hamilton quaternion math shared by every library.
//
// Conventions (used everywhere in mocap):
//  - Quaternions are Hamilton, scalar first (w, x, y, z).
//  - q_AB is the orientation of frame B in frame A: v_A = q_AB * v_B * conj(q_AB) = Rotate(q_AB, v_B).
//  - Composition: q_AC = q_AB * q_BC.
#include <cmath>

namespace mocap {

struct Vec3 {
  double x = 0, y = 0, z = 0;
  constexpr Vec3() = default;
  constexpr Vec3(double x_, double y_, double z_) : x(x_), y(y_), z(z_) {}
  double& operator[](int i) { return i == 0 ? x : (i == 1 ? y : z); }
  double operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
};

inline constexpr Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline constexpr Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline constexpr Vec3 operator-(Vec3 a) { return {-a.x, -a.y, -a.z}; }
inline constexpr Vec3 operator*(double s, Vec3 a) { return {s * a.x, s * a.y, s * a.z}; }
inline constexpr Vec3 operator*(Vec3 a, double s) { return {s * a.x, s * a.y, s * a.z}; }
inline constexpr Vec3 operator/(Vec3 a, double s) { return {a.x / s, a.y / s, a.z / s}; }
inline Vec3& operator+=(Vec3& a, Vec3 b) { a = a + b; return a; }
inline Vec3& operator-=(Vec3& a, Vec3 b) { a = a - b; return a; }
inline Vec3& operator*=(Vec3& a, double s) { a = a * s; return a; }
inline constexpr double Dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline constexpr Vec3 Cross(Vec3 a, Vec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double Norm(Vec3 a) { return std::sqrt(Dot(a, a)); }
inline Vec3 Normalized(Vec3 a) {
  const double n = Norm(a);
  return n > 0 ? a / n : a;
}
inline bool IsFinite(Vec3 a) { return std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z); }

struct Quat {
  double w = 1, x = 0, y = 0, z = 0;
  constexpr Quat() = default;
  constexpr Quat(double w_, double x_, double y_, double z_) : w(w_), x(x_), y(y_), z(z_) {}
  static constexpr Quat Identity() { return {1, 0, 0, 0}; }
  constexpr Vec3 vec() const { return {x, y, z}; }
};

inline constexpr Quat operator*(const Quat& a, const Quat& b) {
  return {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
          a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
          a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
          a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}
inline constexpr Quat operator+(const Quat& a, const Quat& b) {
  return {a.w + b.w, a.x + b.x, a.y + b.y, a.z + b.z};
}
inline constexpr Quat operator*(double s, const Quat& a) { return {s * a.w, s * a.x, s * a.y, s * a.z}; }
inline constexpr Quat Conj(const Quat& q) { return {q.w, -q.x, -q.y, -q.z}; }
inline constexpr double Dot(const Quat& a, const Quat& b) {
  return a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z;
}
inline double Norm(const Quat& q) { return std::sqrt(Dot(q, q)); }
inline Quat Normalized(const Quat& q) {
  const double n = Norm(q);
  return n > 0 ? (1.0 / n) * q : Quat::Identity();
}
inline bool IsFinite(const Quat& q) {
  return std::isfinite(q.w) && std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.z);
}
/// Same rotation with w >= 0 (q and -q are the same rotation).
inline constexpr Quat Canonical(const Quat& q) { return q.w < 0 ? -1.0 * q : q; }

/// v_A = q_AB v_B q_AB*, for unit q. Uses the two-cross-product form (15 mul fewer than q v q*).
inline constexpr Vec3 Rotate(const Quat& q, Vec3 v) {
  const Vec3 u{q.x, q.y, q.z};
  const Vec3 t = 2.0 * Cross(u, v);
  return v + q.w * t + Cross(u, t);
}
/// v_B = q_AB* v_A q_AB.
inline constexpr Vec3 RotateInverse(const Quat& q, Vec3 v) { return Rotate(Conj(q), v); }

/// Rotation by |r| radians about r/|r| (exponential map). Exact; series near zero.
inline Quat FromRotationVector(Vec3 r) {
  const double a2 = Dot(r, r);
  double c, s;  // cos(|r|/2), sin(|r|/2)/|r|
  if (a2 < 1e-2) {
    // |r| < 0.1 rad (a sensor step at up to 10 rad/s x 10 ms): Taylor series in h^2 = a2/4 to h^8;
    // the first omitted terms, h^10/10! and h^10/11!, are < 3e-20.
    const double h2 = 0.25 * a2;
    c = 1.0 + h2 * (-1.0 / 2 + h2 * (1.0 / 24 + h2 * (-1.0 / 720 + h2 * (1.0 / 40320))));
    s = 0.5 * (1.0 + h2 * (-1.0 / 6 + h2 * (1.0 / 120 + h2 * (-1.0 / 5040 + h2 * (1.0 / 362880)))));
  } else {
    const double a = std::sqrt(a2);
    c = std::cos(0.5 * a);
    s = std::sin(0.5 * a) / a;
  }
  return {c, s * r.x, s * r.y, s * r.z};
}
inline Quat FromAxisAngle(Vec3 axis, double angle_rad) {
  return FromRotationVector(angle_rad * Normalized(axis));
}
/// Inverse of FromRotationVector, for unit q; result has |r| <= pi.
inline Vec3 ToRotationVector(const Quat& q_in) {
  const Quat q = Canonical(q_in);
  const double s = Norm(q.vec());
  if (s < 1e-12) return 2.0 * q.vec();
  const double angle = 2.0 * std::atan2(s, q.w);
  return (angle / s) * q.vec();
}
/// Rotation angle of q in [0, pi], radians.
inline double Angle(const Quat& q) {
  return 2.0 * std::atan2(Norm(q.vec()), std::fabs(q.w));
}
/// Angle between two orientations, radians, in [0, pi].
inline double AngleBetween(const Quat& a, const Quat& b) { return Angle(a * Conj(b)); }

/// The shortest rotation taking unit vector `from` onto unit vector `to`.
inline Quat FromTwoVectors(Vec3 from, Vec3 to) {
  const double d = Dot(from, to);
  if (d < -1.0 + 1e-12) {  // antiparallel: any perpendicular axis
    Vec3 axis = Cross(Vec3{1, 0, 0}, from);
    if (Dot(axis, axis) < 1e-12) axis = Cross(Vec3{0, 1, 0}, from);
    return FromAxisAngle(axis, M_PI);
  }
  const Vec3 c = Cross(from, to);
  return Normalized(Quat{1.0 + d, c.x, c.y, c.z});
}

/// 3x3 rotation matrix, row major: R[r][c].
struct Mat3 {
  double m[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  Vec3 operator*(Vec3 v) const {
    return {m[0][0] * v.x + m[0][1] * v.y + m[0][2] * v.z, m[1][0] * v.x + m[1][1] * v.y + m[1][2] * v.z,
            m[2][0] * v.x + m[2][1] * v.y + m[2][2] * v.z};
  }
};
Mat3 operator*(const Mat3& a, const Mat3& b);
double Determinant(const Mat3& m);
/// Inverse by cofactors; the caller checks Determinant() first where it may be singular.
Mat3 Inverse(const Mat3& m);

Mat3 ToRotationMatrix(const Quat& q);
/// Nearest unit quaternion of a rotation matrix (Shepperd's method, branch on the largest term).
Quat FromRotationMatrix(const Mat3& R);

/// Intrinsic Z-Y-X (yaw, pitch, roll) Euler angles of q_WB, radians; pitch in [-pi/2, pi/2].
/// The aerospace convention for a NED world: yaw about down, pitch about the new y, roll about x.
struct EulerZYX {
  double yaw = 0, pitch = 0, roll = 0;
};
EulerZYX ToEulerZYX(const Quat& q);
Quat FromEulerZYX(const EulerZYX& e);

/// Spherical linear interpolation, t in [0, 1], along the shorter arc.
Quat Slerp(const Quat& a, const Quat& b, double t);

}  // namespace mocap
