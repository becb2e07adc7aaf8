#pragma once
// A thin layer over libpq for the PostgreSQL job store: one connection (RAII), results, text
// parameters, transactions, a small pool, and the mapping of PostgreSQL errors to StoreError.
// Every value crosses as text: integers in decimal, doubles in their shortest exact form ("NaN",
// "Infinity" included), so what is written reads back bit for bit.

#include <libpq-fe.h>

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace ehatune::server::detail::pg {

/// One query parameter: text, or NULL.
using Param = std::optional<std::string>;
[[nodiscard]] Param param(std::int64_t v);
[[nodiscard]] Param param(std::uint64_t v);
[[nodiscard]] Param param(double v);
[[nodiscard]] Param param(std::string_view v);
[[nodiscard]] Param param(const char* v);
[[nodiscard]] Param param(bool v);
/// NULL when empty.
[[nodiscard]] Param optional_param(std::string_view v);

/// A query's result, freed on scope exit.
class Result {
 public:
  explicit Result(PGresult* r) : r_(r) {}
  ~Result() { PQclear(r_); }
  Result(Result&& o) noexcept : r_(o.r_) { o.r_ = nullptr; }
  Result& operator=(Result&&) = delete;
  Result(const Result&) = delete;
  Result& operator=(const Result&) = delete;

  [[nodiscard]] int rows() const { return PQntuples(r_); }
  [[nodiscard]] bool is_null(int row, int col) const { return PQgetisnull(r_, row, col) == 1; }
  [[nodiscard]] std::string text(int row, int col) const;
  [[nodiscard]] std::optional<std::string> optional_text(int row, int col) const;
  [[nodiscard]] std::int64_t integer(int row, int col) const;
  [[nodiscard]] std::optional<std::int64_t> optional_integer(int row, int col) const;
  [[nodiscard]] double real(int row, int col) const;
  [[nodiscard]] bool boolean(int row, int col) const;
  /// Rows an INSERT, UPDATE or DELETE changed.
  [[nodiscard]] std::size_t affected() const;

 private:
  PGresult* r_;
};

/// How to reach the server: a libpq URI ("postgresql://user@host:port/db") and what libpq is
/// told besides. The password, when given here, never appears in a message.
struct ConnectOptions {
  std::string uri;
  std::string password;          ///< empty: libpq's own (PGPASSWORD, PGPASSFILE, ~/.pgpass)
  std::string application_name;  ///< shown in pg_stat_activity
  /// A connection attempt, and an unacknowledged write on a dead link, give up after this long
  /// (libpq connect_timeout, tcp_user_timeout); keep-alives find a silent peer as fast.
  std::chrono::milliseconds network_timeout{5000};
};

/// `uri` without a password ("postgresql://user:***@host/db" -> "postgresql://user@host/db").
[[nodiscard]] std::string redact(std::string_view uri);

class Connection {
 public:
  /// Connects; throws StoreError(unavailable) when it cannot.
  explicit Connection(const ConnectOptions& options);
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  /// Runs one statement with text parameters; throws StoreError for what the server or the
  /// network refuses (see raise()), std::runtime_error for a statement the server rejects as
  /// wrong (a programming error).
  Result exec(std::string_view sql, const std::vector<Param>& params = {});
  /// True while the connection is usable; a broken one reconnects at the next reset().
  [[nodiscard]] bool ok() const { return PQstatus(conn_) == CONNECTION_OK; }
  /// Connects again; throws StoreError(unavailable) when it cannot.
  void reset();
  [[nodiscard]] PGconn* handle() { return conn_; }
  [[nodiscard]] const std::string& where() const { return where_; }

 private:
  [[noreturn]] void raise(PGresult* r, std::string_view sql);
  void connect();

  ConnectOptions options_;
  std::string where_;  ///< the redacted URI, for messages
  PGconn* conn_ = nullptr;
};

/// BEGIN on construction; ROLLBACK on scope exit unless commit() ran.
class Transaction {
 public:
  explicit Transaction(Connection& c);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void commit();

 private:
  Connection& c_;
  bool done_ = false;
};

/// A fixed number of connections, opened on first use and reopened after a failure.
class Pool {
 public:
  Pool(ConnectOptions options, std::size_t size);

  /// A connection held until it goes out of scope.
  class Lease {
   public:
    Lease(Pool& pool, std::unique_ptr<Connection> c) : pool_(pool), c_(std::move(c)) {}
    ~Lease() { pool_.give_back(std::move(c_)); }
    Lease(const Lease&) = delete;
    Lease& operator=(const Lease&) = delete;
    Connection& operator*() { return *c_; }
    Connection* operator->() { return c_.get(); }

   private:
    Pool& pool_;
    std::unique_ptr<Connection> c_;
  };
  /// Waits for a free connection; throws StoreError(unavailable) when it cannot connect.
  [[nodiscard]] Lease acquire();
  [[nodiscard]] const ConnectOptions& options() const { return options_; }

 private:
  void give_back(std::unique_ptr<Connection> c);

  ConnectOptions options_;
  std::mutex mutex_;
  std::condition_variable freed_;
  std::vector<std::unique_ptr<Connection>> idle_;
  std::size_t free_slots_;
};

}  // namespace ehatune::server::detail::pg
