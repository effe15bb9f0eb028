// The site configuration (ops::ParseSiteConfig, what mocap-launch reads): every error must be a
// std::invalid_argument naming the file and line; a site that parses must plan.
#include <stdexcept>
#include <string>

#include "mocap/ops/site_config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const mocap::ops::SiteConfig site = mocap::ops::ParseSiteConfig(text, "fuzz.conf");
    mocap::ops::Plan(site, mocap::ops::PlanOptions{});
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
