// mocap-calibrate: the guided calibration of one MARG sensor, live from its raw LCM channel (the
// sensor daemon with publish_raw = true) or from a recorded raw CSV. Writes the calibration file.
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <lcm/lcm-cpp.hpp>
#include <sstream>

#include "mocap/common/lcm_decode.h"
#include "mocap/common/channels.h"
#include "mocap/common/flags.h"
#include "mocap/io/progress.h"
#include "mocap/io/line_reader.h"
#include "mocap/marg_raw_sample_t.hpp"
#include "mocap/sensor/calibration_procedure.h"
#include "mocap/sensor/line_protocol.h"
#include "sensord.h"

using namespace mocap;
using namespace mocap::sensor;

namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

struct Ui {
  bool live = false;
  io::Progress bar{"  "};
  void Show(const std::vector<ProcedureEvent>& events) {
    for (const auto& e : events) {
      if (e.kind == ProcedureEvent::kProgress) {
        bar.SetLabel("  " + e.text);
        bar.Update(e.progress);
        continue;
      }
      bar.Break();
      const char* tag = e.kind == ProcedureEvent::kPrompt ? ">>" : e.kind == ProcedureEvent::kRedo ? "!! redo:"
                        : e.kind == ProcedureEvent::kFailed ? "!! failed:" : "ok";
      std::printf("%s %s\n", tag, e.text.c_str());
      std::fflush(stdout);
    }
  }
};

class RawRx {
 public:
  CalibrationProcedure* proc;
  Ui* ui;
  int64_t t0 = -1;
  long received = 0;
  long malformed = 0;
  void Handle(const lcm::ReceiveBuffer* rb, const std::string&) {
    mocap::marg_raw_sample_t msg;
    if (!DecodeLcm(&msg, rb->data, rb->data_size)) {
      ++malformed;
      return;
    }
    const mocap::marg_raw_sample_t* m = &msg;
    RawSample s;
    s.device_time_us = m->device_time;
    for (int i = 0; i < 3; ++i) {
      s.gyro[i] = m->gyro[i];
      s.accel[i] = m->accel[i];
      s.mag[i] = m->mag[i];
    }
    if (m->mag[0] == mocap::marg_raw_sample_t::MAG_ABSENT) s.flags |= kRawMagAbsent;
    if (t0 < 0) t0 = m->utime;
    ++received;
    ui->Show(proc->Feed(1e-6 * static_cast<double>(m->utime - t0), s));
  }
};

std::vector<CalStep> ParseSteps(const std::string& list) {
  std::vector<CalStep> out;
  std::stringstream ss(list);
  std::string name;
  const CalStep all[] = {CalStep::kGyroStill, CalStep::kAccelPosX, CalStep::kAccelNegX, CalStep::kAccelPosY,
                         CalStep::kAccelNegY, CalStep::kAccelPosZ, CalStep::kAccelNegZ, CalStep::kGyroTurnX,
                         CalStep::kGyroTurnY, CalStep::kGyroTurnZ, CalStep::kMagRotate, CalStep::kField};
  while (std::getline(ss, name, ',')) {
    bool found = false;
    if (name == "accel") {
      for (int i = 1; i <= 6; ++i) out.push_back(all[i]);
      continue;
    }
    if (name == "turns") {
      for (int i = 7; i <= 9; ++i) out.push_back(all[i]);
      continue;
    }
    for (CalStep s : all)
      if (name == CalStepName(s)) {
        out.push_back(s);
        found = true;
      }
    if (!found) throw FlagError("--steps: unknown step '" + name + "'");
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  std::string input, output, lcm_url, wearer = "wearer1", segment = "pelvis", prefix, steps, sensor_id;
  double field = NAN, timeout = 0;
  bool paper = false ;
  ProcedureOptions opt;
  FlagParser flags("mocap-calibrate",
                   "Guided calibration of one MARG sensor (the paper's procedures and better ones): gyro null\n"
                   "from a static capture, accelerometer six-position (full 3x3, or the paper's per-axis with\n"
                   "--paper), gyro sensitivity from one known turn about each axis, magnetometer ellipsoid fit\n"
                   "(or per-axis max/min with --paper) from free rotation, and the local field reference.\n"
                   "It tells you each step, waits for stillness, averages with a progress bar, refuses\n"
                   "degenerate captures with what to redo, and writes the calibration file with residuals\n"
                   "and a verdict. Input: live from MOCAP/<wearer>/<segment>/RAW (run mocap-sensord with\n"
                   "--publish-raw), or -i FILE, a raw CSV (t_us,gx,gy,gz,ax,ay,az,mx,my,mz,temp, e.g. from\n"
                   "mocap-sensord --set record_raw=FILE).");
  flags.AddExit(exit_code::kOk, "calibrated and written");
  flags.AddExit(exit_code::kFailure, "the procedure failed, or no data");
  flags.AddExit(exit_code::kUsage, "bad flags");
  flags.AddString("input-file", 'i', &input, "FILE", "raw CSV recording of the session (default: live LCM)");
  flags.AddString("output-file", 'o', &output, "FILE", "calibration file to write (default <sensor-id>.cal)");
  flags.AddString("lcm-url", 'l', &lcm_url, "URL", "LCM URL for live input (default $LCM_DEFAULT_URL)");
  flags.AddString("wearer", 'w', &wearer, "NAME", "wearer of the sensor (live input)");
  flags.AddString("segment", 's', &segment, "NAME", "segment of the sensor (live input)");
  flags.AddString("prefix", 0, &prefix, "TEXT", "channel prefix (live input)");
  flags.AddString("sensor-id", 0, &sensor_id, "ID", "sensor id written into the file (default <wearer>-<segment>)");
  flags.AddString("steps", 0, &steps, "LIST",
                  "comma-separated steps (default all): gyro-null accel turns mag-rotate field, or single "
                  "ones (accel+X, turn-Y, ...)");
  flags.AddBool("paper", 0, &paper, "the paper's per-axis fits (six-position null/scale, mag max/min)");
  flags.AddDouble("field-strength", 0, &field, "known local field strength, uT (default: fitted)");
  flags.AddDouble("turn-angle", 0, &opt.turn_angle_deg, "the known turn of the gyro steps, deg");
  flags.AddDouble("still-time", 0, &opt.still_time, "stillness required before a capture, s");
  flags.AddDouble("average-time", 0, &opt.average_time, "averaging per static capture, s");
  flags.AddDouble("mag-time", 0, &opt.mag_time, "free rotation collected, s");
  flags.AddDouble("min-coverage", 0, &opt.min_coverage, "fraction of the 26 field directions required");
  flags.AddDouble("timeout", 0, &timeout, "live: give up after this many seconds (0 = never)");
  try {
    const auto pos = flags.ParseOrExit(argc, argv);
    if (!pos.empty()) throw FlagError("unexpected argument '" + pos[0] + "'");
    if (!steps.empty()) opt.steps = ParseSteps(steps);
    if (!SegmentFromName(segment)) throw FlagError("--segment: unknown segment '" + segment + "'");
    if (!(opt.turn_angle_deg > 30)) throw FlagError("--turn-angle must be > 30 deg");
  } catch (const std::exception& e) {
    std::cerr << "mocap-calibrate: " << e.what() << "\n";
    return 2;
  }
  if (sensor_id.empty()) sensor_id = wearer + "-" + segment;
  if (output.empty()) output = sensor_id + ".cal";
  opt.sensor_id = sensor_id;
  opt.accel_full_matrix = !paper;
  opt.mag_ellipsoid = !paper;
  opt.field_strength_uT = field;
  CalibrationProcedure proc(opt);
  Ui ui;
  ui.Show(proc.Start());

  try {
    if (!input.empty()) {
      io::LineReader in(input);
      std::string line, err;
      if (!in.Next(&line) || line.rfind("t_us,", 0) != 0)
        throw std::runtime_error(input + ":1: expected the header " + std::string(kRawCsvHeader));
      int64_t t0 = -1;
      long bad = 0;
      while (!proc.finished() && !proc.failed() && in.Next(&line)) {
        RawSample s;
        if (!ParseRawCsvLine(line, &s, &err)) {
          if (++bad <= 5) std::fprintf(stderr, "mocap-calibrate: %s:%lld: %s (skipped)\n", input.c_str(),
                                       static_cast<long long>(in.line_number()), err.c_str());
          continue;
        }
        if (t0 < 0) t0 = s.device_time_us;
        ui.Show(proc.Feed(1e-6 * static_cast<double>(s.device_time_us - t0), s));
      }
      if (!proc.finished() && !proc.failed()) {
        std::fprintf(stderr, "mocap-calibrate: %s ended during step %s\n", input.c_str(), CalStepName(proc.current_step()));
        return 1;
      }
    } else {
      if (lcm_url.empty()) {
        const char* env = std::getenv("LCM_DEFAULT_URL");
        lcm_url = env ? env : "udpm://239.255.76.67:7667?ttl=0";
      }
      lcm::LCM lcm(lcm_url);
      if (!lcm.good()) throw std::runtime_error("cannot open LCM " + lcm_url);
      RawRx rx{&proc, &ui};
      const std::string ch = channels::Raw(wearer, *SegmentFromName(segment), prefix);
      lcm.subscribe(ch, &RawRx::Handle, &rx);
      std::printf("listening on %s (%s)\n", ch.c_str(), lcm_url.c_str());
      signal(SIGINT, OnSignal);
      signal(SIGTERM, OnSignal);
      const int64_t start = sensord::MonotonicUs();
      while (!g_stop && !proc.finished() && !proc.failed()) {
        lcm.handleTimeout(200);
        const double el = 1e-6 * static_cast<double>(sensord::MonotonicUs() - start);
        if (rx.received == 0 && el > 5 && static_cast<long>(el) % 5 == 0)
          std::fprintf(stderr, "mocap-calibrate: no samples on %s yet (is mocap-sensord running with --publish-raw?)\n",
                       ch.c_str());
        if (timeout > 0 && el > timeout) {
          std::fprintf(stderr, "mocap-calibrate: timeout during step %s\n", CalStepName(proc.current_step()));
          return 1;
        }
      }
      if (g_stop) return 1;
    }
  } catch (const std::exception& e) {
    std::cerr << "mocap-calibrate: " << e.what() << "\n";
    return 1;
  }
  if (proc.failed()) return 1;
  try {
    io::WriteFile(output, FormatCalibration(proc.result()));
  } catch (const std::exception& e) {
    std::cerr << "mocap-calibrate: " << e.what() << "\n";
    return 1;
  }
  std::printf("%swrote %s\n", proc.Report().c_str(), output.c_str());
  return 0;
}
