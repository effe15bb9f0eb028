#pragma once
// Calibration fits (pure). Inputs are nominal SI values (counts * lsb) of static captures or of
// motion, as the calibration procedure collects them.
#include <array>
#include <string>
#include <vector>

#include "mocap/sensor/calibration.h"

namespace mocap::sensor {

/// Mean and spread of a capture (nominal SI).
struct CaptureStats {
  Vec3 mean;
  double rms_dev = 0;  // RMS of |x - mean|
  size_t n = 0;
};
CaptureStats Stats(const std::vector<Vec3>& x);

/// The six-position accelerometer fit. `mean_up[k]` is the mean reading with, in order, +X, -X,
/// +Y, -Y, +Z, -Z pointing up (specific force +g along that axis).
/// full_matrix = false: the paper's procedure, per axis: null = (max + min) / 2, scale so that the
/// two readings are +-1 g. true: the full 3x3 (scale and misalignment), column i of the sensitivity
/// = (m(+i) - m(-i)) / 2g, null = the mean of the pair means.
/// residual: RMS over the six positions of |calibrated| - g, m/s^2.
struct AccelFit {
  TriadCalibration cal;
  double residual = 0;
};
AccelFit FitAccelSixPosition(const std::array<Vec3, 6>& mean_up, double g, bool full_matrix, double lsb);

/// Magnetometer from free rotation. MinMax: the paper's per-axis max/min (null = centre, scale to
/// the mean half-range). Ellipsoid: a full quadric fit (hard iron = centre, soft iron = symmetric
/// square root of the quadric's matrix), scaled so the corrected field has `strength_uT` (NaN: the
/// ellipsoid's mean radius). residual: RMS of (|corrected| - strength) / strength. coverage: the
/// fraction of 26 direction bins around the centre that hold samples; `problem` says why a fit is
/// unusable (empty when fine).
struct MagFit {
  TriadCalibration cal;
  double residual = 0;
  double coverage = 0;
  double strength = 0;
  std::string problem;
};
MagFit FitMagMinMax(const std::vector<Vec3>& nominal, double lsb);
MagFit FitMagEllipsoid(const std::vector<Vec3>& nominal, double strength_uT, double lsb);
double DirectionCoverage(const std::vector<Vec3>& x, Vec3 centre);

/// Gyro sensitivity from three known rotations: integrated[i] = the offset-corrected nominal rate
/// integrated over a rotation by `angle` (rad) about +X, +Y, +Z in turn. Column i of the
/// sensitivity = integrated[i] / angle; the calibration matrix is its inverse.
TriadCalibration FitGyroRotations(const std::array<Vec3, 3>& integrated, double angle, Vec3 offset, double lsb);

/// The local field reference from a static capture of calibrated specific force and field:
/// strength (uT) and dip (deg below the horizon).
struct FieldReference {
  double strength_uT = 0, dip_deg = 0;
};
FieldReference MeasureField(Vec3 accel, Vec3 mag);

}  // namespace mocap::sensor
