// libFuzzer target: the job spec parser (wire::parse_job_spec_text) on arbitrary bytes. A spec it
// accepts must round-trip: its normalised form parses back to the same normalised form
// (job_spec_json.hpp: parse_job_spec(to_json(s)) == s). Anything but a SpecError is a bug.

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "ehatune/wire/job_spec_json.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  ehatune::JobSpec spec;
  try {
    spec = ehatune::wire::parse_job_spec_text(text);
  } catch (const ehatune::wire::SpecError&) {
    return 0;  // rejected with a path and a reason: the expected outcome for bad input
  }
  const nlohmann::json normalised = ehatune::wire::to_json(spec);
  if (ehatune::wire::to_json(ehatune::wire::parse_job_spec(normalised)) != normalised) {
    std::abort();  // the normalised spec does not read back as itself
  }
  return 0;
}
