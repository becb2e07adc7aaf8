#pragma once
/// @file forwarding_job_store.hpp
/// A JobStore that forwards every call to another one. Decorators derive from it and override
/// only the calls they watch: the job manager's health tracking (store_health.hpp), and in tests
/// checkpoint recorders and stores that fail on demand.

#include <memory>
#include <stdexcept>
#include <utility>

#include "ehatune/server/job_store.hpp"

namespace ehatune::server {

class ForwardingJobStore : public JobStore {
 public:
  explicit ForwardingJobStore(std::unique_ptr<JobStore> inner = make_memory_job_store())
      : inner_(std::move(inner)) {
    if (!inner_) throw std::invalid_argument("a forwarding job store needs a store to forward to");
  }

  JobSummary insert(const NewJob& job) override { return inner_->insert(job); }
  [[nodiscard]] std::optional<JobSummary> find(std::string_view id) const override {
    return inner_->find(id);
  }
  [[nodiscard]] std::optional<JobSummary> find_by_idempotency_key(
      std::string_view key) const override {
    return inner_->find_by_idempotency_key(key);
  }
  [[nodiscard]] JobPage list(const JobQuery& query) const override { return inner_->list(query); }
  [[nodiscard]] JobCounts counts() const override { return inner_->counts(); }
  void mark_running(std::string_view id, TimePoint started_at) override {
    inner_->mark_running(id, started_at);
  }
  void mark_cancel_requested(std::string_view id) override { inner_->mark_cancel_requested(id); }
  void record_iteration(std::string_view id, const IterationUpdate& update,
                        const SwarmState& swarm) override {
    inner_->record_iteration(id, update, swarm);
  }
  void finish(std::string_view id, const JobOutcome& outcome) override {
    inner_->finish(id, outcome);
  }
  [[nodiscard]] std::optional<std::vector<HistoryEntry>> history(std::string_view id,
                                                                 std::size_t since) const override {
    return inner_->history(id, since);
  }
  [[nodiscard]] std::optional<std::string> result(std::string_view id) const override {
    return inner_->result(id);
  }
  [[nodiscard]] bool durable() const override { return inner_->durable(); }
  [[nodiscard]] std::vector<JobSummary> unfinished() const override { return inner_->unfinished(); }
  ResumePoint rewind(std::string_view id) override { return inner_->rewind(id); }
  void suspend(std::string_view id, const std::optional<SwarmState>& swarm) override {
    inner_->suspend(id, swarm);
  }
  bool purge(std::string_view id) override { return inner_->purge(id); }
  std::size_t purge_finished_before(TimePoint cutoff) override {
    return inner_->purge_finished_before(cutoff);
  }
  void probe_write() override { inner_->probe_write(); }

 private:
  std::unique_ptr<JobStore> inner_;
};

}  // namespace ehatune::server
