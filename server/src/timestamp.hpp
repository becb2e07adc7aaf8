#pragma once
// RFC 3339 timestamps for the wire: UTC with microseconds, "2024-05-01T12:00:00.123456Z".

#include <string>

#include "ehatune/server/job_record.hpp"

namespace ehatune::server::detail {

[[nodiscard]] std::string format_timestamp(TimePoint time);

}  // namespace ehatune::server::detail
