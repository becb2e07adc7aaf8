#pragma once
// Helpers for the job-store tests: temporary directories, stores of every kind, and the
// NewJob / IterationUpdate values the job manager would write for a real run.

#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "ehatune/core/job.hpp"
#include "ehatune/server/job_store.hpp"
#include "ehatune/server/sqlite_job_store.hpp"
#include "ehatune/wire/job_spec_json.hpp"
#include "ehatune/wire/result_json.hpp"
#include "ehatune/wire/swarm_state_json.hpp"
#include "result_test_support.hpp"

namespace ehatune::test {

using nlohmann::json;

/// A fresh directory under the test temp dir, removed (with everything in it) on scope exit.
class TempDir {
 public:
  TempDir() {
    std::string pattern = ::testing::TempDir() + "ehatune_store_XXXXXX";
    if (!::mkdtemp(pattern.data())) throw std::runtime_error("mkdtemp failed");
    path_ = pattern;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  [[nodiscard]] const std::string& path() const { return path_; }
  [[nodiscard]] std::string file(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

inline std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

inline void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << bytes;
}

/// A small PSO spec: `particles` x `iterations` runs of `duration` seconds.
inline JobSpec small_job_spec(std::size_t particles = 4, std::size_t iterations = 6,
                              double duration = 0.05, std::uint64_t seed = 1) {
  return wire::parse_job_spec(
      json{{"simulation", {{"duration", duration}}},
           {"tuner", {{"particles", particles}, {"iterations", iterations}, {"seed", seed}}}});
}

/// The NewJob the manager would store for `spec`.
inline server::NewJob new_job(const JobSpec& spec, std::string key = {}) {
  server::NewJob j;
  j.name = spec.name;
  j.spec = wire::to_json(spec);
  j.iterations = spec.tuner.pso.iterations;
  j.idempotency_key = std::move(key);
  j.fingerprint = j.spec.dump();
  j.created_at = std::chrono::system_clock::now();
  return j;
}

/// One iteration of a real run, as the manager records it.
struct RecordedIteration {
  server::IterationUpdate update;
  SwarmState swarm;
};

/// The iterations of an uninterrupted run of `spec`, with the updates the manager would write.
inline std::vector<RecordedIteration> recorded_run(const JobSpec& spec) {
  const ParameterMapping mapping(spec.tuner.dimensions);
  const ControllerParams base = controller_params(spec);
  std::vector<RecordedIteration> out;
  TuningControl control;
  control.threads = 1;
  control.on_iteration = [&](const IterationReport& r, const SwarmState& s) {
    server::IterationUpdate u;
    u.entry = server::make_history_entry(r.iteration, wire::to_json(r, mapping));
    u.progress = server::JobProgress{r.iteration, spec.tuner.pso.iterations, r.evaluations};
    u.best = server::JobBest{r.gbest_cost, std::string(to_string(r.gbest_status)),
                             wire::gains_to_json(mapping.apply(base, r.gbest_position))};
    out.push_back(RecordedIteration{u, s});
  };
  (void)run_tuning(spec, control);
  return out;
}

/// What `ehatune tune` prints for `spec`, without elapsed_seconds.
inline json reference_result(const JobSpec& spec) {
  TuningControl control;
  control.threads = 1;
  json r = wire::to_json(run_tuning(spec, control), spec);
  r["spec"] = wire::to_json(spec);
  return without_elapsed(std::move(r));
}

inline server::SqliteStoreOptions sqlite_options(const std::string& path) {
  server::SqliteStoreOptions o;
  o.path = path;
  return o;
}

/// True when this process may write files it does not own (root): permission tests then run in
/// a child that drops to `nobody`.
inline bool running_as_root() {
  return ::geteuid() == 0;
}

}  // namespace ehatune::test
