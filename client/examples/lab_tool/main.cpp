// A small lab tool on ehatune::client: submits a tuning job for the rig's SMC, follows it, and
// prints the tuned gains. It needs only the installed client package (nlohmann-json and
// cpp-httplib), no engine: the spec is a JSON document, the answers are plain values. Usage:
// lab_tool [URL] (default: EHATUNE_URL, else http://127.0.0.1:8080). Exit status 0 when the job
// succeeded.

#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>

#include "ehatune/client/client.hpp"

int main(int argc, char** argv) {
  const char* env = std::getenv("EHATUNE_URL");
  const std::string url = argc > 1 ? argv[1] : (env != nullptr ? env : "http://127.0.0.1:8080");

  // The job as a spec document (README.md "Job spec"): the paper rig and controller (the
  // defaults), a short run and a small swarm.
  const nlohmann::json spec{{"name", "lab tool"},
                            {"simulation", {{"duration", 0.1}}},
                            {"tuner", {{"particles", 6}, {"iterations", 10}}}};

  ehatune::client::ClientOptions options;
  options.timeout = std::chrono::seconds(20);
  const ehatune::client::Client client(url, options);

  const auto job = client.submit(spec);
  if (!job) {
    std::cerr << "lab_tool: submit failed: " << job.error().describe() << "\n";
    return 1;
  }
  std::cout << "submitted " << job->id << " to " << client.url() << "\n";

  const auto done = client.wait(
      job->id,
      [](const ehatune::client::IterationProgress& p) {
        std::printf("iteration %zu/%zu  gbest %.8g\n", p.iteration, p.total_iterations,
                    p.gbest_cost);
      },
      std::chrono::minutes(5));
  if (!done) {
    std::cerr << "lab_tool: " << done.error().describe() << "\n";
    return 1;
  }
  if (done->status != ehatune::client::JobState::succeeded) {
    std::cerr << "lab_tool: " << job->id << " ended " << ehatune::client::to_string(done->status)
              << "\n";
    return 1;
  }

  const auto result = client.result(job->id);
  if (!result) {
    std::cerr << "lab_tool: " << result.error().describe() << "\n";
    return 1;
  }
  const ehatune::client::PidGains& g = result->gains.parallel;
  std::printf("gains: kp %.4f  ki %.6g  kd %.6f\n", g.kp, g.ki, g.kd);
  std::printf("rmse %.8f m after %zu evaluations\n", result->metrics.rmse, result->evaluations);
  return 0;
}
