#pragma once
/// @file store_error.hpp
/// The error a job store raises when it cannot do what it was asked: the database is read-only,
/// full, corrupt, locked by another process, of a newer schema, or cannot be opened. The HTTP
/// layer answers it with 503 (`store_unavailable`); `ehatune serve` reports it at startup and
/// exits 2 without touching the database.

#include <stdexcept>
#include <string>
#include <string_view>

namespace ehatune::server {

class StoreError : public std::runtime_error {
 public:
  enum class Kind {
    unavailable,   ///< cannot be opened or read (missing directory, I/O error, ...)
    read_only,     ///< the file (or its directory) is not writable by this process
    full,          ///< the disk (or the configured page limit) is full
    corrupt,       ///< not a database, or a failed integrity check
    busy,          ///< locked by another connection for longer than the busy timeout
    in_use,        ///< another `ehatune serve` holds the database
    incompatible,  ///< written by a newer ehatune, or another application's database
  };
  StoreError(Kind kind, const std::string& message) : std::runtime_error(message), kind_(kind) {}
  [[nodiscard]] Kind kind() const { return kind_; }

 private:
  Kind kind_;
};

/// "read_only", "full", ...
[[nodiscard]] std::string_view to_string(StoreError::Kind kind);

}  // namespace ehatune::server
