#pragma once
// A multi-sensor recording made by another system (an x-IMU3 GUI session folder, an Xsens MT
// Manager trial) into an LCM log of mocap's own calibrated samples, as the sensor daemons would
// have published them: one MOCAP/<wearer>/<segment>/MARG channel per device (mocap-sensord's
// sources and calibrator, so the values are the daemon's), merged in device time, and the
// device's own orientation estimate (its AHRS: a second opinion) on MOCAP/<wearer>/<segment>/REF.
// mocap-replay then fuses the log like any recording.
//
// The devices of one trial share a clock (the x-IMU3 GUI synchronises its devices; an Xsens trial's
// files share SampleTimeFine): a sample's utime is start_utime + its device time - the trial's
// first device time.
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "mocap/common/segments.h"

namespace mocap::ops {

/// One device of a trial.
struct TrialDevice {
  std::string id;    // serial number (x-IMU3) or device id (Xsens), upper case hex
  std::string name;  // the device's name: the x-IMU3 GUI's ("Left Foot"), "" for Xsens
  std::string path;  // its folder (x-IMU3) or file (Xsens)
};

struct Trial {
  std::string kind;  // "xio" | "xsens"
  std::vector<TrialDevice> devices;  // sorted by path
  /// x-IMU3: the time the GUI set in the devices (Command.json "time"), us since the epoch; 0 = none.
  int64_t clock_set_utime = 0;
};

/// An x-IMU3 GUI session folder: every subfolder with an Inertial.csv (or .csv.gz) is a device,
/// its name and serial from the folder name "<name> <serial> (<interface>)" (or Command.json's
/// "ping"). Throws std::runtime_error when the folder cannot be read or has no device.
Trial FindXioTrial(const std::string& folder);
/// An Xsens trial: the files PREFIX_<DeviceId>.txt or .txt.gz (PREFIX may include a folder). Throws
/// std::runtime_error when there is none.
Trial FindXsensTrial(const std::string& prefix);

/// A segment from a body part's name as other systems write it, case and separators ignored:
/// mocap's own names ("l_thigh"), the x-IMU3 examples' ("Left Upper Leg", "pelvis"), OpenSim's IMU
/// names ("femur_l_imu", "tibia_r_imu", "calcn_l_imu", "torso_imu", "humerus_r_imu", ...) and
/// common words ("Left Thigh", "Right Shin", "Sternum", "Left Lower Arm"). nullopt: unknown.
std::optional<Segment> SegmentFromBodyName(std::string_view name);

/// Device -> segment. A mapping file is either mocap's ("DEVICE = SEGMENT" lines, '#' comments;
/// DEVICE a device id or an x-IMU3 device name; SEGMENT a name SegmentFromBodyName knows) or an
/// OpenSense XsensDataReaderSettings XML (<ExperimentalSensor name="_00B421E6"> with
/// <name_in_model>calcn_l_imu</name_in_model>). Throws std::invalid_argument naming the line or the
/// element for an unknown segment or a malformed line.
std::map<std::string, Segment> ParseDeviceMap(std::string_view text, const std::string& source);

struct DeviceAssignment {
  TrialDevice device;
  Segment segment;
  std::string how;  // "mapping" | "name"
};
/// Which device feeds which segment: the mapping first (keys match a device's id, case
/// ignored, a leading '_' dropped, or its name), else the device's name (SegmentFromBodyName).
/// Devices that map to nothing are left out (returned in *unmapped); a mapping key that matches
/// no device is returned in *unused. Throws std::invalid_argument when two devices map to one
/// segment or no device maps at all (naming the devices).
std::vector<DeviceAssignment> AssignSegments(const Trial& trial, const std::map<std::string, Segment>& mapping,
                                             std::vector<std::string>* unmapped, std::vector<std::string>* unused);

struct ImportOptions {
  std::string wearer = "wearer1";
  std::string channel_prefix;
  /// utime of the trial's first sample, us since the epoch (0: the x-IMU3 clock_set_utime, else
  /// 2000-01-01T00:00:00Z).
  int64_t start_utime = 0;
  double mag_scale = 50;  // uT per the device's magnetometer unit (both report the field ~1)
  /// Calibration files (mocap-calibrate's, source = factory: a magnetometer fit on top of the
  /// device's): sensor id -> file, then <calibration_dir>/<sensor id>.cal when it exists; else the
  /// factory calibration unchanged.
  std::map<std::string, std::string> calibration;
  std::string calibration_dir;
  bool reference = true;  // write the devices' own orientations on REF
  /// Called after each device is read (devices done, devices).
  std::function<void(int, int)> progress;
};

struct ImportedDevice {
  DeviceAssignment assignment;
  std::string sensor_id;  // "<kind>-<id>"
  int64_t samples = 0, malformed = 0, gaps = 0, references = 0;
  double rate_hz = 0;  // median
  std::string calibration;  // the file used, "" = factory
};

struct ImportResult {
  std::vector<ImportedDevice> devices;
  int64_t events = 0;
  int64_t first_utime = 0, last_utime = 0;
};

/// Reads every assigned device and writes the log (LcmLogWriter, truncating). Throws
/// std::runtime_error naming the file for unreadable input or output, std::invalid_argument for a
/// bad calibration file.
ImportResult ImportTrial(const Trial& trial, const std::vector<DeviceAssignment>& devices, const ImportOptions& options,
                         const std::string& out_log);

}  // namespace mocap::ops
