// Operations: the site configuration, the process plan, the daemons' own checks through the plan,
// supervision (a killed process is restarted, output is gathered, a clean stop), mocap-launch.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <fstream>
#include <string>

#include "mocap/io/line_reader.h"
#include "mocap/ops/site_config.h"
#include "mocap/ops/supervisor.h"
#include "mocap/node_status_t.hpp"
#include "mocap/sensor_health_t.hpp"

using namespace mocap;

namespace {

std::string Example(const char* name) { return io::ReadFile(std::string(MOCAP_SOURCE_DIR) + "/ops/examples/" + name); }

std::string Arg(const ops::ProcessSpec& p) { return ops::CommandLine(p.argv); }

std::string TempDir() {
  char t[] = "/tmp/mocap_ops_XXXXXX";
  return mkdtemp(t);
}

}  // namespace

TEST(SiteConfig, ParsesTheExamples) {
  const ops::SiteConfig s = ops::ParseSiteConfig(Example("sim_site.conf"), "sim_site.conf");
  ASSERT_EQ(s.wearers.size(), 2u);
  EXPECT_EQ(s.wearers[0].name, "ann");
  EXPECT_EQ(s.wearers[0].sensors.size(), 15u);
  EXPECT_EQ(s.wearers[1].sensors.size(), 6u);
  EXPECT_EQ(s.wearers[1].positioning_source, "sim");
  EXPECT_DOUBLE_EQ(s.declination_deg, 2.0);
  const ops::SiteConfig f = ops::ParseSiteConfig(Example("field_site.conf"), "field_site.conf");
  EXPECT_EQ(f.wearers[0].sensors.size(), 2u);
  EXPECT_TRUE(f.logger);
}

TEST(SiteConfig, ErrorsNameTheFileLineAndKey) {
  auto err = [](const std::string& text) {
    try {
      ops::ParseSiteConfig(text, "x.conf");
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(err("wearer.ann.sensors = all\nwearer.ann.colour = red\n").rfind("x.conf:2: wearer.ann.colour: unknown key", 0), 0u)
      << err("wearer.ann.sensors = all\nwearer.ann.colour = red\n");
  EXPECT_NE(err("wearer.ann.sensor.tail.source = sim\n").find("x.conf:1: wearer.ann.sensor.tail.source: unknown segment 'tail'"),
            std::string::npos);
  EXPECT_NE(err("wearer.ann.positioning.source = radar\nwearer.ann.sensors = all\n").find("x.conf:1:"), std::string::npos);
  EXPECT_NE(err("wearer.ann.height = 1.7\n").find("wearer ann has no sensors"), std::string::npos);
  EXPECT_NE(err("wearer.ann.sensors = all\nwearer.ann.height = tall\n").find("x.conf:2: wearer.ann.height"), std::string::npos);
  EXPECT_NE(err("site.declination = 120\nwearer.a.sensors = all\n").find("x.conf:1: site.declination"), std::string::npos);
  EXPECT_NE(err("bogus = 1\n").find("x.conf:1: bogus: unknown key"), std::string::npos);
  EXPECT_NE(err("# nothing\n").find("no wearers"), std::string::npos);
}

TEST(SiteConfig, PlanStartsOneDaemonPerSensorAndPassesTheKeys) {
  const ops::SiteConfig s = ops::ParseSiteConfig(Example("sim_site.conf"), "sim_site.conf");
  ops::PlanOptions po;
  po.bin_dir = "/opt/mocap/bin";
  po.sim_epoch_utime = 1800000000000000;
  const auto plan = ops::Plan(s, po);
  ASSERT_EQ(plan.size(), 15u + 6u + 2u + 1u);
  EXPECT_EQ(plan[0].name, "ann/pelvis");
  EXPECT_EQ(plan[0].argv[0], "/opt/mocap/bin/mocap-sensord");
  const std::string foot = Arg(plan[11]);
  EXPECT_EQ(plan[11].name, "ann/l_foot");
  EXPECT_NE(foot.find("--set sim.motion=wearer"), std::string::npos);
  EXPECT_NE(foot.find("--set sim.epoch=1800000000000000"), std::string::npos);
  EXPECT_NE(foot.find("--set sim.gait=walk"), std::string::npos);
  EXPECT_NE(foot.find("--set 'sim.disturbance=20 23 0 15 10'"), std::string::npos);  // its own key
  EXPECT_EQ(Arg(plan[12]).find("sim.disturbance"), std::string::npos);                 // not its neighbour's
  EXPECT_NE(Arg(plan[0]).find("sim.seed=1000"), std::string::npos);  // a board of its own
  EXPECT_NE(Arg(plan[1]).find("sim.seed=1001"), std::string::npos);
  const std::string pos_bob = Arg(plan[22]);
  EXPECT_EQ(plan[22].name, "bob/positiond");
  EXPECT_NE(pos_bob.find("--source sim"), std::string::npos);
  EXPECT_NE(pos_bob.find("--set sim.path=wearer"), std::string::npos);
  EXPECT_NE(pos_bob.find("--set sim.profile=rtk"), std::string::npos);
  EXPECT_NE(pos_bob.find("'site.origin=52.0 4.37 0'"), std::string::npos);
  const std::string fus = Arg(plan.back());
  EXPECT_NE(fus.find("'wearers=ann bob'"), std::string::npos);
  EXPECT_NE(fus.find("wearer.ann.height=1.68"), std::string::npos);
  EXPECT_NE(fus.find("capture_after=3"), std::string::npos);
  // each wearer's sensors: fusiond's capture waits for every one of them
  EXPECT_NE(fus.find("'wearer.ann.segments=pelvis chest head l_upper_arm l_forearm l_hand r_upper_arm r_forearm r_hand "
                     "l_thigh l_shank l_foot r_thigh r_shank r_foot'"),
            std::string::npos)
      << fus;
  // One wearer only; no fusion; with the logger.
  po.only_wearers = {"bob"};
  po.fusion = false;
  po.logger = true;
  po.out_dir = "/data";
  const auto one = ops::Plan(s, po);
  ASSERT_EQ(one.size(), 1u + 6u + 1u);
  EXPECT_EQ(one[0].name, "logger");
  EXPECT_EQ(one[0].stop_stage, 2);
  EXPECT_EQ(one[0].argv.back(), "/data/site.lcmlog");
  // udpm://: mocap-record (lcm-logger drops at high rates); lcm-logger by name or for another URL.
  EXPECT_NE(one[0].argv[0].find("mocap-record"), std::string::npos) << one[0].argv[0];
  ops::SiteConfig s2 = s;
  s2.logger_tool = "lcm-logger";
  EXPECT_EQ(ops::Plan(s2, po)[0].argv[0], "lcm-logger");
  po.lcm_url = "memq://";
  EXPECT_EQ(ops::Plan(s, po)[0].argv[0], "lcm-logger");
  s2.logger_tool = "mocap-record";
  EXPECT_THROW(ops::Plan(s2, po), std::invalid_argument);
  po.lcm_url.clear();
  po.only_wearers = {"zed"};
  EXPECT_THROW(ops::Plan(s, po), std::invalid_argument);
}

TEST(SiteConfig, TheSiteKeyGoesToEveryDaemon) {
  const ops::SiteConfig s =
      ops::ParseSiteConfig(Example("sim_site.conf") + "\nsite.auth_key_file = /etc/mocap/site.key\n", "keyed.conf");
  ops::PlanOptions po;
  po.bin_dir = "/opt/mocap/bin";
  int daemons = 0;
  for (const auto& p : ops::Plan(s, po)) {
    if (p.argv[0].find("mocap-sensord") == std::string::npos && p.argv[0].find("mocap-positiond") == std::string::npos &&
        p.argv[0].find("mocap-fusiond") == std::string::npos)
      continue;
    ++daemons;
    EXPECT_NE(Arg(p).find("--set auth_key_file=/etc/mocap/site.key"), std::string::npos) << p.name;
  }
  EXPECT_EQ(daemons, 15 + 6 + 2 + 1);
}

TEST(SiteConfig, FieldRolesSplitTheSiteBetweenBodyComputersAndTheBase) {
  const ops::SiteConfig s = ops::ParseSiteConfig(
      Example("sim_site.conf") +
          "\nbridge.broker = base.local:8883\nbridge.cafile = /etc/mocap/ca.crt\nbridge.base.username = base\n"
          "wearer.ann.fusion_at = body\nwearer.ann.bridge.username = body-ann\nwearer.ann.bridge.password_file = ann.pw\n",
      "field.conf");
  ops::PlanOptions po;
  po.bin_dir = "/opt/mocap/bin";
  po.role = "body";
  po.only_wearers = {"ann"};
  auto names = [](const std::vector<ops::ProcessSpec>& plan) {
    std::string n;
    for (const auto& p : plan) n += p.name + " ";
    return n;
  };
  // ann's body computer: her sensors, her fusiond (fusion_at = body), her bridge sending postures up.
  const auto ann = ops::Plan(s, po);
  const std::string an = names(ann);
  EXPECT_NE(an.find("ann/pelvis"), std::string::npos) << an;
  EXPECT_NE(an.find("fusiond"), std::string::npos) << an;
  EXPECT_EQ(an.find("bob/"), std::string::npos) << an;
  EXPECT_EQ(ann.back().name, "bridge-ann");
  const std::string ab = Arg(ann.back());
  EXPECT_NE(ab.find("--role body --site"), std::string::npos) << ab;
  EXPECT_NE(ab.find("--broker base.local:8883"), std::string::npos) << ab;
  EXPECT_NE(ab.find("--up state,control"), std::string::npos) << ab;
  EXPECT_EQ(ab.find("stream"), std::string::npos) << ab;
  EXPECT_NE(ab.find("--username body-ann --password-file ann.pw"), std::string::npos) << ab;
  EXPECT_NE(ab.find("--cafile /etc/mocap/ca.crt"), std::string::npos) << ab;
  EXPECT_NE(Arg(ann[ann.size() - 2]).find("wearers=ann"), std::string::npos);
  // Its fusiond and recorder have names of their own (the base hears every body's node status):
  // their statuses and the launcher's watchdog channels say so.
  po.logger = true;
  for (const auto& p : ops::Plan(s, po)) {
    if (p.name == "fusiond") {
      EXPECT_NE(Arg(p).find("node_name=fusiond-ann"), std::string::npos) << Arg(p);
      EXPECT_EQ(p.health_channel, "MOCAP/NODE/fusiond-ann");
    }
    if (p.name == "logger") {
      EXPECT_NE(Arg(p).find("--node-name record-ann"), std::string::npos) << Arg(p);
      EXPECT_EQ(p.health_channel, "MOCAP/NODE/record-ann");
    }
  }
  po.logger = false;
  // bob's: no fusiond (fused at the base), his samples go up.
  po.only_wearers = {"bob"};
  const auto bob = ops::Plan(s, po);
  EXPECT_EQ(names(bob).find("fusiond"), std::string::npos) << names(bob);
  EXPECT_NE(Arg(bob.back()).find("--up state,control,stream"), std::string::npos);
  // The base: fusiond for bob only, the base bridge; no sensors.
  po.role = "base";
  po.only_wearers = {};
  const auto base = ops::Plan(s, po);
  const std::string bn = names(base);
  EXPECT_EQ(bn.find("/pelvis"), std::string::npos) << bn;
  EXPECT_EQ(bn.find("positiond"), std::string::npos) << bn;
  EXPECT_NE(bn.find("fusiond"), std::string::npos) << bn;
  EXPECT_NE(bn.find("bridge-base"), std::string::npos) << bn;
  for (const auto& p : base) {
    if (p.name == "fusiond") {
      EXPECT_NE(Arg(p).find("wearers=bob"), std::string::npos) << Arg(p);
      EXPECT_EQ(p.health_channel, "MOCAP/NODE/fusiond");  // the base's own keeps the plain name
    }
  }
  // What is refused: a body computer without its wearer, a field role without a broker.
  po.role = "body";
  EXPECT_THROW(ops::Plan(s, po), std::invalid_argument);
  po.only_wearers = {"ann"};
  const ops::SiteConfig lab = ops::ParseSiteConfig(Example("sim_site.conf"), "lab.conf");
  EXPECT_THROW(ops::Plan(lab, po), std::invalid_argument);
  EXPECT_THROW(ops::ParseSiteConfig(Example("sim_site.conf") + "\nwearer.ann.fusion_at = cloud\n", "bad.conf"),
               std::invalid_argument);
}

TEST(SiteConfig, RestartBackoffDoublesUpToTheCap) {
  EXPECT_DOUBLE_EQ(ops::RestartDelay(1, 0.5, 30), 0.5);
  EXPECT_DOUBLE_EQ(ops::RestartDelay(2, 0.5, 30), 1.0);
  EXPECT_DOUBLE_EQ(ops::RestartDelay(4, 0.5, 30), 4.0);
  EXPECT_DOUBLE_EQ(ops::RestartDelay(9, 0.5, 30), 30.0);
  EXPECT_DOUBLE_EQ(ops::RestartDelay(1000, 0.5, 30), 30.0);
}

TEST(SiteConfig, TheDaemonsCheckTheirKeysAndTheErrorNamesTheSiteLine) {
  const ops::SiteConfig s = ops::ParseSiteConfig(
      "wearer.ann.sensors = pelvis chest\nwearer.ann.sensor.chest.rate_hz = 5000\nwearer.ann.positioning.source = sim\n"
      "wearer.ann.positioning.sim.rate_hz = 3\n",
      "bad.conf");
  ops::PlanOptions po;
  po.bin_dir = MOCAP_BIN_DIR;
  const std::string errors = ops::CheckPlan(ops::Plan(s, po));
  EXPECT_NE(errors.find("ann/chest: mocap-sensord: rate_hz: must be in 1..1000"), std::string::npos) << errors;
  EXPECT_NE(errors.find("set by bad.conf:2: wearer.ann.sensor.chest.rate_hz"), std::string::npos) << errors;
  EXPECT_EQ(errors.find("ann/pelvis"), std::string::npos) << errors;
  const ops::SiteConfig good = ops::ParseSiteConfig(Example("sim_site.conf"), "sim_site.conf");
  EXPECT_EQ(ops::CheckPlan(ops::Plan(good, po)), "");
}

TEST(Supervisor, RestartsAKilledProcessGathersOutputAndStopsCleanly) {
  const std::string dir = TempDir();
  std::vector<ops::ProcessSpec> specs(3);
  specs[0].name = "worker/a";
  specs[0].argv = {"sh", "-c", "echo started $$; exec sleep 60"};
  specs[1].name = "oneshot";
  specs[1].argv = {"sh", "-c", "echo done; exit 0"};
  specs[2].name = "misconfigured";
  specs[2].argv = {"sh", "-c", "echo 'rate_hz: must be in 1..1000' >&2; exit 2"};
  ops::SupervisorOptions so;
  so.echo = false;
  so.log_dir = dir;
  so.status_period_s = 0;
  so.duration_s = 3;
  so.backoff_initial_s = 0.2;
  ops::Supervisor* self = nullptr;
  bool killed = false;
  so.tick = [&](double t) {
    if (!killed && t > 1.0) {
      const auto st = self->status();
      ASSERT_GT(st[0].pid, 0);
      kill(st[0].pid, SIGKILL);  // a daemon dies
      killed = true;
    }
  };
  ops::Supervisor sup(specs, so);
  self = &sup;
  std::atomic<bool> stop{false};
  const int rc = sup.Run(stop);
  EXPECT_EQ(rc, 1);  // one died, one failed: not clean
  const auto st = sup.status();
  EXPECT_EQ(st[0].restarts, 1);
  EXPECT_EQ(st[0].state, "stopped");
  EXPECT_EQ(st[0].last_exit.rfind("signal 15", 0), 0u) << st[0].last_exit;  // our SIGTERM at the end
  EXPECT_EQ(st[1].state, "done");
  EXPECT_EQ(st[1].restarts, 0);
  EXPECT_EQ(st[2].state, "failed");
  EXPECT_EQ(st[2].restarts, 0);
  const std::string a = io::ReadFile(dir + "/worker_a.log");
  size_t n = 0;
  for (size_t k = 0; (k = a.find("started ", k)) != std::string::npos; ++k) ++n;
  EXPECT_GE(n, 4u) << a;  // two "[launch] started pid" lines and two "started <pid>" from the child
  EXPECT_NE(io::ReadFile(dir + "/misconfigured.log").find("rate_hz: must be in 1..1000"), std::string::npos);
  const std::string events = io::ReadFile(dir + "/launch.log");
  EXPECT_NE(events.find("worker/a died: signal 9"), std::string::npos) << events;
  EXPECT_NE(events.find("restart in 0.2 s"), std::string::npos) << events;
  EXPECT_NE(ops::Supervisor::FormatTable(st).find("worker/a"), std::string::npos);
}

// The watchdog: a process that stops talking on its health channel (SIGSTOP here: a stopped
// daemon neither dies nor answers) is killed and restarted; one that is heard is left alone.
TEST(Supervisor, WatchdogRestartsAStoppedDaemonAndLeavesAHeardOneAlone) {
  std::vector<ops::ProcessSpec> specs(3);
  specs[0].name = "stopped";
  specs[0].argv = {"sleep", "60"};
  specs[0].health_channel = "MOCAP/NODE/stopped";
  specs[1].name = "talking";
  specs[1].argv = {"sleep", "60"};
  specs[1].health_channel = "MOCAP/NODE/talking";
  specs[2].name = "unwatched";
  specs[2].argv = {"sleep", "60"};  // no health channel: never killed by the watchdog
  ops::SupervisorOptions so;
  so.echo = false;
  so.status_period_s = 0;
  so.duration_s = 4;
  so.backoff_initial_s = 0.2;
  so.watchdog_s = 1.0;
  ops::Supervisor* self = nullptr;
  pid_t first_pid = -1;
  so.tick = [&](double t) {
    const auto st = self->status();
    self->Heard("MOCAP/NODE/talking");
    if (first_pid < 0 && st[0].pid > 0) {
      first_pid = st[0].pid;
      self->Heard("MOCAP/NODE/stopped");  // heard once, then stopped
      kill(first_pid, SIGSTOP);
    }
    (void)t;
  };
  ops::Supervisor sup(specs, so);
  self = &sup;
  std::atomic<bool> stop{false};
  sup.Run(stop);
  const auto st = sup.status();
  EXPECT_GE(st[0].watchdog_kills, 1);
  EXPECT_GE(st[0].restarts, 1);
  EXPECT_EQ(st[1].watchdog_kills, 0);
  EXPECT_EQ(st[1].restarts, 0);
  EXPECT_EQ(st[2].watchdog_kills, 0);
  EXPECT_EQ(st[2].restarts, 0);
  EXPECT_NE(ops::Supervisor::FormatTable(st).find("WATCHDOG"), std::string::npos);
  EXPECT_NE(kill(first_pid, 0), 0);  // the stopped one is gone, not left behind
}

// The status table's DROPPED: what each process's newest health message says it dropped, lost,
// superseded, refused or rejected (a bridge's node status, a sensor's health).
TEST(Supervisor, TheStatusTableShowsWhatEachProcessDropped) {
  std::vector<ops::ProcessSpec> specs(3);
  for (int i = 0; i < 3; ++i) specs[i].argv = {"sleep", "60"};
  specs[0].name = "bridge";
  specs[0].health_channel = "MOCAP/NODE/bridge-body-ann";
  specs[1].name = "ann/l_foot";
  specs[1].health_channel = "MOCAP/ann/l_foot/HEALTH";
  specs[2].name = "quiet";
  specs[2].health_channel = "MOCAP/NODE/quiet";
  node_status_t n{};
  n.node = "bridge-body-ann";
  n.counter_names = {"sent", "superseded", "dropped_full", "dropped_disconnected", "refused_auth_up", "auth_valid", "connects"};
  n.counter_values = {1000, 5, 2, 3, 4, 900, 1};
  n.num_counters = 7;
  sensor_health_t h{};
  h.wearer = "ann";
  h.sensor_id = "imu-1";
  h.samples_published = 5000;
  h.samples_dropped = 7;
  h.malformed_input = 2;
  std::string nb(static_cast<size_t>(n.getEncodedSize()), '\0'), hb(static_cast<size_t>(h.getEncodedSize()), '\0');
  n.encode(nb.data(), 0, static_cast<int>(nb.size()));
  h.encode(hb.data(), 0, static_cast<int>(hb.size()));
  ops::SupervisorOptions so;
  so.echo = false;
  so.status_period_s = 0;
  so.duration_s = 1.5;
  ops::Supervisor* self = nullptr;
  std::vector<ops::ProcessStatus> seen;
  so.tick = [&](double t) {
    if (self->status()[0].pid <= 0 || self->status()[1].pid <= 0) return;
    self->Heard(specs[0].health_channel, nb.data(), nb.size());
    self->Heard(specs[1].health_channel, hb.data(), hb.size());
    self->Heard(specs[2].health_channel, "garbage", 7);  // heard, but nothing it can read: no figure
    if (t > 0.5) seen = self->status();
  };
  ops::Supervisor sup(specs, so);
  self = &sup;
  std::atomic<bool> stop{false};
  sup.Run(stop);
  ASSERT_EQ(seen.size(), 3u);
  EXPECT_EQ(seen[0].dropped, 5 + 2 + 3 + 4);  // superseded, dropped twice, refused; not sent/valid/connects
  EXPECT_EQ(seen[1].dropped, 7 + 2);
  EXPECT_EQ(seen[2].dropped, -1);
  const std::string table = ops::Supervisor::FormatTable(seen);
  EXPECT_NE(table.find("DROPPED"), std::string::npos) << table;
  EXPECT_NE(table.find(" 14 "), std::string::npos) << table;
}

// A source starts only once its consumers are heard (start_after_heard), or at the gate's timeout.
TEST(Supervisor, SourcesStartOnceTheirConsumersAreHeard) {
  std::vector<ops::ProcessSpec> specs(3);
  specs[0].name = "consumer";
  specs[0].argv = {"sleep", "60"};
  specs[1].name = "source";
  specs[1].argv = {"sleep", "60"};
  specs[1].start_after_heard = {"MOCAP/NODE/consumer"};
  specs[2].name = "orphan";
  specs[2].argv = {"sleep", "60"};
  specs[2].start_after_heard = {"MOCAP/NODE/never"};
  ops::SupervisorOptions so;
  so.echo = false;
  so.status_period_s = 0;
  so.duration_s = 4;  // room after the gate's timeout for a loaded machine
  so.start_gate_timeout_s = 1.5;
  ops::Supervisor* self = nullptr;
  std::vector<std::pair<double, std::vector<pid_t>>> seen;
  so.tick = [&](double t) {
    const auto st = self->status();
    seen.push_back({t, {st[0].pid, st[1].pid, st[2].pid}});
    if (t >= 0.5) self->Heard("MOCAP/NODE/consumer");
  };
  ops::Supervisor sup(specs, so);
  self = &sup;
  std::atomic<bool> stop{false};
  sup.Run(stop);
  bool source_before_heard = false, source_after = false, orphan_before_timeout = false, orphan_after = false;
  for (const auto& [t, pids] : seen) {
    EXPECT_GT(pids[0], 0);  // the consumer at once
    if (t < 0.5 && pids[1] > 0) source_before_heard = true;
    if (t > 1.0 && pids[1] > 0) source_after = true;
    if (t < 1.4 && pids[2] > 0) orphan_before_timeout = true;
    if (t > 2.0 && pids[2] > 0) orphan_after = true;
  }
  EXPECT_FALSE(source_before_heard);
  EXPECT_TRUE(source_after);
  EXPECT_FALSE(orphan_before_timeout);
  EXPECT_TRUE(orphan_after);
}

TEST(Supervisor, CleanRunReturnsZero) {
  std::vector<ops::ProcessSpec> specs(2);
  specs[0].name = "x";
  specs[0].argv = {"sleep", "30"};
  specs[1].name = "last";
  specs[1].argv = {"sleep", "30"};
  specs[1].stop_stage = 2;
  ops::SupervisorOptions so;
  so.echo = false;
  so.status_period_s = 0;
  so.duration_s = 0.5;
  ops::Supervisor sup(specs, so);
  std::atomic<bool> stop{false};
  EXPECT_EQ(sup.Run(stop), 0);
  EXPECT_EQ(sup.status()[1].state, "stopped");
}

TEST(MocapLaunch, DryRunCheckAndConfigErrors) {
  const std::string bin = std::string(MOCAP_BIN_DIR) + "/mocap-launch";
  const std::string dir = TempDir();
  std::string out;
  EXPECT_EQ(ops::RunCapture({bin, "-c", std::string(MOCAP_SOURCE_DIR) + "/ops/examples/sim_site.conf", "--dry-run"}, &out), 0);
  EXPECT_NE(out.find("# bob/positiond"), std::string::npos);
  EXPECT_NE(out.find("mocap-fusiond"), std::string::npos);
  out.clear();
  EXPECT_EQ(ops::RunCapture({bin, "-c", std::string(MOCAP_SOURCE_DIR) + "/ops/examples/sim_site.conf", "--check"}, &out), 0);
  EXPECT_NE(out.find("OK, 24 processes"), std::string::npos) << out;
  std::ofstream(dir + "/bad.conf") << "wearer.ann.sensors = all\nwearer.ann.sensor.head.serial.baud = 1234\n";
  out.clear();
  EXPECT_EQ(ops::RunCapture({bin, "-c", dir + "/bad.conf", "--check"}, &out), 2);
  EXPECT_NE(out.find("set by " + dir + "/bad.conf:2: wearer.ann.sensor.head.serial.baud"), std::string::npos) << out;
  out.clear();
  EXPECT_EQ(ops::RunCapture({bin, "-c", dir + "/missing.conf"}, &out), 2);
  EXPECT_NE(out.find("missing.conf"), std::string::npos) << out;
}

// The installed tree (any prefix, DESTDIR, find_package(mocap), the systemd units): tests/install/check.sh.
