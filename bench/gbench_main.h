#pragma once
// main() of the Google Benchmark benches: our --help (with the library's flags and the exit
// codes) and --version, the program's own flags through mocap's FlagParser, every other
// --benchmark_* flag passed to the library (unknown ones are an error, exit 2).
#include <benchmark/benchmark.h>

#include <cstring>
#include <string>
#include <vector>

#include "mocap/common/flags.h"

namespace mocap::bench {

/// `configure` adds the program's own flags to the parser.
template <class Configure>
int GoogleBenchmarkMain(int argc, char** argv, const char* program, const std::string& summary, Configure configure) {
  FlagParser flags(program, summary);
  configure(flags);
  flags.SetEpilog(
      "Google Benchmark's flags are taken too, e.g. --benchmark_filter=REGEX, --benchmark_repetitions=N,\n"
      "--benchmark_min_time=SECONDSs, --benchmark_format=console|json|csv, --benchmark_out=FILE.");
  flags.AddExit(exit_code::kOk, "done");
  flags.AddExit(exit_code::kUsage, "bad flags");
  std::vector<const char*> ours = {argv[0]};
  std::vector<char*> theirs = {argv[0]};
  for (int i = 1; i < argc; ++i)
    (std::strncmp(argv[i], "--benchmark_", 12) == 0 ? theirs.push_back(argv[i]) : ours.push_back(argv[i]), void());
  if (!flags.ParseOrExit(static_cast<int>(ours.size()), ours.data()).empty()) {
    std::fprintf(stderr, "%s: takes no arguments (see --help)\n", program);
    return exit_code::kUsage;
  }
  int n = static_cast<int>(theirs.size());
  benchmark::Initialize(&n, theirs.data());
  if (benchmark::ReportUnrecognizedArguments(n, theirs.data())) return exit_code::kUsage;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return exit_code::kOk;
}

}  // namespace mocap::bench
