#pragma once
// CPU time of the benchmark process, for figures a loaded machine inflates less than wall time.

#include <sys/resource.h>

namespace ehatune::bench {

/// CPU seconds of the whole process so far (all threads, user and system).
inline double process_cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  const auto sec = [](const timeval& t) {
    return static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_usec);
  };
  return sec(u.ru_utime) + sec(u.ru_stime);
}

}  // namespace ehatune::bench
