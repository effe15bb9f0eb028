// LcmLogWriter: never truncates a recording (kNew numbers the file, kAppend goes on after the last
// whole event), and a disk that refuses writes loses nothing silently: the error is known at the
// failing Flush, the file always reads back cleanly, held events are written once there is room,
// and what no longer fits is counted. The full disk is a real one: a 256 KiB tmpfs mounted in a
// private mount namespace (root; skipped otherwise).
#include "mocap/io/lcm_log.h"

#include <gtest/gtest.h>
#include <sched.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

namespace mocap::io {
namespace {

std::string TempDir() {
  char tmpl[] = "/tmp/mocap_logw_XXXXXX";
  return mkdtemp(tmpl);
}

std::vector<uint8_t> Payload(int i, size_t n) {
  std::vector<uint8_t> d(n);
  for (size_t k = 0; k < n; ++k) d[k] = static_cast<uint8_t>(i * 7 + static_cast<int>(k));
  return d;
}

// Reads a log back; every event must be whole and the file undamaged.
std::vector<LogEvent> ReadAll(const std::string& path) {
  LcmLogReader r(path);
  std::vector<LogEvent> out;
  LogEvent ev;
  while (r.Next(&ev)) out.push_back(ev);
  EXPECT_FALSE(r.damaged()) << r.damage();
  return out;
}

TEST(LcmLogWriter, NewNeverTouchesAnExistingRecording) {
  const std::string dir = TempDir(), f = dir + "/site.lcmlog";
  {
    LcmLogWriter w(f, LogOpen::kNew);
    EXPECT_EQ(w.path(), f);
    w.Write("A", 1, "x", 1);
    w.Close();
  }
  EXPECT_EQ(NextFreeLogName(f), dir + "/site.1.lcmlog");
  {
    LcmLogWriter w(f, LogOpen::kNew);
    EXPECT_EQ(w.path(), dir + "/site.1.lcmlog");
    w.Write("B", 2, "yy", 2);
    w.Close();
  }
  EXPECT_EQ(NextFreeLogName(f), dir + "/site.2.lcmlog");
  EXPECT_EQ(NextFreeLogName(dir + "/noext"), dir + "/noext");
  ASSERT_EQ(ReadAll(f).size(), 1u);
  EXPECT_EQ(ReadAll(f)[0].channel, "A");
  ASSERT_EQ(ReadAll(dir + "/site.1.lcmlog").size(), 1u);
  // An empty file (a recorder that died before its first write) is reused.
  std::ofstream(dir + "/empty.lcmlog").close();
  EXPECT_EQ(NextFreeLogName(dir + "/empty.lcmlog"), dir + "/empty.lcmlog");
}

TEST(LcmLogWriter, AppendGoesOnAfterTheLastWholeEventAndCutsATornEnd) {
  const std::string dir = TempDir(), f = dir + "/rec.lcmlog";
  {
    LcmLogWriter w(f, LogOpen::kAppend);  // absent: created
    for (int i = 0; i < 10; ++i) w.Write("CH", 1000 + i, Payload(i, 50).data(), 50);
    w.Close();
  }
  // A writer killed in the middle of an event: the last event is torn.
  struct stat st {};
  ASSERT_EQ(stat(f.c_str(), &st), 0);
  ASSERT_EQ(truncate(f.c_str(), st.st_size - 20), 0);
  {
    LcmLogWriter w(f, LogOpen::kAppend);
    EXPECT_EQ(w.appended_after(), 9);
    EXPECT_EQ(w.torn_bytes_cut(), 28 + 2 + 50 - 20);
    EXPECT_EQ(w.events(), 9);  // numbering goes on
    for (int i = 9; i < 15; ++i) w.Write("CH", 1000 + i, Payload(i, 50).data(), 50);
    w.Close();
  }
  const auto ev = ReadAll(f);
  ASSERT_EQ(ev.size(), 15u);
  for (int i = 0; i < 15; ++i) {
    EXPECT_EQ(ev[i].eventnum, i);
    EXPECT_EQ(ev[i].timestamp, 1000 + i);
    EXPECT_EQ(ev[i].data, Payload(i, 50));
  }
}

TEST(LcmLogWriter, TruncateStillReplacesForOutputs) {
  const std::string dir = TempDir(), f = dir + "/out.lcmlog";
  for (int k = 0; k < 2; ++k) {
    LcmLogWriter w(f);
    w.Write("CH", k, "z", 1);
    w.Close();
  }
  ASSERT_EQ(ReadAll(f).size(), 1u);
  EXPECT_EQ(ReadAll(f)[0].timestamp, 1);
}

TEST(LcmLogWriter, AFullDiskIsReportedAtOnceAndNothingIsLostSilently) {
  if (geteuid() != 0 || unshare(CLONE_NEWNS) != 0) GTEST_SKIP() << "needs root for a private mount namespace";
  ASSERT_EQ(mount("none", "/", nullptr, MS_REC | MS_PRIVATE, nullptr), 0);
  const std::string dir = TempDir();
  ASSERT_EQ(mount("tmpfs", dir.c_str(), "tmpfs", 0, "size=256k"), 0);
  // Fill most of the disk with another file, so that it can be freed later.
  const std::string filler = dir + "/filler";
  {
    std::FILE* fp = std::fopen(filler.c_str(), "wb");
    std::vector<char> block(4096, 'f');
    for (int i = 0; i < 40; ++i) std::fwrite(block.data(), 1, block.size(), fp);  // 160 KiB
    std::fclose(fp);
  }
  const std::string f = dir + "/rec.lcmlog";
  LcmLogWriter w(f, LogOpen::kNew, 1 << 16);  // at most 64 KiB held
  int sent = 0, first_failure = -1;
  for (int i = 0; i < 3000; ++i, ++sent) {
    w.Write("MOCAP/ann/pelvis/MARG", 5000 + i, Payload(i, 200).data(), 200);
    if (i % 10 == 9 && !w.Flush() && first_failure < 0) first_failure = i;
  }
  ASSERT_GE(first_failure, 0) << "the disk never filled";
  EXPECT_NE(w.error().find("No space left"), std::string::npos) << w.error();
  EXPECT_GE(w.write_errors(), 1);
  EXPECT_GT(w.events_dropped(), 0);
  // What is on the disk reads back whole: no torn event at its end.
  const int64_t on_disk = w.events_written();
  EXPECT_EQ(static_cast<int64_t>(ReadAll(f).size()), on_disk);
  // Every event is accounted for: on disk, held, or dropped.
  const int64_t held = w.events() - on_disk;
  EXPECT_EQ(on_disk + held + w.events_dropped(), sent);
  // Room again: the held events are written, in order, after the others.
  ASSERT_EQ(unlink(filler.c_str()), 0);
  EXPECT_TRUE(w.Flush()) << w.error();
  EXPECT_TRUE(w.error().empty());
  EXPECT_EQ(w.events_written(), w.events());
  const auto ev = ReadAll(f);
  ASSERT_EQ(static_cast<int64_t>(ev.size()), w.events());
  for (size_t i = 0; i < ev.size(); ++i) EXPECT_EQ(ev[i].eventnum, static_cast<int64_t>(i));
  // Close says that events were lost (dropped while the disk was full).
  EXPECT_THROW(w.Close(), std::runtime_error);
  umount(dir.c_str());
}

}  // namespace
}  // namespace mocap::io
