// libFuzzer target: the checkpoint reader (wire::swarm_state_from_json, what a job store reads
// back to resume a job) on arbitrary bytes. A state it accepts must round-trip exactly (its JSON
// written again is the same document, swarm_state_json.hpp). Anything but a SpecError is a bug.

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "ehatune/wire/job_spec_json.hpp"
#include "ehatune/wire/swarm_state_json.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  ehatune::SwarmState state;
  try {
    state = ehatune::wire::swarm_state_from_json(ehatune::wire::parse_json_text(text));
  } catch (const ehatune::wire::SpecError&) {
    return 0;
  }
  const nlohmann::json written = ehatune::wire::to_json(state);
  if (ehatune::wire::to_json(ehatune::wire::swarm_state_from_json(written)) != written) {
    std::abort();  // a checkpoint that does not restore as itself would break resume
  }
  return 0;
}
