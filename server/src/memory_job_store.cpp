// The in-memory JobStore: a map of records under one mutex. Every method is a short critical
// section that copies in or out; nothing here simulates or blocks.

#include <algorithm>
#include <map>
#include <mutex>
#include <stdexcept>

#include "ehatune/server/job_store.hpp"

namespace ehatune::server {

namespace {

struct Record {
  JobSummary summary;
  std::vector<HistoryEntry> history;  ///< in iteration order
  std::optional<std::string> result;  ///< the document's text, serialised once
};

class MemoryJobStore final : public JobStore {
 public:
  JobSummary insert(const NewJob& job) override {
    const std::lock_guard lock(mutex_);
    Record r;
    r.summary.sequence = ++last_sequence_;
    r.summary.id = job_id(r.summary.sequence);
    r.summary.name = job.name;
    r.summary.spec = job.spec;
    r.summary.progress.iterations = job.iterations;
    r.summary.created_at = job.created_at;
    r.summary.idempotency_key = job.idempotency_key;
    r.summary.fingerprint = job.fingerprint;
    if (!job.idempotency_key.empty()) by_key_[job.idempotency_key] = r.summary.sequence;
    JobSummary copy = r.summary;
    records_.emplace(r.summary.sequence, std::move(r));
    return copy;
  }

  std::optional<JobSummary> find(std::string_view id) const override {
    const std::lock_guard lock(mutex_);
    const Record* r = lookup(id);
    if (!r) return std::nullopt;
    return r->summary;
  }

  std::optional<JobSummary> find_by_idempotency_key(std::string_view key) const override {
    const std::lock_guard lock(mutex_);
    const auto it = by_key_.find(std::string(key));
    if (it == by_key_.end()) return std::nullopt;
    return records_.at(it->second).summary;
  }

  JobPage list(const JobQuery& query) const override {
    const std::lock_guard lock(mutex_);
    JobPage page;
    auto it = query.before_sequence ? records_.lower_bound(*query.before_sequence) : records_.end();
    while (it != records_.begin()) {
      --it;
      const JobSummary& s = it->second.summary;
      if (query.status && s.status != *query.status) continue;
      if (page.jobs.size() == query.limit) {
        page.more = true;
        break;
      }
      page.jobs.push_back(s);
    }
    return page;
  }

  JobCounts counts() const override {
    const std::lock_guard lock(mutex_);
    JobCounts c;
    for (const auto& [sequence, r] : records_) {
      ++c.by_status[static_cast<std::size_t>(r.summary.status)];
    }
    return c;
  }

  void mark_running(std::string_view id, TimePoint started_at) override {
    const std::lock_guard lock(mutex_);
    Record& r = existing(id);
    r.summary.status = JobStatus::running;
    if (!r.summary.started_at) r.summary.started_at = started_at;
  }

  void mark_cancel_requested(std::string_view id) override {
    const std::lock_guard lock(mutex_);
    existing(id).summary.cancel_requested = true;
  }

  void record_iteration(std::string_view id, const IterationUpdate& update,
                        const SwarmState& /*swarm: a persistent store checkpoints it*/) override {
    const std::lock_guard lock(mutex_);
    Record& r = existing(id);
    r.history.push_back(update.entry);
    r.summary.progress = update.progress;
    r.summary.best = update.best;
    r.summary.run_seconds = update.elapsed_seconds;
  }

  void finish(std::string_view id, const JobOutcome& outcome) override {
    const std::lock_guard lock(mutex_);
    Record& r = existing(id);
    r.summary.status = outcome.status;
    r.summary.error = outcome.error;
    r.summary.stop_reason = outcome.stop_reason;
    r.summary.finished_at = outcome.finished_at;
    if (outcome.progress) r.summary.progress = *outcome.progress;
    if (outcome.best) r.summary.best = *outcome.best;
    r.result.reset();
    if (outcome.result) {
      r.result = outcome.result->dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
    }
    r.summary.has_result = outcome.result.has_value();
  }

  std::optional<std::vector<HistoryEntry>> history(std::string_view id,
                                                   std::size_t since) const override {
    const std::lock_guard lock(mutex_);
    const Record* r = lookup(id);
    if (!r) return std::nullopt;
    // Entries are in iteration order.
    const auto first =
        std::partition_point(r->history.begin(), r->history.end(),
                             [&](const HistoryEntry& e) { return e.iteration <= since; });
    return std::vector<HistoryEntry>(first, r->history.end());
  }

  std::optional<std::string> result(std::string_view id) const override {
    const std::lock_guard lock(mutex_);
    const Record* r = lookup(id);
    if (!r) return std::nullopt;
    return r->result;
  }

  bool durable() const override { return false; }

  std::vector<JobSummary> unfinished() const override {
    const std::lock_guard lock(mutex_);
    std::vector<JobSummary> out;
    for (const auto& [sequence, r] : records_) {
      if (!is_finished(r.summary.status)) out.push_back(r.summary);
    }
    return out;
  }

  ResumePoint rewind(std::string_view id) override {
    // No checkpoints here: the job starts afresh.
    const std::lock_guard lock(mutex_);
    Record& r = existing(id);
    r.history.clear();
    r.summary.status = JobStatus::queued;
    r.summary.progress.iteration = 0;
    r.summary.progress.evaluations = 0;
    r.summary.best.reset();
    r.summary.run_seconds = 0.0;
    return {};
  }

  void suspend(std::string_view id, const std::optional<SwarmState>& /*not kept*/) override {
    const std::lock_guard lock(mutex_);
    existing(id);  // status stays running
  }

  bool purge(std::string_view id) override {
    const std::lock_guard lock(mutex_);
    const auto sequence = job_sequence(id);
    const auto it = sequence ? records_.find(*sequence) : records_.end();
    if (it == records_.end() || !is_finished(it->second.summary.status)) return false;
    if (!it->second.summary.idempotency_key.empty()) {
      by_key_.erase(it->second.summary.idempotency_key);
    }
    records_.erase(it);
    return true;
  }

  void probe_write() override {}  // memory always takes writes

  std::size_t purge_finished_before(TimePoint cutoff) override {
    const std::lock_guard lock(mutex_);
    std::size_t n = 0;
    for (auto it = records_.begin(); it != records_.end();) {
      const JobSummary& s = it->second.summary;
      if (is_finished(s.status) && s.finished_at && *s.finished_at < cutoff) {
        if (!s.idempotency_key.empty()) by_key_.erase(s.idempotency_key);
        it = records_.erase(it);
        ++n;
      } else {
        ++it;
      }
    }
    return n;
  }

 private:
  const Record* lookup(std::string_view id) const {
    const auto sequence = job_sequence(id);
    if (!sequence) return nullptr;
    const auto it = records_.find(*sequence);
    return it == records_.end() ? nullptr : &it->second;
  }
  /// The record of a job the manager created; a missing one is a programming error.
  Record& existing(std::string_view id) {
    const auto sequence = job_sequence(id);
    const auto it = sequence ? records_.find(*sequence) : records_.end();
    if (it == records_.end()) throw std::logic_error("job store: no job " + std::string(id));
    return it->second;
  }

  mutable std::mutex mutex_;
  std::uint64_t last_sequence_ = 0;
  std::map<std::uint64_t, Record> records_;
  std::map<std::string, std::uint64_t> by_key_;
};

}  // namespace

std::unique_ptr<JobStore> make_memory_job_store() {
  return std::make_unique<MemoryJobStore>();
}

}  // namespace ehatune::server
