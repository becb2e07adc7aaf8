// The progress view of a job: fraction, elapsed time and the ETA, for every state a job can be in,
// including one resumed after its service was down for a long time.

#include <gtest/gtest.h>

#include <chrono>

#include "job_json.hpp"

namespace ehatune::server::detail {
namespace {

using namespace std::chrono_literals;

JobSummary running_job(std::size_t iteration, std::size_t iterations,
                       std::chrono::seconds since_start) {
  JobSummary j;
  j.id = "job-1";
  j.status = JobStatus::running;
  j.progress = JobProgress{iteration, iterations, iteration * 4};
  const TimePoint now = std::chrono::system_clock::now();
  j.created_at = now - since_start;
  j.started_at = now - since_start;
  return j;
}

TEST(JobProgressJson, AQueuedJobHasNeitherElapsedTimeNorAnEta) {
  JobSummary j;
  j.progress = JobProgress{0, 100, 0};
  const nlohmann::json p = progress_to_json(j, std::chrono::system_clock::now());
  EXPECT_EQ(p.at("fraction"), 0.0);
  EXPECT_TRUE(p.at("elapsed_seconds").is_null());
  EXPECT_TRUE(p.at("eta_seconds").is_null());
}

TEST(JobProgressJson, TheEtaOfARunningJobComesFromItsRunningTimePerIteration) {
  // 25 of 100 iterations in 10 s of running time: 30 s to go.
  JobSummary j = running_job(25, 100, 10s);
  j.run_seconds = 10.0;
  const TimePoint now = *j.started_at + 10s;
  const nlohmann::json p = progress_to_json(j, now);
  EXPECT_EQ(p.at("fraction"), 0.25);
  EXPECT_DOUBLE_EQ(p.at("elapsed_seconds").get<double>(), 10.0);
  EXPECT_DOUBLE_EQ(p.at("eta_seconds").get<double>(), 30.0);
}

TEST(JobProgressJson, AJobResumedAfterDowntimeKeepsAnHonestEta) {
  // Started two hours ago, the service was down in between: 10 s of running time for 25 of 100
  // iterations still means 30 s to go, not six hours. Elapsed stays the wall time since start.
  JobSummary j = running_job(25, 100, 7200s);
  j.run_seconds = 10.0;
  const TimePoint now = *j.started_at + 7200s;
  const nlohmann::json p = progress_to_json(j, now);
  EXPECT_DOUBLE_EQ(p.at("elapsed_seconds").get<double>(), 7200.0);
  EXPECT_DOUBLE_EQ(p.at("eta_seconds").get<double>(), 30.0);
  // Without a recorded running time (an older record), the wall time is the estimate.
  j.run_seconds = 0.0;
  EXPECT_DOUBLE_EQ(progress_to_json(j, now).at("eta_seconds").get<double>(), 3.0 * 7200.0);
}

TEST(JobProgressJson, AFinishedJobIsCompleteWithNothingToGo) {
  JobSummary j = running_job(40, 100, 20s);
  j.status = JobStatus::succeeded;
  j.stop_reason = "stalled";
  j.finished_at = *j.started_at + 20s;
  const nlohmann::json p = progress_to_json(j, *j.finished_at + 1h);
  EXPECT_EQ(p.at("fraction"), 1.0);  // it ended on its own (the stall rule)
  EXPECT_DOUBLE_EQ(p.at("elapsed_seconds").get<double>(), 20.0);
  EXPECT_EQ(p.at("eta_seconds"), 0.0);
  // Cancelled: it did not complete.
  j.status = JobStatus::cancelled;
  j.stop_reason = "cancelled";
  EXPECT_EQ(progress_to_json(j, *j.finished_at).at("fraction"), 0.4);
}

}  // namespace
}  // namespace ehatune::server::detail
