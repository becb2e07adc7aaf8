// The progress view of a job: fraction, elapsed time and the ETA, for every state a job can be in,
// including one resumed after its service was down for a long time; and the job, progress and
// error documents as wire writes them and reads them back (wire/documents).

#include <gtest/gtest.h>

#include <chrono>

#include "api_error.hpp"
#include "ehatune/wire/documents.hpp"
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

TEST(JobDocumentJson, AJobRecordReadsBackAsTheClientsValues) {
  JobSummary j = running_job(25, 100, 10s);
  j.name = "rig 2";
  j.spec = nlohmann::json{{"name", "rig 2"}};
  j.best = JobBest{1.5e-4, "ok", nlohmann::json{{"kp", 400.0}}};
  j.cancel_requested = true;
  j.run_seconds = 10.0;
  const TimePoint now = *j.started_at + 10s;
  const nlohmann::json written = job_to_json(j, true, now);
  EXPECT_EQ(written.at("links").at("events"), "/v1/jobs/job-1/events");
  EXPECT_EQ(written.at("progress"), progress_to_json(j, now));
  EXPECT_FALSE(written.at("progress").contains("phase"));  // absent unless polishing

  const wire::doc::JobInfo read = wire::doc::job_info_from_json(written);
  EXPECT_EQ(read.id, "job-1");
  EXPECT_EQ(read.name, "rig 2");
  EXPECT_EQ(read.status, wire::doc::JobState::running);
  EXPECT_EQ(read.progress.iteration, 25U);
  EXPECT_EQ(read.progress.iterations, 100U);
  EXPECT_EQ(read.progress.evaluations, 100U);
  EXPECT_EQ(read.progress.fraction, 0.25);
  EXPECT_DOUBLE_EQ(*read.progress.eta_seconds, 30.0);
  EXPECT_EQ(read.best_cost, 1.5e-4);
  EXPECT_EQ(read.best_status, "ok");
  EXPECT_EQ(read.best_gains, j.best->gains);
  EXPECT_TRUE(read.cancel_requested);
  EXPECT_FALSE(read.finished_at.has_value());
  EXPECT_EQ(read.spec, j.spec);
  // What the client reads, the writer writes again: the document is its values.
  nlohmann::json again = wire::doc::to_json(read);
  EXPECT_EQ(again, written);

  // A failed job in a list: error, no spec.
  j.status = JobStatus::failed;
  j.error = JobError{"simulation_failed", "the best gains diverged"};
  j.finished_at = now;
  const wire::doc::JobInfo failed = wire::doc::job_info_from_json(job_to_json(j, false, now));
  EXPECT_EQ(failed.status, wire::doc::JobState::failed);
  EXPECT_TRUE(failed.finished());
  EXPECT_EQ(failed.error_code, "simulation_failed");
  EXPECT_EQ(failed.error_message, "the best gains diverged");
  EXPECT_TRUE(failed.spec.is_null());
}

TEST(JobDocumentJson, EveryStatusNameIsTheTables) {
  for (JobStatus s : kJobStatuses) {
    JobSummary j;
    j.id = "job-7";
    j.status = s;
    const auto read = wire::doc::job_info_from_json(job_to_json(j, false, TimePoint{}));
    EXPECT_EQ(wire::doc::to_string(read.status), to_string(s));
    EXPECT_EQ(read.finished(), is_finished(s));
  }
}

TEST(JobDocumentJson, ThePolishPhaseOfProgressRoundTrips) {
  wire::doc::JobProgressInfo p;
  p.iteration = 100;
  p.iterations = 100;
  p.fraction = 1.0;
  p.phase = wire::doc::Phase::polish;
  const nlohmann::json j = wire::doc::to_json(p);
  EXPECT_EQ(j.at("phase"), "polish");
  EXPECT_TRUE(j.at("eta_seconds").is_null());
  EXPECT_EQ(wire::doc::progress_from_json(j).phase, wire::doc::Phase::polish);
  nlohmann::json bad = j;
  bad["phase"] = "sanding";
  try {
    (void)wire::doc::progress_from_json(bad);
    ADD_FAILURE() << "accepted";
  } catch (const wire::doc::DocumentError& e) {
    EXPECT_EQ(e.path(), "/phase");
  }
}

TEST(ErrorDocumentJson, TheServersErrorBodyIsTheClientsErrorInfo) {
  const nlohmann::json body = error_body("invalid_value", "expected > 0", "/tuner/particles");
  EXPECT_EQ(body, nlohmann::json::parse(R"({"error": {"code": "invalid_value",
      "message": "expected > 0", "path": "/tuner/particles"}})"));
  const wire::doc::ErrorInfo e = wire::doc::error_from_json(body);
  EXPECT_EQ(e.code, "invalid_value");
  EXPECT_EQ(e.message, "expected > 0");
  EXPECT_EQ(e.path, "/tuner/particles");
  EXPECT_THROW((void)wire::doc::error_from_json(nlohmann::json{{"oops", 1}}),
               wire::doc::DocumentError);
  EXPECT_THROW((void)wire::doc::error_from_json(nlohmann::json{{"error", {{"message", "x"}}}}),
               wire::doc::DocumentError);
}

}  // namespace
}  // namespace ehatune::server::detail
