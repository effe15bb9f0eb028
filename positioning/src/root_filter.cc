#include "mocap/positioning/root_filter.h"

#include <algorithm>
#include <cmath>

namespace mocap::positioning {

RootFilter::RootFilter(const RootFilterParams& p) : params_(p) {}

void RootFilter::Predict(Axis& a, double dt) const {
  // x' = F x, P' = F P F^T + Q with F = [1 dt; 0 1], Q = q [dt^3/3 dt^2/2; dt^2/2 dt].
  const double q = params_.accel_psd;
  a.p += dt * a.v;
  const double ppp = a.Ppp + 2 * dt * a.Ppv + dt * dt * a.Pvv + q * dt * dt * dt / 3;
  const double ppv = a.Ppv + dt * a.Pvv + q * dt * dt / 2;
  a.Pvv += q * dt;
  a.Ppp = ppp;
  a.Ppv = ppv;
}

bool RootFilter::AddFix(Vec3 z, Vec3 sigma, int64_t t_fix, int64_t now, Vec3 vel, Vec3 sigma_vel) {
  (void)now;
  auto has_v = [&](int i) { return std::isfinite(vel[i]) && sigma_vel[i] > 0; };
  const bool restart = t_ < 0 || (last_accept_ >= 0 && t_fix - last_accept_ > params_.lost_after * 1e6);
  if (restart) {
    for (int i = 0; i < 3; ++i) {
      const double sv = has_v(i) ? sigma_vel[i] : params_.initial_velocity_sigma;
      ax_[i] = {z[i], has_v(i) ? vel[i] : 0, sigma[i] * sigma[i], 0, sv * sv};
    }
    t_ = t_fix;
    last_accept_ = t_fix;
    ++accepted_;
    return true;
  }
  // Bring the state to the fix time: forward if the fix is newer, else compare against the state
  // moved back by v * age (latency compensation; covariance kept, conservative).
  Axis tmp[3] = {ax_[0], ax_[1], ax_[2]};
  const double dt = 1e-6 * static_cast<double>(t_fix - t_);
  if (dt > 0)
    for (auto& a : tmp) Predict(a, dt);
  else
    for (auto& a : tmp) a.p += dt * a.v;
  double d2 = 0;
  for (int i = 0; i < 3; ++i) {
    const double r = sigma[i] * sigma[i];
    const double e = z[i] - tmp[i].p;
    d2 += e * e / (tmp[i].Ppp + r);
  }
  if (d2 > params_.gate_chi2) {
    ++rejected_;
    return false;
  }
  for (int i = 0; i < 3; ++i) {
    Axis& a = tmp[i];
    const double r = sigma[i] * sigma[i];
    const double s = a.Ppp + r;
    const double kp = a.Ppp / s, kv = a.Ppv / s;
    const double e = z[i] - a.p;
    a.p += kp * e;
    a.v += kv * e;
    const double ppp = (1 - kp) * a.Ppp, ppv = (1 - kp) * a.Ppv, pvv = a.Pvv - kv * a.Ppv;
    a.Ppp = ppp, a.Ppv = ppv, a.Pvv = pvv;
    if (has_v(i)) {  // the receiver's velocity: H = [0 1]
      const double rv = sigma_vel[i] * sigma_vel[i];
      const double sv = a.Pvv + rv;
      const double gp = a.Ppv / sv, gv = a.Pvv / sv;
      const double ev = vel[i] - a.v;
      a.p += gp * ev;
      a.v += gv * ev;
      const double qpp = a.Ppp - gp * a.Ppv, qpv = a.Ppv - gp * a.Pvv, qvv = a.Pvv - gv * a.Pvv;
      a.Ppp = qpp, a.Ppv = qpv, a.Pvv = qvv;
    }
    if (dt < 0) a.p -= dt * a.v;  // back to the state's time
    ax_[i] = a;
  }
  if (dt > 0) t_ = t_fix;
  last_accept_ = std::max(last_accept_, t_fix);
  ++accepted_;
  return true;
}

RootFilter::Out RootFilter::At(int64_t now) const {
  Out o;
  if (t_ < 0) return o;
  const double since = 1e-6 * static_cast<double>(now - last_accept_);
  // Extrapolate at most max_extrapolation s past the last accepted fix, then hold.
  const double dt_state = 1e-6 * static_cast<double>(now - t_);
  const double horizon = std::min(dt_state, 1e-6 * static_cast<double>(last_accept_ - t_) + params_.max_extrapolation);
  for (int i = 0; i < 3; ++i) {
    Axis a = ax_[i];
    if (horizon > 0) Predict(a, horizon);
    o.p_W[i] = a.p;
    o.v_W[i] = since > params_.max_extrapolation ? 0.0 : a.v;
    o.sigma[i] = std::sqrt(std::max(0.0, a.Ppp));
  }
  o.state = since > params_.lost_after ? RootState::kLost
            : since > params_.fix_timeout ? RootState::kExtrapolated
                          : RootState::kFix;
  return o;
}

}  // namespace mocap::positioning
