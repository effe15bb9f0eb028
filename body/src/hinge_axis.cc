#include "mocap/body/hinge_axis.h"

#include <algorithm>
#include <cmath>

namespace mocap::body {
namespace {

Vec3 FromSpherical(double phi, double theta) {
  return {std::cos(phi) * std::cos(theta), std::cos(phi) * std::sin(theta), std::sin(phi)};
}

void ToSpherical(Vec3 j, double* phi, double* theta) {
  j = Normalized(j);
  *phi = std::asin(std::clamp(j.z, -1.0, 1.0));
  *theta = std::atan2(j.y, j.x);
}

// The residuals e_k = |g1 x j1| - |g2 x j2| and their sum of squares.
double Cost(const std::vector<Vec3>& g1, const std::vector<Vec3>& g2, const double x[4], std::vector<double>* e) {
  const Vec3 j1 = FromSpherical(x[0], x[1]), j2 = FromSpherical(x[2], x[3]);
  double s = 0;
  e->resize(g1.size());
  for (size_t k = 0; k < g1.size(); ++k) {
    (*e)[k] = Norm(Cross(g1[k], j1)) - Norm(Cross(g2[k], j2));
    s += (*e)[k] * (*e)[k];
  }
  return s;
}

// Solves the 4x4 system A x = b (Gaussian elimination with partial pivoting); false if singular.
bool Solve4(double A[4][4], double b[4], double x[4]) {
  for (int c = 0; c < 4; ++c) {
    int p = c;
    for (int r = c + 1; r < 4; ++r)
      if (std::fabs(A[r][c]) > std::fabs(A[p][c])) p = r;
    if (std::fabs(A[p][c]) < 1e-12) return false;
    for (int k = 0; k < 4; ++k) std::swap(A[c][k], A[p][k]);
    std::swap(b[c], b[p]);
    for (int r = c + 1; r < 4; ++r) {
      const double f = A[r][c] / A[c][c];
      for (int k = c; k < 4; ++k) A[r][k] -= f * A[c][k];
      b[r] -= f * b[c];
    }
  }
  for (int c = 3; c >= 0; --c) {
    double s = b[c];
    for (int k = c + 1; k < 4; ++k) s -= A[c][k] * x[k];
    x[c] = s / A[c][c];
  }
  return true;
}

}  // namespace

std::optional<HingeAxes> EstimateHingeAxes(const std::vector<Vec3>& g1, const std::vector<Vec3>& g2, Vec3 j1_guess,
                                           Vec3 j2_guess) {
  if (g1.size() != g2.size() || g1.size() < 50 || !(Norm(j1_guess) > 0) || !(Norm(j2_guess) > 0)) return std::nullopt;
  double x[4];
  ToSpherical(j1_guess, &x[0], &x[1]);
  ToSpherical(j2_guess, &x[2], &x[3]);
  std::vector<double> e, ep;
  double cost = Cost(g1, g2, x, &e);
  HingeAxes h;
  // Gauss-Newton with a numeric Jacobian and a step halved until the cost falls (Levenberg's
  // damping when it does not).
  double lambda = 1e-6;
  for (int it = 0; it < 50; ++it) {
    h.iterations = it + 1;
    const size_t n = g1.size();
    std::vector<std::array<double, 4>> J(n);
    constexpr double kStep = 1e-6;
    for (int p = 0; p < 4; ++p) {
      double xp[4] = {x[0], x[1], x[2], x[3]};
      xp[p] += kStep;
      Cost(g1, g2, xp, &ep);
      for (size_t k = 0; k < n; ++k) J[k][static_cast<size_t>(p)] = (ep[k] - e[k]) / kStep;
    }
    double A[4][4] = {}, b[4] = {};
    for (size_t k = 0; k < n; ++k)
      for (int r = 0; r < 4; ++r) {
        b[r] -= J[k][static_cast<size_t>(r)] * e[k];
        for (int c = 0; c < 4; ++c) A[r][c] += J[k][static_cast<size_t>(r)] * J[k][static_cast<size_t>(c)];
      }
    bool improved = false;
    for (int tries = 0; tries < 20 && !improved; ++tries) {
      double Ad[4][4], bd[4], dx[4];
      for (int r = 0; r < 4; ++r) {
        bd[r] = b[r];
        for (int c = 0; c < 4; ++c) Ad[r][c] = A[r][c] + (r == c ? lambda * (A[r][r] + 1e-9) : 0.0);
      }
      if (!Solve4(Ad, bd, dx)) {
        lambda *= 10;
        continue;
      }
      const double xn[4] = {x[0] + dx[0], x[1] + dx[1], x[2] + dx[2], x[3] + dx[3]};
      std::vector<double> en;
      const double cn = Cost(g1, g2, xn, &en);
      if (cn < cost) {
        const double drop = cost - cn;
        std::copy(xn, xn + 4, x);
        e.swap(en);
        cost = cn;
        lambda = std::max(lambda / 10, 1e-9);
        improved = true;
        if (drop < 1e-12 * std::max(1.0, cost)) it = 50;  // converged
      } else {
        lambda *= 10;
      }
    }
    if (!improved) break;  // no step lowers the cost: at the minimum
  }
  h.j1 = FromSpherical(x[0], x[1]);
  h.j2 = FromSpherical(x[2], x[3]);
  h.rms = std::sqrt(cost / static_cast<double>(g1.size()));
  double ex = 0;
  for (size_t k = 0; k < g1.size(); ++k) ex += 0.5 * (Dot(g1[k], h.j1) * Dot(g1[k], h.j1) + Dot(g2[k], h.j2) * Dot(g2[k], h.j2));
  h.excitation = std::sqrt(ex / static_cast<double>(g1.size()));
  if (!(h.excitation >= 0.5) || !IsFinite(h.j1) || !IsFinite(h.j2)) return std::nullopt;
  return h;
}

}  // namespace mocap::body
