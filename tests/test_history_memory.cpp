// A running job's history answered from the job manager's memory (issue 9: readers never wait
// for the disk): it is exactly what the store's history gives, entry for entry and byte for byte,
// for every `since` (before, at and after the end), while the job runs, across a resume from a
// checkpoint (where the entries up to the checkpoint came from the store), while its end is
// being written and right after it finished; and while the job runs the store's history is not
// read at all. The store is real SQLite behind a decorator that holds chosen writes and counts
// history reads.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <limits>
#include <mutex>
#include <set>
#include <string>
#include <thread>

#include "ehatune/server/forwarding_job_store.hpp"
#include "ehatune/server/job_manager.hpp"
#include "store_test_support.hpp"

namespace ehatune::test {
namespace {

using server::HistoryEntry;
using server::JobManager;
using server::JobStatus;
using namespace std::chrono_literals;

/// SQLite that holds chosen writes until go(): the record of iteration k before it is written
/// (hold(k)), or a job's finish (hold(kFinish)); and counts the history reads asked of it.
class HoldingStore final : public server::ForwardingJobStore {
 public:
  using ForwardingJobStore::ForwardingJobStore;
  static constexpr std::size_t kFinish = std::numeric_limits<std::size_t>::max();

  mutable std::atomic<std::size_t> history_reads{0};

  [[nodiscard]] std::optional<std::vector<HistoryEntry>> history(std::string_view id,
                                                                 std::size_t since) const override {
    ++history_reads;
    return ForwardingJobStore::history(id, since);
  }
  /// The store's own answer, not counted.
  [[nodiscard]] std::optional<std::vector<HistoryEntry>> stored_history(std::string_view id,
                                                                        std::size_t since) const {
    return ForwardingJobStore::history(id, since);
  }
  void record_iteration(std::string_view id, const server::IterationUpdate& u,
                        const SwarmState& swarm) override {
    wait_if(u.entry.iteration);
    ForwardingJobStore::record_iteration(id, u, swarm);
  }
  void finish(std::string_view id, const server::JobOutcome& outcome) override {
    wait_if(kFinish);
    ForwardingJobStore::finish(id, outcome);
  }

  void hold(std::size_t point) {
    const std::lock_guard lock(mutex_);
    holds_.insert(point);
  }
  /// Waits (at most 60 s) until the write at `point` is held.
  bool wait_held(std::size_t point) {
    std::unique_lock lock(mutex_);
    return changed_.wait_for(lock, 60s, [&] { return held_ == point; });
  }
  void go() {
    const std::lock_guard lock(mutex_);
    held_ = 0;
    changed_.notify_all();
  }
  /// Holds nothing more (a failed check does not leave a runner held).
  void open() {
    const std::lock_guard lock(mutex_);
    holds_.clear();
    held_ = 0;
    changed_.notify_all();
  }

 private:
  void wait_if(std::size_t point) {
    std::unique_lock lock(mutex_);
    if (holds_.erase(point) == 0) return;
    held_ = point;
    changed_.notify_all();
    changed_.wait(lock, [&] { return held_ != point; });
  }

  std::mutex mutex_;
  std::condition_variable changed_;
  std::set<std::size_t> holds_;
  std::size_t held_ = 0;
};

struct Opened {
  HoldingStore& disk;
  ~Opened() { disk.open(); }
};

server::ManagerOptions one_runner() {
  server::ManagerOptions o;
  o.threads = 2;
  o.max_running_jobs = 1;
  return o;
}

/// The manager's history of `id` equals the store's for every `since` around `done` entries
/// (before the first, inside, at the end, after it), byte for byte, and has `done` entries.
void expect_same_history(const JobManager& m, const HoldingStore& disk, const std::string& id,
                         std::size_t done) {
  for (const std::size_t since :
       {std::size_t{0}, std::size_t{1}, done / 2, done - 1, done, done + 1, done + 1000}) {
    const auto memory = m.history(id, since);
    const auto stored = disk.stored_history(id, since);
    ASSERT_TRUE(memory && stored) << "since " << since;
    ASSERT_EQ(memory->size(), stored->size()) << "since " << since;
    EXPECT_EQ(memory->size(), since < done ? done - since : 0) << "since " << since;
    for (std::size_t i = 0; i < memory->size(); ++i) {
      EXPECT_EQ((*memory)[i].iteration, (*stored)[i].iteration) << "since " << since;
      EXPECT_EQ((*memory)[i].json, (*stored)[i].json) << "since " << since << ", entry " << i;
    }
  }
}

/// The entries are the reference run's, in order.
void expect_reference_history(const std::vector<HistoryEntry>& entries, const json& expected) {
  ASSERT_EQ(entries.size(), expected.size());
  for (std::size_t i = 0; i < entries.size(); ++i) {
    EXPECT_EQ(entries[i].iteration, i + 1);
    EXPECT_EQ(entries[i].json, expected[i].dump());
  }
}

TEST(HistoryFromMemory, IsTheStoresHistoryWhileAJobRunsPolishesEndsAndRightAfterItFinished) {
  TempDir dir;
  const JobSpec spec =
      wire::parse_job_spec(json{{"simulation", {{"duration", 0.05}}},
                                {"tuner",
                                 {{"particles", 4},
                                  {"iterations", 6},
                                  {"seed", 3},
                                  {"polish", {{"method", "nelder_mead"}, {"evaluations", 40}}}}}});
  const json expected = reference_result(spec).at("history");
  const std::size_t total = expected.size();
  ASSERT_GT(total, 7u) << "the polish should add steps after the 6 iterations";
  auto owned = std::make_unique<HoldingStore>(
      server::open_sqlite_job_store(sqlite_options(dir.file("jobs.db"))));
  HoldingStore& disk = *owned;
  disk.hold(3);      // a swarm iteration
  disk.hold(7);      // the first polish step
  disk.hold(total);  // the last entry
  disk.hold(HoldingStore::kFinish);
  JobManager m(one_runner(), std::move(owned));
  const Opened opened{disk};  // before the manager (which owns the store) goes
  const std::string id = m.submit(spec).job.id;

  const std::size_t reads = disk.history_reads;
  for (const std::size_t k : {std::size_t{3}, std::size_t{7}, total}) {
    ASSERT_TRUE(disk.wait_held(k)) << "iteration " << k;
    // Entries 1 .. k-1 are written; k is on its way.
    EXPECT_EQ(m.find(id)->status, JobStatus::running);
    expect_same_history(m, disk, id, k - 1);
    disk.go();
  }
  // The end being written: still running, its history complete, from memory.
  ASSERT_TRUE(disk.wait_held(HoldingStore::kFinish));
  EXPECT_EQ(m.find(id)->status, JobStatus::running);
  expect_same_history(m, disk, id, total);
  EXPECT_EQ(disk.history_reads, reads) << "a running job's history was read from the store";
  disk.go();

  // The first read that finds it finished finds its history complete.
  std::uint64_t seen = m.version();
  while (!server::is_finished(m.find(id)->status)) seen = m.wait_for_change(seen, 10ms);
  const auto after = m.history(id, 0);
  ASSERT_TRUE(after);
  expect_reference_history(*after, expected);
  EXPECT_EQ(m.find(id)->status, JobStatus::succeeded);
  expect_same_history(m, disk, id, total);
  // Once the runner has let go of it, the store answers.
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  while (disk.history_reads == reads && std::chrono::steady_clock::now() < deadline) {
    (void)m.history(id, 0);
    std::this_thread::sleep_for(1ms);
  }
  EXPECT_GT(disk.history_reads, reads);
  expect_same_history(m, disk, id, total);
}

TEST(HistoryFromMemory, IsTheStoresHistoryAcrossAResumeFromACheckpoint) {
  TempDir dir;
  const JobSpec spec = small_job_spec(4, 10, 0.05, 5);
  const json expected = reference_result(spec).at("history");
  std::string id;
  {
    auto owned = std::make_unique<HoldingStore>(
        server::open_sqlite_job_store(sqlite_options(dir.file("jobs.db"))));
    HoldingStore& disk = *owned;
    disk.hold(5);
    JobManager m(one_runner(), std::move(owned));
    const Opened opened{disk};
    id = m.submit(spec).job.id;
    ASSERT_TRUE(disk.wait_held(5));
    expect_same_history(m, disk, id, 4);
    // A graceful stop: iteration 5 is written with its checkpoint, and the job stays running.
    EXPECT_EQ(m.begin_shutdown().suspended_running, 1u);
    disk.go();
    m.join();
    EXPECT_EQ(disk.stored_history(id, 0)->size(), 5u);
  }
  auto owned = std::make_unique<HoldingStore>(
      server::open_sqlite_job_store(sqlite_options(dir.file("jobs.db"))));
  HoldingStore& disk = *owned;
  disk.hold(6);  // the first iteration after the checkpoint
  disk.hold(8);
  JobManager m(one_runner(), std::move(owned));
  const Opened opened{disk};
  EXPECT_EQ(m.recovery().resumed, 1u);
  const std::size_t reads = disk.history_reads;
  // Entries 1 .. 5 came from the store (the checkpoint's), the rest from this run.
  ASSERT_TRUE(disk.wait_held(6));
  expect_same_history(m, disk, id, 5);
  disk.go();
  ASSERT_TRUE(disk.wait_held(8));
  expect_same_history(m, disk, id, 7);
  for (const std::size_t since : {std::size_t{4}, std::size_t{5}, std::size_t{6}}) {
    EXPECT_EQ(m.history(id, since)->size(), 7 - since);
  }
  EXPECT_EQ(disk.history_reads, reads) << "a running job's history was read from the store";
  disk.go();
  std::uint64_t seen = m.version();
  while (!server::is_finished(m.find(id)->status)) seen = m.wait_for_change(seen, 10ms);
  EXPECT_EQ(m.find(id)->status, JobStatus::succeeded);
  expect_reference_history(*m.history(id, 0), expected);
  expect_same_history(m, disk, id, 10);
}

}  // namespace
}  // namespace ehatune::test
