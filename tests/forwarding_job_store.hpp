#pragma once
// A JobStore that forwards every call to an in-memory store: tests derive from it and override
// only the calls they watch or break (a checkpoint recorder, a failing listing).

#include "ehatune/server/job_store.hpp"

namespace ehatune::test {

class ForwardingJobStore : public server::JobStore {
 public:
  server::JobSummary insert(const server::NewJob& job) override { return inner_->insert(job); }
  std::optional<server::JobSummary> find(std::string_view id) const override {
    return inner_->find(id);
  }
  std::optional<server::JobSummary> find_by_idempotency_key(std::string_view key) const override {
    return inner_->find_by_idempotency_key(key);
  }
  server::JobPage list(const server::JobQuery& query) const override { return inner_->list(query); }
  server::JobCounts counts() const override { return inner_->counts(); }
  void mark_running(std::string_view id, server::TimePoint t) override {
    inner_->mark_running(id, t);
  }
  void mark_cancel_requested(std::string_view id) override { inner_->mark_cancel_requested(id); }
  void record_iteration(std::string_view id, const server::IterationUpdate& update,
                        const SwarmState& swarm) override {
    inner_->record_iteration(id, update, swarm);
  }
  void finish(std::string_view id, const server::JobOutcome& outcome) override {
    inner_->finish(id, outcome);
  }
  std::optional<std::vector<nlohmann::json>> history(std::string_view id,
                                                     std::size_t since) const override {
    return inner_->history(id, since);
  }
  std::optional<nlohmann::json> result(std::string_view id) const override {
    return inner_->result(id);
  }
  bool durable() const override { return inner_->durable(); }
  std::vector<server::JobSummary> unfinished() const override { return inner_->unfinished(); }
  server::ResumePoint rewind(std::string_view id) override { return inner_->rewind(id); }
  void suspend(std::string_view id, const std::optional<SwarmState>& swarm) override {
    inner_->suspend(id, swarm);
  }
  bool purge(std::string_view id) override { return inner_->purge(id); }
  std::size_t purge_finished_before(server::TimePoint cutoff) override {
    return inner_->purge_finished_before(cutoff);
  }

 private:
  std::unique_ptr<server::JobStore> inner_ = server::make_memory_job_store();
};

}  // namespace ehatune::test
