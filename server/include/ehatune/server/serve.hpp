#pragma once
/// @file serve.hpp
/// `ehatune serve`: run the service in the foreground until SIGTERM or SIGINT.

#include <iosfwd>

#include "ehatune/server/config.hpp"

namespace ehatune::server {

/// Binds, prints `listening on http://HOST:PORT ...` to `out`, serves, and on SIGTERM or SIGINT
/// shuts down gracefully (Service::shutdown: new jobs refused, queued and running jobs cancelled
/// and kept with their history, requests in flight answered), prints what it cancelled and
/// returns 0. The access log goes to `log`, one JSON object per line. Throws std::runtime_error
/// when it cannot bind.
int serve(const ServerConfig& config, std::ostream& out, std::ostream& log);

}  // namespace ehatune::server
